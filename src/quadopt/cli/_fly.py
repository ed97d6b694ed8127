"""``quadopt fly`` and ``quadopt fig7``: flights in the simulator beside the checker's verdict."""

from __future__ import annotations

import argparse
from typing import Any

from quadopt._console import progress_bar
from quadopt.cli._common import (
    EXIT_INFEASIBLE,
    EXIT_OK,
    header,
    load,
    load_problem_vehicle,
    optional_module,
    print_json,
    save,
    wants_progress,
)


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
    flight = optional_module("flight")
    problem = load(args.file, ("check", "repair", "show"), "fly", args.margin, args.vehicle)
    progress = progress_bar(wants_progress(args), "fly")
    # the margin is the check's reserve; the simulator flies the vehicle itself
    flown = problem.vehicle if problem.margin is None else load_problem_vehicle(problem)
    if problem.task == "show":
        motion, yaw, periods = problem.show, None, None
        feasible = optional_module("shows").run_show(problem, problem.vehicle).feasible
    else:
        from quadopt import check

        motion, yaw, periods = problem.primitive, problem.yaw, args.periods
        feasible = check(motion, problem.vehicle, yaw).feasible
    result = flight.fly(motion, flown, yaw=yaw, periods=periods, progress=progress, **_fly_options(args))
    if args.json:
        print_json({"command": "fly", "file": problem.path, "title": problem.name,
                     "check_feasible": feasible, "flight": result.as_dict(series=args.series)})
    else:
        print(header(problem))
        print(format_flight_table(result, feasible))
    if args.output:
        from quadopt.plot import plot_flight

        fig = plot_flight(result, title=problem.name)
        args.out.write(args.output, lambda p: save(fig, p))
    return EXIT_INFEASIBLE if result.clipped.any() else EXIT_OK


def cmd_fig7(args: argparse.Namespace) -> int:
    flight = optional_module("flight")
    problem = load(args.file, ("map",), "fig7", args.margin, args.vehicle)
    o = problem.options
    show = wants_progress(args)
    steps = o.amplitudes[o.amplitudes > 0]
    # the simulator flies the vehicle itself; a margin narrows the predicted boundaries only
    flown = problem.vehicle if problem.margin is None else load_problem_vehicle(problem)
    smap = flight.saturation_map(problem.primitive, flown, o.omegas, steps, margin=problem.margin,
                                 workers=args.workers, progress=progress_bar(show, "fig7"),
                                 periods=args.periods, **_fly_options(args))
    if args.json:
        print_json({"command": "fig7", "file": problem.path, "title": problem.name,
                     "map": smap.as_dict()})
    else:
        print(header(problem))
        print(str(smap))
    if args.output:
        from quadopt.flight._saturation import predicted_curves
        from quadopt.plot import plot_saturation_map

        curves = predicted_curves(problem.primitive, flown, o.omegas, margin=problem.margin,
                                  progress=progress_bar(show, "boundaries"))
        fig = plot_saturation_map(smap, curves, title=problem.name).figure
        args.out.write(args.output, lambda p: save(fig, p))
    return EXIT_OK

