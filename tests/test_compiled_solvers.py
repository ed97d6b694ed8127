"""The rotor stage's compiled SQP solvers (quadopt.optimisation._compiled, issue 13): the same
answers as the solver on CasADi's graph, iterate for iterate; loaded without building the graph;
a damaged cache file rebuilt and said once, in a fresh process as a user's next run meets it."""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from quadopt import Vehicle, figure1, repair
from quadopt.optimisation import _compiled, _rotor_nlp
from quadopt.optimisation._coefficients import _base_phases
from quadopt.optimisation._projection import _clarabel_projection
from quadopt.optimisation._rotor_nlp import _bounds, _NlpFamily
from quadopt.optimisation._solvers import SOLVERS, solve_ipopt
from quadopt.trajectories.fourier import as_yaw

ROOT = Path(__file__).parent.parent
FMA = Vehicle.preset("fma2011")
CC = _compiled.compiler()
#: The compiled functions are CasADi's own C of the same graph (no fast-math, no FMA contraction
#: on this target): the same arithmetic up to the order CasADi's virtual machine keeps, so the
#: answers agree to rounding.
ATOL_SAME = 1e-12
#: A build takes a few seconds per solver; a hang is what this guards against.
TIMEOUT_S = 400


@pytest.fixture(scope="module")
def cache(tmp_path_factory) -> Path:
    assert CC is not None, "no C compiler (cc, gcc or $CC): the compiled solvers cannot be tested"
    return tmp_path_factory.mktemp("solvers")


@pytest.fixture
def policy(monkeypatch, cache):
    """Set the policy and the cache for one test, with the in-memory solver cache emptied before
    and after (its keys do not name the policy)."""
    def use(name: str) -> None:
        monkeypatch.setenv("QUADOPT_CACHE", str(cache))
        monkeypatch.setenv("QUADOPT_COMPILED_SOLVERS", name)
        SOLVERS.clear()
    yield use
    SOLVERS.clear()


def _libraries(cache: Path) -> list[Path]:
    return sorted(cache.glob("quadopt_sqp_*.so"))


def _sampled_solve(intent, slots: int | None = None):
    """The rotor stage's first solve (every base sample carried) from the Clarabel warm start."""
    yaw = as_yaw(0.0)
    base = _base_phases(intent, yaw, False)
    slots = slots or base.size
    phases = np.resize(base, slots)
    proj = _clarabel_projection(intent, FMA, base, np.ones((2 * intent.n_harmonics, 3)))[0]
    nlp = _NlpFamily(FMA, intent.n_harmonics, "coef", False, 0.0)(slots, method="sqp")
    c0 = np.vstack([intent.a, intent.b])
    p = np.concatenate([phases, c0.T.ravel(), np.ones(c0.size), [intent.omega], [0.0]])
    lbg, ubg, _ = _bounds(FMA, np.ones(slots, dtype=bool), 0.0)
    return solve_ipopt(nlp.solver, proj.T.ravel(), lbg=lbg, ubg=ubg, p=p, status=nlp.method.status)


@pytest.mark.parametrize("slots", [24, 8])
def test_a_compiled_solver_answers_as_the_graph_solver_iterate_for_iterate(policy, cache, slots):
    intent = figure1().with_omega(2 * math.pi / 4.0)
    policy("off")
    graph = _sampled_solve(intent, slots)
    policy("build")
    compiled = _sampled_solve(intent, slots)
    assert len(_libraries(cache)) >= 1
    assert compiled.status is graph.status and compiled.status.ok
    assert compiled.iterations == graph.iterations
    np.testing.assert_allclose(compiled.x, graph.x, rtol=0, atol=ATOL_SAME)
    np.testing.assert_allclose(compiled.lam_g, graph.lam_g, rtol=0, atol=ATOL_SAME)


def test_two_compiled_solvers_live_side_by_side_in_one_process(policy):
    """Every library exports the same names (nlp_fg, ...): each solver must call its own."""
    intent = figure1().with_omega(2 * math.pi / 4.0)
    policy("off")
    want = [_sampled_solve(intent, s).x for s in (8, 24)]
    policy("build")
    got = [_sampled_solve(intent, s).x for s in (8, 24, 8)]
    for w, g in zip(want + want[:1], got):
        np.testing.assert_allclose(g, w, rtol=0, atol=ATOL_SAME)


def test_a_repair_on_compiled_solvers_equals_the_repair_on_the_graph(policy):
    intent = figure1().with_omega(2 * math.pi / 4.0)
    policy("off")
    graph = repair(intent, FMA)
    policy("build")
    compiled = repair(intent, FMA)
    assert compiled.feasible and compiled.status == graph.status
    assert (compiled.iterations, compiled.checks, compiled.refinements) == \
        (graph.iterations, graph.checks, graph.refinements)
    for a, b in ((compiled.primitive.a, graph.primitive.a), (compiled.primitive.b, graph.primitive.b)):
        np.testing.assert_allclose(a, b, rtol=0, atol=ATOL_SAME)


def test_a_cached_solver_is_loaded_without_building_the_graph(policy, monkeypatch):
    intent = figure1().with_omega(2 * math.pi / 4.0)
    policy("build")
    want = _sampled_solve(intent, 24)
    policy("cache")

    def no_graph(*args, **kwargs):
        raise AssertionError("the graph was built although the cache holds the solver")

    monkeypatch.setattr(_rotor_nlp, "_build", no_graph)
    monkeypatch.setattr(_rotor_nlp, "_one_sample", no_graph)
    got = _sampled_solve(intent, 24)
    np.testing.assert_allclose(got.x, want.x, rtol=0, atol=ATOL_SAME)


def test_the_cache_policy_never_compiles_and_off_never_loads(policy, tmp_path, monkeypatch):
    intent = figure1().with_omega(2 * math.pi / 4.0)
    policy("cache")
    monkeypatch.setenv("QUADOPT_CACHE", str(tmp_path))  # an empty cache
    a = _sampled_solve(intent, 12)
    assert not _libraries(tmp_path)
    policy("off")
    monkeypatch.setenv("QUADOPT_CACHE", str(tmp_path))
    b = _sampled_solve(intent, 12)
    assert a.iterations == b.iterations and not _libraries(tmp_path)


def test_the_background_builder_compiles_what_a_process_met_for_the_next(policy, tmp_path, monkeypatch):
    """The default: a miss solves on the graph (no wait) and leaves a job; the background builder
    compiles it, and the next process (here: the solver cache emptied) loads it, same answer."""
    intent = figure1().with_omega(2 * math.pi / 4.0)
    cache = tmp_path / "cache"
    policy("background")
    monkeypatch.setenv("QUADOPT_CACHE", str(cache))
    first = _sampled_solve(intent, 24)
    builder = _compiled._BUILDERS.pop(str(cache))
    assert builder.wait(timeout=TIMEOUT_S) == 0
    assert len(_libraries(cache)) == 1 and not list(_compiled._jobs(cache).glob("*"))
    SOLVERS.clear()
    monkeypatch.setattr(_rotor_nlp, "_build", None)  # the graph is not built again: loaded
    again = _sampled_solve(intent, 24)
    assert again.iterations == first.iterations
    np.testing.assert_allclose(again.x, first.x, rtol=0, atol=ATOL_SAME)


#: A fresh process: one sampled solve (of argv[1] slots), its coefficients to full precision.
PROBE = """
import math, sys, quadopt as q
import test_compiled_solvers as t
res = t._sampled_solve(q.figure1().with_omega(2 * math.pi / 4.0), int(sys.argv[1]))
print(res.status.value, " ".join(repr(float(v)) for v in res.x))
"""


def _probe(cache: Path, slots: int = 24) -> subprocess.CompletedProcess:
    env = dict(os.environ, QUADOPT_CACHE=str(cache), QUADOPT_COMPILED_SOLVERS="build",
               PYTHONPATH=os.pathsep.join([str(ROOT / "src"), str(ROOT / "tests")]))
    return subprocess.run([sys.executable, "-c", PROBE, str(slots)], capture_output=True, text=True,
                          env=env, timeout=TIMEOUT_S)


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> tuple[Path, str, Path]:
    """A cache holding one good solver (24 slots), the answer it gives, and a good library of
    another problem (8 slots)."""
    cache = tmp_path_factory.mktemp("probe")
    r = _probe(cache)
    assert r.returncode == 0 and r.stdout.startswith("solved"), r.stderr
    assert len(_libraries(cache)) == 1 and r.stderr == ""
    other = tmp_path_factory.mktemp("other")
    assert _probe(other, 8).returncode == 0
    return cache, r.stdout, _libraries(other)[0]


@pytest.mark.parametrize("damage", ["truncate", "empty", "garbage", "flip", "wrong answer"])
def test_a_damaged_cached_solver_is_rebuilt_and_said_once(built, tmp_path, damage):
    cache = tmp_path / "cache"
    shutil.copytree(built[0], cache)
    lib = _libraries(cache)[0]
    data = lib.read_bytes()
    if damage == "truncate":
        lib.write_bytes(data[: len(data) // 3])
    elif damage == "empty":
        lib.write_bytes(b"")
    elif damage == "garbage":
        lib.write_bytes(os.urandom(4096))
    elif damage == "flip":
        lib.write_bytes(data[:5000] + bytes([data[5000] ^ 0xFF]) + data[5001:])
    else:  # another problem's good library, named for its own bytes: only its answer is wrong
        lib.unlink()
        other = built[2]
        shutil.copy(other, lib.with_name(lib.name.rsplit("_", 1)[0] + f"_{_compiled._digest(other)}.so"))
    r = _probe(cache)
    assert r.returncode == 0, r.stderr
    assert r.stdout == built[1]
    assert r.stderr.count("is damaged") == 1, r.stderr
    assert len(_libraries(cache)) == 1
    again = _probe(cache)
    assert again.stdout == built[1] and again.stderr == ""  # trusted silently next time
