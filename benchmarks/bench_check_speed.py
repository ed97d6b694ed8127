"""Benchmark (issues 13 and 10): the checker of this tree beside a baseline tree, in the same run.

Each measurement is a whole process per tree, baseline and candidate alternating so that the
machine's load (two shared cores) falls on both alike; medians over ``--repeats`` runs. In each
process (warm: kernels loaded, one call first):

- ``check`` of Fig. 1 (median of ``CHECK_REPEATS`` calls) and its **kernel floor**: the compiled
  kernels' calls of one check, recorded and replayed alone (the same samples, no Python around them);
- ``check_many`` of ``MANY`` random N = 3 primitives (``bench_speed.py``'s set) beside a loop of
  ``check`` and beside the kernel floor of the batch (its recorded kernel calls replayed), as
  primitives per second; the reports must equal the loop's;
- the same for a family of realistic primitives: the Fig. 1 shape at 0.5-1.5 times its largest
  flyable amplitude, periods 4-12 s (what maps and libraries certify);
- motor lag (issue 10): ``check`` for the Crazyflie's circle and side-to-side and Table I's
  side-to-side with tau = 50 ms at 8 rad/s, beside the same vehicles with tau = 0 (paired medians).

Usage (the baseline is any source tree, e.g. ``git archive <commit> src | tar -x -C /tmp/base``)::

    python benchmarks/bench_check_speed.py --baseline /tmp/base/src [--repeats 3]

Writes ``benchmarks/results/check_speed.md`` (or ``--output``).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

from _common import machine

ROOT = Path(__file__).resolve().parent.parent

MEASURE = r'''
import inspect, json, math, statistics, time
from concurrent.futures import ProcessPoolExecutor
import numpy as np
import quadopt as q
from quadopt.physics import _kernel

CHECK_REPEATS, MANY = 31, {many}
V = q.Vehicle.preset("fma2011")


class Recorder:
    def __init__(self):
        self.calls = []

    def __enter__(self):  # every entry into compiled code, whichever this tree has
        entries = (("_Kernel", "__call__"), ("_Kernel", "rows"), ("_IntervalKernel", "__call__"))
        self.saved = [(cls, name, getattr(cls, name)) for cls, name in
                      ((getattr(_kernel, c, None), m) for c, m in entries)
                      if cls is not None and hasattr(cls, name)]
        for cls, name, orig in self.saved:
            def wrapped(kern, *args, _orig=orig, **kw):
                self.calls.append((kern, _orig, args, kw))
                return _orig(kern, *args, **kw)
            setattr(cls, name, wrapped)
        return self

    def __exit__(self, *exc):
        for cls, name, orig in self.saved:
            setattr(cls, name, orig)

    def replay(self):
        for kern, orig, args, kw in self.calls:
            orig(kern, *args, **kw)


def median(fn, repeats=CHECK_REPEATS):
    fn()
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return statistics.median(ts)


def random_set():
    rng = np.random.default_rng(100)
    out = []
    for _ in range(MANY):
        scale = rng.uniform(0.02, 0.3)
        out.append(q.FourierPrimitive(2 * np.pi / rng.uniform(1.0, 4.0), [0, 0, 2],
                                      scale * rng.normal(size=(3, 3)), scale * rng.normal(size=(3, 3))))
    return out


def fig1_set():
    rng = np.random.default_rng(11)
    shapes = [q.figure1().with_omega(2 * np.pi / T) for T in np.linspace(4.0, 12.0, 10)]
    shapes = [(p, q.max_amplitude(p, V)) for p in shapes]
    return [p.scaled(rng.uniform(0.5, 1.5) * a) for p, a in (shapes[i % 10] for i in range(MANY))]


res = {{}}
fig1 = q.figure1()
with Recorder() as rec:
    q.check(fig1, V)
res["check_us"] = median(lambda: q.check(fig1, V)) * 1e6
res["floor_us"] = median(rec.replay) * 1e6
res["samples"] = sum(int(np.shape(c[2][0])[0]) for c in rec.calls)
res["calls"] = len(rec.calls)
for name, prims in (("random", random_set()), ("fig1", fig1_set())):
    q.check_many(prims[:5], V)
    t = time.perf_counter(); loop = [q.check(p, V) for p in prims]; t_loop = time.perf_counter() - t
    t = time.perf_counter(); many = q.check_many(prims, V); t_many = time.perf_counter() - t
    with Recorder() as rec:
        q.check_many(prims, V)
    t = time.perf_counter(); rec.replay(); t_floor = time.perf_counter() - t
    pool_rate, pool_equal = None, None
    if "executor" in inspect.signature(q.check_many).parameters:
        t = time.perf_counter()
        with ProcessPoolExecutor(2) as pool:  # its start-up (two fresh interpreters) counted
            pooled = q.check_many(prims, V, executor=pool)
        pool_rate, pool_equal = MANY / (time.perf_counter() - t), pooled == tuple(loop)
    res[name] = {{"loop": MANY / t_loop, "many": MANY / t_many, "floor": MANY / t_floor,
                  "pool": pool_rate, "pool_equal": pool_equal,
                  "equal": many == tuple(loop), "feasible": sum(r.feasible for r in many)}}
lag = {{}}
cf2 = q.Vehicle.preset("crazyflie2")
fma = q.Vehicle.preset("fma2011").replace(tau=0.05)
for name, shape, veh in (("Crazyflie circle", q.circle(1.0, 1.0), cf2),
                         ("Crazyflie side-to-side", q.side_to_side(1.0, 1.0), cf2),
                         ("Table I side-to-side, tau = 50 ms", q.side_to_side(1.0, 1.0), fma)):
    paper = veh.replace(tau=0.0)
    prim = shape.with_omega(8.0).scaled(0.5 * q.max_amplitude(shape.with_omega(8.0), veh))
    q.check(prim, veh), q.check(prim, paper)
    ta, tb = [], []
    for _ in range(CHECK_REPEATS):
        for v, out in ((veh, ta), (paper, tb)):
            t = time.perf_counter(); q.check(prim, v); out.append(time.perf_counter() - t)
    lag[name] = statistics.median(ta) / statistics.median(tb)
res["lag"] = lag
print(json.dumps(res))
'''


def _run(src: str, many: int) -> dict:
    env = {**os.environ, "PYTHONPATH": src}
    out = subprocess.run([sys.executable, "-c", MEASURE.format(many=many)], cwd=ROOT, env=env,
                         check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def _med(runs: list[dict], *keys: str) -> float:
    vals = []
    for r in runs:
        for k in keys:
            r = r[k]
        vals.append(r)
    return statistics.median(vals)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--baseline", required=True, help="the baseline's src folder")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--many", type=int, default=200)
    ap.add_argument("--output", default=str(ROOT / "benchmarks" / "results" / "check_speed.md"))
    args = ap.parse_args()
    trees = {"baseline": args.baseline, "this tree": str(ROOT / "src")}
    runs: dict[str, list[dict]] = {k: [] for k in trees}
    for i in range(args.repeats):
        for name, src in trees.items():
            runs[name].append(_run(src, args.many))
            print(name, i, json.dumps(runs[name][-1]), flush=True)
    b, c = runs["baseline"], runs["this tree"]
    load = os.getloadavg()
    lines = ["# The checker's speed beside a baseline tree (issues 13 and 10)", "",
             f"Machine: {machine()}; load average {load[0]:.1f} at the end (two cores shared by several "
             f"sessions). Whole processes, baseline and this tree alternating, {args.repeats} runs each; "
             f"medians. Baseline: `{args.baseline}`.", "",
             "## check of Fig. 1 beside its kernel floor", "",
             "| tree | kernel samples (calls) | check, us | kernel floor, us | check / floor |",
             "|---|---:|---:|---:|---:|"]
    for name, rs in runs.items():
        lines.append(f"| {name} | {rs[0]['samples']} ({rs[0]['calls']}) | {_med(rs, 'check_us'):.0f} | "
                     f"{_med(rs, 'floor_us'):.0f} | "
                     f"{statistics.median(r['check_us'] / r['floor_us'] for r in rs):.1f}x |")
    for key, title in (("random", f"{args.many} random N = 3 primitives (bench_speed.py's set)"),
                       ("fig1", f"{args.many} Fig. 1 primitives at 0.5-1.5x their largest amplitude, "
                                "T = 4-12 s")):
        lines += ["", f"## check_many: {title}", "",
                  "| tree | loop of check, /s | check_many, /s | check_many on 2 processes (start-up "
                  "included), /s | kernel floor, /s | equal to the loop | feasible |",
                  "|---|---:|---:|---:|---:|---|---:|"]
        for name, rs in runs.items():
            pool = "n/a"
            if rs[0][key].get("pool") is not None:
                pool = f"{_med(rs, key, 'pool'):.0f}"
            equal = all(r[key]["equal"] and r[key].get("pool_equal") is not False for r in rs)
            lines.append(f"| {name} | {_med(rs, key, 'loop'):.0f} | {_med(rs, key, 'many'):.0f} | "
                         f"{pool} | {_med(rs, key, 'floor'):.0f} | {equal} | {rs[0][key]['feasible']} |")
    lines += ["", "## Motor lag: check with lag over the paper's model (tau = 0), at 8 rad/s", "",
              "| case | baseline | this tree |", "|---|---:|---:|"]
    for case in b[0]["lag"]:
        lines.append(f"| {case} | {_med(b, 'lag', case):.2f}x | {_med(c, 'lag', case):.2f}x |")
    text = "\n".join(lines) + "\n"
    Path(args.output).write_text(text, encoding="utf-8")
    print(text)


if __name__ == "__main__":
    main()
