"""Show repair: work on the whole show until every item is certified, or say what is impossible.

A segment repaired to the edge of the vehicle's limits (margin +0.000) leaves its neighbours no
room: the transitions beside it start at a state on the limit and fail. So the repair goes round:

1. every infeasible segment is replaced by a repair of its *intent* (the choreographer's primitive,
   never an earlier repair), tempo fixed; by default the figure is kept (one common scale of the
   oscillation, ``fixed=("omega", "shape")``: a circle stays a circle), or, with
   ``mode="free"``, the nearest primitive in RMS (which may change the figure; the report says so);
2. every infeasible transition, lead-in and lead-out is lengthened by whole beats, by default
   taking the beats from the segment before it so that every later segment starts on the beat it
   started on (:func:`lengthen_items`), until it is certified as planned and as exported;
3. once the checker accepts every item and the whole show, it must also accept the show as the
   Crazyflie export flies it: the degree-7 fit (:func:`quadopt.shows.export.fit_as_flown`) is
   checked, and an item whose fitted pieces fail counts as failing (the fit matches the path
   through jerk only, and its error grows with each derivative: with motor lag the command rows
   depend on the 5th);
4. segments beside items that still fail are repaired again with more reserve (margin) than
   before and the round repeats. (The first round already keeps ``EXPORT_RESERVE``: a segment
   repaired to the very edge would fail again once fitted for export.) Where only the export as
   flown fails, the next reserve is sized from the fit's measured cost, the deficit as flown
   (:func:`_next_reserve`); otherwise, or if that round fails too, it is the next of
   ``RESERVE_STEPS``.

With a safety envelope every verdict above is against it too, and the segments are repaired inside
it (:func:`quadopt.repair` with ``envelope=``), each motion limit narrowed by the same fraction as
the rotor band and the floor, ceiling and arena by the fit's position tolerance
(:func:`reserved_envelope`): the fit moves the speeds and the acceleration as it moves the forces.

It stops when the checker accepts every item, the whole show and its export as flown, or when the
reserves are used up; then each item that still fails comes with the reason.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from quadopt._validate import finite_float
from quadopt.checking._envelope import Envelope
from quadopt.checking._feasibility import check
from quadopt.errors import InvalidInput
from quadopt.physics.vehicle import Vehicle
from quadopt.shows._character import character_change
from quadopt.shows._model import Choreography, Segment, ShowItem, ShowItemKind
from quadopt.shows._report import (
    ItemChange,
    ItemReport,
    RepairMode,
    SegmentRepair,
    check_items,
    why_infeasible,
)
from quadopt.shows.export import DEFAULT_TOLERANCE, DEFAULT_YAW_TOLERANCE, fit_as_flown
from quadopt.trajectories.fourier import FourierPrimitive

__all__ = ["EXPORT_RESERVE", "RESERVE_STEPS", "ItemChange", "RepairMode", "lengthen_items", "repair_show",
           "reserved_envelope"]

#: Slack beyond the caller's margin, as a fraction of the rotor band f_max - f_min, that a repaired
#: segment keeps in the first round: room for the Crazyflie export, whose 1 mm polynomial fit moves
#: the rotor forces a little (0.0117 m/s^2 over f_max on the Crazyflie circle of
#: tests/test_show_workflow.py when repaired to margin 0 with tau = 0; 1 % of that band is
#: 0.048 m/s^2). With motor lag it is not always enough: the command rows depend on the 5th
#: derivative, where the fit errs most (0.050 m/s^2 on that circle with the stock preset, which
#: keeps only 0.022 m/s^2 of command slack from a 0.048 m/s^2 force reserve), nor on fma2011
#: (that circle's fit took rotor 2 0.061 m/s^2 below f_min), so the export as flown is checked and
#: later rounds add reserve where it fails.
EXPORT_RESERVE = 0.01
#: Extra slack, as fractions of the rotor band, given to repaired segments in later rounds so that
#: the transitions beside them have room. 2 % of the Table I band is 0.12 m/s^2; the last step,
#: 16 %, is about a 1 m/s^2 reserve.
RESERVE_STEPS = (0.02, 0.05, 0.1, 0.16)
#: The reserve sized from a measured fit error is the deficit as flown times this: the fit's error
#: scales with the figure, which the larger reserve shrinks only by a percent or so, so a quarter
#: more than the deficit leaves room; the round re-checks as flown, and falls back to the next step.
FIT_DEFICIT_SLACK = 1.25
#: Rounds whose reserve is sized from the measured deficit before the fixed steps take over: each
#: costs a repair of the segments beside the failure, so a few, then the next step.
MAX_SIZED_ROUNDS = 3
#: Envelope quantities that place the path (narrowed by the fit's tolerance, not by a fraction).
_PLACEMENT = ("altitude", "x", "y")
#: The repair must keep the tempo to this (it is fixed; a looser value would be a different beat).
TEMPO_RTOL = 1e-12


#: The motion limits of an envelope (the rest place the path: floor, ceiling, arena).
_MOTION_LIMITS = ("horizontal_speed", "climb_speed", "descent_speed", "acceleration", "tilt",
                  "body_rate", "yaw_rate")


def reserved_envelope(envelope: Envelope | None, fraction: float, position: float = 0.0,
                      ) -> Envelope | None:
    """``envelope`` narrowed for a repair: every motion limit (speeds, acceleration, tilt, rates)
    by ``fraction`` of itself, the floor raised, the ceiling lowered and the arena shrunk by
    ``position`` m (the Crazyflie fit's position tolerance: the fitted path stays within it). A
    narrowing that would empty a position limit leaves that limit as given."""
    if envelope is None:
        return None
    kw = {f: getattr(envelope, f) * (1.0 - fraction) for f in _MOTION_LIMITS
          if getattr(envelope, f) is not None}
    lo, hi = envelope.floor, envelope.ceiling
    if lo is not None and (hi is None or lo + position < hi - position):
        kw["floor"] = lo + position
    if hi is not None and (lo is None or lo + position < hi - position):
        kw["ceiling"] = hi - position
    a = envelope.arena
    if a is not None and a[0] + position < a[1] - position and a[2] + position < a[3] - position:
        kw["arena"] = (a[0] + position, a[1] - position, a[2] + position, a[3] - position)
    return dataclasses.replace(envelope, **kw)


def _envelope_or_none(field: str, envelope: Any) -> None:
    if envelope is not None and not isinstance(envelope, Envelope):
        raise InvalidInput(field, envelope, "a quadopt.checking.Envelope or None")


def _item_of(chor: Choreography, kind: ShowItemKind, index: int) -> ShowItem:
    return next(it for it in chor.items() if it.kind == kind and it.index == index)


def _longer(chor: Choreography, it: ShowItem, extra: int, keep_timing: bool) -> Choreography | str:
    """The show with item ``it`` longer by ``extra`` beats, or why that cannot keep the timing."""
    if it.kind == ShowItemKind.LEAD_IN:
        # the lead-in starts earlier: every segment keeps its time
        if keep_timing and chor.grid is not None:
            return ("on a song's grid the show starts on the grid's first beat: a longer lead-in "
                    "would move every later segment (allow it with keep_timing=False)")
        shift = -extra * chor.beat if keep_timing else 0.0
        return dataclasses.replace(chor, lead_in_beats=chor.lead_in_beats + extra, t0=chor.t0 + shift)
    if it.kind == ShowItemKind.LEAD_OUT:
        return dataclasses.replace(chor, lead_out_beats=chor.lead_out_beats + extra)
    beats = list(chor.transition_beats)
    beats[it.index] += extra
    segments = list(chor.segments)
    if keep_timing:
        seg = segments[it.index]
        have = seg.n_beats(chor.bpm)
        if have - extra < 1:
            return (f"segment {it.index} has {have} beat(s): it cannot give {extra} to the "
                    f"transition after it and keep the later segments on their beats")
        segments[it.index] = dataclasses.replace(seg, periods=None, seconds=None, beats=have - extra)
    return dataclasses.replace(chor, segments=tuple(segments), transition_beats=tuple(beats))


def _item_verdict(it: ShowItem, vehicle: Vehicle, fit: tuple[float, float] | None,
                  envelope: Envelope | None = None) -> Any:
    """The checker's verdict on one item as planned, and (with ``fit`` = (position tolerance m,
    yaw tolerance rad)) as the Crazyflie export flies it, the first that fails (else the plan's),
    both within ``envelope``. An item is one smooth piece of the show, and the export fits each
    smooth piece on its own, so this is the verdict on the item's pieces of the show's export."""
    rep = check(it.trajectory, vehicle, it.yaw, envelope=envelope)
    if not rep.feasible or fit is None:
        return rep
    _, flown, fyaw = fit_as_flown(it.trajectory, it.yaw, *fit)
    as_flown = check(flown, vehicle, fyaw, envelope=envelope)
    return rep if as_flown.feasible else as_flown


def lengthen_items(choreography: Choreography, vehicle: Vehicle, *, max_beats: int = 16,
                   keep_timing: bool = True, kinds: tuple[ShowItemKind, ...] | None = None,
                   fit: tuple[float, float] | None = None, envelope: Envelope | None = None,
                   ) -> tuple[Choreography, tuple[ItemChange, ...], tuple[str, ...]]:
    """Lengthen every infeasible transition (and lead-in, lead-out) until the checker accepts it.

    Parameters
    ----------
    choreography : Choreography
    vehicle : Vehicle
    max_beats : int
        The longest an item may become, beats.
    keep_timing : bool
        Take the added beats from the end of the segment before a transition, so that every later
        segment starts on the beat it started on (a lead-in starts earlier instead; a lead-out
        just ends later). False: later segments move later by whole beats.
    kinds : tuple of ShowItemKind, optional
        Which items to lengthen (default: transitions, lead-in and lead-out).
    fit : (float, float), optional
        Position (m) and yaw (rad) tolerances of the Crazyflie export: an item counts as certified
        only when its degree-7 fit, as flown, is certified too (default: the item as planned).
    envelope : Envelope, optional
        Every verdict is within it too (:class:`~quadopt.checking.Envelope`).

    Returns
    -------
    (Choreography, tuple of ItemChange, tuple of str)
        The new show, what was lengthened, and for each item that no length up to ``max_beats``
        certifies, why (that item keeps its old length).
    """
    if isinstance(max_beats, bool) or int(max_beats) != max_beats or max_beats < 1:
        raise InvalidInput("max_beats", max_beats, "an integer >= 1")
    kinds = kinds or (ShowItemKind.TRANSITION, ShowItemKind.LEAD_IN, ShowItemKind.LEAD_OUT)
    chor = choreography
    changes: list[ItemChange] = []
    failures: list[str] = []
    for it0 in choreography.items():
        if it0.kind not in kinds:
            continue
        it = _item_of(chor, it0.kind, it0.index)
        if _item_verdict(it, vehicle, fit, envelope).feasible:
            continue
        why = f"no length up to {max_beats} beats is certified"
        for n in range(it.beats + 1, int(max_beats) + 1):
            trial = _longer(chor, it, n - it.beats, keep_timing)
            if isinstance(trial, str):
                why = trial
                break
            new = _item_of(trial, it.kind, it.index)
            rep = _item_verdict(new, vehicle, fit, envelope)
            if rep.feasible:
                taken = it.index if keep_timing and it.kind == ShowItemKind.TRANSITION else None
                changes.append(ItemChange(it.kind, it.index, it.beats, n, taken))
                chor = trial
                break
            why = (f"no length up to {max_beats} beats is certified (at {n} beats: "
                   f"{why_infeasible(rep)})")
        else:
            failures.append(f"{it.name}: {why}")
            continue
        if isinstance(trial, str):
            failures.append(f"{it.name}: {why}")
    return chor, tuple(changes), tuple(failures)


def _intent(seg: Segment, bpm: float, yaw: float, tempo: tuple[float, float] | None,
            ) -> tuple[FourierPrimitive, Any]:
    """The primitive and yaw a segment is repaired as: at the show's tempo, or on a song's grid at
    the fastest tempo the segment is played at (one period; run_show re-checks it as flown, warp
    and all)."""
    if tempo is None:
        return seg.local_primitive(bpm), seg.local_yaw(bpm, yaw)
    fastest = tempo[1]
    p0 = seg.primitive
    return FourierPrimitive(seg.omega(fastest), p0.a0, p0.a, p0.b), seg.local_yaw(fastest, yaw)


def _repair_segment(seg: Segment, bpm: float, yaw: float, vehicle: Vehicle, margin: float,
                    mode: RepairMode, tempo: tuple[float, float] | None = None,
                    envelope: Envelope | None = None) -> Any:
    from quadopt.optimisation._repair import repair  # CasADi: import on first use

    fixed = ("omega", "shape") if mode == RepairMode.SHAPE else ("omega",)
    intent, seg_yaw = _intent(seg, bpm, yaw, tempo)
    result = repair(intent, vehicle, fixed=fixed, margin=margin, yaw=seg_yaw, envelope=envelope)
    if result.feasible and not math.isclose(result.primitive.omega, intent.omega, rel_tol=TEMPO_RTOL):
        raise InvalidInput("repair(...).primitive.omega", result.primitive.omega,
                           f"the show's tempo, omega = {intent.omega:.12g} rad/s")
    return result


def _placed(seg: Segment, primitive: FourierPrimitive) -> Segment:
    p = primitive
    return seg.with_primitive(FourierPrimitive(p.omega, p.a0, p.a, p.b))


def _flown_failures(chor: Choreography, vehicle: Vehicle, tolerance: float, yaw_tolerance: float,
                    envelope: Envelope | None = None) -> list[ItemReport]:
    """The items whose pieces of the Crazyflie export, as flown, the checker rejects (empty when
    it accepts the whole flown show, the verdict :func:`quadopt.shows.export.export_crazyflie`
    gives)."""
    from quadopt.trajectories.piecewise import PiecewiseTrajectory, PiecewiseYaw

    _, flown, fyaw = fit_as_flown(chor, None, tolerance, yaw_tolerance)
    if check(flown, vehicle, fyaw, envelope=envelope).feasible:
        return []
    pairs = list(zip(flown.pieces(), fyaw.pieces()))
    out = []
    for it in chor.items():
        eps = 1e-9 * max(1.0, abs(it.t_end))  # the read-back start times are sums of durations
        mine = [(p, y) for p, y in pairs if it.t0 - eps <= p.t0 < it.t_end - eps]
        if not mine:
            continue
        rep = check(PiecewiseTrajectory(tuple(p for p, _ in mine)), vehicle,
                    PiecewiseYaw(tuple(y for _, y in mine)), envelope=envelope)
        if not rep.feasible:
            out.append(ItemReport(it, rep))
    return out


def _neighbours(item: ShowItem, n_segments: int) -> tuple[int, ...]:
    """The segments whose states an item joins."""
    if item.kind == ShowItemKind.LEAD_IN:
        return (0,)
    if item.kind == ShowItemKind.LEAD_OUT:
        return (n_segments - 1,)
    if item.kind == ShowItemKind.TRANSITION:
        return (item.index, item.index + 1)
    return (item.index,)


def repair_show(choreography: Choreography, vehicle: Vehicle, *, margin: float = 0.0,
                mode: RepairMode | str = RepairMode.SHAPE, compare: bool = True, max_beats: int = 16,
                keep_timing: bool = True, item_reports: tuple[ItemReport, ...] | None = None,
                fit_tolerance: float | None = DEFAULT_TOLERANCE,
                fit_yaw_tolerance: float = DEFAULT_YAW_TOLERANCE, envelope: Envelope | None = None,
                ) -> tuple[Choreography, tuple[SegmentRepair, ...], tuple[ItemChange, ...], tuple[str, ...]]:
    """Repair a whole show until every item is certified, or say what is impossible and why.

    Parameters
    ----------
    choreography : Choreography
    vehicle : Vehicle
    margin : float
        Slack kept from every rotor limit, m/s^2: every item is certified against
        ``vehicle.shrunk(margin)`` and the repairs keep it (real vehicles saturate before the model
        does, and feedback needs room).
    mode : RepairMode or {"shape", "free"}
        ``"shape"`` (default) keeps each repaired segment's figure: one common scale of its
        oscillation, certified (a circle stays a circle, its centre and tempo kept). ``"free"``: the
        nearest primitive in RMS, tempo fixed, which may change the figure.
    compare : bool
        With ``mode="shape"``, also compute the free repair of each repaired segment, so that the
        report compares the two.
    max_beats : int
        The longest a transition, lead-in or lead-out may become, beats.
    keep_timing : bool
        Lengthened transitions take their beats from the segment before them, so later segments
        stay on their beats (see :func:`lengthen_items`).
    item_reports : tuple of ItemReport, optional
        Verdicts already computed for ``choreography``.
    fit_tolerance : float or None
        Position tolerance of the Crazyflie export, m (:func:`quadopt.shows.export.export_crazyflie`):
        the show is repaired until its degree-7 fit within this tolerance (and
        ``fit_yaw_tolerance``, rad) is certified as flown too, so that the export needs no
        ``force``. None: certify the show itself only.
    fit_yaw_tolerance : float
        Yaw tolerance of that fit, rad.
    envelope : Envelope, optional
        Limits every verdict (as planned, as flown) keeps, the floor included (``run_show`` adds
        it); segments are repaired inside it, narrowed by each round's reserve (:func:`reserved_envelope`).

    Returns
    -------
    (Choreography, tuple of SegmentRepair, tuple of ItemChange, tuple of str)
        The repaired show, the segment repairs (the last one applied to each segment), the items
        lengthened, and the reasons for what is still infeasible (empty when every item, the
        whole show and, with ``fit_tolerance``, its export as flown are certified; re-check with
        :func:`quadopt.shows.run_show`).
    """
    mode = RepairMode(mode)
    if fit_tolerance is not None:  # before any work: a bad tolerance is the caller's error
        fit_tolerance = finite_float("fit_tolerance", fit_tolerance, positive=True)
    fit_yaw_tolerance = finite_float("fit_yaw_tolerance", fit_yaw_tolerance, positive=True)
    # every item is certified against the limits narrowed by the margin, as the repairs are
    checker = vehicle.shrunk(margin) if margin else vehicle
    _envelope_or_none("repair_show.envelope", envelope)
    reports = item_reports if item_reports is not None else check_items(choreography, checker, envelope)
    band, intents = vehicle.f_max - vehicle.f_min, choreography.segments
    tempos = {it.index: it.tempo for it in choreography.items() if it.kind == ShowItemKind.SEGMENT}
    repaired: dict[int, tuple[Any, float]] = {}  # segment -> (result, reserve used)
    need = {r.item.index for r in reports if r.item.kind == ShowItemKind.SEGMENT and not r.feasible}
    fit = None if fit_tolerance is None else (fit_tolerance, fit_yaw_tolerance)
    reserve, sized = EXPORT_RESERVE, []  # the rounds whose reserve was sized: (reserve, deficit)
    while True:
        inside = reserved_envelope(envelope, reserve, fit_tolerance or 0.0)
        segments = _repair_round(choreography, vehicle, repaired, need, margin, reserve * band, mode,
                                 tempos, inside)
        chor, changes, failures, bad, flown_bad, done = _round_verdict(
            dataclasses.replace(choreography, segments=tuple(segments)), checker, envelope, fit,
            max_beats, keep_timing)
        if done or reserve >= RESERVE_STEPS[-1]:
            break
        # give the neighbours of what still fails (as planned or as flown) more room, from their intents
        need = {i for r in bad + flown_bad for i in _neighbours(r.item, len(intents))}
        reserve = _next_reserve(reserve, None if bad else flown_bad, band, sized)
    reasons = (_reasons(chor, checker, bad, repaired, failures, max_beats, envelope)
               + _flown_reasons(flown_bad, fit_tolerance))
    out = _segment_repairs(choreography, vehicle, repaired, margin, mode, compare, tempos, envelope,
                           fit_tolerance or 0.0)
    return chor, out, changes, reasons


def _next_reserve(reserve: float, flown_bad: list[ItemReport] | None, band: float,
                  history: list[tuple[float, float]]) -> float:
    """The next round's reserve, a fraction of the rotor band.

    Where only the export as flown fails (``flown_bad``), it is sized from what the fit measurably
    costs: the deepest violation as flown, ``deficit`` (a rotor bound over the band, or an envelope
    motion limit relative to itself), is what the next reserve must win back. How much flown
    margin a unit of reserve wins is measured too: 1 for a force row at first, then the secant
    through this round and the last (``history`` of (reserve, deficit), appended here); a
    command row wins less (its limit ``sqrt(f_i f_max)`` moves less than ``f_max``). The step
    is ``FIT_DEFICIT_SLACK`` times the deficit over that rate. Otherwise (items failing as
    planned, a singular item, a non-positive rate, ``MAX_SIZED_ROUNDS`` used, or a size beyond
    it), the next of ``RESERVE_STEPS``.
    """
    step = next(s for s in RESERVE_STEPS if s > reserve)
    if (not flown_bad or any(r.report.singular for r in flown_bad)
            or len(history) >= MAX_SIZED_ROUNDS):
        return step
    deficit = max(max([-r.report.margin / band]
                      + [-m.relative for m in r.report.envelope if m.quantity not in _PLACEMENT])
                  for r in flown_bad)
    rate = 1.0
    if history:
        r0, d0 = history[-1]
        rate = (d0 - deficit) / (reserve - r0) if reserve > r0 else 0.0
    history.append((reserve, deficit))
    if rate <= 0.0:
        return step
    sized = reserve + FIT_DEFICIT_SLACK * deficit / rate
    return sized if reserve < sized < step else step


def _round_verdict(base: Choreography, checker: Vehicle, envelope: Envelope | None,
                   fit: tuple[float, float] | None, max_beats: int, keep_timing: bool) -> tuple:
    """A round's show with its failing transitions and leads lengthened, and its verdicts:
    ``(show, changes, failures, items that fail, items that fail as flown, done)``; done when the
    checker accepts every item, the whole show and (with ``fit``) its export as flown."""
    chor, changes, failures = lengthen_items(base, checker, max_beats=max_beats,
                                             keep_timing=keep_timing, fit=fit, envelope=envelope)
    bad = [r for r in check_items(chor, checker, envelope) if not r.feasible]
    flown_bad: list[ItemReport] = []
    if bad or not check(chor.trajectory(), checker, chor.yaw_trajectory(), envelope=envelope).feasible:
        return chor, changes, failures, bad, flown_bad, False
    if fit is not None:
        flown_bad = _flown_failures(chor, checker, *fit, envelope)
    return chor, changes, failures, bad, flown_bad, not flown_bad


def _flown_reasons(flown_bad: list[ItemReport], fit_tolerance: float | None) -> tuple[str, ...]:
    """Why each item that the Crazyflie export would fly infeasibly still is, after every reserve."""
    return tuple(f"{r.item.name}: as the Crazyflie export flies it (degree-7 fit within "
                 f"{fit_tolerance * 1e3:g} mm), after every reserve "
                 f"({', '.join(f'{s:g}' for s in RESERVE_STEPS)} of the rotor band): "
                 f"{why_infeasible(r.report)}" for r in flown_bad)


def _repair_round(choreography: Choreography, vehicle: Vehicle, repaired: dict[int, tuple[Any, float]],
                  need: set[int], margin: float, reserve: float, mode: RepairMode,
                  tempos: dict[int, Any], envelope: Envelope | None = None) -> list[Any]:
    """One round of :func:`repair_show`: the segments in ``need`` repaired from their intents
    with ``reserve`` (m/s^2) kept beyond ``margin`` and inside ``envelope`` (already narrowed by
    the round's reserve), recorded in ``repaired``; the others as repaired before, or as written.
    Returns the show's segments."""
    intents, bpm, yaw0 = choreography.segments, choreography.bpm, choreography.yaw
    segments = list(intents)
    for i, (res, _) in repaired.items():
        if res.feasible:
            segments[i] = _placed(intents[i], res.primitive)
    for i in sorted(need):
        res = _repair_segment(intents[i], bpm, yaw0, vehicle, margin + reserve, mode, tempos.get(i),
                              envelope)
        repaired[i] = (res, reserve)
        segments[i] = _placed(intents[i], res.primitive) if res.feasible else intents[i]
    return segments


def _segment_repairs(choreography: Choreography, vehicle: Vehicle,
                     repaired: dict[int, tuple[Any, float]], margin: float, mode: RepairMode,
                     compare: bool, tempos: dict[int, Any], envelope: Envelope | None = None,
                     position: float = 0.0) -> tuple[SegmentRepair, ...]:
    """The last repair of each repaired segment, with what it did to the figure and, for a
    shape-keeping repair with ``compare``, the free repair beside it (inside the same narrowed
    ``envelope``)."""
    intents, bpm, yaw0 = choreography.segments, choreography.bpm, choreography.yaw
    out = []
    for i, (res, reserve) in sorted(repaired.items()):
        intent = _intent(intents[i], bpm, yaw0, tempos.get(i))[0]
        free = None
        if compare and mode == RepairMode.SHAPE and res.feasible:
            band = vehicle.f_max - vehicle.f_min
            free = _repair_segment(intents[i], bpm, yaw0, vehicle, margin + reserve, RepairMode.FREE,
                                   tempos.get(i),
                                   reserved_envelope(envelope, reserve / band, position))
        out.append(SegmentRepair(
            i, res, mode=mode, reserve=reserve,
            character_change=character_change(intent, res.primitive) if res.feasible else None,
            free=free,
            free_character_change=None if free is None or not free.feasible
            else character_change(intent, free.primitive)))
    return tuple(out)


def _reasons(chor: Choreography, vehicle: Vehicle, bad: list[ItemReport], repaired: dict[int, Any],
             failures: tuple[str, ...], max_beats: int, envelope: Envelope | None = None,
             ) -> tuple[str, ...]:
    """Why each item that is still infeasible is: the repair's reason for a segment, the longest
    length tried for a transition, the binding limit otherwise."""
    out = []
    for r in bad:
        it = r.item
        if it.kind == ShowItemKind.SEGMENT and it.index in repaired and not repaired[it.index][0].feasible:
            out.append(f"{it.name}: {repaired[it.index][0].reason}")
            continue
        told = [f for f in failures if f.startswith(f"{it.name}:")]
        if told:
            out += told
            continue
        out.append(f"{it.name}: infeasible after every reserve ({', '.join(f'{s:g}' for s in RESERVE_STEPS)} "
                   f"of the rotor band) and up to {max_beats} beats: "
                   f"{why_infeasible(r.report)}")
    if not bad:
        whole = check(chor.trajectory(), vehicle, chor.yaw_trajectory(), envelope=envelope)
        if not whole.feasible:
            out.append(f"the whole show: {why_infeasible(whole)}")
    return tuple(out)
