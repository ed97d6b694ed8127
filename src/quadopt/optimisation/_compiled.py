"""The rotor stage's SQP solvers compiled to C once per machine and kept on disk, like the checker's
kernel: a new process loads a verified shared library in about a millisecond instead of tracing the
physics and building CasADi's graph (40-60 ms for the first solver of a process), and each SQP
iteration evaluates the constraint Jacobian in compiled code instead of CasADi's virtual machine
(about ten times faster per solve; ``benchmarks/results/repair_speed.md``).

The library is the solver's own oracle functions (``nlp_fg``, ``nlp_jac_fg``, ``nlp_grad``)
emitted by CasADi (``Function.generate_dependencies``) from the very graph :func:`_rotor_nlp._build`
builds, and ``nlpsol(..., "sqpmethod", library)`` solves on them: the same arithmetic, the same
iterates (the tests compare every iterate's answer to 1e-12 and the iteration counts). CasADi's own
serialisation (``Function.serialize``) was measured and not used: deserialising a solver takes
longer than building it (20-24 ms against 14 ms unexpanded; an expanded one is 10 MB and 130-270 ms).

Keyed without building the graph (:func:`recipe`): the text of the modules that write the
expressions, CasADi's version, the compiler and every argument of the build. The file's name
carries the SHA-256 of its bytes, checked before it is loaded; after loading, the constraint and
objective functions must give a known answer (hover: the rotors carry the mixer's share of g, the
objective its closed form), else the file is removed, said once, and built again. The compiler runs with the
kernel's time limit in its own process group (:mod:`quadopt.physics._kernel_cache`).

``$QUADOPT_COMPILED_SOLVERS`` picks the policy: ``build`` (the default: compile on a miss, a few
seconds once per machine and problem size), ``cache`` (use what is on disk, never compile: the
test suite runs so), ``off`` (CasADi's virtual machine always, as before).
"""

from __future__ import annotations

import enum
import hashlib
import logging
import math
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any, Callable

import numpy as np

from quadopt._cache import cache_dir
from quadopt.physics._kernel_cache import (
    _BUILD_PREFIX,
    KernelUnavailable,
    _compile,
    _digest,
    clean_stale_builds,
)

log = logging.getLogger(__name__)

_STEM = "quadopt_sqp"
#: The known answer must come out to rounding: hover is a handful of operations from g / 4.
RTOL_KNOWN_ANSWER = 1e-12
#: What CasADi's sqpmethod calls on a library (limited-memory Hessian: no ``nlp_hess_l``).
SYMBOLS = ("nlp_fg", "nlp_jac_fg", "nlp_grad")
_SAID: set[str] = set()  # damage said once per file name and process


class Policy(enum.Enum):
    """When a compiled solver is used (``$QUADOPT_COMPILED_SOLVERS``)."""

    BUILD = "build"  # compile on a miss, then load
    CACHE = "cache"  # load what is on disk; on a miss CasADi's virtual machine
    OFF = "off"  # never

    @classmethod
    def current(cls) -> Policy:
        text = os.environ.get("QUADOPT_COMPILED_SOLVERS", "build").strip().lower()
        try:
            return cls(text)
        except ValueError:
            return cls.BUILD


def compiler() -> str | None:
    """The C compiler: ``$CC``, else ``cc``, else ``gcc``; None without one."""
    return os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")


def recipe(build_args: tuple, builder: str) -> str:
    """The cache key of a rotor-stage solver: the SHA-256 of everything the library is made of,
    without building it (the modules that write its expressions, ``builder`` the file of the one
    that poses the NLP, CasADi's version, the compiler, the build's arguments: vehicle by value,
    N, slots, mode, free tempo, yaw, options)."""
    import casadi as ca

    from quadopt.optimisation import _solvers
    from quadopt.physics import dynamics, jet, vehicle

    parts = [Path(m.__file__).read_text(encoding="utf-8")  # type: ignore[arg-type]
             for m in (dynamics, jet, vehicle, _solvers)]
    parts.append(Path(builder).read_text(encoding="utf-8"))
    parts += [Path(__file__).read_text(encoding="utf-8"), ca.__version__, compiler() or "",
              repr(build_args)]
    return hashlib.sha256("\0".join(parts).encode()).hexdigest()[:16]


def known_answer(path: Path, n: int, slots: int, mode: str, omega_free: bool, varying_yaw: bool,
                 hover: np.ndarray, lag: bool) -> bool:
    """Hover (no oscillation) at every slot: the rotors carry ``hover`` (4,), the mixer's thrust
    column times g (eq. 8 at zero torque; g / 4 each on a symmetric vehicle; with motor lag each
    command row u_i / sqrt(f_i) is sqrt(f_i)), and the objective is its closed form 1/2 sum w T^2
    for the target T; at the intent's tempo the tempo term is zero."""
    import casadi as ca

    fg = ca.external("nlp_fg", str(path))
    rng = np.random.default_rng(13)
    target = rng.normal(size=(2 * n, 3))
    w = 1.0 + rng.random((2 * n, 3))
    omega0 = 2.0
    x = [np.zeros(6 * n)] if mode == "coef" else [np.zeros(1)]
    if omega_free:
        x.append([omega0])
    p = [np.linspace(0.0, 2 * math.pi, slots, endpoint=False), target.T.ravel(), w.T.ravel(),
         [omega0], [1.0]]
    if varying_yaw:
        p.append(np.zeros((4 if lag else 3) * slots))
    out = fg(np.concatenate([np.ravel(v) for v in x]), np.concatenate([np.ravel(v) for v in p]))
    f, g = float(out[0]), np.asarray(out[1], dtype=float).ravel()
    want_g = np.tile(hover, slots)
    if lag:
        want_g = np.concatenate([want_g, np.sqrt(want_g)])
    want_f = 0.5 * float(np.sum(w * target**2))
    return bool(g.shape == want_g.shape and np.allclose(g, want_g, rtol=RTOL_KNOWN_ANSWER, atol=0)
                and math.isclose(f, want_f, rel_tol=RTOL_KNOWN_ANSWER))


def _say(path: Path, reason: str) -> None:
    if path.name not in _SAID:
        _SAID.add(path.name)
        log.warning("quadopt: the cached solver %s is damaged (%s); building it again", path, reason)


def cached_solver(key: str, make_solver: Callable[[], Any], known: Callable[[Path], bool],
                  options: dict[str, Any]) -> Any | None:
    """The compiled sqpmethod of ``key`` with ``options``: loaded from the cache when a verified
    library is there; else, with the policy ``build``, compiled from ``make_solver()`` (the graph
    solver, whose oracle functions are emitted), verified and kept. None when no compiled solver
    can be had (policy, no compiler, a failed build): the caller uses the graph solver."""
    import casadi as ca

    policy = Policy.current()
    if policy is Policy.OFF:
        return None
    cache = cache_dir()
    path = _verified(cache, key, known)
    if path is None and policy is Policy.BUILD:
        path = _build(cache, key, make_solver, known)
    if path is None:
        return None
    return ca.nlpsol(_STEM, "sqpmethod", str(path), options)


def _verified(cache: Path, key: str, known: Callable[[Path], bool]) -> Path | None:
    """The cached library of ``key`` whose bytes match its name and whose known answer holds;
    damaged ones are removed (and said once)."""
    if not cache.is_dir():
        return None
    for path in sorted(cache.glob(f"{_STEM}_{key}_*.so")):
        want = path.stem[len(f"{_STEM}_{key}_"):]
        try:
            if path.stat().st_size > 0 and _digest(path) == want:
                if known(path):
                    return path
                reason = "it gives a wrong answer on its known case"
            else:
                reason = "its bytes do not match the checksum in its name (truncated or overwritten)"
        except (OSError, RuntimeError) as e:  # CasADi raises RuntimeError on a bad library
            reason = " ".join(str(e).split())[:200]
        _say(path, reason)
        path.unlink(missing_ok=True)
    return None


def _build(cache: Path, key: str, make_solver: Callable[[], Any],
           known: Callable[[Path], bool]) -> Path | None:
    cc = compiler()
    if cc is None:
        return None
    try:
        cache.mkdir(parents=True, exist_ok=True)
        clean_stale_builds(cache)
        workdir = Path(tempfile.mkdtemp(prefix=f"{_BUILD_PREFIX}{os.getpid()}-", dir=cache))
    except OSError as e:
        log.debug("quadopt: no compiled solver (%s)", e)
        return None
    try:
        solver = make_solver()
        here = os.getcwd()
        os.chdir(workdir)  # generate_dependencies writes into the working directory
        try:
            solver.generate_dependencies("nlp.c")
        finally:
            os.chdir(here)
        src = (workdir / "nlp.c").read_text(encoding="utf-8")
        # -O1: half of -O2's compile time (1.8 against 3.3 s of CPU at N = 3) for solves as fast
        built = _compile(cc, src, workdir, "-O1")
        if not known(built):
            raise KernelUnavailable("the compiled solver gives a wrong answer on its known case")
        final = cache / f"{_STEM}_{key}_{_digest(built)}.so"
        os.replace(built, final)  # atomic: concurrent builders agree, readers see whole files
        return final
    except (OSError, RuntimeError, KernelUnavailable) as e:
        log.warning("quadopt: the rotor stage's solver is not compiled (%s); CasADi evaluates it", e)
        return None
    finally:
        shutil.rmtree(workdir, ignore_errors=True)
