"""Show reports: the checker's verdict on every segment, transition and lead, and on the whole show."""

from __future__ import annotations

import dataclasses
from typing import Any

from quadopt.checking._feasibility import FeasibilityReport, check
from quadopt.physics.vehicle import Vehicle
from quadopt.shows._model import Choreography, ShowItem, ShowItemKind

__all__ = ["ItemReport", "SegmentRepair", "ShowReport", "check_items"]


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


@dataclasses.dataclass(frozen=True)
class SegmentRepair:
    """What repair in place did to one segment.

    Attributes
    ----------
    index : int
        Segment index.
    result : RepairResult
        From :func:`quadopt.repair` (tempo fixed); certified by the checker.
    """

    index: int
    result: Any

    @property
    def feasible(self) -> bool:
        return bool(self.result.feasible)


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
    """

    choreography: Choreography
    vehicle: Vehicle
    items: tuple[ItemReport, ...]
    show: FeasibilityReport
    repairs: tuple[SegmentRepair, ...] = ()
    original: "ShowReport | None" = None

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
            "repairs": [{"segment": r.index, **r.result.as_dict()} for r in self.repairs],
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
            res = r.result
            lines.append(f"  repaired segment {r.index} ({c.segments[r.index].name or r.index}): "
                         f"status {res.status}, moved {res.distance:.4g} m, "
                         f"{'feasible' if r.feasible else 'STILL INFEASIBLE'}")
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
        if any(seg.yaw is not None for seg in c.segments):
            lines.append("  yaw: " + "; ".join(
                f"{seg.name or i}: {_describe_yaw(seg.local_yaw(c.bpm, c.yaw))}"
                for i, seg in enumerate(c.segments)))
        lines.append("  whole show: " + str(self.show).splitlines()[0])
        return "\n".join(lines)


def _describe_yaw(yaw: Any) -> str:
    if yaw.constant is not None:
        return f"{yaw.constant:.4g} rad"
    return f"{yaw.a0:.4g} rad + Fourier, {yaw.a.size} harmonic(s) of {yaw.omega:.4g} rad/s"


def check_items(choreography: Choreography, vehicle: Vehicle) -> tuple[ItemReport, ...]:
    return tuple(ItemReport(it, check(it.trajectory, vehicle, it.yaw))
                 for it in choreography.items())
