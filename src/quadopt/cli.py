"""The ``quadopt`` command: check, trace boundaries, map, repair, plot and show problem files.

Exit codes: 0 feasible or done, 1 infeasible, 2 bad input or solver failure; every failure prints a
one-line reason on stderr. ``--json`` prints one JSON document on stdout for scripts.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import sys
from pathlib import Path
from typing import Any, Callable

import numpy as np

from quadopt._console import call_with_progress as _call_with_progress
from quadopt._console import format_changes
from quadopt._console import progress_bar as _progress
from quadopt.errors import InvalidInput, QuadoptError, SolverFailed

EXIT_OK, EXIT_INFEASIBLE, EXIT_ERROR = 0, 1, 2

_EPILOG = {
    "check": """example:
  quadopt check problems/fig1_check.toml
  quadopt check problems/fig1_check.toml --json
  quadopt check problems/repair_fig1_fast.toml -o rotors.png --csv inputs.csv""",
    "boundary": """example:
  quadopt boundary problems/boundary_side_to_side.toml
  quadopt boundary problems/fig5_circle.toml --csv boundary.csv -o boundary.svg""",
    "map": """example:
  quadopt map problems/fig4_side_to_side.toml -o fig4.png
  quadopt map problems/fig6_circle_k_inf.toml --csv fig6.csv --json""",
    "repair": """example:
  quadopt repair problems/repair_fig1_fast.toml -o repaired.toml
  quadopt check repaired.toml          # the output is itself a problem file
  quadopt repair problems/repair_side_to_side.toml --figure repair.png --json""",
    "plot": """example:
  quadopt plot problems/fig1_check.toml -o fig1.pdf
  quadopt plot problems/fig5_circle.toml            # writes fig5_circle.png here""",
    "show": """example:
  quadopt show problems/show_three_primitives.toml
  quadopt show problems/show_three_primitives.toml --csv samples.csv -o crazyflie.csv
  quadopt show my_show.toml --repair --margin 0.2 -o crazyflie.csv
  quadopt show my_show.toml --lengthen-transitions --max-beats 8
  quadopt show my_show.toml -o crazyflie.csv --force   # write it even if not certified""",
    "library": """example:
  quadopt library                       # every named primitive, its parameters and units
  quadopt library --bpm 120 --vehicle crazyflie2 --json""",
    "tempo": """example:
  quadopt tempo 120                     # what may I do at 120 bpm on the Table I vehicle?
  quadopt tempo 96 --vehicle crazyflie2 --beats-per-period 2 --json
  quadopt tempo problems/drum_loop_ramp.wav   # per tempo section of a song (quadopt[music])""",
    "beats": """example:
  quadopt beats problems/drum_loop_ramp.wav          # tempo, bars, tempo sections
  quadopt beats song.flac --json                     # every beat time, for scripts
  quadopt beats song.ogg -o beats.png                # onsets, beat grid, tempo over time""",
    "fly": """example:
  quadopt fly problems/fig1_check.toml                  # rotorpy, quadopt's controller
  quadopt fly problems/show_three_primitives.toml --json
  quadopt fly problems/repair_fig1_fast.toml --controller rotorpy_se3 -o flight.png
exit codes: 0 no motor command clipped, 1 some clipped, 2 bad input or no simulator""",
    "fig7": """example:
  quadopt fig7 problems/fig7_crazyflie.toml -o fig7.png
  quadopt fig7 problems/fig7_crazyflie.toml --json --workers 1""",
    "demo": """example:
  quadopt demo                  # writes ./quadopt-demo/*.png and summary.md
  quadopt demo -o /tmp/demo""",
}


class _Fail(Exception):
    """A one-line reason to stop with exit code 2."""


# -- output helpers --------------------------------------------------------------------------------
def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.floating, float)):
        v = float(x)
        return v if math.isfinite(v) else (None if math.isnan(v) else ("inf" if v > 0 else "-inf"))
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x


def _print_json(doc: dict[str, Any]) -> None:
    print(json.dumps(_jsonable(doc), indent=2))


def _write_csv(path: str, header: list[str], rows: Any) -> Path:
    p = Path(path)
    if p.parent and not p.parent.exists():
        p.parent.mkdir(parents=True, exist_ok=True)
    with p.open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for row in rows:
            # repr: the shortest text that reads back as the same float
            w.writerow([repr(float(v)) if isinstance(v, (float, np.floating)) else v for v in row])
    return p


def _save(fig: Any, path: str) -> Path:
    from quadopt.plot.figures import save_figure

    return save_figure(fig, path)


def _load(path: str, tasks: tuple[str, ...], command: str, margin: float | None = None):
    from quadopt.problem import load_problem

    problem = load_problem(path)
    if margin is not None:  # --margin: the reserve for every limit, instead of the file's
        import dataclasses

        base = problem.vehicle if problem.margin is None else load_problem_vehicle(problem)
        problem = dataclasses.replace(problem, vehicle=base.with_margin(margin), margin=margin)
    if problem.task not in tasks:
        raise _Fail(f"{path}: task = {problem.task!r}, but `quadopt {command}` needs a file with task "
                    + " or ".join(repr(t) for t in tasks))
    return problem


def load_problem_vehicle(problem: Any):
    """The problem's vehicle as its file writes it, before the file's ``margin``."""
    from quadopt.problem import parse_vehicle

    return parse_vehicle(problem.vehicle_table, problem.path, "vehicle")


def _module(name: str):
    import importlib

    try:
        return importlib.import_module(f"quadopt.{name}")
    except ImportError as e:
        raise _Fail(f"quadopt.{name} is not available in this install ({e})") from e


# -- tables a person reads at a glance -------------------------------------------------------------
def format_report_table(report: Any) -> str:
    """The ten bounds of a :class:`~quadopt.FeasibilityReport` as a short table, worst marked."""
    binding = report.binding
    lines = [f"  {'bound':<12} {'limit':>8} {'extreme':>9} {'margin':>9} {'at t [s]':>9}",
             "  " + "-" * 51]
    for b in report.bounds:
        flag = "  VIOLATED" if b.margin < 0 else ""
        if b is binding:
            flag += " <- worst" if b.margin < 0 else "  <- tightest"
        lines.append(f"  {b.quantity + ' ' + b.bound:<12} {b.limit:>8.3f} {b.value:>9.3f} "
                     f"{b.margin:>+9.3f} {b.time:>9.3f}{flag}")
    lines.append("  (m/s^2, mass-normalised; margin = slack to the limit, negative when violated)")
    return "\n".join(lines)


def _verdict_line(report: Any) -> str:
    b = report.binding
    where = f"{b.quantity} {b.bound} at t = {b.time:.3f} s"
    env = getattr(report, "envelope", ())
    env_bad = sorted((m for m in env if not m.ok), key=lambda m: m.relative)
    if report.feasible:
        tail = f"; envelope binding: {report.envelope_binding.describe()}" if env else ""
        return f"verdict: FEASIBLE, margin {report.margin:+.3f} m/s^2 ({where}){tail}"
    if report.singular is None and b.margin >= 0 and env_bad:  # the rotors are fine: the envelope
        return "verdict: INFEASIBLE, " + "; ".join(m.describe() for m in env_bad)
    why = report.singular or f"{b.quantity} {b.bound} off by {-b.margin:.3f} m/s^2 at t = {b.time:.3f} s"
    return f"verdict: INFEASIBLE, {why}"


def _header(problem: Any) -> str:
    v = problem.vehicle
    yaw = problem.yaw if isinstance(problem.yaw, float) else "Fourier series"
    return (f"{problem.name}  ({problem.path})\nvehicle {v.name}: f_i in [{v.f_min:g}, {v.f_max:g}] m/s^2, "
            f"k = {v.k:g} m; yaw {yaw}")


# -- the commands ----------------------------------------------------------------------------------
def cmd_check(args: argparse.Namespace) -> int:
    from quadopt import check, nominal_inputs
    from quadopt.checking._feasibility import BASE_SAMPLES_PER_FEATURE

    problem = _load(args.file, ("check", "repair"), "check", args.margin)
    samples = getattr(problem.options, "samples_per_feature", BASE_SAMPLES_PER_FEATURE)
    report = check(problem.primitive, problem.vehicle, problem.yaw, samples_per_feature=samples,
                   envelope=getattr(problem, "envelope", None))
    if args.json:
        _print_json({"command": "check", "file": problem.path, "title": problem.name,
                     "report": report.as_dict()})
    else:
        print(_header(problem))
        print(f"interval t = [{report.t0:.3f}, {report.t_end:.3f}] s")
        print(format_report_table(report))
        for m in getattr(report, "envelope", ()):
            print(f"  envelope: {m.describe()}")
        print(_verdict_line(report))
    if args.csv:
        from quadopt.plot.figures import sample_times

        t = sample_times(problem.primitive)
        ni = nominal_inputs(problem.primitive, problem.vehicle, t, problem.yaw)
        pos = problem.primitive.derivatives(t, 0)[0]
        rows = np.column_stack([t, pos, ni.thrust, ni.motor_forces])
        args.out.write(args.csv, lambda p: _write_csv(p, ["t_s", "x_m", "y_m", "z_m", "thrust_m_s2",
                                                           "f1_m_s2", "f2_m_s2", "f3_m_s2", "f4_m_s2"],
                                                      rows))
    if args.output:
        from quadopt.plot import plot_check

        fig = plot_check(problem.primitive, problem.vehicle, problem.yaw, report, title=problem.name)
        args.out.write(args.output, lambda p: _save(fig, p))
    return EXIT_OK if report.feasible else EXIT_INFEASIBLE


def _note(args: argparse.Namespace, text: str) -> None:
    # with --json, stdout carries only the document: notes go to stderr
    print(text, file=sys.stderr if getattr(args, "json", False) else sys.stdout)


def _boundary_of(problem: Any, omegas: np.ndarray, show_progress: bool, paper: bool = False):
    """The boundary of the problem's vehicle; ``paper``: of the same vehicle without motor lag."""
    boundary = _module("optimisation")
    vehicle = problem.vehicle.replace(tau=0.0) if paper else problem.vehicle
    return _call_with_progress(boundary.trace_boundary, problem.primitive, vehicle, omegas,
                               yaw=problem.yaw, progress=_progress(show_progress, "boundary"))


def _paper_boundary_of(problem: Any, omegas: np.ndarray, show_progress: bool):
    """For a vehicle with motor lag, the boundary of the paper's model (tau = 0) to draw beside
    the flight-realistic one; None otherwise."""
    if not problem.vehicle.has_lag:
        return None
    return _boundary_of(problem, omegas, show_progress, paper=True)


def format_boundary_table(b: Any) -> str:
    lines = [f"  {'omega [rad/s]':>13} {'thrust A [m]':>13} {'rotors A [m]':>13} {'rotors/thrust':>14}",
             "  " + "-" * 56]
    for w, at, am in zip(b.omegas, b.thrust_limit, b.motor_limit):
        ratio = am / at if at > 0 else float("nan")
        lines.append(f"  {w:>13.3f} {at:>13.4f} {am:>13.4f} {ratio:>14.3f}")
    return "\n".join(lines)


def cmd_boundary(args: argparse.Namespace) -> int:
    problem = _load(args.file, ("boundary", "map"), "boundary", args.margin)
    omegas = problem.options.omegas
    b = _boundary_of(problem, omegas, _show_progress(args))
    paper = _paper_boundary_of(problem, omegas, _show_progress(args))
    if args.json:
        doc = {"command": "boundary", "file": problem.path, "title": problem.name,
               "vehicle": problem.vehicle.name, "omegas": b.omegas,
               "thrust_limit": b.thrust_limit, "motor_limit": b.motor_limit}
        if paper is not None:
            doc["paper_motor_limit"] = paper.motor_limit
        _print_json(doc)
    else:
        print(_header(problem))
        print("largest feasible amplitude of the shape at each frequency:")
        print(format_boundary_table(b))
        if paper is not None:
            print(f"with motor lag (tau = {problem.vehicle.tau:g} s); the paper's model (tau = 0) "
                  "allows, in m:")
            print("  " + "  ".join(f"{w:.3g}: {a:.4f}" for w, a in zip(paper.omegas, paper.motor_limit)))
    if args.csv:
        args.out.write(args.csv, lambda p: _write_csv(p, ["omega_rad_s", "thrust_limit_m", "motor_limit_m"],
                                                      zip(b.omegas, b.thrust_limit, b.motor_limit)))
    if args.output:
        from quadopt.plot import plot_boundary

        fig = plot_boundary(b, title=problem.name, paper_boundary=paper).figure
        args.out.write(args.output, lambda p: _save(fig, p))
    return EXIT_OK


#: Characters of the text map: feasible, infeasible by single rotors, by collective thrust.
MAP_GLYPHS = (".", "+", "#")


def format_map(amplitudes: np.ndarray, omegas: np.ndarray, fmap: np.ndarray, width: int = 60) -> str:
    """The feasibility map as text, amplitude up, omega right (. feasible, + rotors, # thrust)."""
    cols = np.unique(np.linspace(0, omegas.size - 1, min(width, omegas.size)).round().astype(int))
    lines = []
    for i in range(amplitudes.size - 1, -1, -1):
        lab = f"{amplitudes[i]:7.3f} |" if (i % max(1, amplitudes.size // 8) == 0
                                          or i == amplitudes.size - 1) else "        |"
        lines.append(lab + "".join(MAP_GLYPHS[int(fmap[i, j])] for j in cols))
    lines.append("  A [m] +" + "-" * cols.size)
    lines.append(f"         omega {omegas[0]:g} .. {omegas[-1]:g} rad/s   "
                 f"({MAP_GLYPHS[0]} feasible, {MAP_GLYPHS[1]} infeasible by single rotors, "
                 f"{MAP_GLYPHS[2]} by collective thrust)")
    return "\n".join(lines)


def cmd_map(args: argparse.Namespace) -> int:
    problem = _load(args.file, ("map",), "map", args.margin)
    opts = problem.options
    boundary = _module("optimisation")
    show = _show_progress(args)
    fmap = _call_with_progress(boundary.feasibility_map, problem.primitive, problem.vehicle,
                               opts.amplitudes, opts.omegas, yaw=problem.yaw,
                               progress=_progress(show, "map"))
    fmap = np.asarray(fmap, dtype=int)
    b = _boundary_of(problem, opts.omegas, show) if opts.boundary else None
    paper = _paper_boundary_of(problem, opts.omegas, show) if opts.boundary else None
    counts = {name: int(np.sum(fmap == k)) for k, name in
              enumerate(("feasible", "infeasible_motors", "infeasible_thrust"))}
    if args.json:
        doc = {"command": "map", "file": problem.path, "title": problem.name,
               "vehicle": problem.vehicle.name, "amplitudes": opts.amplitudes, "omegas": opts.omegas,
               "map": fmap, "counts": counts,
               "legend": {"0": "feasible", "1": "infeasible by single rotors only",
                          "2": "infeasible by collective thrust"}}
        if b is not None:
            doc["boundary"] = {"omegas": b.omegas, "thrust_limit": b.thrust_limit,
                               "motor_limit": b.motor_limit}
            if paper is not None:
                doc["boundary"]["paper_motor_limit"] = paper.motor_limit
        _print_json(doc)
    else:
        print(_header(problem))
        print(format_map(opts.amplitudes, opts.omegas, fmap))
        total = fmap.size
        print(f"cells: {counts['feasible']}/{total} feasible, {counts['infeasible_motors']} infeasible "
              f"by single rotors only, {counts['infeasible_thrust']} by collective thrust")
    if args.csv:
        rows = ((a, w, int(fmap[i, j])) for i, a in enumerate(opts.amplitudes)
                for j, w in enumerate(opts.omegas))
        args.out.write(args.csv, lambda p: _write_csv(p, ["amplitude_m", "omega_rad_s", "class"], rows))
    if args.output:
        fig = _map_figure(problem, fmap, b, paper)
        args.out.write(args.output, lambda p: _save(fig, p))
    return EXIT_OK


def _map_figure(problem: Any, fmap: np.ndarray, boundary: Any, paper: Any = None):
    maps = _module("plot.maps")
    ax = maps.plot_feasibility_map(problem.options.amplitudes, problem.options.omegas, fmap,
                                   boundary=boundary, title=problem.name, paper_boundary=paper,
                                   tau=problem.vehicle.tau)
    return ax.figure


def _repair_of(problem: Any):
    rep = _module("optimisation")
    o = problem.options
    return rep.repair(problem.primitive, problem.vehicle, fixed=o.fixed, margin=o.margin,
                      yaw=problem.yaw, weights=o.weights)


def cmd_repair(args: argparse.Namespace) -> int:
    from quadopt import check
    from quadopt.problem import problem_to_toml

    problem = _load(args.file, ("repair", "check"), "repair", args.margin)
    if problem.task == "check":
        from quadopt.problem import RepairOptions

        problem = _replace_options(problem, RepairOptions())
    intent_report = check(problem.primitive, problem.vehicle, problem.yaw)
    result = _repair_of(problem)
    if args.json:
        _print_json({"command": "repair", "file": problem.path, "title": problem.name,
                     "intent": intent_report.as_dict(), "result": result.as_dict()})
    else:
        print(_header(problem))
        print("intent:  " + _verdict_line(intent_report).removeprefix("verdict: "))
        print(f"repair:  {result.status}, distance {result.distance:.4g} m RMS from the intent "
              f"(kept: {', '.join(result.fixed) or 'nothing'}; margin {result.margin:g} m/s^2; "
              f"{result.solve_time:.2f} s)")
        print(f"         {result.reason}")
        print("what changed:")
        print(format_changes(problem.primitive, result.primitive))
        print("repaired primitive, certified by the checker:")
        print(format_report_table(result.report))
        print(_verdict_line(result.report))
    if args.output:
        out = Path(args.output)
        text = problem_to_toml(
            result.primitive, problem.vehicle, problem.yaw, task="check",
            title=f"{problem.name} (repaired)",
            comment=(f"Written by `quadopt repair {problem.path}`: status {result.status}, "
                     f"distance {result.distance:.6g} m from the intent, certified "
                     f"{'FEASIBLE' if result.feasible else 'INFEASIBLE'} "
                     f"(margin {result.report.margin:+.4g} m/s^2).\nCheck it again with "
                     f"`quadopt check {out.name}`."))
        args.out.write(out, lambda p: p.write_text(text, encoding="utf-8"))
    if args.figure:
        from quadopt.plot import plot_repair

        fig = plot_repair(problem.primitive, result.primitive, problem.vehicle, problem.yaw,
                          title=problem.name, intent_report=intent_report, repaired_report=result.report)
        args.out.write(args.figure, lambda p: _save(fig, p))
    if result.feasible:
        return EXIT_OK
    if result.status == "impossible":
        print(f"quadopt: no feasible primitive within what is fixed: {result.reason}", file=sys.stderr)
        return EXIT_INFEASIBLE
    print(f"quadopt: the repair did not reach a certified answer ({result.status}): {result.reason}",
          file=sys.stderr)
    return EXIT_ERROR


def _replace_options(problem: Any, options: Any):
    import dataclasses

    return dataclasses.replace(problem, options=options)


def cmd_plot(args: argparse.Namespace) -> int:
    from quadopt.problem import TASKS

    problem = _load(args.file, TASKS, "plot", args.margin)
    fig = make_figure(problem, show_progress=_show_progress(args))
    args.out.write(args.output, lambda p: _save(fig, p))
    return EXIT_OK


def make_figure(problem: Any, show_progress: bool = False):
    """The figure of a problem's task: check, boundary, map, repair (intent beside repair) or show."""
    from quadopt import plot

    if problem.task == "check":
        return plot.plot_check(problem.primitive, problem.vehicle, problem.yaw, title=problem.name)
    if problem.task == "boundary":
        b = _boundary_of(problem, problem.options.omegas, show_progress)
        paper = _paper_boundary_of(problem, problem.options.omegas, show_progress)
        return plot.plot_boundary(b, title=problem.name, paper_boundary=paper).figure
    if problem.task == "map":
        boundary = _module("optimisation")
        o = problem.options
        fmap = _call_with_progress(boundary.feasibility_map, problem.primitive, problem.vehicle,
                                   o.amplitudes, o.omegas, yaw=problem.yaw,
                                   progress=_progress(show_progress, "map"))
        b = _boundary_of(problem, o.omegas, show_progress) if o.boundary else None
        paper = _paper_boundary_of(problem, o.omegas, show_progress) if o.boundary else None
        return _map_figure(problem, np.asarray(fmap, dtype=int), b, paper)
    if problem.task == "repair":
        result = _repair_of(problem)
        return plot.plot_repair(problem.primitive, result.primitive, problem.vehicle, problem.yaw,
                                title=problem.name, repaired_report=result.report)
    grid = getattr(problem.show, "grid", None)
    if grid is not None and grid.song is not None:
        # a show set to a song: the song's onsets and beats with the segments and their margins
        report = _module("shows").run_show(problem, problem.vehicle)
        return plot.plot_song(grid.song, report, title=problem.name)
    show_plot = getattr(plot, "plot_show_report", None)
    if show_plot is None:
        raise _Fail("figures of a show need quadopt.plot.show, which is not available")
    out = show_plot(problem.show, problem.vehicle, title=problem.name)
    return getattr(out, "figure", out)


def cmd_show(args: argparse.Namespace) -> int:
    problem = _load(args.file, ("show",), "show")  # run_show applies --margin itself
    if getattr(problem, "fleet", None) is not None or getattr(problem, "envelope", None) is not None:
        return _cmd_fleet(args, problem)  # a show with an envelope: a fleet of one
    chor = _module("shows")
    # --margin replaces the file's top-level margin, as for every other command
    vehicle = problem.vehicle if not args.margin or problem.margin is None else load_problem_vehicle(problem)
    # the problem, not only its [show] table: a top-level yaw in the file belongs to the show
    report = chor.run_show(problem, vehicle, repair=args.repair or args.free_repair,
                           margin=args.margin, mode="free" if args.free_repair else "shape",
                           max_beats=args.max_beats, keep_timing=not args.shift_later,
                           lengthen=args.lengthen_transitions)
    flown = refused = None
    if args.csv or args.output:
        export = _module("shows.export")
        too_long = None
        if args.output:  # decided before anything is written: no partial output on a refusal
            uploads = _module("shows.uploads")
            too_long = uploads.too_long(export.fit_crazyflie(report.choreography,
                                                             tolerance=args.tolerance))
            if too_long and not args.split:
                raise _Fail(too_long)
        if args.csv:
            args.out.write(args.csv, lambda p: export.write_samples_csv(report.choreography,
                                                                        problem.vehicle, p),
                           "(samples of the nominal inputs)")
        why = None if report.feasible else "the show's report is INFEASIBLE (" + (", ".join(
            r.item.name for r in report.infeasible) or "the whole show") + ")"
        if args.output and too_long and why and not args.force:
            refused = why  # the parts of a long show are not written uncertified either
        elif args.output and too_long:
            flown = uploads.export_uploads(report.choreography, args.output, report.vehicle,
                                           tolerance=args.tolerance)
        elif args.output:
            flown = export.export_crazyflie(report.choreography, args.output, report.vehicle,
                                            tolerance=args.tolerance, force=args.force, uncertified=why)
    first = report.choreography.items()[0]
    start = first.trajectory.derivatives(first.t0, 0)[0, 0]
    start_yaw = float(first.yaw.derivatives(first.t0, 0)[0, 0])
    if args.json:
        doc = {"command": "show", "file": problem.path, "title": problem.name,
               "report": report.as_dict(),
               "start": {"position": start.tolist(), "yaw": start_yaw, "time": first.t0}}
        if flown is not None:
            doc["export"] = flown.as_dict()
        _print_json(doc)
    else:
        print(_header(problem))
        print(str(report))
        # Crazyswarm2's startTrajectory is relative by default: say where the drone must stand
        print(f"  start: x {start[0]:+.3f}  y {start[1]:+.3f}  z {start[2]:+.3f} m, yaw "
              f"{start_yaw:+.4f} rad, hovering (take off there first, or add [fleet] takeoff_beats)")
        if flown is not None:
            # what the vehicle would fly: pieces, uploads, fit error, and its own verdict
            print(str(flown))
    if flown is not None and not getattr(flown, "written", True):
        refused = flown.uncertified
    if refused is not None:
        print(f"quadopt: not exported: {args.output}: not certified ({refused}); --force "
              "writes it, marked UNCERTIFIED in a comment line after the header", file=sys.stderr)
    ok = report.feasible and (flown is None or flown.feasible is not False)
    return EXIT_OK if ok else EXIT_INFEASIBLE


def _cmd_fleet(args: argparse.Namespace, problem: Any) -> int:
    """``quadopt show`` of a file with ``[[drones]]``: every drone, every pair, start positions."""
    fleet = _module("shows.fleet")
    if args.repair or args.free_repair or args.lengthen_transitions or args.margin:
        raise _Fail("--repair, --free-repair, --lengthen-transitions and --margin work on one show; "
                    "a fleet file is checked as written")
    if args.csv:
        raise _Fail("--csv samples one show; for a fleet use -o DIR (one Crazyflie file per drone)")
    executor = None
    if args.workers and args.workers > 1:
        from concurrent.futures import ProcessPoolExecutor

        executor = ProcessPoolExecutor(max_workers=args.workers)
    crew = problem.fleet
    if crew is None:
        from quadopt._problem_fleet import parse_fleet

        crew = parse_fleet(None, None, problem.show, problem.path, problem.yaw)
    try:
        report = fleet.run_fleet(crew, problem.vehicle, executor=executor,
                                 envelope=getattr(problem, "envelope", None))
    finally:
        if executor is not None:
            executor.shutdown()
    manifest = None
    if args.output:
        manifest = fleet.export_fleet(report, args.output, split=args.split, tolerance=args.tolerance)
    if args.json:
        doc = {"command": "show", "file": problem.path, "title": problem.name,
               "fleet": report.as_dict()}
        if manifest is not None:
            doc["manifest"] = manifest
        _print_json(doc)
    else:
        print(_header(problem))
        print(str(report))
        if manifest is not None:
            print(f"wrote {len(manifest['drones'])} Crazyflie files and manifest.json to {args.output}")
            for d in manifest["drones"]:
                print(f"  {d['file']}: {d['n_pieces']} pieces, {d['uploads']} upload(s), as flown "
                      f"{'feasible' if d['flown_feasible'] else 'INFEASIBLE'}")
                for step in d.get("how_to_fly", []):
                    print(f"    {step}")
    flown_ok = manifest is None or all(d["flown_feasible"] for d in manifest["drones"])
    return EXIT_OK if report.feasible and flown_ok else EXIT_INFEASIBLE


def _tempo_in_range(library: Any, bpm: float, beats_per_period: float) -> None:
    """The tempo's omega must be one a primitive can have (quadopt.trajectories.fourier.OMEGA_RANGE)."""
    from quadopt.trajectories.fourier import OMEGA_RANGE

    if not (math.isfinite(beats_per_period) and beats_per_period > 0):
        raise _Fail(f"--beats-per-period {beats_per_period:g}: expected a number of beats > 0")
    omega = library.tempo_omega(bpm, beats_per_period)
    if not OMEGA_RANGE[0] <= omega <= OMEGA_RANGE[1]:
        lo, hi = (w * 60.0 * beats_per_period / (2.0 * math.pi) for w in OMEGA_RANGE)
        raise _Fail(f"tempo {bpm:g} bpm: expected {lo:.3g} to {hi:.3g} bpm at {beats_per_period:g} beats "
                    f"per period (omega {omega:.3g} rad/s is outside [{OMEGA_RANGE[0]:g}, "
                    f"{OMEGA_RANGE[1]:g}] rad/s)")


def _tempo_or_song(text: str) -> float | None:
    """The tempo if ``text`` is a number of beats per minute, None if it names a song."""
    try:
        bpm = float(text)
    except ValueError:
        return None
    if not (math.isfinite(bpm) and bpm > 0):
        raise _Fail(f"tempo = {text!r}: expected beats per minute > 0, or a song file")
    return bpm


def _answers_json(answers: Any) -> list[dict[str, Any]]:
    return [{"name": a.name, "size_parameter": a.size_parameter, "max_size_m": a.max_size,
             "omega_rad_s": a.omega} for a in answers]


def _print_answers(answers: Any) -> None:
    print(f"  {'primitive':<16} {'size':<10} {'largest':>10}")
    print("  " + "-" * 40)
    for a in answers:
        unit = "x" if a.size_parameter == "scale" else "m"  # a scale multiplies the shape as given
        print(f"  {a.name:<16} {a.size_parameter:<10} {a.max_size:>10.4f} {unit}")


def cmd_library(args: argparse.Namespace) -> int:
    """Every named primitive with its parameters and units; with --bpm the largest sizes there."""
    from quadopt.physics.vehicle import as_vehicle
    from quadopt.trajectories.builders import BUILDERS, UNITS

    library = _module("shows.library")
    answers = {}
    vehicle = None
    if args.bpm is not None:
        vehicle = as_vehicle(args.vehicle, "--vehicle")
        answers = {a.name: a for a in library.what_at_tempo(vehicle, args.bpm, args.beats_per_period)}
    entries = []
    for name, b in BUILDERS.items():
        params = [{"name": p, "unit": UNITS.get(p, ""), "required": p not in b.defaults,
                   **({"default": np.asarray(b.defaults[p]).tolist()} if p in b.defaults else {})}
                  for p in b.parameters]
        entry = {"name": name, "size": b.size, "description": b.description.replace("``", ""),
                 "parameters": params}
        if name in answers:
            entry["max_size"] = answers[name].max_size
            entry["omega_rad_s"] = answers[name].omega
        entries.append(entry)
    if args.json:
        _print_json({"command": "library", "bpm": args.bpm, "beats_per_period": args.beats_per_period,
                     "vehicle": None if vehicle is None else vehicle.name, "primitives": entries})
        return EXIT_OK
    print("named primitives (problem files: builder = NAME or library = NAME; Python: "
          "quadopt.library.build(NAME, ...))")
    for e in entries:
        print(f"\n  {e['name']}: {e['description']}")
        for p in e["parameters"]:
            given = "required" if p["required"] else f"default {p['default']}"
            size = "  (size)" if p["name"] == e["size"] else ""
            print(f"    {p['name']:<13} {p['unit']:<32} {given}{size}")
        if "max_size" in e:
            print(f"    at {args.bpm:g} bpm, {args.beats_per_period:g} beats per period (omega = "
                  f"{e['omega_rad_s']:.4g} rad/s) on {vehicle.name}: {e['size']} <= {e['max_size']:.4g} "
                  "(certified by the checker)")
    if args.bpm is None:
        print("\n(add --bpm BPM for the largest size of each at that tempo, certified)")
    return EXIT_OK


def cmd_tempo(args: argparse.Namespace) -> int:
    from quadopt.physics.vehicle import as_vehicle

    library = _module("shows.library")
    vehicle = as_vehicle(args.vehicle, "--vehicle")
    bpm = _tempo_or_song(args.tempo)
    if bpm is None:
        return _tempo_of_song(args, library, vehicle)
    _tempo_in_range(library, bpm, args.beats_per_period)
    answers = library.what_at_tempo(vehicle, bpm, args.beats_per_period)
    if args.json:
        _print_json({"command": "tempo", "bpm": bpm, "beats_per_period": args.beats_per_period,
                     "vehicle": vehicle.name, "answers": _answers_json(answers)})
        return EXIT_OK
    omega = answers[0].omega if answers else float("nan")
    print(f"{bpm:g} bpm, {args.beats_per_period:g} beats per period: omega = {omega:.4g} rad/s "
          f"on {vehicle.name}")
    _print_answers(answers)
    print("(every size certified by the checker at this tempo; cached, see quadopt.shows.library)")
    return EXIT_OK


def _tempo_of_song(args: argparse.Namespace, library: Any, vehicle: Any) -> int:
    """`quadopt tempo SONG`: the answers at the fastest tempo of each of the song's tempo sections."""
    song = _module("music").analyse(args.tempo)
    per_section = [library.what_at_tempo(vehicle, s.bpm_max, args.beats_per_period) for s in song.sections]
    if args.json:
        _print_json({"command": "tempo", "song": song.path, "tempo_bpm": song.tempo,
                     "beats_per_period": args.beats_per_period, "vehicle": vehicle.name,
                     "sections": [{**s.as_dict(), "answered_at_bpm": s.bpm_max, "answers": _answers_json(a)}
                                  for s, a in zip(song.sections, per_section)]})
        return EXIT_OK
    print(f"{Path(song.path).name}: mean tempo {song.tempo:.2f} bpm, {len(song.sections)} tempo "
          f"section(s); {args.beats_per_period:g} beats per period on {vehicle.name}")
    for i, (s, answers) in enumerate(zip(song.sections, per_section)):
        print(f"section {i}: {s.start:.2f}-{s.end:.2f} s, beats {s.first_beat}-"
              f"{s.first_beat + s.n_beats - 1}, {s.bpm_min:.2f}-{s.bpm_max:.2f} bpm ({s.kind.value}); "
              f"sizes at its fastest, {s.bpm_max:.2f} bpm (omega = {answers[0].omega:.4g} rad/s)")
        _print_answers(answers)
    print("(every size certified by the checker at the tempo it names; a section's slower beats are "
          "certified for a show by `quadopt show`)")
    return EXIT_OK


def cmd_beats(args: argparse.Namespace) -> int:
    music = _module("music")
    song = music.analyse(args.song, beats_per_bar=args.beats_per_bar)
    if args.output:
        from quadopt.plot.music import plot_song

        fig = plot_song(song, title=Path(song.path).name)
        args.out.write(args.output, lambda p: _save(fig, p))
    if args.json:
        _print_json({"command": "beats", **song.as_dict()})
        return EXIT_OK
    print(str(song))
    print(f"  {'beat':>5} {'time s':>9} {'bpm':>8}  bar")
    down = set() if song.downbeats is None else set(np.round(song.downbeats, 9).tolist())
    bar = 0
    for i, (t, bpm) in enumerate(zip(song.beats, song.local_tempo)):
        mark = ""
        if round(float(t), 9) in down:
            bar += 1
            mark = f"| bar {bar}"
        print(f"  {i:>5} {t:>9.3f} {bpm:>8.2f}  {mark}")
    return EXIT_OK


def _fly_options(args: argparse.Namespace) -> dict[str, Any]:
    opts: dict[str, Any] = {"controller": args.controller, "aero": not args.no_aero}
    if args.dt is not None:
        opts["dt"] = args.dt
    return opts


def format_flight_table(result: Any, feasible: bool | None) -> str:
    """A flight's saturation and tracking beside the checker's verdict."""
    clipped = bool(result.clipped.any())
    lines = [str(result)]
    if feasible is not None:
        agree = "agree" if feasible != clipped else "DISAGREE"
        lines.append(f"  check: {'FEASIBLE' if feasible else 'INFEASIBLE'}; flight: "
                     f"{'commands clipped' if clipped else 'no command clipped'} ({agree})")
    return "\n".join(lines)


def cmd_fly(args: argparse.Namespace) -> int:
    flight = _module("flight")
    problem = _load(args.file, ("check", "repair", "show"), "fly", args.margin)
    progress = _progress(_show_progress(args), "fly")
    # the margin is the check's reserve; the simulator flies the vehicle itself
    flown = problem.vehicle if problem.margin is None else load_problem_vehicle(problem)
    if problem.task == "show":
        motion, yaw, periods = problem.show, None, None
        feasible = _module("shows").run_show(problem, problem.vehicle).feasible
    else:
        from quadopt import check

        motion, yaw, periods = problem.primitive, problem.yaw, args.periods
        feasible = check(motion, problem.vehicle, yaw).feasible
    result = flight.fly(motion, flown, yaw=yaw, periods=periods, progress=progress, **_fly_options(args))
    if args.json:
        _print_json({"command": "fly", "file": problem.path, "title": problem.name,
                     "check_feasible": feasible, "flight": result.as_dict(series=args.series)})
    else:
        print(_header(problem))
        print(format_flight_table(result, feasible))
    if args.output:
        from quadopt.plot import plot_flight

        fig = plot_flight(result, title=problem.name)
        args.out.write(args.output, lambda p: _save(fig, p))
    return EXIT_INFEASIBLE if result.clipped.any() else EXIT_OK


def cmd_fig7(args: argparse.Namespace) -> int:
    flight = _module("flight")
    problem = _load(args.file, ("map",), "fig7", args.margin)
    o = problem.options
    show = _show_progress(args)
    steps = o.amplitudes[o.amplitudes > 0]
    # the simulator flies the vehicle itself; a margin narrows the predicted boundaries only
    flown = problem.vehicle if problem.margin is None else load_problem_vehicle(problem)
    smap = flight.saturation_map(problem.primitive, flown, o.omegas, steps, margin=problem.margin,
                                 workers=args.workers, progress=_progress(show, "fig7"),
                                 periods=args.periods, **_fly_options(args))
    if args.json:
        _print_json({"command": "fig7", "file": problem.path, "title": problem.name,
                     "map": smap.as_dict()})
    else:
        print(_header(problem))
        print(str(smap))
    if args.output:
        from quadopt.flight._saturation import predicted_curves
        from quadopt.plot import plot_saturation_map

        curves = predicted_curves(problem.primitive, flown, o.omegas, margin=problem.margin,
                                  progress=_progress(show, "boundaries"))
        fig = plot_saturation_map(smap, curves, title=problem.name).figure
        args.out.write(args.output, lambda p: _save(fig, p))
    return EXIT_OK


def cmd_demo(args: argparse.Namespace) -> int:
    from quadopt.demo import run_demo

    result = run_demo(args.output, progress=_show_progress(args), echo=print)
    return EXIT_OK if result.ok else EXIT_ERROR


def _show_progress(args: argparse.Namespace) -> bool:
    if getattr(args, "no_progress", False):
        return False
    return bool(getattr(args, "progress", False)) or sys.stderr.isatty()


# -- the parser ------------------------------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="quadopt",
        description="Can a quadrotor fly this motion primitive, and if not, what is the nearest one it "
                    "can? (Schoellig et al., ACC 2011.) Every command reads a problem file "
                    "(TOML; schema: docs/problem-files.md).",
        epilog="exit codes: 0 feasible or done, 1 infeasible, 2 bad input or solver failure\n\n"
               "examples:\n  quadopt demo\n  quadopt check problems/fig1_check.toml\n"
               "  quadopt map problems/fig4_side_to_side.toml -o fig4.png\n"
               "  quadopt repair problems/repair_fig1_fast.toml -o repaired.toml",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    from quadopt import __version__

    parser.add_argument("--version", action="version", version=f"quadopt {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    def add(name: str, help_: str, fn: Callable[[argparse.Namespace], int], file: bool = True):
        p = sub.add_parser(name, help=help_, description=help_, epilog=_EPILOG[name],
                           formatter_class=argparse.RawDescriptionHelpFormatter)
        if file:
            p.add_argument("file", metavar="FILE", help="problem file (.toml)")
            if name != "show":  # show has its own --margin (it also sets the repair's slack)
                p.add_argument("--margin", type=float, metavar="M", default=None,
                               help="reserve for feedback, m/s^2 per rotor: every limit narrowed by M "
                                    "(overrides the file's margin)")
        p.set_defaults(func=fn)
        return p

    def sweeps(p: argparse.ArgumentParser) -> None:
        g = p.add_mutually_exclusive_group()
        g.add_argument("--progress", action="store_true", help="progress bar on stderr (default: when "
                                                                "stderr is a terminal)")
        g.add_argument("--no-progress", action="store_true", help="no progress bar")

    p = add("check", "Certify a primitive over its whole interval: thrust (eq. 18) and rotors (eq. 12).",
            cmd_check)
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.add_argument("-o", "--output", metavar="FIG", help="figure: path, rotor forces, thrust "
                                                          "(.png, .svg, .pdf)")
    p.add_argument("--csv", metavar="CSV", help="write t, position, thrust and rotor forces")

    p = add("boundary", "Largest feasible amplitude per frequency: thrust and single-rotor boundaries.",
            cmd_boundary)
    p.add_argument("--json", action="store_true", help="print the curves as JSON")
    p.add_argument("-o", "--output", metavar="FIG", help="figure of the boundaries (.png, .svg, .pdf)")
    p.add_argument("--csv", metavar="CSV", help="write omega, thrust limit, motor limit")
    sweeps(p)

    p = add("map", "Feasibility over amplitude x frequency, as in the paper's Figs. 4-6.", cmd_map)
    p.add_argument("--json", action="store_true", help="print the map as JSON")
    p.add_argument("-o", "--output", metavar="FIG", help="figure of the map (.png, .svg, .pdf)")
    p.add_argument("--csv", metavar="CSV", help="write amplitude, omega, class (0/1/2) per cell")
    sweeps(p)

    p = add("repair", "Find the nearest feasible primitive to the intent (certified by the checker).",
            cmd_repair)
    p.add_argument("-o", "--output", metavar="TOML", help="write the repaired primitive as a problem "
                                                           "file (task = check)")
    p.add_argument("--figure", metavar="FIG", help="figure: intent beside repair (.png, .svg, .pdf)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")

    p = add("plot", "Draw the figure of a problem file's task.", cmd_plot)
    p.add_argument("-o", "--output", metavar="FIG", help="figure path (.png, .svg, .pdf); default "
                                                          "FILE's name with .png, here")
    sweeps(p)

    p = add("show", "Check a choreography: every segment, every transition, and the whole show.",
            cmd_show)
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.add_argument("--repair", action="store_true",
                   help="repair the whole show until every item is certified (tempo and each "
                        "segment's figure kept; transitions lengthened) or say what is impossible")
    p.add_argument("--free-repair", action="store_true",
                   help="as --repair, but segments get the nearest primitive in RMS, which may "
                        "change their figure (the report says so)")
    p.add_argument("--lengthen-transitions", action="store_true",
                   help="only lengthen infeasible transitions, lead-in and lead-out (whole beats)")
    p.add_argument("--max-beats", type=int, default=16, metavar="N",
                   help="longest a lengthened transition may become, beats (default 16)")
    p.add_argument("--shift-later", action="store_true",
                   help="lengthened transitions push later segments later (default: their beats "
                        "are taken from the segment before, so later segments keep their beats)")
    p.add_argument("--margin", type=float, default=0.0, metavar="M",
                   help="slack to keep from every rotor limit, m/s^2: the show is checked (and "
                        "repaired) against [f_min + M, f_max - M] (default 0)")
    p.add_argument("--force", action="store_true",
                   help="write -o even if the show is not certified (the file then says so)")
    p.add_argument("--csv", metavar="CSV", help="write samples of the show's nominal inputs (CSV)")
    p.add_argument("-o", "--output", metavar="CSV", help="export the show as Crazyflie piecewise "
                                                          "polynomials (CSV), fitted and re-checked; "
                                                          "for a fleet ([[drones]]) a folder: one "
                                                          "file per drone and manifest.json")
    p.add_argument("--tolerance", type=float, default=1e-3, metavar="M",
                   help="largest position error of the Crazyflie fit, m (default 0.001)")
    p.add_argument("--split", action="store_true",
                   help="a show longer than one upload (31 pieces): write it as parts of 15 pieces "
                        "with a plan (start times, upload order); without it such a show is refused")
    p.add_argument("--workers", type=int, default=0, metavar="N",
                   help="check a fleet's drones on N local processes (default: here, serially)")

    p = add("library", "List every named primitive with its parameters and units (and, with --bpm, "
                       "the largest size of each at that tempo).", cmd_library, file=False)
    p.add_argument("--bpm", type=float, default=None, help="tempo, beats per minute")
    p.add_argument("--beats-per-period", type=float, default=4.0,
                   help="beats in one period of each primitive (default 4)")
    p.add_argument("--vehicle", default="fma2011", help="vehicle preset (default fma2011)")
    p.add_argument("--json", action="store_true", help="print the list as JSON")

    p = add("tempo", "What may I do at this tempo (or on this song)? The largest size of every library "
                     "primitive.", cmd_tempo, file=False)
    p.add_argument("tempo", metavar="BPM|SONG", help="tempo, beats per minute; or a song (WAV, FLAC, "
                                                      "OGG, MP3), answered per tempo section")
    p.add_argument("--beats-per-period", type=float, default=4.0,
                   help="beats in one period of each primitive (default 4)")
    p.add_argument("--vehicle", default="fma2011", help="vehicle preset (default fma2011)")
    p.add_argument("--json", action="store_true", help="print the answers as JSON")

    p = add("beats", "A song's tempo, beats, bars and tempo over time (needs quadopt[music]).",
            cmd_beats, file=False)
    p.add_argument("song", metavar="SONG", help="audio file: WAV, FLAC, OGG; MP3 where libsndfile "
                                                "decodes it")
    p.add_argument("--beats-per-bar", type=int, default=None, help="the meter, if known (default: "
                                                                   "try 4 and 3)")
    p.add_argument("--json", action="store_true", help="print the analysis as JSON")
    p.add_argument("-o", "--output", metavar="FIG", help="figure: onsets, beat grid, tempo over time")

    def flying(p: argparse.ArgumentParser, periods: int) -> None:
        p.add_argument("--periods", type=int, default=periods,
                       help=f"periods of a primitive to fly (default {periods})")
        p.add_argument("--dt", type=float, default=None, help="simulator step, s")
        p.add_argument("--controller", choices=("quadopt", "rotorpy_se3"), default="quadopt",
                       help="quadopt's feedforward SE(3) controller (default) or rotorpy's SE3Control")
        p.add_argument("--no-aero", action="store_true", help="no rotor drag in the simulator")
        p.add_argument("--json", action="store_true", help="print the result as JSON")
        sweeps(p)

    p = add("fly", "Fly a primitive or show in the simulator rotorpy: saturation and tracking error.",
            cmd_fly)
    flying(p, 3)
    p.add_argument("--series", action="store_true", help="with --json: include the time series")
    p.add_argument("-o", "--output", metavar="FIG", help="figure: intended vs flown path, rotor "
                                                          "commands against their limits")

    p = add("fig7", "The paper's Fig. 7 in simulation: the amplitude of 1-percent saturation per tempo "
                    "(a map file: its omegas are the tempos, its amplitudes the steps).", cmd_fig7)
    flying(p, 2)
    p.add_argument("--workers", type=int, default=None, help="processes (default: one per core)")
    p.add_argument("-o", "--output", metavar="FIG", help="figure: onsets over the predicted regions")

    p = add("demo", "Reproduce the paper (Figs. 1, 4-6) and a repair; write figures and a summary.",
            cmd_demo, file=False)
    p.add_argument("-o", "--output", metavar="DIR", default="quadopt-demo",
                   help="output folder (default ./quadopt-demo)")
    sweeps(p)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit code (0 feasible/done, 1 infeasible, 2 error)."""
    parser = build_parser()
    try:
        args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    except SystemExit as e:  # argparse has printed the usage and its one-line reason
        return int(e.code) if isinstance(e.code, int) else EXIT_ERROR
    from quadopt._outputs import Outputs

    with Outputs([getattr(args, a, None) for a in ("file", "song")],
                 note=lambda text: _note(args, text)) as out:
        code = _run(args, out)
        if code != EXIT_ERROR:  # a command that fails leaves no file behind
            out.commit()
        return code


#: The output options of each command: (attribute, option, kind of file); validated before any work.
_OUTPUT_OPTIONS = {
    "check": (("csv", "--csv", "csv"), ("output", "-o", "figure")),
    "boundary": (("csv", "--csv", "csv"), ("output", "-o", "figure")),
    "map": (("csv", "--csv", "csv"), ("output", "-o", "figure")),
    "repair": (("output", "-o", "toml"), ("figure", "--figure", "figure")),
    "plot": (("output", "-o", "figure"),),
    "show": (("csv", "--csv", "csv"),),  # -o is a Crazyflie file or, for a fleet, a folder
    "beats": (("output", "-o", "figure"),),
    "fly": (("output", "-o", "figure"),),
    "fig7": (("output", "-o", "figure"),),
}


def _run(args: argparse.Namespace, out: Any) -> int:
    """Validate the output paths, run the command, and turn every failure into one line on stderr."""
    try:
        if args.command == "plot" and args.output is None:
            args.output = f"{Path(args.file).stem}.png"
        for attr, option, kind in _OUTPUT_OPTIONS.get(args.command, ()):
            setattr(args, attr, out.path(option, getattr(args, attr, None), kind))
        args.out = out
        return args.func(args)
    except _Fail as e:
        print(f"quadopt: error: {e}", file=sys.stderr)
    except SolverFailed as e:
        print(f"quadopt: solver failed: {_one_line(e)}", file=sys.stderr)
    except QuadoptError as e:
        # a library error met while running a file names the file too (a file error already does)
        where = getattr(args, "file", None)
        named = where and isinstance(e, InvalidInput) and not str(e).startswith(where)
        prefix = f"{where}: " if named else ""
        print(f"quadopt: error: {prefix}{_one_line(e)}", file=sys.stderr)
    except BrokenPipeError:  # `quadopt ... | head`: the reader has gone, nothing to report
        try:
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except (OSError, ValueError):  # stdout is not a real file (captured in tests)
            pass
        return EXIT_OK
    except OSError as e:
        print(f"quadopt: error: {e.filename or ''}: {e.strerror or e}", file=sys.stderr)
    except (RecursionError, MemoryError) as e:
        print(f"quadopt: error: {getattr(args, 'file', '') or args.command}: the input is too large or "
              f"too deeply nested ({type(e).__name__})", file=sys.stderr)
    except Exception as e:  # a bug: still one line and exit 2, with the traceback on request
        if os.environ.get("QUADOPT_DEBUG"):
            raise
        print(f"quadopt: internal error in `quadopt {args.command}` on {getattr(args, 'file', '') or '-'}"
              f": {type(e).__name__}: {_one_line(e)[:300]} (please report it; QUADOPT_DEBUG=1 shows the "
              f"traceback)", file=sys.stderr)
    return EXIT_ERROR


def _one_line(e: BaseException) -> str:
    return " ".join(str(e).split())
