"""Show operations: check a show, repair its segments in place, lengthen its transitions."""

from __future__ import annotations

import dataclasses
from typing import Any, Iterable, Sequence

from quadopt._validate import finite_float
from quadopt.checking._envelope import FLOOR_CLEARANCE, Envelope
from quadopt.checking._feasibility import check
from quadopt.errors import InvalidInput
from quadopt.physics.vehicle import Vehicle
from quadopt.shows._character import character_change
from quadopt.shows._model import Choreography, ShowItemKind
from quadopt.shows._report import ItemReport, RepairMode, SegmentRepair, ShowReport, check_items
from quadopt.shows._show_repair import _intent, _placed, _repair_segment, lengthen_items, repair_show
from quadopt.shows.export import DEFAULT_TOLERANCE, DEFAULT_YAW_TOLERANCE

__all__ = ["lengthen_transitions", "repair_segments", "run_show", "show_envelope"]


def repair_segments(choreography: Choreography, vehicle: Vehicle, *, margin: float = 0.0,
                    only: Iterable[int] | None = None,
                    item_reports: Sequence[ItemReport] | None = None,
                    mode: RepairMode | str = RepairMode.SHAPE,
                    ) -> tuple[Choreography, tuple[SegmentRepair, ...]]:
    """Repair infeasible segments in place, tempo fixed, once (no transition is touched).

    Each infeasible segment's primitive (at the show's tempo) is handed to :func:`quadopt.repair`
    with ``fixed=("omega", "shape")`` (``mode="shape"``, the default: one common scale, the figure
    kept) or ``fixed=("omega",)`` (``mode="free"``: the nearest primitive in RMS); the certified
    primitive it returns replaces it, and the transitions around it are rebuilt from the new end
    states. A rebuilt transition is not certified by the repair of its neighbours: to repair a
    whole show use :func:`run_show` with ``repair=True`` (:func:`quadopt.shows.repair_show`).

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
    mode : RepairMode or {"shape", "free"}
    """
    mode = RepairMode(mode)
    reports = item_reports if item_reports is not None else check_items(choreography, vehicle)
    wanted = None if only is None else set(only)
    segments = list(choreography.segments)
    done: list[SegmentRepair] = []
    for r in reports:
        it = r.item
        if it.kind != ShowItemKind.SEGMENT or r.feasible or (wanted is not None and it.index not in wanted):
            continue
        seg = segments[it.index]
        result = _repair_segment(seg, choreography.bpm, choreography.yaw, vehicle, margin, mode,
                                 it.tempo)
        done.append(SegmentRepair(it.index, result, mode=mode, character_change=(
            character_change(_intent(seg, choreography.bpm, choreography.yaw, it.tempo)[0],
                             result.primitive) if result.feasible else None)))
        if result.feasible:
            segments[it.index] = _placed(seg, result.primitive)
    return choreography.with_segments(segments), tuple(done)


def lengthen_transitions(choreography: Choreography, vehicle: Vehicle, *, max_beats: int = 16,
                         keep_timing: bool = True) -> tuple[Choreography, tuple[int | None, ...]]:
    """Give each infeasible transition more beats until the checker accepts it.

    Transition i is rebuilt with ``transition_beats[i] + 1, + 2, ...`` up to ``max_beats`` beats and
    certified on its own with :func:`quadopt.check`. With ``keep_timing`` (the default) the added
    beats come from the end of segment i, so segment i + 1 and every later segment start on the
    beat they started on (segment i then ends earlier, and the transition starts from its new end
    state); a segment cannot give away its last beat. ``keep_timing=False``: the end states stay
    and every later segment moves later by the added beats. The reasons for a join that cannot be
    made: :func:`quadopt.shows.lengthen_items`.

    Returns
    -------
    (Choreography, tuple)
        The new show, and per join the beats now used (None where no length up to ``max_beats``
        is feasible, or the beats cannot be found; that join keeps its old length).
    """
    chor, changes, failures = lengthen_items(choreography, vehicle, max_beats=max_beats,
                                             keep_timing=keep_timing, kinds=(ShowItemKind.TRANSITION,))
    beats: list[int | None] = list(chor.transition_beats)
    failed = {it.index for it in choreography.items() if it.kind == ShowItemKind.TRANSITION
              and any(f.startswith(f"{it.name}:") for f in failures)}
    for i in failed:
        beats[i] = None
    return chor, tuple(beats)


def run_show(problem_or_choreography: Any, vehicle: Vehicle | None = None, *, repair: bool = False,
             margin: float = 0.0, mode: RepairMode | str = RepairMode.SHAPE, compare: bool = True,
             max_beats: int = 16, keep_timing: bool = True, lengthen: bool = False,
             envelope: Envelope | None = None, fit_tolerance: float | None = DEFAULT_TOLERANCE,
             fit_yaw_tolerance: float = DEFAULT_YAW_TOLERANCE) -> ShowReport:
    """Check a show segment by segment, transition by transition, and as a whole.

    Parameters
    ----------
    problem_or_choreography : Choreography, or a Problem with ``choreography`` (or ``show``)
        and ``vehicle`` attributes (``quadopt.problem.load_problem`` of a ``task = "show"`` file).
    vehicle : Vehicle, optional
        Overrides the problem's vehicle; required with a bare Choreography.
    repair : bool
        Repair the whole show (:func:`quadopt.shows.repair_show`): segments (tempo fixed, the
        figure kept unless ``mode="free"``), transitions, lead-in and lead-out, until every item is
        certified or the report says what is impossible; ``original`` keeps the verdict before.
    margin : float
        Slack kept from every rotor limit, m/s^2: the show is checked against
        ``vehicle.shrunk(margin)`` (the report's vehicle), and a repair keeps that slack.
    mode, compare, max_beats, keep_timing, fit_tolerance, fit_yaw_tolerance
        As :func:`quadopt.shows.repair_show`: by default a repaired show is certified as its
        Crazyflie export (1 mm, 1 mrad) flies it too, so that the export needs no ``force``.
    lengthen : bool
        Without ``repair``: only lengthen the infeasible transitions, lead-in and lead-out
        (:func:`quadopt.shows.lengthen_items`), the segments untouched.
    envelope : Envelope, optional
        Speed, acceleration, tilt, rate, altitude and arena limits
        (:class:`~quadopt.checking.Envelope`) of every verdict. In a show the floor is always one:
        the path stays ``FLOOR_CLEARANCE`` above z = 0 whatever is given (a tighter floor is
        kept). Given an envelope, a repair works inside it (and the floor): every item, the whole
        show and its export as flown are certified within it. Without one the repairs work on the
        rotor limits alone (as before the envelope), and their result is re-checked with the floor.

    Returns
    -------
    ShowReport
    """
    chor = _choreography_of(problem_or_choreography)
    if vehicle is None and not isinstance(problem_or_choreography, Choreography):
        vehicle = getattr(problem_or_choreography, "vehicle", None)
    if isinstance(vehicle, str):  # a preset name
        vehicle = Vehicle.preset(vehicle)
    if not isinstance(vehicle, Vehicle):
        raise InvalidInput("run_show.vehicle", vehicle, "a Vehicle (e.g. Vehicle.preset('fma2011'))")
    margin = finite_float("run_show.margin", margin, nonnegative=True)
    checker = vehicle.shrunk(margin) if margin else vehicle
    if envelope is not None and not isinstance(envelope, Envelope):
        raise InvalidInput("run_show.envelope", envelope, "a quadopt.checking.Envelope or None")
    given = envelope is not None
    envelope = show_envelope(envelope)
    items = check_items(chor, checker, envelope)
    report = ShowReport(chor, checker, items, check(chor.trajectory(), checker, chor.yaw_trajectory(),
                                                    envelope=envelope))
    if not (repair or lengthen) or report.feasible and all(r.feasible for r in items):
        return report
    if not repair:
        longer, changes, failures = lengthen_items(chor, checker, max_beats=max_beats,
                                                   keep_timing=keep_timing,
                                                   envelope=envelope if given else None)
        items2 = check_items(longer, checker, envelope)
        whole = check(longer.trajectory(), checker, longer.yaw_trajectory(), envelope=envelope)
        still = tuple(f"{r.item.name}: {r.report.singular or r.report.binding.describe()}"
                      for r in items2 if not r.feasible and r.item.kind == ShowItemKind.SEGMENT)
        return ShowReport(longer, checker, items2, whole, original=report, lengthened=changes,
                          impossible=still + failures)
    fixed, repairs, changes, impossible = repair_show(
        chor, vehicle, margin=margin, mode=mode, compare=compare, max_beats=max_beats,
        keep_timing=keep_timing, fit_tolerance=fit_tolerance, fit_yaw_tolerance=fit_yaw_tolerance,
        # inside the envelope when one is given; else on the rotor limits alone, as before it
        envelope=envelope if given else None,
        item_reports=items if given else check_items(chor, checker))
    items2 = check_items(fixed, checker, envelope)
    return ShowReport(fixed, checker, items2, check(fixed.trajectory(), checker, fixed.yaw_trajectory(),
                                                    envelope=envelope),
                      repairs=repairs, original=report, lengthened=changes, impossible=impossible)


def show_envelope(envelope: Envelope | None) -> Envelope:
    """The limits a show is certified against: ``envelope`` and always the floor,
    ``FLOOR_CLEARANCE`` above z = 0 (a tighter floor given is kept)."""
    return Envelope(floor=FLOOR_CLEARANCE).merged(envelope)


def _choreography_of(obj: Any) -> Choreography:
    """The show of a Choreography or of a show problem (its top-level yaw, when [show] gives none)."""
    if isinstance(obj, Choreography):
        return obj
    found = getattr(obj, "choreography", None) or getattr(obj, "show", None)
    if not isinstance(found, Choreography):
        raise InvalidInput("run_show.problem_or_choreography", obj,
                           "a Choreography or a show problem (task = \"show\")")
    top_yaw = getattr(obj, "yaw", 0.0)
    if not isinstance(top_yaw, (int, float)):
        raise InvalidInput("yaw", top_yaw, "a constant Euler yaw (rad) for a show")
    if top_yaw and not found.yaw:  # the file's top-level yaw, when [show] gives none
        found = dataclasses.replace(found, yaw=float(top_yaw))
    return found
