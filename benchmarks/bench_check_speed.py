"""Benchmark (issues 13 and 10): the checker of this tree beside a baseline tree, in the same run.

Each measurement is a whole process per tree, baseline and candidate alternating so that the
machine's load (two shared cores) falls on both alike; medians over ``--repeats`` runs. In each
process (warm: kernels loaded, one call first):

- ``check`` of Fig. 1 (median of ``CHECK_REPEATS`` calls) and its **kernel floor**: what the two
  compiled kernels alone cost for the work the check reports, the same for every tree however the
  check drives them (from Python or from the compiled proof loop). It is the sum of two timed
  calls (medians), each ONE call on inputs built beforehand (building them is not timed):

  * the point kernel, ``quadopt.physics._kernel.kernel(4, variant).rows(d, y, params, limits,
    parallel=False)``, on ``report.effort.samples`` samples of the path (equally spaced over one
    period; ``d`` from ``quadopt.physics.signals.acceleration_derivatives``, the yaw 0), single
    threaded as the check calls it;
  * the interval kernel, ``_kernel.interval_kernel(variant)(mid, rad, ymid, yrad, vehicle)``, on
    ``report.effort.enclosures`` cells of the path (equal cells over one period), the inputs as
    ``quadopt.checking._enclosure.derivative_enclosures`` builds them with the piece's ``plan``.

  The Newton points of the polish (``report.effort.newton_iterations``, shown beside) are point
  evaluations too but are not in the floor. The **recorded replay** (the kernel calls the check makes
  from Python, recorded and replayed alone: the floor with the per-call cost of many small calls)
  is shown only for a tree whose check calls its kernels from Python; with the compiled loop
  (``quadopt.checking._compiled_proof``, used for these Fourier paths) it would record nothing;
- ``check_many`` of ``MANY`` random N = 3 primitives (``bench_speed.py``'s set) beside a loop of
  ``check`` and beside the kernel floor of the batch (as above, the samples and enclosures of all
  the batch's reports stacked, the kernels called once each; and the recorded replay where it
  means something), as primitives per second; the reports must equal the loop's;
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
from quadopt.checking import _enclosure
from quadopt.physics import _kernel
from quadopt.physics.dynamics import first_path_order
from quadopt.physics.signals import _limits, acceleration_derivatives, path_order
from quadopt.trajectories.fourier import as_yaw

CHECK_REPEATS, MANY, FLOOR_REPEATS = 31, {many}, 7
V = q.Vehicle.preset("fma2011")
YAW = as_yaw(0.0)
try:  # a tree with the compiled proof loop: its check calls the kernels from C for these paths
    from quadopt.checking import _compiled_proof
except ImportError:
    _compiled_proof = None


def compiled(prim):
    return _compiled_proof is not None and bool(_compiled_proof.serves(prim, YAW, V))


def floor_inputs(prim, report):
    # the kernels' inputs for the report's work: effort.samples points, effort.enclosures cells
    a = float(prim.t0)
    b = a + float(min(prim.duration, prim.period))
    n, m = report.effort.samples, report.effort.enclosures
    jet = path_order(V, 4)
    d = acceleration_derivatives(prim, np.linspace(a, b, n), jet, V)
    y = np.zeros((n, jet + 1))  # the yaw 0 (as signals.limit_rows_from_derivatives passes it)
    how = _enclosure.plan(prim, YAW, V, a, b)
    edges = np.linspace(a, b, m + 1)
    mid, rad, ymid, yrad = _enclosure.derivative_enclosures(prim, YAW, a, b, edges[:-1], edges[1:],
                                                            how.bounds, how.order, how.low)
    off = 3 * (first_path_order(V) - how.low)  # as _enclosure.remainder_bounds slices them
    return d, y, mid[:, off:], rad[:, off:], ymid, yrad


def kernel_floor(prims, reports, repeats):
    # the point kernel on all the samples, the interval kernel on all the cells: one call each
    parts = [floor_inputs(p, r) for p, r in zip(prims, reports)]
    d, y, mid, rad = (np.vstack([x[i] for x in parts]) for i in range(4))
    ymid = None if parts[0][4] is None else np.vstack([x[4] for x in parts])
    yrad = None if parts[0][5] is None else np.vstack([x[5] for x in parts])
    variant = _kernel.variant_of(V)
    point, interval = _kernel.kernel(4, variant), _kernel.interval_kernel(variant)
    params, limits = _kernel.vehicle_params(V), _limits(V)
    t_point = median(lambda: point.rows(d, y, params, limits, parallel=False), repeats)
    t_interval = median(lambda: interval(mid, rad, ymid, yrad, V), repeats)
    return t_point, t_interval, d.shape[0], mid.shape[0]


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
    report = q.check(fig1, V)
res["check_us"] = median(lambda: q.check(fig1, V)) * 1e6
t_point, t_interval, _, _ = kernel_floor([fig1], [report], CHECK_REPEATS)
res["point_us"], res["interval_us"] = t_point * 1e6, t_interval * 1e6
res["floor_us"] = res["point_us"] + res["interval_us"]
res["samples"], res["enclosures"] = report.effort.samples, report.effort.enclosures
res["newton"] = report.effort.newton_iterations
res["compiled"] = compiled(fig1)
res["replay_us"] = median(rec.replay) * 1e6
res["calls"] = len(rec.calls)
for name, prims in (("random", random_set()), ("fig1", fig1_set())):
    q.check_many(prims[:5], V)
    t = time.perf_counter(); loop = [q.check(p, V) for p in prims]; t_loop = time.perf_counter() - t
    t = time.perf_counter(); many = q.check_many(prims, V); t_many = time.perf_counter() - t
    with Recorder() as rec:
        q.check_many(prims, V)
    t = time.perf_counter(); rec.replay(); t_replay = time.perf_counter() - t
    t_point, t_interval, n_samples, n_cells = kernel_floor(prims, many, FLOOR_REPEATS)
    t_floor = t_point + t_interval
    pool_rate, pool_equal = None, None
    if "executor" in inspect.signature(q.check_many).parameters:
        t = time.perf_counter()
        with ProcessPoolExecutor(2) as pool:  # its start-up (two fresh interpreters) counted
            pooled = q.check_many(prims, V, executor=pool)
        pool_rate, pool_equal = MANY / (time.perf_counter() - t), pooled == tuple(loop)
    res[name] = {{"loop": MANY / t_loop, "many": MANY / t_many, "floor": MANY / t_floor,
                  "replay": MANY / t_replay, "calls": len(rec.calls), "samples": n_samples,
                  "enclosures": n_cells, "compiled": all(compiled(p) for p in prims),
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
    ap.add_argument("--label", default=None, help="how the results name the baseline")
    ap.add_argument("--output", default=str(ROOT / "benchmarks" / "results" / "check_speed.md"))
    args = ap.parse_args()
    trees = {"baseline": args.baseline, "this tree": str(ROOT / "src")}
    runs: dict[str, list[dict]] = {k: [] for k in trees}
    load0 = os.getloadavg()
    for i in range(args.repeats):
        for name, src in trees.items():
            runs[name].append(_run(src, args.many))
            print(name, i, json.dumps(runs[name][-1]), flush=True)
    b, c = runs["baseline"], runs["this tree"]
    load = os.getloadavg()
    lines = ["# The checker's speed beside a baseline tree (issues 13 and 10)", "",
             f"Machine: {machine()}; load average {load0[0]:.2f} / {load0[1]:.2f} / {load0[2]:.2f} "
             f"(1 / 5 / 15 min) before, {load[0]:.2f} / {load[1]:.2f} / {load[2]:.2f} after (two "
             f"cores shared by several sessions). Whole processes, baseline and this tree alternating, "
             f"{args.repeats} runs each; medians. Baseline: `{args.label or args.baseline}`.", "",
             "**Kernel floor** = the two compiled kernels alone on the work the check reports, one "
             "call each on inputs built beforehand: the point kernel (`_kernel.kernel(4, variant).rows`, "
             "single threaded) on `report.effort.samples` samples of the path plus the interval kernel "
             "(`_kernel.interval_kernel(variant)`) on `report.effort.enclosures` cells, inputs as "
             "`_enclosure.derivative_enclosures` builds them (Newton points not included). The same "
             "measurement for both trees. **Recorded replay** = the kernel calls the check makes from "
             "Python, recorded and replayed alone; shown only where the check makes them from Python "
             "(with the compiled proof loop the kernels are called from C and it records ~nothing).", "",
             "## check of Fig. 1 beside its kernel floor", "",
             "| tree | samples / enclosures / Newton points | check, us | kernel floor (point + "
             "interval), us | check / floor | recorded replay, us (calls) |",
             "|---|---:|---:|---:|---:|---:|"]
    for name, rs in runs.items():
        r0 = rs[0]
        replay = ("n/a (compiled loop)" if r0.get("compiled") else
                  f"{_med(rs, 'replay_us'):.0f} ({r0['calls']})")
        lines.append(f"| {name} | {r0['samples']} / {r0['enclosures']} / {r0['newton']} | "
                     f"{_med(rs, 'check_us'):.0f} | {_med(rs, 'floor_us'):.0f} "
                     f"({_med(rs, 'point_us'):.0f} + {_med(rs, 'interval_us'):.0f}) | "
                     f"{statistics.median(r['check_us'] / r['floor_us'] for r in rs):.1f}x | {replay} |")
    for key, title in (("random", f"{args.many} random N = 3 primitives (bench_speed.py's set)"),
                       ("fig1", f"{args.many} Fig. 1 primitives at 0.5-1.5x their largest amplitude, "
                                "T = 4-12 s")):
        lines += ["", f"## check_many: {title}", "",
                  "| tree | loop of check, /s | check_many, /s | check_many on 2 processes (start-up "
                  "included), /s | kernel floor, /s (samples / enclosures) | recorded replay, /s "
                  "| equal to the loop | feasible |",
                  "|---|---:|---:|---:|---:|---:|---|---:|"]
        for name, rs in runs.items():
            pool = "n/a"
            if rs[0][key].get("pool") is not None:
                pool = f"{_med(rs, key, 'pool'):.0f}"
            r0 = rs[0][key]
            replay = "n/a (compiled loop)" if r0.get("compiled") else f"{_med(rs, key, 'replay'):.0f}"
            equal = all(r[key]["equal"] and r[key].get("pool_equal") is not False for r in rs)
            lines.append(f"| {name} | {_med(rs, key, 'loop'):.0f} | {_med(rs, key, 'many'):.0f} | "
                         f"{pool} | {_med(rs, key, 'floor'):.0f} ({r0['samples']} / {r0['enclosures']}) | "
                         f"{replay} | {equal} | {r0['feasible']} |")
    lines += ["", "## Motor lag: check with lag over the paper's model (tau = 0), at 8 rad/s", "",
              "| case | baseline | this tree |", "|---|---:|---:|"]
    for case in b[0]["lag"]:
        lines.append(f"| {case} | {_med(b, 'lag', case):.2f}x | {_med(c, 'lag', case):.2f}x |")
    text = "\n".join(lines) + "\n"
    Path(args.output).write_text(text, encoding="utf-8")
    print(text)


if __name__ == "__main__":
    main()
