"""Shared test settings: CI runs hypothesis derandomized, so a red run is reproducible."""

import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True, print_blob=True)
settings.register_profile("dev", print_blob=True)
settings.load_profile("ci" if os.environ.get("CI") else "dev")

# The rotor stage's compiled solvers (quadopt.optimisation._compiled): the suite uses those already
# on disk but never compiles new ones on a miss (a few seconds per problem size, which a fresh CI
# machine would pay for every size the suite meets); tests/test_compiled_solvers.py builds its own.
os.environ.setdefault("QUADOPT_COMPILED_SOLVERS", "cache")
