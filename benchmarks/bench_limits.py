"""Benchmark: what a check and a repair cost as the number of harmonics N grows, in whole processes
(wall time and peak memory), beside the paper's N = 3 measured in the same run.

These numbers set the defaults of ``quadopt.limits.Limits`` (check_harmonics, repair_harmonics):
below them a call stays near or under a gigabyte. Primitives: random coefficients decaying as
1 / k^3, scaled by 10 for the repair so that the intent is infeasible (seeded: every run measures
the same paths).
Writes ``benchmarks/results/limits.md``. Run: ``.venv/bin/python benchmarks/bench_limits.py``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from _common import machine

import quadopt as q

HERE = Path(__file__).parent
CHECK_N = (3, 100, 300, q.Limits().check_harmonics)
REPAIR_N = (3, 5, 10, 12)
TIMEOUT_S = 1800

CHILD = """
import json, resource, sys, time
import numpy as np
import quadopt as q
kind, n = sys.argv[1], int(sys.argv[2])
rng = np.random.default_rng(0)
k = np.arange(1, n + 1)[:, None]
p = q.FourierPrimitive(2.0, [0, 0, 1], rng.normal(size=(n, 3)) * 0.3 / k**3,
                       rng.normal(size=(n, 3)) * 0.3 / k**3)
v = q.Vehicle.preset("fma2011")
q.check(q.figure1(), v)  # the compiled evaluator is loaded before the clock starts
t = time.perf_counter()
out = q.check(p, v).feasible if kind == "check" else q.repair(p.scaled(10.0), v).status
print(json.dumps({"seconds": time.perf_counter() - t, "outcome": str(out),
                  "peak_gb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6}))
"""


def measure(kind: str, n: int) -> dict:
    env = dict(os.environ, PYTHONPATH=str(HERE.parent / "src"))
    r = subprocess.run([sys.executable, "-c", CHILD, kind, str(n)], capture_output=True, text=True,
                       timeout=TIMEOUT_S, env=env, check=True)
    return json.loads(r.stdout.strip().splitlines()[-1])


def main() -> None:
    lines = ["# Cost of check and repair against the number of harmonics N", "",
             f"Machine: {machine()}. Whole processes; peak resident memory of the process (GB), wall "
             "time of the call alone (s). Baseline: N = 3 (the paper's Fig. 1 size), same run.", "",
             "| call | N | seconds | peak GB | outcome |", "|---|---|---|---|---|"]
    for kind, ns in (("check", CHECK_N), ("repair", REPAIR_N)):
        for n in ns:
            m = measure(kind, n)
            print(kind, n, m, flush=True)
            lines.append(f"| {kind} | {n} | {m['seconds']:.2f} | {m['peak_gb']:.2f} | {m['outcome']} |")
            # written after every row: a long repair that is stopped keeps what was measured
            (HERE / "results" / "limits.md").write_text("\n".join(lines + ["", f"Defaults: {q.Limits()}."])
                                                        + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
