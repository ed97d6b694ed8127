"""Benchmark of the choreography issue: show check, repair in place, Crazyflie export, and the
library's "what may I do at this tempo?" cold against cached.

Baselines measured in the same run:
- the whole show through ``check(show.trajectory())`` against checking each segment and
  transition on its own (what a user would do without ``pieces()``);
- a cached answer from the library against the cold computation (boundary.max_amplitude).
- the Crazyflie fit against a fixed piece length of half a beat (0.25 s at 120 bpm), the
  simplest schedule, at the same tolerance-free Hermite construction: pieces and largest error.

Writes ``benchmarks/results/choreography.md``. Run: ``.venv/bin/python benchmarks/bench_choreography.py``.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from _common import machine  # noqa: E402

from quadopt import check  # noqa: E402
from quadopt.problem import load_problem  # noqa: E402
from quadopt.shows import library, run_show  # noqa: E402
from quadopt.shows.export import export_crazyflie, fit_crazyflie  # noqa: E402
from quadopt.trajectories.piecewise import PiecewiseTrajectory, hermite_piece  # noqa: E402

REPEATS = 5


def _best(fn, repeats=REPEATS):
    best = float("inf")
    out = None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out



def _fixed_schedule(trajectory, step: float):
    pieces = []
    for src in trajectory.pieces():
        n = max(1, int(round(src.duration / step)))
        knots = np.linspace(src.t0, src.t0 + src.duration, n + 1)
        st = src.derivatives(knots, 3)
        pieces += [hermite_piece(st[:, i], st[:, i + 1], knots[i], knots[i + 1] - knots[i]) for i in range(n)]
    flown = PiecewiseTrajectory(tuple(pieces))
    t = np.linspace(trajectory.t0, trajectory.t_end, 40001)
    err = float(np.max(np.linalg.norm(trajectory.derivatives(t, 0)[0] - flown.derivatives(t, 0)[0], axis=1)))
    return len(pieces), err


def main() -> None:
    problem = load_problem(ROOT / "problems" / "show_three_primitives.toml")
    show, veh = problem.show, problem.vehicle
    traj = show.trajectory()
    rows = []

    t_show, rep = _best(lambda: check(traj, veh))
    t_items, _ = _best(lambda: [check(it.trajectory, veh) for it in show.items()])
    rows.append(("check the whole show (7 pieces, 20 s)", f"{t_show * 1e3:.1f} ms",
                 f"per-item checks: {t_items * 1e3:.1f} ms", f"margin {rep.margin:+.4f} m/s^2"))
    t_run, srep = _best(lambda: run_show(show, veh))
    rows.append(("run_show (every item + whole show)", f"{t_run * 1e3:.1f} ms", "-",
                 "FEASIBLE" if srep.feasible else "INFEASIBLE"))

    from quadopt.shows import Choreography, Segment

    wild = Choreography([Segment(library.build("side_to_side", amplitude=2.5, omega=1.0, centre=(0, 0, 2)),
                                 4, periods=2, name="sway")] + list(show.segments[1:]), show.bpm,
                        transition_beats=6)
    t_rep, rrep = _best(lambda: run_show(wild, veh, repair=True, margin=0.5), repeats=2)
    rows.append(("run_show with repair in place (1 of 3 segments)", f"{t_rep * 1e3:.0f} ms", "-",
                 f"before: {'ok' if rrep.original.feasible else 'INFEASIBLE'}, after: "
                 f"{'FEASIBLE' if rrep.feasible else 'INFEASIBLE'}"))

    with tempfile.TemporaryDirectory() as tmp:
        os.environ["QUADOPT_CACHE"] = tmp
        t0 = time.perf_counter()
        cold = library.what_at_tempo(veh, 120, 4)
        t_cold = time.perf_counter() - t0
        t_hot, hot = _best(lambda: library.what_at_tempo(veh, 120, 4))
        assert [a.max_size for a in cold] == [a.max_size for a in hot]
        rows.append(("what_at_tempo(120 bpm), 6 primitives, cached", f"{t_hot * 1e3:.2f} ms",
                     f"cold: {t_cold * 1e3:.0f} ms", ", ".join(f"{a.name} {a.max_size:.3g} m" for a in hot)))

        for tol in (1e-2, 1e-3, 1e-4):
            t_fit, fit = _best(lambda: fit_crazyflie(show, tolerance=tol))
            rows.append((f"Crazyflie fit, tolerance {tol * 1e3:g} mm", f"{t_fit * 1e3:.1f} ms",
                         "-", f"{fit.n_pieces} pieces ({fit.uploads} upload(s)), largest error "
                              f"{fit.max_error * 1e3:.3g} mm"))
        n_fixed, e_fixed = _fixed_schedule(traj, show.beat / 2)
        rows.append(("fixed half-beat pieces (baseline schedule)", "-", "-",
                     f"{n_fixed} pieces, largest error {e_fixed * 1e3:.3g} mm"))
        t_exp, exp = _best(lambda: export_crazyflie(show, Path(tmp) / "cf.csv", veh), repeats=3)
        rows.append(("export_crazyflie: fit + write + read back + check flown", f"{t_exp * 1e3:.1f} ms",
                     "-", f"{exp.n_pieces} pieces, error {exp.max_error * 1e3:.3g} mm, flown "
                          f"{'FEASIBLE' if exp.feasible else 'INFEASIBLE'} "
                          f"(margin {exp.report.margin:+.4f})"))

    lines = ["# Choreography benchmark", "", f"Machine: {machine()}.",
             f"Show: `problems/show_three_primitives.toml` (3 segments at 120 bpm, fma2011). Best of "
             f"{REPEATS} unless noted.", "",
             "| what | quadopt | baseline | result |", "|---|---|---|---|"]
    lines += [f"| {a} | {b} | {c} | {d} |" for a, b, c, d in rows]
    out = ROOT / "benchmarks" / "results" / "choreography.md"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
