"""The rotor stage's SQP solvers compiled to C once per machine and kept on disk, like the checker's
kernel: a new process loads a verified shared library in about a millisecond instead of tracing the
physics and building CasADi's graph (40-60 ms for the first solver of a process), and each SQP
iteration evaluates the constraint Jacobian in compiled code instead of CasADi's virtual machine
(about ten times faster per solve; ``benchmarks/results/repair_speed.md``).

The library is the solver's own oracle functions (``nlp``, ``nlp_fg``, ``nlp_jac_fg``,
``nlp_grad``) emitted by CasADi's code generator from the very graph :func:`_rotor_nlp._build`
builds, and ``nlpsol(..., "sqpmethod", library)`` solves on them: the same arithmetic, the same
iterates (the tests compare the answers to 1e-12 and the iteration counts). CasADi's own
serialisation (``Function.serialize``) was measured and not used: deserialising a solver takes
longer than building it (20-24 ms against 14 ms unexpanded; an expanded one is 10 MB and 130-270 ms).

Keyed without building the graph (:func:`recipe`): the text of the modules that write the
expressions, CasADi's version, the compiler and every argument of the build. The file's name
carries the SHA-256 of its bytes, checked before it is loaded; after loading, the constraint and
objective functions must give a known answer (hover: the rotors carry the mixer's share of g,
the objective its closed form), else the file is removed, said once, and built again. The
compiler runs with the kernel's time limit in its own process group
(:mod:`quadopt.physics._kernel_cache`).

``$QUADOPT_COMPILED_SOLVERS`` picks the policy on a miss:

- ``background`` (the default): this process solves on the graph solver, as before, and leaves
  the build's arguments as a job (about a millisecond) for one background builder per cache (a
  detached, low-priority Python process), which builds the graph, emits its C and compiles it,
  so that the next process loads the library; 1-2 s of CPU per problem size that no user waits for;
- ``build``: compile now and use it (benchmarks and the tests of this module);
- ``cache``: load what is on disk, never compile (the test suite: a fresh CI machine would
  otherwise compile every size the suite meets);
- ``off``: CasADi's virtual machine always, as before.
"""

from __future__ import annotations

import enum
import hashlib
import json
import logging
import math
import os
import pickle
import shutil
import subprocess
import sys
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
_BUILDERS: dict[str, subprocess.Popen] = {}  # the background builder this process started, by cache


class Policy(enum.Enum):
    """When a compiled solver is used (``$QUADOPT_COMPILED_SOLVERS``)."""

    BACKGROUND = "background"  # on a miss the graph solver; compiled by a background builder
    BUILD = "build"  # compile on a miss, then load
    CACHE = "cache"  # load what is on disk; on a miss CasADi's virtual machine
    OFF = "off"  # never

    @classmethod
    def current(cls) -> Policy:
        text = os.environ.get("QUADOPT_COMPILED_SOLVERS", "background").strip().lower()
        try:
            return cls(text)
        except ValueError:
            return cls.BACKGROUND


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


def known_answer(path: Path, meta: dict[str, Any]) -> bool:
    """Hover (no oscillation) at every slot: the rotors carry ``meta["hover"]`` (4,), the mixer's
    thrust column times g (eq. 8 at zero torque; g / 4 each on a symmetric vehicle; with motor lag
    each command row u_i / sqrt(f_i) is sqrt(f_i)), and the objective is its closed form
    1/2 sum w T^2 for the target T; at the intent's tempo the tempo term is zero. ``meta``: the
    build's n, slots, mode, omega_free, varying_yaw, hover, lag (:func:`meta`)."""
    import casadi as ca

    n, slots, lag = meta["n"], meta["slots"], meta["lag"]
    fg = ca.external("nlp_fg", str(path))
    rng = np.random.default_rng(13)
    target = rng.normal(size=(2 * n, 3))
    w = 1.0 + rng.random((2 * n, 3))
    omega0 = 2.0
    x = [np.zeros(6 * n)] if meta["mode"] == "coef" else [np.zeros(1)]
    if meta["omega_free"]:
        x.append([omega0])
    p = [np.linspace(0.0, 2 * math.pi, slots, endpoint=False), target.T.ravel(), w.T.ravel(),
         [omega0], [1.0]]
    if meta["varying_yaw"]:
        p.append(np.zeros((4 if lag else 3) * slots))
    out = fg(np.concatenate([np.ravel(v) for v in x]), np.concatenate([np.ravel(v) for v in p]))
    f, g = float(out[0]), np.asarray(out[1], dtype=float).ravel()
    want_g = np.tile(np.asarray(meta["hover"], dtype=float), slots)
    if lag:
        want_g = np.concatenate([want_g, np.sqrt(want_g)])
    want_f = 0.5 * float(np.sum(w * target**2))
    return bool(g.shape == want_g.shape and np.allclose(g, want_g, rtol=RTOL_KNOWN_ANSWER, atol=0)
                and math.isclose(f, want_f, rel_tol=RTOL_KNOWN_ANSWER))


def meta(n: int, slots: int, mode: str, omega_free: bool, varying_yaw: bool, hover: Any,
         lag: bool) -> dict[str, Any]:
    """What :func:`known_answer` needs of a build (JSON, so that a background build reads it)."""
    return {"n": n, "slots": slots, "mode": mode, "omega_free": omega_free, "varying_yaw": varying_yaw,
            "hover": [float(v) for v in hover], "lag": lag}


def _say(path: Path, reason: str) -> None:
    if path.name not in _SAID:
        _SAID.add(path.name)
        log.warning("quadopt: the cached solver %s is damaged (%s); building it again", path, reason)


def cached_solver(key: str, make_solver: Callable[[], Any], info: dict[str, Any],
                  options: dict[str, Any], job: tuple[Callable[..., Any], tuple]) -> Any | None:
    """The compiled sqpmethod of ``key`` with ``options``, loaded from the cache when a verified
    library is there. On a miss, by the policy: ``background`` leaves ``job`` (a module-level
    function and its arguments that build the graph solver, pickled: the background builder
    builds the graph and writes the C, so that this process pays about a millisecond) and
    starts the builder; ``build`` compiles the C of ``make_solver()`` (the graph solver, whose
    oracle functions are emitted) now. None when no compiled solver is loaded (the caller uses
    the graph solver)."""
    import casadi as ca

    policy = Policy.current()
    if policy is Policy.OFF:
        return None
    cache = cache_dir()
    path = _verified(cache, key, info)
    if path is None and compiler() is not None:
        if policy is Policy.BACKGROUND:
            _queue(cache, key, pickle.dumps((job, info)))
        elif policy is Policy.BUILD:
            try:
                path = _build(cache, key, _source(make_solver(), info), info)
            except (OSError, RuntimeError) as e:
                log.warning("quadopt: the rotor stage's solver is not compiled (%s)", e)
    if path is None:
        return None
    return ca.nlpsol(_STEM, "sqpmethod", str(path), options)


def _source(solver: Any, info: dict[str, Any]) -> str:
    """The C of a graph solver's oracle and of the functions it evaluates (what
    ``generate_dependencies`` writes, without its working-directory file), headed by ``info``."""
    import casadi as ca

    gen = ca.CodeGenerator("nlp.c", {"with_header": False})
    gen.add(solver.oracle())
    for name in solver.get_function():
        gen.add(solver.get_function(name))
    return f"/* quadopt {json.dumps(info)} */\n" + gen.dump()


def _verified(cache: Path, key: str, info: dict[str, Any]) -> Path | None:
    """The cached library of ``key`` whose bytes match its name and whose known answer holds;
    damaged ones are removed (and said once)."""
    if not cache.is_dir():
        return None
    for path in sorted(cache.glob(f"{_STEM}_{key}_*.so")):
        want = path.stem[len(f"{_STEM}_{key}_"):]
        try:
            if path.stat().st_size > 0 and _digest(path) == want:
                if known_answer(path, info):
                    return path
                reason = "it gives a wrong answer on its known case"
            else:
                reason = "its bytes do not match the checksum in its name (truncated or overwritten)"
        except (OSError, RuntimeError) as e:  # CasADi raises RuntimeError on a bad library
            reason = " ".join(str(e).split())[:200]
        _say(path, reason)
        path.unlink(missing_ok=True)
    return None


def _build(cache: Path, key: str, src: str, info: dict[str, Any]) -> Path | None:
    """Compile ``src``, check its known answer, and move it into the cache under its checksum."""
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
        # -O1: half of -O2's compile time (1.8 against 3.3 s of CPU at N = 3) for solves as fast
        built = _compile(cc, src, workdir, "-O1")
        if not known_answer(built, info):
            raise KernelUnavailable("the compiled solver gives a wrong answer on its known case")
        final = cache / f"{_STEM}_{key}_{_digest(built)}.so"
        os.replace(built, final)  # atomic: concurrent builders agree, readers see whole files
        return final
    except (OSError, RuntimeError, KernelUnavailable) as e:
        log.warning("quadopt: the rotor stage's solver is not compiled (%s); CasADi evaluates it", e)
        return None
    finally:
        shutil.rmtree(workdir, ignore_errors=True)


def _jobs(cache: Path) -> Path:
    return cache / f"{_STEM}_jobs"


def _queue(cache: Path, key: str, payload: bytes) -> None:
    """Leave ``payload`` as a job for the background builder and start one unless one runs."""
    try:
        jobs = _jobs(cache)
        jobs.mkdir(parents=True, exist_ok=True)
        job = jobs / f"{key}.job"
        if job.exists():
            return  # queued already (by this process or another)
        tmp = job.with_name(f"{job.name}.{os.getpid()}.tmp")
        tmp.write_bytes(payload)
        os.replace(tmp, job)  # atomic: the builder reads whole jobs
        started = _BUILDERS.get(str(cache))
        if (started is not None and started.poll() is None) or _busy(cache):
            return  # a builder runs (or is starting: it takes the lock once imported)
        _BUILDERS[str(cache)] = subprocess.Popen(
            [sys.executable, "-c", _BUILDER, str(cache)], stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
            env={**os.environ, "PYTHONPATH": _here_on_path()})
    except OSError as e:
        log.debug("quadopt: the solver is not queued for compiling (%s)", e)


def _here_on_path() -> str:
    """This quadopt first on the background builder's path (it may run from a source tree)."""
    src = str(Path(__file__).resolve().parents[2])
    return os.pathsep.join([src, *[p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]])


def _lock(cache: Path):
    import fcntl

    fh = (cache / f"{_STEM}.lock").open("a")
    try:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        fh.close()
        return None
    return fh


def _busy(cache: Path) -> bool:
    """Whether a background builder holds the cache's lock."""
    fh = _lock(cache)
    if fh is None:
        return True
    fh.close()
    return False


#: The background builder's process: low priority from its first instruction (before it imports
#: quadopt), so that the user's process that started it keeps the CPU.
_BUILDER = ("import os, sys; os.nice(10)\n"
            "from pathlib import Path\n"
            "from quadopt.optimisation._compiled import run_jobs\n"
            "run_jobs(Path(sys.argv[1]))\n")


def run_jobs(cache: Path) -> int:
    """The background builder: build the graph solver of every job in ``cache``, emit its C,
    compile, verify and keep it (one builder per cache), until none is left; returns how many
    libraries it built. A job is a pickle this user's quadopt wrote into this user's cache (as
    trusted as the libraries beside it)."""
    fh = _lock(cache)
    if fh is None:
        return 0  # another builder runs and picks up every job
    built = 0
    try:
        while True:
            jobs = sorted(_jobs(cache).glob("*.job"), key=lambda p: p.stat().st_mtime)
            if not jobs:
                return built
            job = jobs[0]
            try:
                (make, args), info = pickle.loads(job.read_bytes())
                key = job.stem
                if _verified(cache, key, info) is None and \
                        _build(cache, key, _source(make(*args), info), info) is not None:
                    built += 1
            except (OSError, ValueError, RuntimeError, pickle.UnpicklingError, AttributeError,
                    ImportError, TypeError) as e:
                log.debug("quadopt: job %s dropped (%s)", job, e)
            job.unlink(missing_ok=True)
    finally:
        fh.close()
