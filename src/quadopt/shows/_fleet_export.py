"""A fleet's export: one Crazyflie file per drone (or its uploads), read back and checked, and a
``manifest.json``; written only when the fleet is certified, or with ``force``."""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

from quadopt.errors import InvalidInput

__all__ = ["export_fleet"]

# The types below (FleetReport, Drone, DroneStart, Vehicle) come from quadopt.shows.fleet, which
# re-exports this module's function; they are named in the docstrings, annotated as Any.


def export_fleet(report: Any, directory: str | Path, *, split: bool = False,
                 force: bool = False, envelope: Any = None, **fit: Any) -> dict[str, Any]:
    """One Crazyflie file per drone (or its uploads), fitted, read back and checked, and a
    ``manifest.json``.

    Parameters
    ----------
    report : FleetReport
        From :func:`run_fleet`.
    directory : str or Path
        Created if missing; holds ``<drone>.csv`` (or ``<drone>.part<k>.csv`` and
        ``<drone>.uploads.json``) and ``manifest.json``.
    split : bool
        A drone's show longer than one upload is split into parts
        (:func:`~quadopt.shows.uploads.export_uploads`); without it such a fleet is refused
        before anything is written.
    force : bool
        Write the files even when the fleet is not certified (its report, or a drone's file as
        flown); each such file then says ``UNCERTIFIED`` in a comment line. Without it an
        uncertified fleet writes nothing, as a single show does (issue 14, item 9).
    envelope : Envelope, optional
        The envelope the fleet was checked against (:func:`run_fleet`): every drone's file as
        flown is certified within its motion limits, ceiling and arena. Not its floor: a drone's
        floor is the ground during take-off and landing and ``FLOOR_CLEARANCE`` above it while it
        flies, certified on the plan, which the file follows within the fit's ``tolerance``.
    **fit
        ``tolerance``, ``yaw_tolerance`` for the fit.

    Returns
    -------
    dict
        The manifest: per drone its file(s), start position and heading, start time, pieces,
        uploads, fit errors and the verdict on the flown polynomials. ``written`` says whether
        the directory holds them; if not, ``uncertified`` says why.

    Raises
    ------
    InvalidInput
        A drone's show needs more than one upload and ``split`` is False.
    """
    from quadopt.shows.export import fit_crazyflie
    from quadopt.shows.uploads import too_long

    long = {}
    for d in report.fleet.drones:
        why = too_long(fit_crazyflie(d.trajectory(), d.yaw_trajectory(), **fit))
        if why and not split:
            raise InvalidInput(f"drone {d.name!r}", "export", why)
        long[d.name] = bool(why)
    out = Path(directory).absolute()
    out.parent.mkdir(parents=True, exist_ok=True)
    # everything is written into a scratch folder beside the target and moved in only once the
    # verdict allows it: an uncertified fleet without --force leaves no file behind
    scratch = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        why = _fleet_uncertified(report)
        flown_env = None if envelope is None else dataclasses.replace(envelope, floor=None)
        entries = [_export_drone(d, start, long[d.name], scratch, report.vehicle, why, fit, flown_env)
                   for d, start in zip(report.fleet.drones, report.starts)]
        if why is None:
            bad = [e["name"] for e in entries if not e["flown_feasible"]]
            why = None if not bad else "as flown (the files read back): " + ", ".join(bad)
        manifest = _manifest(report, entries, written=why is None or force, uncertified=why)
        if manifest["written"]:
            (scratch / "manifest.json").write_text(json.dumps(manifest, indent=2) + "\n")
            out.mkdir(exist_ok=True)
            for f in sorted(scratch.iterdir(), key=lambda f: f.name == "manifest.json"):
                os.replace(f, out / f.name)  # the manifest last: it lists what is there
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    return manifest


def _fleet_uncertified(report: Any) -> str | None:
    """Why the fleet's report is not certified, or None."""
    if report.feasible:
        return None
    parts = [f"drone {n!r} INFEASIBLE" for n in report.infeasible_drones]
    if not report.separation.feasible:
        parts.append("separation INFEASIBLE")
    return "the fleet's report: " + ", ".join(parts)


def _export_drone(d: Any, start: Any, long: bool, folder: Path, vehicle: Any,
                  why: str | None, fit: dict[str, Any], envelope: Any = None) -> dict[str, Any]:
    """One drone's file(s) in ``folder``, fitted, read back and checked; its manifest entry.

    Written as if forced (marked ``UNCERTIFIED`` with ``why`` or its own flown verdict):
    :func:`export_fleet` decides afterwards whether the folder's files are kept.
    """
    from quadopt.shows.export import export_crazyflie
    from quadopt.shows.uploads import export_uploads

    entry = {"name": d.name, "start_position": list(start.position), "start_yaw": start.yaw,
             "start_time": start.time, "on_floor": start.on_floor}
    if long:
        plan = export_uploads(d.trajectory(), folder / f"{d.name}.csv", vehicle,
                              yaw=d.yaw_trajectory(), uncertified=why, envelope=envelope, **fit)
        entry.update(file=plan.plan_path.name, parts=[p.path.name for p in plan.parts],
                     n_pieces=plan.n_pieces, uploads=len(plan.parts),
                     max_error=plan.max_error, max_yaw_error=plan.max_yaw_error,
                     flown_feasible=plan.feasible, how_to_fly=plan.how_to_fly())
    else:
        exp = export_crazyflie(d.trajectory(), folder / f"{d.name}.csv", vehicle,
                               yaw=d.yaw_trajectory(), force=True, uncertified=why,
                               envelope=envelope, **fit)
        entry.update(file=f"{d.name}.csv", n_pieces=exp.n_pieces, uploads=exp.uploads,
                     max_error=exp.max_error, max_yaw_error=exp.max_yaw_error,
                     flown_feasible=exp.feasible)
    return entry


def _manifest(report: Any, entries: list[dict[str, Any]], *, written: bool,
              uncertified: str | None) -> dict[str, Any]:
    """The fleet's ``manifest.json``: the drones' entries and how to fly them."""
    from quadopt.shows.export import CRAZYFLIE_MAX_PIECES

    return {
        "fleet": report.fleet.name, "vehicle": report.vehicle.name, "feasible": report.feasible,
        "written": written, "uncertified": uncertified,
        "separation": report.separation.as_dict(), "max_pieces_per_upload": CRAZYFLIE_MAX_PIECES,
        "how_to_fly": ("place each drone at start_position facing start_yaw; upload its file (or "
                       "its first two parts); at start_time start_trajectory(relative=False) on "
                       "every drone together (a split drone follows its own how_to_fly)"),
        "drones": entries,
    }
