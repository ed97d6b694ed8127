"""Show operations: check a show, repair its segments in place, lengthen its transitions."""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Iterable, Sequence

from quadopt.checking._feasibility import check
from quadopt.errors import InvalidInput
from quadopt.physics.vehicle import Vehicle
from quadopt.shows._model import Choreography, ShowItemKind
from quadopt.shows._report import ItemReport, SegmentRepair, ShowReport, check_items
from quadopt.trajectories.fourier import FourierPrimitive
from quadopt.trajectories.piecewise import TRANSITION_ORDER, YAW_TRANSITION_ORDER, transition, yaw_transition

__all__ = ["lengthen_transitions", "repair_segments", "run_show"]


def repair_segments(choreography: Choreography, vehicle: Vehicle, *, margin: float = 0.0,
                    only: Iterable[int] | None = None,
                    item_reports: Sequence[ItemReport] | None = None,
                    ) -> tuple[Choreography, tuple[SegmentRepair, ...]]:
    """Repair infeasible segments in place, tempo fixed (``fixed=("omega",)``).

    Each infeasible segment's primitive (at the show's tempo) is handed to
    :func:`quadopt.repair`; the nearest feasible primitive it returns replaces it, and the
    transitions around it are rebuilt from the new end states. Re-check the result with
    :func:`run_show`: a rebuilt transition is not certified by the repair of its neighbours.

    Parameters
    ----------
    choreography : Choreography
    vehicle : Vehicle
    margin : float
        Slack to keep from every rotor limit, m/s^2 (passed to ``repair``).
    only : iterable of int, optional
        Segment indices to consider; default all.
    item_reports : sequence of ItemReport, optional
        Verdicts already computed for ``choreography`` (saves re-checking).
    """
    from quadopt.optimisation._repair import repair  # CasADi: import on first use

    reports = item_reports if item_reports is not None else check_items(choreography, vehicle)
    wanted = None if only is None else set(only)
    segments = list(choreography.segments)
    done: list[SegmentRepair] = []
    for r in reports:
        it = r.item
        if it.kind != ShowItemKind.SEGMENT or r.feasible or (wanted is not None and it.index not in wanted):
            continue
        seg = segments[it.index]
        if it.tempo is None:
            intent = seg.local_primitive(choreography.bpm)
            yaw = seg.local_yaw(choreography.bpm, choreography.yaw)
        else:
            # on a song's grid: repaired at the fastest tempo the segment is played at (one
            # period), then re-checked as flown, warp and all, by run_show
            fastest = it.tempo[1]
            p0 = seg.primitive
            intent = FourierPrimitive(seg.omega(fastest), p0.a0, p0.a, p0.b)
            yaw = seg.local_yaw(fastest, choreography.yaw)
        result = repair(intent, vehicle, fixed=("omega",), margin=margin, yaw=yaw)
        done.append(SegmentRepair(it.index, result))
        if result.feasible:
            p = result.primitive
            if not math.isclose(p.omega, intent.omega, rel_tol=1e-12):
                raise InvalidInput("repair(...).primitive.omega", p.omega,
                                   f"the show's tempo, omega = {intent.omega:.12g} rad/s")
            segments[it.index] = seg.with_primitive(
                FourierPrimitive(p.omega, p.a0, p.a, p.b))
    return choreography.with_segments(segments), tuple(done)


def lengthen_transitions(choreography: Choreography, vehicle: Vehicle, *, max_beats: int = 16,
                         ) -> tuple[Choreography, tuple[int | None, ...]]:
    """Give each infeasible transition more beats until the checker accepts it.

    Transition i is rebuilt with ``transition_beats[i] + 1, + 2, ...`` up to ``max_beats`` beats
    (its end states do not change, so the other parts are untouched) and certified on its own
    with :func:`quadopt.check`.

    Returns
    -------
    (Choreography, tuple)
        The new show, and per join the beats now used (None where no length up to ``max_beats``
        is feasible; that join keeps its old length).
    """
    if isinstance(max_beats, bool) or int(max_beats) != max_beats or max_beats < 1:
        raise InvalidInput("max_beats", max_beats, "an integer >= 1")
    beats = list(choreography.transition_beats)
    found: list[int | None] = list(beats)
    by_join = {it.index: it for it in choreography.items() if it.kind == ShowItemKind.TRANSITION}
    for i, it in sorted(by_join.items()):
        if check(it.trajectory, vehicle, it.yaw).feasible:
            continue
        start = it.trajectory.derivatives(it.t0, TRANSITION_ORDER)[:, 0]
        end = it.trajectory.derivatives(it.t_end, TRANSITION_ORDER)[:, 0]
        start_yaw = it.yaw.derivatives(it.t0, YAW_TRANSITION_ORDER)[:, 0]
        end_yaw = it.yaw.derivatives(it.t_end, YAW_TRANSITION_ORDER)[:, 0]
        found[i] = None
        for n in range(beats[i] + 1, int(max_beats) + 1):
            d = choreography.span(it.beat, n)  # on a song, n of the song's beats
            trial = transition(start, end, it.t0, d)
            if check(trial, vehicle, yaw_transition(start_yaw, end_yaw, it.t0, d)).feasible:
                found[i] = beats[i] = n
                break
    return dataclasses.replace(choreography, transition_beats=tuple(beats)), tuple(found)


def run_show(problem_or_choreography: Any, vehicle: Vehicle | None = None, *, repair: bool = False,
             margin: float = 0.0) -> ShowReport:
    """Check a show segment by segment, transition by transition, and as a whole.

    Parameters
    ----------
    problem_or_choreography : Choreography, or a Problem with ``choreography`` (or ``show``)
        and ``vehicle`` attributes (``quadopt.problem.load_problem`` of a ``task = "show"`` file).
    vehicle : Vehicle, optional
        Overrides the problem's vehicle; required with a bare Choreography.
    repair : bool
        Repair infeasible segments in place (tempo fixed) and re-check the show; the report keeps
        the verdict before repair in ``original``.
    margin : float
        Slack for the repair, m/s^2.

    Returns
    -------
    ShowReport
    """
    chor = problem_or_choreography
    if not isinstance(chor, Choreography):
        found = getattr(chor, "choreography", None) or getattr(chor, "show", None)
        if not isinstance(found, Choreography):
            raise InvalidInput("run_show.problem_or_choreography", chor,
                               "a Choreography or a show problem (task = \"show\")")
        if vehicle is None:
            vehicle = getattr(chor, "vehicle", None)
        top_yaw = getattr(chor, "yaw", 0.0)
        if not isinstance(top_yaw, (int, float)):
            raise InvalidInput("yaw", top_yaw, "a constant Euler yaw (rad) for a show")
        if top_yaw and not found.yaw:  # the file's top-level yaw, when [show] gives none
            found = dataclasses.replace(found, yaw=float(top_yaw))
        chor = found
    if not isinstance(vehicle, Vehicle):
        raise InvalidInput("run_show.vehicle", vehicle, "a Vehicle (e.g. Vehicle.preset('fma2011'))")
    items = check_items(chor, vehicle)
    report = ShowReport(chor, vehicle, items, check(chor.trajectory(), vehicle, chor.yaw_trajectory()))
    if not repair or all(r.feasible for r in items if r.item.kind == ShowItemKind.SEGMENT):
        return report
    fixed, repairs = repair_segments(chor, vehicle, margin=margin, item_reports=items)
    items2 = check_items(fixed, vehicle)
    return ShowReport(fixed, vehicle, items2, check(fixed.trajectory(), vehicle,
                                                    fixed.yaw_trajectory()),
                      repairs=repairs, original=report)
