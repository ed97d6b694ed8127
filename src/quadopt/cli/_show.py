"""``quadopt show``: a choreography or a fleet checked, repaired on request, and exported."""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path
from typing import Any

from quadopt.cli._common import (
    EXIT_INFEASIBLE,
    EXIT_OK,
    Fail,
    header,
    load,
    load_problem_vehicle,
    optional_module,
    print_json,
)


def _check_tolerance(value: float) -> None:
    """``--tolerance`` in its range, before any work (the library would name its own parameter)."""
    import math

    from quadopt.shows.export import TOLERANCE_RANGE

    lo, hi = TOLERANCE_RANGE
    if not (math.isfinite(value) and lo <= value <= hi):
        raise Fail(f"--tolerance {value:g}: expected the Crazyflie fit's largest position error in "
                   f"[{lo:g}, {hi:g}] m (default 0.001)")


def cmd_show(args: argparse.Namespace) -> int:
    _check_tolerance(args.tolerance)
    problem = load(args.file, ("show",), "show")  # run_show applies --margin itself
    several = getattr(problem, "fleet", None) is not None
    # -o is a Crazyflie file (or the stem of its parts) or, for a fleet, a folder: checked before any work
    args.output = args.out.path("-o", args.output, "folder" if several else "csv")
    if several:
        return _cmd_fleet(args, problem)
    chor = optional_module("shows")
    # a show is certified (and repaired, and exported) within its [envelope] and always the floor
    envelope = getattr(problem, "envelope", None)
    # --margin replaces the file's top-level margin, as for every other command
    vehicle = problem.vehicle if not args.margin or problem.margin is None else load_problem_vehicle(problem)
    # the problem, not only its [show] table: a top-level yaw in the file belongs to the show
    report = chor.run_show(problem, vehicle, repair=args.repair or args.free_repair,
                           margin=args.margin, mode="free" if args.free_repair else "shape",
                           max_beats=args.max_beats, keep_timing=not args.shift_later,
                           lengthen=args.lengthen_transitions, envelope=envelope,
                           # a repair keeps room for the export at the fit's tolerance
                           fit_tolerance=args.tolerance)
    flown, refused = _export(args, problem, report, chor.show_envelope(envelope))
    first = report.choreography.items()[0]
    start = first.trajectory.derivatives(first.t0, 0)[0, 0]
    start_yaw = float(first.yaw.derivatives(first.t0, 0)[0, 0])
    if args.json:
        doc = {"command": "show", "file": problem.path, "title": problem.name,
               "report": report.as_dict(),
               "start": {"position": start.tolist(), "yaw": start_yaw, "time": first.t0}}
        if flown is not None:
            doc["export"] = flown.as_dict()
        print_json(doc)
    else:
        print(header(problem))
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
    fleet = optional_module("shows.fleet")
    if args.repair or args.free_repair or args.lengthen_transitions or args.margin:
        raise Fail("--repair, --free-repair, --lengthen-transitions and --margin work on one show; "
                    "a fleet file is checked as written")
    if args.csv:
        raise Fail("--csv samples one show; for a fleet use -o DIR (one Crazyflie file per drone)")
    executor = None
    if args.workers and args.workers > 1:
        executor = fleet.local_pool(args.workers, problem.vehicle)  # warmed workers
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
    if args.output:  # staged in a folder beside it; its files move in only when the command succeeds
        manifest = args.out.write_folder(args.output, lambda d: fleet.export_fleet(
            report, d, split=args.split, force=args.force, tolerance=args.tolerance,
            envelope=getattr(problem, "envelope", None)), None)
        if not manifest["written"]:
            args.out.drop(args.output)  # an uncertified fleet without --force: nothing is written
    if args.json:
        doc = {"command": "show", "file": problem.path, "title": problem.name,
               "fleet": report.as_dict()}
        if manifest is not None:
            doc["manifest"] = manifest
        print_json(doc)
    else:
        print(header(problem))
        print(str(report))
        if manifest is not None and manifest["written"]:
            print(f"wrote {len(manifest['drones'])} Crazyflie files and manifest.json to {args.output}")
            for d in manifest["drones"]:
                print(f"  {d['file']}: {d['n_pieces']} pieces, {d['uploads']} upload(s), as flown "
                      f"{'feasible' if d['flown_feasible'] else 'INFEASIBLE'}")
                for step in d.get("how_to_fly", []):
                    print(f"    {step}")
    if manifest is not None and not manifest["written"]:
        print(f"quadopt: not exported: {args.output}: not certified ({manifest['uncertified']}); "
              "--force writes the files, each uncertified one marked UNCERTIFIED in a comment line "
              "after the header", file=sys.stderr)
    flown_ok = manifest is None or all(d["flown_feasible"] for d in manifest["drones"])
    return EXIT_OK if report.feasible and flown_ok else EXIT_INFEASIBLE



def _export(args: argparse.Namespace, problem: Any, report: Any, envelope: Any) -> tuple[Any, str | None]:
    """``--csv`` and ``-o`` of one show, staged (they appear only when the command succeeds): what
    was exported (a Crazyflie export or an upload plan, or None, each certified as flown within
    ``envelope``) and why ``-o`` was refused."""
    if not (args.csv or args.output):
        return None, None
    export = optional_module("shows.export")
    too_long = None
    if args.output:  # decided before anything is written: no partial output on a refusal
        uploads = optional_module("shows.uploads")
        too_long = uploads.too_long(export.fit_crazyflie(report.choreography, tolerance=args.tolerance))
        if too_long and not args.split:
            raise Fail(too_long)
    if args.csv:
        args.out.write(args.csv, lambda p: export.write_samples_csv(report.choreography,
                                                                    problem.vehicle, p),
                       "(samples of the nominal inputs)")
    why = None if report.feasible else "the show's report is INFEASIBLE (" + (", ".join(
        r.item.name for r in report.infeasible) or "the whole show") + ")"
    out = args.output
    if out is None:
        return None, None
    if too_long and why and not args.force:
        return None, why  # the parts of a long show are not written uncertified either
    if too_long:  # the parts and the plan, staged in a folder beside them
        plan = args.out.write_folder(out.parent, lambda d: uploads.export_uploads(
            report.choreography, d / out.name, report.vehicle, tolerance=args.tolerance,
            uncertified=why, envelope=envelope), None)
        if plan.uncertified is not None and not args.force:
            args.out.drop(out.parent)  # uncertified as flown: written only with --force
            return _moved_plan(plan, out.parent), plan.uncertified
        return _moved_plan(plan, out.parent), None
    flown = args.out.write(out, lambda p: export.export_crazyflie(
        report.choreography, p, report.vehicle, tolerance=args.tolerance, force=args.force,
        uncertified=why, envelope=envelope), None)
    if not flown.written:
        args.out.drop(out)
    return dataclasses.replace(flown, path=out), None


def _moved_plan(plan: Any, folder: Path) -> Any:
    """An upload plan written in a staging folder, with the paths its files will have in ``folder``."""
    parts = tuple(dataclasses.replace(p, path=folder / p.path.name) for p in plan.parts)
    return dataclasses.replace(plan, parts=parts, plan_path=folder / plan.plan_path.name)
