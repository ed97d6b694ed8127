"""Benchmark of the safety envelope: what its rows cost the checker.

In one run, best of REPEATS, whole ``check`` calls on the paper's Fig. 1 primitive and on the
three-primitive show:
- baseline: ``check`` with no envelope (the thrust and rotor rows only);
- the path limits (speeds, acceleration, altitude, arena: jets of the path alone);
- every limit (adds tilt and body rates: the numpy jets of rigid_body beside the compiled rows).

Writes ``benchmarks/results/envelope.md``. Run: ``.venv/bin/python benchmarks/bench_envelope.py``.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from _common import machine  # noqa: E402

from quadopt import Envelope, Vehicle, check, figure1  # noqa: E402
from quadopt.problem import load_problem  # noqa: E402

REPEATS = 5
PATH = Envelope(horizontal_speed=8, climb_speed=3, descent_speed=3, acceleration=40, floor=-5,
                ceiling=150, arena=(-10, 10, -10, 10))
ALL = PATH.merged(Envelope(tilt=1.4, body_rate=35.0, yaw_rate=10.0))


def _best(fn):
    best = float("inf")
    for _ in range(REPEATS):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def main() -> None:
    fma = Vehicle.preset("fma2011")
    show = load_problem(ROOT / "problems" / "show_three_primitives.toml").show
    cases = [("Fig. 1 primitive", figure1(), 0.0),
             ("three-primitive show (20 s)", show.trajectory(), show.yaw_trajectory())]
    lines = ["# Safety envelope: cost of its rows in check", "", f"Machine: {machine()}", "",
             "| path | no envelope (baseline) | path limits | every limit |", "|---|---:|---:|---:|"]
    for name, path, yaw in cases:
        t0 = _best(lambda: check(path, fma, yaw))
        t1 = _best(lambda: check(path, fma, yaw, envelope=PATH))
        t2 = _best(lambda: check(path, fma, yaw, envelope=ALL))
        lines.append(f"| {name} | {t0 * 1e3:.1f} ms | {t1 * 1e3:.1f} ms | {t2 * 1e3:.1f} ms |")
    load = os.getloadavg()
    lines += ["", f"Best of {REPEATS}. Load average {load[0]:.1f} (1 min) on {os.cpu_count()} cores "
              "during the run (the machine was shared)."]
    text = "\n".join(lines)
    print(text)
    (ROOT / "benchmarks" / "results" / "envelope.md").write_text(text + "\n")


if __name__ == "__main__":
    main()
