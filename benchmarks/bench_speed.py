"""Benchmark (issue 13): speed where users wait, each measurement beside its baseline in the same run.

- ``cli``: ``quadopt repair problems/repair_fig1_fast.toml`` and ``quadopt check
  problems/fig1_check.toml`` as whole processes, beside the process floor of the same interpreter
  (``python -c pass``) and of ``import quadopt`` (repeated runs, min / median / max);
- ``repairs``: the first and three later repairs in one fresh process, N = 1, 3, 6, 12 (the later
  repair is the first's baseline), by the defaults (the SQP rotor stage, IPOPT as its fallback,
  the grid screen) beside the old path behind settings (IPOPT only, no screen, the full polish)
  in alternating processes;
- ``floor``: :func:`quadopt.check` beside its kernel floor, the compiled kernel's time for exactly
  the samples that check evaluated (recorded from the kernel calls of one check, replayed), for
  N = 1..24 and for Fig. 1 over 1..100 periods;
- ``rapidquad``: the thrust-only test of Mueller, Hehn and D'Andrea (T-RO 2015; ``_rapidquad.py``)
  on random quintic segments beside quadopt's check on the same segments, with the agreement of
  the verdicts (quadopt's ``thrust_feasible``).

The machine is shared with other sessions while this runs: the ratios are the result.
Writes ``benchmarks/results/speed.md``. Run: ``python benchmarks/bench_speed.py [section ...]``.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from _common import machine, median_time, process_env
from _rapidquad import Segment, Verdict, thrust_test

import quadopt as q
from quadopt.physics import _kernel

ROOT = Path(__file__).resolve().parent.parent
VEHICLE = q.Vehicle.preset("fma2011")
CLI_REPEATS = 5
CHECK_REPEATS = 30
RAPIDQUAD_CASES = 200


def _stats(ts: list[float], unit: float = 1e3, fmt: str = ".1f") -> str:
    return f"{statistics.median(ts) * unit:{fmt}} ({min(ts) * unit:{fmt}}-{max(ts) * unit:{fmt}})"


def _process(args: list[str]) -> float:
    env = process_env(ROOT / "src")
    start = time.perf_counter()
    subprocess.run([sys.executable, *args], cwd=ROOT, env=env, check=False, capture_output=True)
    return time.perf_counter() - start


def cli() -> list[str]:
    cases = {"python -c pass (interpreter floor)": ["-c", "pass"],
             "python -c 'import quadopt' (import floor)": ["-c", "import quadopt"],
             "quadopt check problems/fig1_check.toml": ["-m", "quadopt", "check", "problems/fig1_check.toml"],
             "quadopt repair problems/repair_fig1_fast.toml":
                 ["-m", "quadopt", "repair", "problems/repair_fig1_fast.toml"]}
    times: dict[str, list[float]] = {k: [] for k in cases}
    for _ in range(CLI_REPEATS):  # interleaved, so that the machine's load falls on all alike
        for name, args in cases.items():
            times[name].append(_process(args))
    base = statistics.median(times["python -c pass (interpreter floor)"])
    rows = ["| process | ms, median (min-max) | / interpreter floor |", "|---|---:|---:|"]
    rows += [f"| `{k}` | {_stats(v)} | {statistics.median(v) / base:.1f}x |" for k, v in times.items()]
    return [f"## Whole processes ({CLI_REPEATS} runs each, interleaved)", "", *rows, ""]


_REPAIR_SCRIPT = """
import time, numpy as np, quadopt as q
v = q.Vehicle.preset("fma2011")
a, b = np.array({a}), np.array({b})
s = q.RepairSettings(**{settings!r})
intent = q.FourierPrimitive(2 * np.pi / 4, [0, 0, 2], a, b)
t = time.perf_counter(); r = q.repair(intent, v, settings=s); first = time.perf_counter() - t
later = []
for _ in range(3):
    t = time.perf_counter(); r2 = q.repair(intent, v, settings=s); later.append(time.perf_counter() - t)
print(first, *later, r.feasible and q.check(r.primitive, v).feasible, r2.feasible, r.distance)
"""
#: Fresh processes per N and path (each: one first repair, three later ones).
REPAIR_PROCESSES = 3
#: The default, and the path at the session's start (817f7fe) behind settings: IPOPT alone, the
#: checker on every refinement, the polish to the width of its bracket.
PATHS = {"default": {}, "old path (baseline)": {"rotor_solvers": ("ipopt",), "screen_refinements": False,
                                                  "polish_margin": 0.0}}


def _intent(n: int) -> tuple[np.ndarray, np.ndarray]:
    """A random N-harmonic shape at T = 4 s, 1.5 times beyond its largest flyable amplitude."""
    rng = np.random.default_rng(13 + n)
    decay = 1.0 / np.arange(1, n + 1)[:, None] ** 2
    shape = q.FourierPrimitive(2 * np.pi / 4, [0, 0, 2], rng.normal(size=(n, 3)) * decay,
                               rng.normal(size=(n, 3)) * decay)
    p = shape.scaled(1.5 * q.max_amplitude(shape, VEHICLE))
    return p.a, p.b


def repairs() -> list[str]:
    rows = ["| N | rotor stage | first repair, s, median (min-max) | later repair, s, median (min-max) | "
            "first / later | certified | distance, m |", "|---:|---|---:|---:|---:|---|---:|"]
    for n in (1, 3, 6, 12):
        a, b = _intent(n)
        runs: dict[str, list[list[str]]] = {k: [] for k in PATHS}
        for _ in range(REPAIR_PROCESSES):  # alternating, so that the machine's load falls on both alike
            for name, settings in PATHS.items():
                script = _REPAIR_SCRIPT.format(a=a.tolist(), b=b.tolist(), settings=settings)
                runs[name].append(subprocess.run([sys.executable, "-c", script], cwd=ROOT,
                                                 env=process_env(ROOT / "src"), check=True,
                                                 capture_output=True, text=True).stdout.split())
        for name, outs in runs.items():
            first = [float(o[0]) for o in outs]
            later = [float(x) for o in outs for x in o[1:4]]
            ok = all(o[4] == "True" and o[5] == "True" for o in outs)
            rows.append(f"| {n} | {name} | {_stats(first, 1, '.3f')} | {_stats(later, 1, '.3f')} | "
                        f"{statistics.median(first) / statistics.median(later):.1f}x | {ok} | "
                        f"{float(outs[0][6]):.4f} |")
            print(rows[-1], flush=True)
    return ["## First and later repairs in one process (tempo kept, T = 4 s)", "",
            f"{REPAIR_PROCESSES} fresh processes per N and rotor stage, alternating; each times its "
            "first repair (solver builds included) and three later ones of the same intent. "
            "Certified: the checker accepts every answer.", "", *rows, ""]


class _Recorder:
    """Records the inputs of every compiled-kernel call during one check, to replay them alone."""

    def __init__(self):
        self.calls: list[tuple] = []

    #: Every entry into compiled code: the point kernel's signals and its margin rows, the
    #: interval kernel's enclosures.
    ENTRIES = (("_Kernel", "__call__"), ("_Kernel", "rows"), ("_IntervalKernel", "__call__"))

    def __enter__(self):
        self._saved = [(cls, name, getattr(cls, name)) for cls, name in
                       ((getattr(_kernel, c, None), m) for c, m in self.ENTRIES)
                       if cls is not None and hasattr(cls, name)]
        for cls, name, orig in self._saved:
            def wrapped(kern, *args, _orig=orig, **kwargs):
                self.calls.append((kern, _orig, args, kwargs))
                return _orig(kern, *args, **kwargs)
            setattr(cls, name, wrapped)
        return self

    def __exit__(self, *exc):
        for cls, name, orig in self._saved:
            setattr(cls, name, orig)

    def replay(self) -> None:
        for kern, orig, args, kwargs in self.calls:
            orig(kern, *args, **kwargs)


def _median(fn, repeats: int = CHECK_REPEATS) -> float:
    return median_time(fn, repeats)


def _floor_row(label: str, p) -> str:
    with _Recorder() as rec:
        r = q.check(p, VEHICLE)
    samples = sum(int(np.shape(c[2][0])[0]) for c in rec.calls)
    ours = _median(lambda: q.check(p, VEHICLE))
    floor = _median(rec.replay)
    return (f"| {label} | {samples} in {len(rec.calls)} calls | {ours * 1e6:.0f} | {floor * 1e6:.0f} | "
            f"{ours / floor:.1f}x | {'feasible' if r.feasible else 'infeasible'} |")


def floor() -> list[str]:
    head = ["| path | kernel samples | check, us | kernel floor, us | check / floor | verdict |",
            "|---|---:|---:|---:|---:|---|"]
    rows = [*head]
    rng = np.random.default_rng(24)
    for n in range(1, 25):
        decay = 0.3 / np.arange(1, n + 1)[:, None] ** 2
        p = q.FourierPrimitive(2 * np.pi / 6, [0, 0, 2], rng.normal(size=(n, 3)) * decay,
                               rng.normal(size=(n, 3)) * decay)
        rows.append(_floor_row(f"random N = {n}, T = 6 s", p))
        print(rows[-1], flush=True)
    periods = [*head]
    fig1 = q.figure1()
    for k in (1, 2, 5, 10, 20, 50, 100):
        periods.append(_floor_row(f"Fig. 1 over {k} periods", fig1.with_interval(0.0, k * fig1.period)))
        print(periods[-1], flush=True)
    return ["## check beside its kernel floor", "",
            "Floor: the compiled kernel's calls of one check, recorded and replayed alone (the same "
            f"samples, no Python around them). Medians of {CHECK_REPEATS}.", "", *rows, "",
            "### Fig. 1 over many periods", "", *periods, ""]


def _quintic(rng) -> tuple[np.ndarray, float]:
    """A random quintic segment of 0.5-2 s with accelerations of order 10 m/s^2: about three quarters
    of them leave the Table I vehicle's thrust range somewhere."""
    duration = float(rng.uniform(0.5, 2.0))
    scale = np.array([1, 1, 2.5, 2, 2, 1.5])[:, None] / duration ** np.arange(6)[:, None]
    c = rng.normal(size=(6, 3)) * scale
    return c, duration


def rapidquad() -> list[str]:
    rng = np.random.default_rng(2015)
    cases = [_quintic(rng) for _ in range(RAPIDQUAD_CASES)]
    q.check(q.PolynomialPiece(cases[0][0], 0.0, cases[0][1]), VEHICLE)  # load the kernel before timing
    t_rq, t_q = [], []
    agree = disagree = undecided = feasible = 0
    for c, duration in cases:
        start = time.perf_counter()
        seg = Segment(c, duration)
        v_rq = thrust_test(seg, VEHICLE.thrust_min, VEHICLE.thrust_max)
        t_rq.append(time.perf_counter() - start)
        piece = q.PolynomialPiece(c, 0.0, duration)
        start = time.perf_counter()
        r = q.check(piece, VEHICLE)
        t_q.append(time.perf_counter() - start)
        feasible += r.thrust_feasible
        if v_rq is Verdict.INDETERMINABLE:
            undecided += 1
        elif (v_rq is Verdict.FEASIBLE) == r.thrust_feasible:
            agree += 1
        else:
            disagree += 1
    return ["## Thrust-only peer baseline: RapidQuad's recursive test (Mueller et al. 2015)", "",
            f"{RAPIDQUAD_CASES} random quintic segments (0.5-2 s); quadopt's full check (thrust and "
            f"rotors) beside RapidQuad's thrust test (pure Python transcription, `_rapidquad.py`).", "",
            "| test | us per segment, median (min-max) |", "|---|---:|",
            f"| quadopt `check` | {_stats(t_q, 1e6)} |",
            f"| RapidQuad thrust test | {_stats(t_rq, 1e6)} |", "",
            f"Verdicts: quadopt thrust-feasible on {feasible}; RapidQuad decided {agree + disagree}, "
            f"agreeing with quadopt's thrust verdict on {agree} and disagreeing on {disagree}; "
            f"indeterminable on {undecided}.", ""]


MANY = 500
MANY_REPEATS = 5


def many() -> list[str]:
    rng = np.random.default_rng(100)
    prims = []
    for _ in range(MANY):
        scale = rng.uniform(0.02, 0.3)
        prims.append(q.FourierPrimitive(2 * np.pi / rng.uniform(1.0, 4.0), [0, 0, 2],
                                        scale * rng.normal(size=(3, 3)), scale * rng.normal(size=(3, 3))))
    t_loop, t_many = [], []
    for _ in range(MANY_REPEATS):  # alternating, so the machine's load falls on both alike
        start = time.perf_counter()
        loop = [q.check(p, VEHICLE) for p in prims]
        t_loop.append(time.perf_counter() - start)
        start = time.perf_counter()
        batch = q.check_many(prims, VEHICLE)
        t_many.append(time.perf_counter() - start)
    same = batch == tuple(loop)
    rate = [MANY / t for t in t_many]
    rate_loop = [MANY / t for t in t_loop]
    return [f"## check_many beside a loop of check ({MANY} random N = 3 primitives, {MANY_REPEATS} runs)", "",
            "| | primitives per second, median (min-max) |", "|---|---:|",
            f"| loop of `check` | {_stats(rate_loop, 1)} |", f"| `check_many` | {_stats(rate, 1)} |", "",
            f"Speed-up {statistics.median(rate) / statistics.median(rate_loop):.2f}x; reports equal to the "
            f"loop's: {same}; feasible: {sum(r.feasible for r in batch)} of {MANY}.", ""]


SECTIONS = {"cli": cli, "repairs": repairs, "floor": floor, "rapidquad": rapidquad, "many": many}


def main() -> None:
    names = sys.argv[1:] or list(SECTIONS)
    parts = ["# Speed where users wait (issue 13)", "",
             f"Machine: {machine()}; shared with other sessions during the run, so absolute times vary "
             "(up to several times); ratios are measured in the same run.", ""]
    for name in names:
        print(f"== {name}", flush=True)
        parts += SECTIONS[name]()
    text = "\n".join(parts)
    out = ROOT / "benchmarks" / "results" / ("speed.md" if not sys.argv[1:] else
                                             f"speed_{'_'.join(names)}.md")
    out.write_text(text, encoding="utf-8")
    print(text)


if __name__ == "__main__":
    main()
