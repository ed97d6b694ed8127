"""Long shows on a Crazyflie: split the fitted pieces into uploads that fit its trajectory memory.

The firmware keeps every uploaded trajectory in one 4096-byte memory, 132 bytes per degree-7
piece: 31 pieces at once (:data:`~quadopt.shows.export.CRAZYFLIE_MAX_PIECES`). A longer show is
split at piece joins into parts of at most :data:`PIECES_PER_PART` = 15 pieces, so that two parts
fit at once (2 x 15 x 132 = 3960 bytes): part k is uploaded to trajectory id ``1 + k % 2`` at piece
offset ``(k % 2) * 15``; parts 1 and 2 are uploaded before take-off, and while part k flies (k >= 2
in flight order, counted from 1) part k + 1 is uploaded into the half that part k - 1 has left. A
part starts exactly where the previous one ends (the fit is continuous through jerk at every
knot) and is started with ``start_trajectory(id, relative=False)`` at its start time.

:func:`export_uploads` fits the show, writes one CSV per part and a JSON plan, reads every part back
with :func:`~quadopt.shows.export.read_crazyflie_csv` at its start time, and certifies what would be
flown (all parts in sequence) with :func:`quadopt.check`.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np

from quadopt.checking._feasibility import FeasibilityReport, check
from quadopt.errors import InvalidInput
from quadopt.physics.vehicle import Vehicle
from quadopt.shows._report import why_infeasible
from quadopt.shows.export import (
    CRAZYFLIE_MAX_PIECES,
    DEFAULT_TOLERANCE,
    DEFAULT_YAW_TOLERANCE,
    CrazyflieFit,
    fit_crazyflie,
    flown_yaw,
    read_crazyflie_csv,
    write_crazyflie_csv,
)
from quadopt.trajectories.piecewise import PiecewiseTrajectory

__all__ = ["PIECES_PER_PART", "Upload", "UploadPlan", "split_fit", "export_uploads", "too_long"]

#: Pieces per part: two parts share the firmware's memory (31 pieces), so the next part is
#: uploaded while this one flies.
PIECES_PER_PART = CRAZYFLIE_MAX_PIECES // 2


@dataclasses.dataclass(frozen=True)
class Upload:
    """One part of a split show.

    Attributes
    ----------
    index : int
        0, 1, ... in flight order.
    path : Path
        Its Crazyflie CSV (local time from 0).
    t0 : float
        When it starts on the show's clock, s: call ``start_trajectory`` then.
    duration : float, s
    n_pieces : int
    trajectory_id : int
        Firmware trajectory id, alternating 1, 2.
    piece_offset : int
        Where in the trajectory memory its pieces go (0 or :data:`PIECES_PER_PART`).
    """

    index: int
    path: Path
    t0: float
    duration: float
    n_pieces: int
    trajectory_id: int
    piece_offset: int


@dataclasses.dataclass(frozen=True, eq=False)
class UploadPlan:
    """A show split into uploads, read back and checked.

    Attributes
    ----------
    parts : tuple of Upload
    plan_path : Path
        The JSON plan beside the parts.
    n_pieces : int
        All parts together.
    max_error, max_yaw_error : float, m and rad
        Of the parts read back against the show (``ERROR_SAMPLES`` per piece, via the fit).
    flown : PiecewiseTrajectory
        Every part read back at its start time, in sequence.
    report : FeasibilityReport or None
        ``check`` of ``flown`` with its yaw, if a vehicle was given.
    uncertified : str or None
        Why the parts are marked ``UNCERTIFIED``; None when they are certified.
    """

    parts: tuple[Upload, ...]
    plan_path: Path
    n_pieces: int
    max_error: float
    max_yaw_error: float
    flown: PiecewiseTrajectory
    report: FeasibilityReport | None
    uncertified: str | None = None

    @property
    def feasible(self) -> bool | None:
        return None if self.report is None else self.report.feasible

    def how_to_fly(self) -> list[str]:
        """Steps for Crazyswarm2 (``upload_trajectory``, ``start_trajectory``), one per line."""
        steps = [f"before take-off: upload {p.path.name} as trajectory {p.trajectory_id} at piece "
                 f"offset {p.piece_offset}" for p in self.parts[:2]]
        for k, p in enumerate(self.parts):
            steps.append(f"t = {p.t0:.3f} s: start_trajectory({p.trajectory_id}, relative=False)"
                         f"  # {p.path.name}, {p.n_pieces} pieces, until t = {p.t0 + p.duration:.3f} s")
            if k >= 1 and k + 1 < len(self.parts):
                q = self.parts[k + 1]
                steps.append(f"  while it flies: upload {q.path.name} as trajectory {q.trajectory_id} "
                             f"at piece offset {q.piece_offset} (freed by "
                             f"{self.parts[k - 1].path.name}), done before t = {q.t0:.3f} s")
        return steps

    def as_dict(self) -> dict[str, Any]:
        return {"n_pieces": self.n_pieces, "pieces_per_part": PIECES_PER_PART,
                "max_error": self.max_error, "max_yaw_error": self.max_yaw_error,
                "feasible": self.feasible,
                "parts": [{**dataclasses.asdict(p), "path": p.path.name} for p in self.parts],
                "how_to_fly": self.how_to_fly(),
                "report": None if self.report is None else self.report.as_dict()}

    def __str__(self) -> str:
        lines = [f"Crazyflie upload plan {self.plan_path}: {self.n_pieces} pieces in {len(self.parts)} "
                 f"parts of at most {PIECES_PER_PART} (two fit the firmware's {CRAZYFLIE_MAX_PIECES} "
                 f"at once), largest error {self.max_error * 1e3:.3g} mm, "
                 f"{self.max_yaw_error * 1e3:.3g} mrad"]
        lines += ["  " + s for s in self.how_to_fly()]
        if self.report is not None:
            lines.append("  as flown (every part read back): " + str(self.report).replace("\n", "\n  "))
        return "\n".join(lines)


def too_long(fit: CrazyflieFit) -> str | None:
    """Why one upload cannot hold the fit (None if it can): the reason a command refuses with."""
    if fit.n_pieces <= CRAZYFLIE_MAX_PIECES:
        return None
    return (f"the fitted show has {fit.n_pieces} pieces at a tolerance of {fit.tolerance * 1e3:.3g} mm "
            f"but a Crazyflie holds {CRAZYFLIE_MAX_PIECES}: split it into uploads (--split) or "
            f"loosen --tolerance")


def split_fit(fit: CrazyflieFit, pieces_per_part: int = PIECES_PER_PART) -> list[CrazyflieFit]:
    """The fit's pieces in consecutive parts of at most ``pieces_per_part`` (split at piece joins)."""
    if (isinstance(pieces_per_part, bool) or not isinstance(pieces_per_part, (int, np.integer))
            or not 1 <= pieces_per_part <= CRAZYFLIE_MAX_PIECES):
        raise InvalidInput("pieces_per_part", pieces_per_part,
                           f"an integer in 1..{CRAZYFLIE_MAX_PIECES}")
    pieces = fit.trajectory.pieces()
    return [dataclasses.replace(fit, trajectory=PiecewiseTrajectory(pieces[k:k + pieces_per_part]))
            for k in range(0, len(pieces), pieces_per_part)]


def export_uploads(trajectory: Any, stem: str | Path, vehicle: Vehicle | None = None, yaw: Any = None,
                   tolerance: float = DEFAULT_TOLERANCE,
                   yaw_tolerance: float = DEFAULT_YAW_TOLERANCE,
                   uncertified: str | None = None, envelope: Any = None) -> UploadPlan:
    """Fit a show, write it as uploads ``<stem>.part<k>.csv`` and a plan ``<stem>.uploads.json``,
    read every part back and check what would be flown.

    Parameters
    ----------
    trajectory : Choreography or trajectory
    stem : str or Path
        ``show.csv`` gives ``show.part1.csv``, ... and ``show.uploads.json``.
    vehicle : Vehicle, optional
        Certify the flown parts for it.
    yaw, tolerance, yaw_tolerance
        As for :func:`~quadopt.shows.export.export_crazyflie`.
    uncertified : str, optional
        Why the show is not certified (its report): every part then says ``UNCERTIFIED`` in a
        comment line after the header, as does every part of a show whose parts, read back, are
        not certified for ``vehicle``. The caller decides whether such files are kept (the CLI
        only with ``--force``): ``plan.uncertified`` says why, None when certified.
    envelope : Envelope, optional
        Certify the flown parts within it too, as :func:`~quadopt.shows.export.export_crazyflie`.
    """
    fit = fit_crazyflie(trajectory, yaw, tolerance, yaw_tolerance)
    stem = Path(stem)
    base = stem.with_suffix("") if stem.suffix == ".csv" else stem
    parts, flown_pieces = [], []
    for k, part in enumerate(split_fit(fit)):
        path = write_crazyflie_csv(part, base.parent / f"{base.name}.part{k + 1}.csv")
        t0 = float(part.trajectory.t0)
        back = read_crazyflie_csv(path, t0=t0)
        flown_pieces += back.pieces()
        parts.append(Upload(k, path, t0, float(part.trajectory.duration), len(back),
                            1 + k % 2, (k % 2) * PIECES_PER_PART))
    flown = PiecewiseTrajectory(tuple(flown_pieces))
    report = None if vehicle is None else check(flown, vehicle, flown_yaw(flown), envelope=envelope)
    if uncertified is None and report is not None and not report.feasible:
        uncertified = "as flown (the parts read back): " + why_infeasible(report)
    if uncertified is not None:  # the same polynomials again, each part marked
        note = (f"UNCERTIFIED: quadopt did not certify this trajectory"
                f"{'' if vehicle is None else ' on ' + vehicle.name}: {uncertified}. "
                "Written with --force; flying it may saturate the rotors.")
        for part, up in zip(split_fit(fit), parts):
            write_crazyflie_csv(part, up.path, note)
    plan = UploadPlan(tuple(parts), base.parent / f"{base.name}.uploads.json", len(flown),
                      fit.max_error, fit.max_yaw_error, flown, report, uncertified)
    plan.plan_path.write_text(json.dumps(plan.as_dict(), indent=2) + "\n")
    return plan
