"""Benchmark (issue 13): the repair's speed where users wait, beside a baseline tree in the same run.

- ``cli``: ``quadopt repair problems/repair_fig1_fast.toml`` as a whole process (the interpreter
  floor ``python -c pass`` and ``import quadopt`` beside it), baseline and this tree alternating;
  this tree with its compiled solvers in the cache (a user's every run after the first on a
  machine), and once more with an empty solver cache (the first run on a machine: the compile);
- ``stages``: where a cold process's time goes (imports, solver builds, solves, checks), timed
  inside ``quadopt.cli.main`` by wrapping the functions that do each;
- ``repairs``: the first and three later repairs in one fresh process for N = 1, 3, 6, 12 (the
  random intents of ``bench_speed.py``), each tree in alternating processes.

Usage (the baseline is any source tree, e.g. ``git archive <commit> src | tar -x -C /tmp/base``)::

    python benchmarks/bench_repair_speed.py --baseline /tmp/base/src [--repeats 7] [section ...]

Writes ``benchmarks/results/repair_speed.md`` with the load average before and after.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _common import machine, process_env

ROOT = Path(__file__).resolve().parent.parent
REPAIR = ["-m", "quadopt", "repair", "problems/repair_fig1_fast.toml"]
#: Warm-up runs compile their solvers at once (the default leaves them to a background builder,
#: which would then compete with the timed runs).
BUILD = {"QUADOPT_COMPILED_SOLVERS": "build"}


def _load() -> str:
    return f"{os.getloadavg()[0]:.2f}"


def _stats(ts: list[float], unit: float = 1e3, fmt: str = ".0f") -> str:
    return f"{statistics.median(ts) * unit:{fmt}} ({min(ts) * unit:{fmt}}-{max(ts) * unit:{fmt}})"


def _run(src: Path, args: list[str], env_extra: dict[str, str] | None = None) -> float:
    env = {**process_env(src), **(env_extra or {})}
    start = time.perf_counter()
    subprocess.run([sys.executable, *args], cwd=ROOT, env=env, check=True, capture_output=True)
    return time.perf_counter() - start


def _kernel_only_cache() -> Path:
    """A fresh cache holding the checker's compiled kernels (not the solvers): the first run on a
    machine whose kernel is built, as quadopt check would leave it."""
    from quadopt._cache import cache_dir

    fresh = Path(tempfile.mkdtemp(prefix="quadopt-bench-cache-"))
    for f in cache_dir().glob("quadopt_*"):
        if not f.name.startswith("quadopt_sqp_") and f.is_file():
            shutil.copy(f, fresh / f.name)
    return fresh


def _wait_for_builder(cache: Path, limit: float = 300.0) -> None:
    from quadopt.optimisation import _compiled

    end = time.perf_counter() + limit
    time.sleep(1.0)  # the builder takes its lock once it has imported quadopt
    while _compiled._busy(cache) and time.perf_counter() < end:
        time.sleep(0.2)


def cli(base: Path, repeats: int) -> list[str]:
    here = ROOT / "src"
    _run(here, REPAIR, BUILD)  # the compiled solvers in the cache, as after a user's first run
    cases = {"python -c pass (interpreter floor)": (here, ["-c", "pass"]),
             "python -c 'import quadopt' (this tree)": (here, ["-c", "import quadopt"]),
             "baseline: quadopt repair": (base, REPAIR),
             "this tree: quadopt repair": (here, REPAIR),
             "this tree, QUADOPT_COMPILED_SOLVERS=off": (here, REPAIR)}
    times: dict[str, list[float]] = {k: [] for k in cases}
    for _ in range(repeats):  # interleaved, so that the machine's load falls on all alike
        for name, (src, args) in cases.items():
            extra = {"QUADOPT_COMPILED_SOLVERS": "off"} if "off" in name else None
            times[name].append(_run(src, args, extra))
    first = []
    for _ in range(2):  # the default policy: the graph solvers now, compiled in the background
        cache = _kernel_only_cache()
        first.append(_run(here, REPAIR, {"QUADOPT_CACHE": str(cache)}))
        _wait_for_builder(cache)  # not to load the runs that follow
        shutil.rmtree(cache, ignore_errors=True)
    base_med = statistics.median(times["baseline: quadopt repair"])
    rows = ["| process | ms, median (min-max) | / baseline repair |", "|---|---:|---:|"]
    rows += [f"| {k} | {_stats(v)} | {statistics.median(v) / base_med:.2f} |" for k, v in times.items()]
    rows.append(f"| this tree, first run on a machine (graph solvers; C left to the background builder; "
                f"2 runs) | {_stats(first)} | "
                f"{statistics.median(first) / base_med:.2f} |")
    return [f"## `quadopt repair problems/repair_fig1_fast.toml`, whole processes ({repeats} runs each, "
            "interleaved)", "", *rows, ""]


_STAGES = r"""
import time
T0 = time.perf_counter()
import numpy
T1 = time.perf_counter()
import casadi
T2 = time.perf_counter()
import quadopt, quadopt.cli
T3 = time.perf_counter()
import contextlib, io
import quadopt.optimisation._bracket as B, quadopt.optimisation._refinement as RF
import quadopt.optimisation._rotor_nlp as R, quadopt.optimisation._repair as REP
acc = {}
def wrap(mod, name, label):
    f = getattr(mod, name)
    def g(*a, **k):
        s = time.perf_counter()
        try:
            return f(*a, **k)
        finally:
            d = acc.setdefault(label, [0, 0.0]); d[0] += 1; d[1] += time.perf_counter() - s
    setattr(mod, name, g)
wrap(B, "check", "checks"); wrap(R, "_made", "solver builds or loads")
wrap(RF, "solve_ipopt", "solves"); wrap(REP, "_clarabel_projection", "Clarabel")
from quadopt.cli import main
T4 = time.perf_counter()
with contextlib.redirect_stdout(io.StringIO()):
    main(["repair", "problems/repair_fig1_fast.toml"])
T5 = time.perf_counter()
out = {"import numpy": T1 - T0, "import casadi": T2 - T1, "import quadopt (its own modules)": T3 - T2,
       "the command (parse, repair, print)": T5 - T4}
for k, (n, t) in acc.items():
    out[f"  of which {k} ({n} calls)"] = t
print(repr(out))
"""


def stages(repeats: int) -> list[str]:
    here = ROOT / "src"
    runs = []
    for _ in range(repeats):
        out = subprocess.run([sys.executable, "-c", _STAGES], cwd=ROOT, env=process_env(here), check=True,
                             capture_output=True, text=True).stdout
        runs.append(eval(out.strip().splitlines()[-1]))  # noqa: S307  (our own repr of a dict)
    floor = [_run(here, ["-c", "pass"]) for _ in range(repeats)]
    rows = ["| stage | ms, median (min-max) |", "|---|---:|",
            f"| interpreter start and exit (`python -c pass`) | {_stats(floor)} |"]
    rows += [f"| {k} | {_stats([r.get(k, 0.0) for r in runs])} |" for k in runs[0]]
    return [f"## Where a cold `quadopt repair` process's time goes (this tree, {repeats} processes)", "",
            *rows, ""]


_REPAIR_SCRIPT = """
import time, numpy as np, quadopt as q
v = q.Vehicle.preset("fma2011")
a, b = np.array({a}), np.array({b})
intent = q.FourierPrimitive(2 * np.pi / 4, [0, 0, 2], a, b)
t = time.perf_counter(); r = q.repair(intent, v); first = time.perf_counter() - t
later = []
for _ in range(3):
    t = time.perf_counter(); r2 = q.repair(intent, v); later.append(time.perf_counter() - t)
print(first, *later, r.feasible and q.check(r.primitive, v).feasible, r2.feasible, r.distance)
"""


def _intent(n: int):
    """bench_speed.py's random N-harmonic shape at T = 4 s, 1.5 times its largest amplitude."""
    import numpy as np

    import quadopt as q

    rng = np.random.default_rng(13 + n)
    decay = 1.0 / np.arange(1, n + 1)[:, None] ** 2
    shape = q.FourierPrimitive(2 * np.pi / 4, [0, 0, 2], rng.normal(size=(n, 3)) * decay,
                               rng.normal(size=(n, 3)) * decay)
    p = shape.scaled(1.5 * q.max_amplitude(shape, q.Vehicle.preset("fma2011")))
    return p.a, p.b


def repairs(base: Path, processes: int) -> list[str]:
    here = ROOT / "src"
    trees = {"baseline": base, "this tree": here}
    rows = ["| N | tree | first repair, ms, median (min-max) | later repair, ms, median (min-max) | "
            "first / later | certified | distance, m |", "|---:|---|---:|---:|---:|---|---:|"]
    for n in (1, 3, 6, 12):
        a, b = _intent(n)
        script = _REPAIR_SCRIPT.format(a=a.tolist(), b=b.tolist())
        subprocess.run([sys.executable, "-c", script], cwd=ROOT, env={**process_env(here), **BUILD},
                       check=True, capture_output=True)  # this tree's solvers compiled once (per machine)
        runs: dict[str, list[list[str]]] = {k: [] for k in trees}
        for _ in range(processes):
            for name, src in trees.items():
                runs[name].append(subprocess.run([sys.executable, "-c", script], cwd=ROOT,
                                                 env=process_env(src), check=True, capture_output=True,
                                                 text=True).stdout.split())
        for name, outs in runs.items():
            first = [float(o[0]) for o in outs]
            later = [float(x) for o in outs for x in o[1:4]]
            ok = all(o[4] == "True" and o[5] == "True" for o in outs)
            rows.append(f"| {n} | {name} | {_stats(first)} | {_stats(later)} | "
                        f"{statistics.median(first) / statistics.median(later):.1f}x | {ok} | "
                        f"{float(outs[0][6]):.4f} |")
            print(rows[-1], flush=True)
    return ["## First and later repairs in one process (N = 1, 3, 6, 12; tempo kept, T = 4 s)", "",
            f"{processes} fresh processes per N and tree, alternating; each times its first repair "
            "(solver builds or loads included) and three later ones of the same intent.", "", *rows, ""]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", required=True, type=Path, help="the baseline's src directory")
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--processes", type=int, default=2)
    ap.add_argument("--label", default="")
    ap.add_argument("sections", nargs="*", help="cli, stages, repairs (default: all)")
    args = ap.parse_args()
    before = _load()
    started = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    parts = []
    for section in args.sections or ["cli", "stages", "repairs"]:
        if section == "cli":
            new = cli(args.baseline, args.repeats)
        elif section == "stages":
            new = stages(args.repeats)
        elif section == "repairs":
            new = repairs(args.baseline, args.processes)
        else:
            ap.error(f"unknown section {section!r}: expected cli, stages or repairs")
        print("\n".join(new), flush=True)
        parts += new
    text = "\n".join([
        "# The repair's speed (issue 13) beside a baseline tree", "",
        f"Machine: {machine()}. Started {started}; load average (1 min) {before} before, {_load()} after "
        "(two cores shared with other sessions). Baseline: `" + str(args.baseline) + "`"
        + (f" ({args.label})" if args.label else "") + ".", "", *parts])
    out = ROOT / "benchmarks" / "results" / "repair_speed.md"
    out.write_text(text, encoding="utf-8")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
