"""Benchmark: the optimisers of this tree beside those of a baseline tree, in the same run.

For a change that must leave speed alone (a restructuring) or that claims a speed-up. Each
measurement is a whole process, alternating baseline and candidate so that the machine's load
(two shared cores here) falls on both alike; min / median / max over ``--repeats`` runs.

- ``cli repair``: ``quadopt repair problems/repair_fig1_fast.toml`` as a user runs it (cold: imports,
  solver builds, the repair, the output); ``cli check``: ``quadopt check problems/fig1_check.toml``;
- ``warm repairs``: in one process, after a warm-up, Fig. 1 at T = 4 s and 3 s (tempo kept) and the
  same at T = 4 s with the tempo free, timed together;
- ``max_amplitude``: side-to-side and circle at 4 and 8 rad/s, warm;
- ``trace_boundary``: Fig. 5 (circle, Table I vehicle) at 100 omegas in [2, 20] rad/s, warm.

Usage (the baseline is any source tree, e.g. ``git archive <commit> src | tar -x -C /tmp/base``)::

    python benchmarks/bench_ab.py --baseline /tmp/base/src [--repeats 5] [--only cli]

Writes ``benchmarks/results/ab.md`` (or ``--output``): ``ab_refactor.md`` holds the issue 9
restructuring beside the tree before it, ``ab_cold_start.md`` the issue 13 cold start.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time
from pathlib import Path

from _common import machine, process_env

ROOT = Path(__file__).resolve().parent.parent

WARM = {
    "warm repairs": """
import math, time, quadopt as q
v = q.Vehicle.preset("fma2011")
fig1 = q.figure1()
cases = [(fig1.with_omega(2 * math.pi / 4.0), ("omega",)), (fig1.with_omega(2 * math.pi / 3.0), ("omega",)),
         (fig1.with_omega(2 * math.pi / 4.0), ())]
for intent, fixed in cases:
    q.repair(intent, v, fixed=fixed)
t = time.perf_counter()
for intent, fixed in cases:
    q.repair(intent, v, fixed=fixed)
print(time.perf_counter() - t)
""",
    "max_amplitude": """
import time, quadopt as q
v = q.Vehicle.preset("fma2011")
shapes = [b(1.0, w) for b in (q.side_to_side, q.circle) for w in (4.0, 8.0)]
for s in shapes:
    q.max_amplitude(s, v)
t = time.perf_counter()
for s in shapes:
    q.max_amplitude(s, v)
print(time.perf_counter() - t)
""",
    "trace_boundary": """
import time, numpy as np, quadopt as q
v = q.Vehicle.preset("fma2011")
q.trace_boundary(q.circle(1.0, 1.0), v, np.linspace(2.0, 20.0, 10))
t = time.perf_counter()
q.trace_boundary(q.circle(1.0, 1.0), v, np.linspace(2.0, 20.0, 100))
print(time.perf_counter() - t)
""",
}


CLI = {"cli repair": ["repair", "problems/repair_fig1_fast.toml"],
       "cli check": ["check", "problems/fig1_check.toml"]}


def run(src: Path, what: str) -> float:
    """Wall time of one measurement with ``src`` first on the path, s."""
    env = process_env(src)
    if what in CLI:
        start = time.perf_counter()
        subprocess.run([sys.executable, "-m", "quadopt", *CLI[what]], cwd=ROOT, env=env, check=True,
                       capture_output=True)
        return time.perf_counter() - start
    out = subprocess.run([sys.executable, "-c", WARM[what]], cwd=ROOT, env=env, check=True,
                         capture_output=True, text=True)
    return float(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", required=True, type=Path, help="the baseline's src directory")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--only", choices=[*CLI, *WARM], action="append")
    ap.add_argument("--label", default="this tree")
    ap.add_argument("--output", default="ab.md", help="file name under benchmarks/results/")
    args = ap.parse_args()
    here = ROOT / "src"
    rows = []
    for what in args.only or [*CLI, *WARM]:
        times: dict[str, list[float]] = {"base": [], "new": []}
        for _ in range(args.repeats):
            times["base"].append(run(args.baseline, what))
            times["new"].append(run(here, what))

        def cell(ts: list[float]) -> str:
            return f"{statistics.median(ts) * 1e3:.0f} ({min(ts) * 1e3:.0f}-{max(ts) * 1e3:.0f})"

        ratio = statistics.median(times["new"]) / statistics.median(times["base"])
        rows.append(f"| {what} | {cell(times['base'])} | {cell(times['new'])} | {ratio:.2f} |")
        print(rows[-1], flush=True)
    text = "\n".join([
        f"# {args.label} beside a baseline tree", "",
        f"Machine: {machine()}. Whole processes, baseline and candidate alternating, {args.repeats} "
        "runs each; ms, median (min-max). Baseline: `" + str(args.baseline) + "`.", "",
        "| measurement | baseline ms | this tree ms | ratio |", "|---|---|---|---|", *rows, ""])
    out = ROOT / "benchmarks" / "results" / args.output
    out.write_text(text, encoding="utf-8")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
