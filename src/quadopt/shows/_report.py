"""Show reports: the checker's verdict on every segment, transition and lead, and on the whole show."""

from __future__ import annotations

import dataclasses
import enum
from typing import Any

from quadopt.checking._feasibility import FeasibilityReport, check
from quadopt.physics.vehicle import Vehicle
from quadopt.shows._model import Choreography, ShowItem, ShowItemKind

__all__ = ["ItemChange", "ItemReport", "RepairMode", "SegmentRepair", "ShowReport", "check_items",
           "why_infeasible"]


def why_infeasible(report: FeasibilityReport) -> str:
    """What fails in a verdict, in words: the singularity, else the worst violated envelope limit
    when the rotors hold, else the binding rotor bound."""
    if report.singular:
        return report.singular
    bad = [m for m in report.envelope if not m.ok]
    if bad and report.thrust_feasible and report.motors_feasible:
        return min(bad, key=lambda m: m.relative).describe()
    return report.binding.describe()


@dataclasses.dataclass(frozen=True)
class ItemReport:
    """The checker's verdict on one segment or transition.

    Attributes
    ----------
    item : ShowItem
    report : FeasibilityReport
        Certified over the item's whole interval.
    """

    item: ShowItem
    report: FeasibilityReport

    @property
    def feasible(self) -> bool:
        return self.report.feasible

    def as_dict(self) -> dict[str, Any]:
        it = self.item
        return {"kind": it.kind, "index": it.index, "name": it.name, "beat": it.beat,
                "beats": it.beats, "t0": it.t0, "t_end": it.t_end, "song_beat": it.song_beat,
                "drift_s": it.drift, "tempo_bpm": it.tempo, **self.report.as_dict()}


class RepairMode(enum.StrEnum):
    """How a segment is repaired: keep its figure (one common scale) or the free RMS repair."""

    SHAPE = "shape"
    FREE = "free"


@dataclasses.dataclass(frozen=True)
class ItemChange:
    """A transition, lead-in or lead-out made longer.

    Attributes
    ----------
    kind : ShowItemKind
    index : int
        The join (a transition leaves segment ``index``), -1 for the lead-in, the number of
        segments for the lead-out.
    beats_before, beats_after : int
    taken_from : int or None
        The segment shortened by the same number of beats so that later segments keep their beats
        (None: nothing later moved, or ``keep_timing=False`` and later segments moved).
    """

    kind: ShowItemKind
    index: int
    beats_before: int
    beats_after: int
    taken_from: int | None = None

    def describe(self) -> str:
        what = {ShowItemKind.LEAD_IN: "lead-in", ShowItemKind.LEAD_OUT: "lead-out"}.get(
            self.kind, f"transition {self.index}->{self.index + 1}")
        how = (f", {self.beats_after - self.beats_before} beat(s) taken from the end of segment "
               f"{self.taken_from}" if self.taken_from is not None else "")
        return f"lengthened {what}: {self.beats_before} -> {self.beats_after} beats{how}"


@dataclasses.dataclass(frozen=True)
class SegmentRepair:
    """What repair in place did to one segment.

    Attributes
    ----------
    index : int
        Segment index.
    result : RepairResult
        From :func:`quadopt.repair` (tempo fixed), applied to the segment; certified by the checker.
    mode : RepairMode
        ``SHAPE``: one common scale of the oscillation (the figure kept); ``FREE``: the nearest
        primitive in RMS.
    reserve : float, m/s^2
        Slack beyond the caller's margin that this repair kept, to give its transitions room.
        Within a safety envelope each motion limit was narrowed by the same fraction of itself,
        ``reserve / (f_max - f_min)`` (:func:`quadopt.shows.reserved_envelope`).
    character_change : str or None
        What the applied repair changed in the figure (:func:`quadopt.shows.character_change`),
        None if it is the same move.
    free : RepairResult or None
        The free RMS repair of the same intent, for comparison (shape mode only).
    free_character_change : str or None
        What the free repair would have changed in the figure.
    """

    index: int
    result: Any
    mode: RepairMode = RepairMode.FREE
    reserve: float = 0.0
    character_change: str | None = None
    free: Any = None
    free_character_change: str | None = None

    @property
    def feasible(self) -> bool:
        return bool(self.result.feasible)

    def as_dict(self) -> dict[str, Any]:
        out = {"segment": self.index, "mode": str(self.mode), "reserve": self.reserve,
               "character_change": self.character_change, **self.result.as_dict()}
        if self.free is not None:
            out["free"] = {"status": str(self.free.status), "distance": self.free.distance,
                           "feasible": bool(self.free.feasible),
                           "character_change": self.free_character_change}
        return out

    def describe(self, name: str) -> list[str]:
        res = self.result
        how = ("kept its figure (one common scale)" if self.mode == RepairMode.SHAPE
               else "free RMS repair")
        reserve = (f", keeps {self.reserve:.3g} m/s^2 beyond the margin (room for its transitions and "
                   "the export's fit)" if self.reserve else "")
        lines = [f"  repaired segment {self.index} ({name}): status {res.status}, {how}, moved "
                 f"{res.distance:.4g} m{reserve}, {'feasible' if self.feasible else 'STILL INFEASIBLE'}"]
        if self.feasible:
            lines.append("    figure: " + (f"CHANGED: {self.character_change}" if self.character_change
                                          else "the same move (shape and direction of travel kept)"))
        if self.free is not None:
            change = self.free_character_change or "the same move"
            lines.append(f"    the free RMS repair would move {self.free.distance:.4g} m "
                         f"({'certified' if self.free.feasible else 'not certified'}; figure: {change})")
        return lines


@dataclasses.dataclass(frozen=True)
class ShowReport:
    """Verdicts for a whole show: per segment, per transition, and the show as one path.

    Attributes
    ----------
    choreography : Choreography
        The show that was checked (after repair, if any).
    vehicle : Vehicle
    items : tuple of ItemReport
        In time order.
    show : FeasibilityReport
        ``check(choreography.trajectory(), vehicle, choreography.yaw_trajectory())``: the whole
        show, every join included, with its yaw.
    repairs : tuple of SegmentRepair
        Segments repaired in place before this check (empty if none).
    original : ShowReport or None
        The report before repair.
    lengthened : tuple of ItemChange
        Transitions, lead-in and lead-out made longer before this check.
    impossible : tuple of str
        After a repair: what is still infeasible, and why (empty when every item is certified).
    """

    choreography: Choreography
    vehicle: Vehicle
    items: tuple[ItemReport, ...]
    show: FeasibilityReport
    repairs: tuple[SegmentRepair, ...] = ()
    original: "ShowReport | None" = None
    lengthened: tuple[ItemChange, ...] = ()
    impossible: tuple[str, ...] = ()

    @property
    def feasible(self) -> bool:
        return self.show.feasible

    @property
    def margin(self) -> float:
        return self.show.margin

    @property
    def infeasible(self) -> tuple[ItemReport, ...]:
        return tuple(r for r in self.items if not r.feasible)

    def segments(self) -> tuple[ItemReport, ...]:
        return tuple(r for r in self.items if r.item.kind == ShowItemKind.SEGMENT)

    def transitions(self) -> tuple[ItemReport, ...]:
        return tuple(r for r in self.items if r.item.kind != ShowItemKind.SEGMENT)

    def as_dict(self) -> dict[str, Any]:
        c = self.choreography
        return {
            "name": c.name, "bpm": c.bpm, "beats": c.n_beats, "duration": c.duration,
            "music": None if c.grid is None else {
                "song": c.grid.source, "first_beat": c.grid.first_beat, "t0": c.t0,
                "max_drift_s": max((it.drift for it in c.items() if it.drift is not None), default=0.0)},
            "vehicle": self.vehicle.name, "feasible": self.feasible, "margin": self.margin,
            "show": self.show.as_dict(), "items": [r.as_dict() for r in self.items],
            "repairs": [r.as_dict() for r in self.repairs],
            "lengthened": [{"kind": str(ch.kind), "index": ch.index, "beats_before": ch.beats_before,
                            "beats_after": ch.beats_after, "taken_from": ch.taken_from}
                           for ch in self.lengthened],
            "impossible": list(self.impossible),
            "original": None if self.original is None else {
                "feasible": self.original.feasible, "margin": self.original.margin,
                "infeasible": [r.item.name for r in self.original.infeasible]},
        }

    def __str__(self) -> str:
        c = self.choreography
        head = "FEASIBLE" if self.feasible else "INFEASIBLE"
        lines = [f"{head}: show {c.name!r} on {self.vehicle.name}: {len(c.segments)} segments at "
                 f"{c.bpm:g} bpm, {c.n_beats} beats = {c.duration:.3f} s, margin "
                 f"{self.margin:+.4g} m/s^2"]
        if self.original is not None:
            bad = ", ".join(r.item.name for r in self.original.infeasible) or "none"
            lines.append(f"  before repair: {'feasible' if self.original.feasible else 'INFEASIBLE'}"
                         f" (infeasible: {bad})")
        for r in self.repairs:
            lines += r.describe(c.segments[r.index].name or str(r.index))
        lines += [f"  {ch.describe()}" for ch in self.lengthened]
        lines += [f"  impossible: {why}" for why in self.impossible]
        song = c.grid is not None
        if song:
            drifts = [it.drift for it in c.items() if it.drift is not None]
            lines.append(f"  on the song {c.grid.source}: the show starts on its beat {c.grid.first_beat} "
                         f"(t = {c.t0:.3f} s); beats are the song's, mean tempo {c.bpm:.2f} bpm; "
                         f"largest drift of a segment's beats from the song's {1e3 * max(drifts):.1f} ms")
        extra = f" {'song beat':>9} {'drift':>8} {'tempo [bpm]':>13}" if song else ""
        lines.append(f"  {'kind':<10} {'name':<22} {'beats':>11} {'t [s]':>17}{extra}  verdict     "
                     f"{'thrust':>9} {'rotors':>9}  binding")
        for r in self.items:
            it, rep = r.item, r.report
            verdict = "ok" if rep.feasible else "INFEASIBLE"
            b = rep.binding
            cols = ""
            if song:
                drift = f"{1e3 * it.drift:>5.1f} ms" if it.drift is not None else " " * 8
                tempo = " " * 13
                if it.tempo is not None:
                    lo, hi = it.tempo
                    tempo = f"{lo:>13.2f}" if hi - lo < 5e-3 else f"{lo:>6.2f}-{hi:<6.2f}"
                cols = f" {it.song_beat:>9} {drift} {tempo}"
            lines.append(f"  {it.kind:<10} {it.name[:22]:<22} {it.beat:>4}..{it.beat + it.beats:<5}"
                         f" {it.t0:>7.3f}..{it.t_end:<8.3f}{cols} {verdict:<10} {rep.thrust_margin:>+9.3f} "
                         f"{rep.motor_margin:>+9.3f}  {b.quantity} {b.bound} at t = {b.time:.3f} s")
            for m in sorted((m for m in rep.envelope if not m.ok), key=lambda m: m.relative):
                lines.append(f"  {'':<10} envelope: {m.describe()}")
        if any(seg.yaw is not None for seg in c.segments):
            lines.append("  yaw: " + "; ".join(
                f"{seg.name or i}: {_describe_yaw(seg.local_yaw(c.bpm, c.yaw))}"
                for i, seg in enumerate(c.segments)))
        lines.append("  whole show: " + str(self.show).splitlines()[0])
        if self.show.envelope_binding is not None and self.show.envelope_feasible:
            lines.append("  envelope: " + self.show.envelope_binding.describe())
        return "\n".join(lines)


def _describe_yaw(yaw: Any) -> str:
    if yaw.constant is not None:
        return f"{yaw.constant:.4g} rad"
    return f"{yaw.a0:.4g} rad + Fourier, {yaw.a.size} harmonic(s) of {yaw.omega:.4g} rad/s"


def check_items(choreography: Choreography, vehicle: Vehicle,
                envelope: Any = None) -> tuple[ItemReport, ...]:
    return tuple(ItemReport(it, check(it.trajectory, vehicle, it.yaw, envelope=envelope))
                 for it in choreography.items())
