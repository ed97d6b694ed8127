"""``quadopt boundary``, ``map`` and ``repair``: the optimisers on a problem file."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

from quadopt._console import call_with_progress, format_changes, progress_bar
from quadopt.cli._common import (
    EXIT_ERROR,
    EXIT_INFEASIBLE,
    EXIT_OK,
    envelope_json,
    envelope_kw,
    envelope_words,
    format_report_table,
    header,
    load,
    optional_module,
    print_json,
    save,
    verdict_line,
    wants_progress,
    write_csv,
)


def boundary_of(problem: Any, omegas: np.ndarray, show_progress: bool, paper: bool = False):
    """The boundary of the problem's vehicle; ``paper``: of its paper's model
    (:meth:`quadopt.Vehicle.paper_model`: no motor lag, no rotor drag, its yaw convention kept)."""
    boundary = optional_module("optimisation")
    vehicle = problem.vehicle.paper_model() if paper else problem.vehicle
    return call_with_progress(boundary.trace_boundary, problem.primitive, vehicle, omegas,
                               yaw=problem.yaw, progress=progress_bar(show_progress, "boundary"),
                               **envelope_kw(problem))


def paper_boundary_of(problem: Any, omegas: np.ndarray, show_progress: bool):
    """For a vehicle with motor lag or rotor drag, the boundary of its paper's model (neither) to
    draw beside the flight-realistic one; None for a vehicle that is the paper's model."""
    if problem.vehicle.is_paper_model:
        return None
    return boundary_of(problem, omegas, show_progress, paper=True)


def format_boundary_table(b: Any, binding: bool = False) -> str:
    """The boundary as a table; ``binding``: with the limit that binds at each omega."""
    lines = [f"  {'omega [rad/s]':>13} {'thrust A [m]':>13} {'rotors A [m]':>13} {'rotors/thrust':>14}"
             + ("  binding" if binding else ""), "  " + "-" * (56 + (40 if binding else 0))]
    names = b.binding if binding and len(b.binding) == b.omegas.size else [""] * b.omegas.size
    for w, at, am, bind in zip(b.omegas, b.thrust_limit, b.motor_limit, names):
        ratio = am / at if at > 0 else float("nan")
        tail = f"  {bind}" if binding else ""
        lines.append(f"  {w:>13.3f} {at:>13.4f} {am:>13.4f} {ratio:>14.3f}{tail}")
    return "\n".join(lines)


def cmd_boundary(args: argparse.Namespace) -> int:
    problem = load(args.file, ("boundary", "map"), "boundary", args.margin, args.vehicle)
    omegas = problem.options.omegas
    b = boundary_of(problem, omegas, wants_progress(args))
    paper = paper_boundary_of(problem, omegas, wants_progress(args))
    if args.json:
        doc = {"command": "boundary", "file": problem.path, "title": problem.name,
               "vehicle": problem.vehicle.name, "omegas": b.omegas,
               "thrust_limit": b.thrust_limit, "motor_limit": b.motor_limit,
               "binding": list(b.binding), "envelope": envelope_json(problem.envelope)}
        if paper is not None:
            doc["paper_motor_limit"] = paper.motor_limit
        print_json(doc)
    else:
        print(header(problem))
        with_env = problem.envelope is not None
        print("largest feasible amplitude of the shape at each frequency"
              + (f" ({envelope_words(problem.envelope)}; 'rotors' is every limit):" if with_env else ":"))
        print(format_boundary_table(b, binding=with_env))
        if paper is not None:
            v = problem.vehicle
            print(f"with {' and '.join(v.beyond_paper(values=True))}; the paper's model of the vehicle "
                  f"({', '.join('no ' + t for t in v.beyond_paper())}; {v.yaw_convention} yaw kept) "
                  "allows, in m:")
            print("  " + "  ".join(f"{w:.3g}: {a:.4f}" for w, a in zip(paper.omegas, paper.motor_limit)))
    if args.csv:
        args.out.write(args.csv, lambda p: write_csv(p, ["omega_rad_s", "thrust_limit_m", "motor_limit_m"],
                                                      zip(b.omegas, b.thrust_limit, b.motor_limit)))
    if args.output:
        from quadopt.plot import plot_boundary

        fig = plot_boundary(b, title=problem.name, paper_boundary=paper, vehicle=problem.vehicle).figure
        args.out.write(args.output, lambda p: save(fig, p))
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
    problem = load(args.file, ("map",), "map", args.margin, args.vehicle)
    opts = problem.options
    boundary = optional_module("optimisation")
    show = wants_progress(args)
    fmap = call_with_progress(boundary.feasibility_map, problem.primitive, problem.vehicle,
                               opts.amplitudes, opts.omegas, yaw=problem.yaw,
                               progress=progress_bar(show, "map"), **envelope_kw(problem))
    fmap = np.asarray(fmap, dtype=int)
    b = boundary_of(problem, opts.omegas, show) if opts.boundary else None
    paper = paper_boundary_of(problem, opts.omegas, show) if opts.boundary else None
    counts = {name: int(np.sum(fmap == k)) for k, name in
              enumerate(("feasible", "infeasible_motors", "infeasible_thrust"))}
    if args.json:
        doc = {"command": "map", "file": problem.path, "title": problem.name,
               "vehicle": problem.vehicle.name, "amplitudes": opts.amplitudes, "omegas": opts.omegas,
               "map": fmap, "counts": counts,
               "legend": {"0": "feasible", "1": "infeasible by single rotors only"
                          + (" or the envelope" if problem.envelope is not None else ""),
                          "2": "infeasible by collective thrust"},
               "envelope": envelope_json(problem.envelope)}
        if b is not None:
            doc["boundary"] = {"omegas": b.omegas, "thrust_limit": b.thrust_limit,
                               "motor_limit": b.motor_limit, "binding": list(b.binding)}
            if paper is not None:
                doc["boundary"]["paper_motor_limit"] = paper.motor_limit
        print_json(doc)
    else:
        print(header(problem))
        print(format_map(opts.amplitudes, opts.omegas, fmap))
        total = fmap.size
        print(f"cells: {counts['feasible']}/{total} feasible, {counts['infeasible_motors']} infeasible "
              f"by single rotors only" + (" or the envelope" if problem.envelope is not None else "")
              + f", {counts['infeasible_thrust']} by collective thrust")
    if args.csv:
        rows = ((a, w, int(fmap[i, j])) for i, a in enumerate(opts.amplitudes)
                for j, w in enumerate(opts.omegas))
        args.out.write(args.csv, lambda p: write_csv(p, ["amplitude_m", "omega_rad_s", "class"], rows))
    if args.output:
        fig = map_figure(problem, fmap, b, paper)
        args.out.write(args.output, lambda p: save(fig, p))
    return EXIT_OK


def map_figure(problem: Any, fmap: np.ndarray, boundary: Any, paper: Any = None):
    maps = optional_module("plot.maps")
    ax = maps.plot_feasibility_map(problem.options.amplitudes, problem.options.omegas, fmap,
                                   boundary=boundary, title=problem.name, paper_boundary=paper,
                                   vehicle=problem.vehicle)
    return ax.figure


def repair_of(problem: Any):
    rep = optional_module("optimisation")
    o = problem.options
    return rep.repair(problem.primitive, problem.vehicle, fixed=o.fixed, margin=o.margin,
                      yaw=problem.yaw, weights=o.weights, **envelope_kw(problem))


def cmd_repair(args: argparse.Namespace) -> int:
    from quadopt import check
    from quadopt.problem import problem_to_toml

    problem = load(args.file, ("repair", "check"), "repair", args.margin, args.vehicle)
    if problem.task == "check":
        from quadopt.problem import RepairOptions

        problem = _replace_options(problem, RepairOptions())
    result = repair_of(problem)
    intent_report = result.intent_report
    if intent_report is None or result.margin != 0.0:  # a report against other limits than shown
        intent_report = check(problem.primitive, problem.vehicle, problem.yaw, **envelope_kw(problem))
    if args.json:
        print_json({"command": "repair", "file": problem.path, "title": problem.name,
                     "intent": intent_report.as_dict(), "result": result.as_dict()})
    else:
        print(header(problem))
        print("intent:  " + verdict_line(intent_report).removeprefix("verdict: "))
        print(f"repair:  {result.status}, distance {result.distance:.4g} m RMS from the intent "
              f"(kept: {', '.join(result.fixed) or 'nothing'}; margin {result.margin:g} m/s^2; "
              f"{result.solve_time:.2f} s)")
        print(f"         {result.reason}")
        print("what changed:")
        print(format_changes(problem.primitive, result.primitive))
        print("repaired primitive, certified by the checker:")
        print(format_report_table(result.report))
        print(verdict_line(result.report))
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
        args.out.write(args.figure, lambda p: save(fig, p))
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

