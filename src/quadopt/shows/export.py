"""Export a show: a sampled CSV of the nominal inputs, and the Crazyflie piecewise-polynomial CSV.

The Crazyflie firmware (and Crazyswarm's ``uav_trajectory.py``) flies a trajectory of degree-7
polynomial pieces, one row per piece::

    Duration,x^0,...,x^7,y^0,...,y^7,z^0,...,z^7,yaw^0,...,yaw^7

local time from 0 to Duration (s), ascending powers, SI units (m, rad). quadopt fits each smooth
piece of a show with degree-7 Hermite pieces that match position, velocity, acceleration and
jerk of the show at every knot (8 conditions, degree 7), and the Euler yaw likewise (yaw through
its 3rd derivative), adding knots until the position error and the yaw error are within stated
tolerances. Degree 7 cannot also match snap, so the flown rotor forces step at the knots;
:func:`export_crazyflie` therefore reads the written file back, evaluates its polynomials (path
and yaw) and certifies what the vehicle would actually fly with :func:`quadopt.check`.
"""

from __future__ import annotations

import csv
import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np

from quadopt._validate import finite_float
from quadopt.checking._feasibility import FeasibilityReport, check
from quadopt.errors import InvalidInput
from quadopt.physics.vehicle import Vehicle, as_vehicle
from quadopt.shows._report import why_infeasible
from quadopt.shows._samples import (  # re-exported: the sampled CSV is an export too
    SAMPLE_COLUMNS,
    SAMPLE_HEADER,
    SAMPLE_UNITS,
    _as_path,
    sample_show,
    write_samples_csv,
)
from quadopt.trajectories.piecewise import (
    PiecewiseTrajectory,
    PiecewiseYaw,
    PolynomialPiece,
    PolynomialYaw,
    hermite_piece,
    yaw_transition,
)
from quadopt.trajectories.protocols import Trajectory

__all__ = [
    "CRAZYFLIE_DEGREE", "CRAZYFLIE_MAX_PIECES", "CrazyflieFit", "CrazyflieExport", "SAMPLE_COLUMNS",
    "SAMPLE_HEADER", "SAMPLE_UNITS", "TOLERANCE_RANGE",
    "fit_crazyflie", "write_crazyflie_csv", "read_crazyflie_csv", "flown_yaw", "fit_as_flown",
    "export_crazyflie",
    "sample_show", "write_samples_csv",
]

#: Degree of a Crazyflie trajectory piece (firmware ``struct poly4d``: 8 coefficients per axis).
CRAZYFLIE_DEGREE = 7
#: Pieces that fit in one upload: the firmware's trajectory memory is 4096 bytes
#: (crazyflie-firmware, ``TRAJECTORY_MEMORY_SIZE``) and a poly4d piece takes 4 x 8 floats + a
#: float duration = 132 bytes, so 31 pieces.
CRAZYFLIE_MAX_PIECES = 31
#: Default position tolerance of the fit, m: 1 mm, well below a motion-capture arena's tracking
#: error and the Crazyflie's hover wobble.
DEFAULT_TOLERANCE = 1e-3
#: Position tolerances ``quadopt show --tolerance`` accepts, m. Below 1 um the fit would promise
#: more than the firmware holds: it stores and evaluates the coefficients in float32 (relative
#: 6e-8, ~1e-7 m on metre-sized positions before the cancellation of eight terms). Above 10 cm
#: the flown path is no longer the certified show beside it: Crazyswarm's downwash radii are
#: 0.12 m, and the separation, floor and arena are certified on the show as planned. A judgement.
TOLERANCE_RANGE = (1e-6, 0.1)
#: Default yaw tolerance of the fit, rad: 1 mrad (0.06 degrees). A judgement, not a measured
#: figure: it is meant to sit well below the yaw a motion-capture system resolves on a Crazyflie
#: and the yaw wobble of the attitude controller (both of the order of a few mrad; a guess).
DEFAULT_YAW_TOLERANCE = 1e-3
#: Samples per fitted piece on which the position error is measured. The error of a Hermite
#: interpolant of degree 7 is x^(8)(xi) tau^4 (h - tau)^4 / 8!: one smooth bump per piece, whose
#: peak this grid locates to a relative error below 1e-3.
ERROR_SAMPLES = 64
#: Upper bound on the knots added to one smooth piece before the fit gives up.
MAX_SUBPIECES = 4096
#: Matching derivatives 0..3 at each knot: 8 conditions, a degree-7 polynomial.
_FIT_ORDER = (CRAZYFLIE_DEGREE - 1) // 2

#: Rows a written file has at least: Crazyswarm's (v1) ``uav_trajectory.Trajectory.loadcsv`` calls
#: ``np.loadtxt(..., skiprows=1, usecols=range(33))`` without ``ndmin=2`` and iterates the rows,
#: which fails on a one-row file (Crazyswarm2's copy passes ``ndmin=2``).
MIN_ROWS = 2

_AXES = ("x", "y", "z", "yaw")
CRAZYFLIE_HEADER = ["Duration"] + [f"{a}^{j}" for a in _AXES for j in range(CRAZYFLIE_DEGREE + 1)]


def _smooth_pieces(trajectory: Trajectory) -> tuple[Any, ...]:
    return tuple(trajectory.pieces())


def _yaw_pieces(yaw: Any, pieces: tuple[Any, ...]) -> list[Any]:
    """The yaw to fit on each smooth piece: a piecewise yaw's own piece where its pieces are the
    path's (so each side of a join is fitted from its own piece), else the yaw itself."""
    if isinstance(yaw, PiecewiseYaw):
        ys = tuple(yaw.pieces())
        if len(ys) == len(pieces) and all(
                abs(float(y.t0) - float(p.t0)) <= 1e-9 * max(1.0, abs(float(p.t0)))
                for y, p in zip(ys, pieces)):
            return list(ys)
    return [yaw] * len(pieces)


# -- the fit ---------------------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True, eq=False)
class CrazyflieFit:
    """Degree-7 pieces that follow a show.

    Attributes
    ----------
    trajectory : PiecewiseTrajectory
        The pieces (each a degree-7 :class:`PolynomialPiece` with its degree-7 yaw polynomial).
    yaw : yaw object
        The Euler yaw that was fitted (a constant, a :class:`~quadopt.FourierYaw`, a show's
        :class:`~quadopt.trajectories.PiecewiseYaw`), rad.
    tolerance : float
        Requested largest position error, m.
    max_error : float
        Largest position error measured (``ERROR_SAMPLES`` per piece), m.
    yaw_tolerance : float
        Requested largest yaw error, rad.
    max_yaw_error : float
        Largest yaw error measured (``ERROR_SAMPLES`` per piece), rad.
    """

    trajectory: PiecewiseTrajectory
    yaw: Any
    tolerance: float
    max_error: float
    yaw_tolerance: float = DEFAULT_YAW_TOLERANCE
    max_yaw_error: float = 0.0

    @property
    def n_pieces(self) -> int:
        return len(self.trajectory)

    @property
    def uploads(self) -> int:
        """Uploads needed at :data:`CRAZYFLIE_MAX_PIECES` pieces each."""
        return math.ceil(self.n_pieces / CRAZYFLIE_MAX_PIECES)


def _max_position_error(source: Any, fitted: PolynomialPiece) -> float:
    t = np.linspace(fitted.t0, fitted.t_end, ERROR_SAMPLES + 1)
    diff = source.derivatives(t, 0)[0] - fitted.derivatives(t, 0)[0]
    return float(np.max(np.linalg.norm(diff, axis=1)))


def _max_yaw_error(yaw: Any, fitted: PolynomialPiece) -> float:
    t = np.linspace(fitted.t0, fitted.t_end, ERROR_SAMPLES + 1)
    return float(np.max(np.abs(yaw.derivatives(t, 0)[0] - fitted.yaw_derivatives(t, 0)[0])))


def _fit_piece(source: Any, yaw: Any, tolerance: float, yaw_tolerance: float,
               ) -> tuple[list[PolynomialPiece], float, float]:
    t0, duration = float(source.t0), float(source.duration)
    n = 1  # then jump by the h^8 law of the error: a few rounds reach the tolerance
    while True:
        knots = np.linspace(t0, t0 + duration, n + 1)
        states = source.derivatives(knots, _FIT_ORDER)  # (4, n + 1, 3)
        yaws = yaw.derivatives(knots, _FIT_ORDER)  # (4, n + 1)
        pieces = []
        for i in range(n):
            h = knots[i + 1] - knots[i]
            p = hermite_piece(states[:, i], states[:, i + 1], knots[i], h)
            y = yaw_transition(yaws[:, i], yaws[:, i + 1], knots[i], h).coefficients
            y = np.concatenate([y, np.zeros(CRAZYFLIE_DEGREE + 1 - y.size)])  # a held yaw: degree 0
            pieces.append(PolynomialPiece(p.coefficients, p.t0, p.duration, y))
        err = max(_max_position_error(source, p) for p in pieces)
        yaw_err = max(_max_yaw_error(yaw, p) for p in pieces)
        if err <= tolerance and yaw_err <= yaw_tolerance:
            return pieces, err, yaw_err
        if n >= MAX_SUBPIECES:
            raise InvalidInput("tolerance", (tolerance, yaw_tolerance),
                               f"tolerances the fit can reach with {MAX_SUBPIECES} pieces per "
                               f"smooth piece (got {err:.3g} m, {yaw_err:.3g} rad)")
        # the interpolation error scales as h^8: aim just below the tighter tolerance
        ratio = max(err / tolerance, yaw_err / yaw_tolerance)
        n = min(MAX_SUBPIECES, max(n + 1, math.ceil(n * 1.05 * ratio ** (1 / 8))))


def fit_crazyflie(trajectory: Any, yaw: Any = None, tolerance: float = DEFAULT_TOLERANCE,
                  yaw_tolerance: float = DEFAULT_YAW_TOLERANCE) -> CrazyflieFit:
    """Degree-7 Crazyflie pieces within ``tolerance`` (m) of a show's position and within
    ``yaw_tolerance`` (rad) of its yaw.

    Parameters
    ----------
    trajectory : Choreography or trajectory
        A show, a primitive, or any path with ``derivatives``.
    yaw : float or yaw object, optional
        Euler yaw, rad: a constant, a :class:`~quadopt.FourierYaw`, a
        :class:`~quadopt.trajectories.PiecewiseYaw` (default: the show's own yaw, else 0).
    tolerance : float
        Largest position error allowed, m, > 0.
    yaw_tolerance : float
        Largest yaw error allowed, rad, > 0.

    Notes
    -----
    Each smooth piece of the source is split at equal knots; on each sub-interval the Hermite
    polynomials of degree 7 match derivatives 0..3 (through jerk; for the yaw, through its 3rd
    derivative) of the source at both knots, so the fit is continuous through jerk everywhere
    and exact at the knots. The flown yaw acceleration is therefore continuous, and with it the
    yaw's share of the rotor forces.
    """
    path, yaw = _as_path(trajectory, yaw)
    tolerance = finite_float("tolerance", tolerance, positive=True)
    yaw_tolerance = finite_float("yaw_tolerance", yaw_tolerance, positive=True)
    pieces: list[PolynomialPiece] = []
    worst = worst_yaw = 0.0
    smooth = _smooth_pieces(path)
    for src, ysrc in zip(smooth, _yaw_pieces(yaw, smooth)):
        fitted, err, yaw_err = _fit_piece(src, ysrc, tolerance, yaw_tolerance)
        pieces += fitted
        worst, worst_yaw = max(worst, err), max(worst_yaw, yaw_err)
    return CrazyflieFit(PiecewiseTrajectory(tuple(pieces)), yaw, tolerance, worst, yaw_tolerance,
                        worst_yaw)


# -- the file ----------------------------------------------------------------------------------------------
def write_crazyflie_csv(fit: CrazyflieFit, path: str | Path, note: str | None = None) -> Path:
    """Write the pieces as a Crazyflie/Crazyswarm CSV (header + one row per piece); returns the path.

    ``note``, if given, is written as ``# ...`` comment lines right after the header: the readers
    skip them (numpy's ``loadtxt`` as Crazyswarm calls it skips the header row, then ``#`` lines;
    :func:`read_crazyflie_csv` too), so the file carries e.g. "UNCERTIFIED" without breaking them.
    """
    path = Path(path)
    pieces = fit.trajectory.pieces()
    if len(pieces) < MIN_ROWS:  # one piece: the same polynomial as two rows, split at its middle
        pieces = _halves(pieces[0])
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(CRAZYFLIE_HEADER)
        for line in (note or "").splitlines():
            fh.write(f"# {line}\n")
        for p in pieces:
            row = [p.duration] + [c for axis in range(3) for c in p.coefficients[:, axis]]
            row += list(p.yaw if p.yaw is not None else np.zeros(CRAZYFLIE_DEGREE + 1))
            w.writerow([repr(float(x)) for x in row])  # repr: shortest exact round trip
    return path


def _taylor_shift(c: np.ndarray, h: float) -> np.ndarray:
    """Ascending coefficients of ``p(s + h)`` from those of ``p(s)`` (rows): exact binomial expansion."""
    n = c.shape[0]
    out = np.zeros_like(c)
    for k in range(n):
        for j in range(k, n):
            out[k] += c[j] * math.comb(j, k) * h ** (j - k)
    return out


def _halves(piece: PolynomialPiece) -> tuple[PolynomialPiece, PolynomialPiece]:
    """One piece as two back to back, the same polynomial (the second re-expanded at the middle)."""
    h = 0.5 * piece.duration
    yaw = piece.yaw if piece.yaw is not None else np.zeros(CRAZYFLIE_DEGREE + 1)
    second = PolynomialPiece(_taylor_shift(piece.coefficients, h), piece.t0 + h, piece.duration - h,
                             _taylor_shift(yaw[:, None], h)[:, 0])
    return PolynomialPiece(piece.coefficients, piece.t0, h, yaw), second


def read_crazyflie_csv(path: str | Path, t0: float = 0.0) -> PiecewiseTrajectory:
    """Read a Crazyflie/Crazyswarm CSV back into a :class:`PiecewiseTrajectory` starting at ``t0``.

    Each piece is a degree-7 :class:`PolynomialPiece` with its yaw polynomial (rad) attached.
    The files Crazyswarm ships are read as well: the header in any case (``duration,x^0,...``),
    optionally as a ``#`` comment (numpy's ``savetxt(header=...)``), trailing commas on the header
    and the rows, and ``#`` comment lines after the header.
    """
    path = Path(path)
    with path.open(newline="") as fh:
        rows = list(csv.reader(fh))
    expected = [h.lower() for h in CRAZYFLIE_HEADER]
    header = _cells(rows[0]) if rows else []
    if header and header[0].startswith("#"):
        header[0] = header[0].lstrip("#").strip()
    if [h.lower() for h in header] != expected:
        raise InvalidInput(f"{path}: header", rows[0] if rows else None,
                           "Duration,x^0,...,x^7,y^0,...,y^7,z^0,...,z^7,yaw^0,...,yaw^7 (any case)")
    pieces = []
    t = finite_float("t0", t0)
    for i, raw in enumerate(rows[1:], start=2):
        row = _cells(raw)
        if not row or row[0].startswith("#"):
            continue
        if len(row) != len(CRAZYFLIE_HEADER):
            raise InvalidInput(f"{path}: line {i}", row, f"{len(CRAZYFLIE_HEADER)} numbers")
        try:
            vals = np.array([float(x) for x in row])
        except ValueError as e:
            raise InvalidInput(f"{path}: line {i}", row, "numbers") from e
        n = CRAZYFLIE_DEGREE + 1
        coef = np.column_stack([vals[1 + a * n: 1 + (a + 1) * n] for a in range(3)])
        try:
            piece = PolynomialPiece(coef, t, vals[0], vals[1 + 3 * n: 1 + 4 * n])
        except InvalidInput as e:
            raise InvalidInput(f"{path}: line {i}: {e.field}", e.value, e.expected) from e
        pieces.append(piece)
        t += piece.duration
    if not pieces:
        raise InvalidInput(f"{path}", "no rows", "at least one piece")
    return PiecewiseTrajectory(tuple(pieces))


def _cells(row: list[str]) -> list[str]:
    """The cells of a CSV row, stripped, without the empty ones a trailing comma leaves."""
    cells = [c.strip() for c in row]
    while cells and cells[-1] == "":
        cells.pop()
    return cells


def flown_yaw(trajectory: PiecewiseTrajectory) -> PiecewiseYaw:
    """The yaw polynomials of a file read back (:func:`read_crazyflie_csv`), as the checker's yaw.

    One :class:`~quadopt.trajectories.PolynomialYaw` per row, on the same pieces as the path, so
    ``check(flown, vehicle, flown_yaw(flown))`` certifies what the vehicle would fly, yaw included.
    """
    pieces = []
    for p in trajectory.pieces():
        coef = p.yaw if getattr(p, "yaw", None) is not None else np.zeros(1)
        pieces.append(PolynomialYaw(coef, p.t0, p.duration))
    return PiecewiseYaw(tuple(pieces))


def fit_as_flown(trajectory: Any, yaw: Any = None, tolerance: float = DEFAULT_TOLERANCE,
                 yaw_tolerance: float = DEFAULT_YAW_TOLERANCE,
                 ) -> tuple[CrazyflieFit, PiecewiseTrajectory, PiecewiseYaw]:
    """The Crazyflie fit of a show and what the vehicle would fly from it.

    The fit (:func:`fit_crazyflie`) is written to a scratch file and read back
    (:func:`read_crazyflie_csv`), so the path and yaw returned are exactly the polynomials of the
    file :func:`export_crazyflie` writes: ``check(flown, vehicle, flown_yaw)`` is its verdict.

    Returns
    -------
    (CrazyflieFit, PiecewiseTrajectory, PiecewiseYaw)
        The fit, the flown path (m, from the show's start time) and the flown yaw (rad).
    """
    import tempfile

    source, yaw = _as_path(trajectory, yaw)
    fit = fit_crazyflie(source, yaw, tolerance, yaw_tolerance)
    with tempfile.TemporaryDirectory() as tmp:
        flown = read_crazyflie_csv(write_crazyflie_csv(fit, Path(tmp) / "flown.csv"), t0=float(source.t0))
    return fit, flown, flown_yaw(flown)


@dataclasses.dataclass(frozen=True, eq=False)
class CrazyflieExport:
    """A written Crazyflie file, read back and checked.

    Attributes
    ----------
    path : Path
    n_pieces : int
        Pieces fitted (a lone piece is written as two rows, :data:`MIN_ROWS`; ``flown`` has the rows).
    uploads : int
        Uploads of at most :data:`CRAZYFLIE_MAX_PIECES` pieces each (1: the show fits the firmware's
        trajectory memory at once).
    tolerance : float, m
    fit_error : float, m
        Largest position error of the fit (before writing).
    max_error : float, m
        Largest position error of the file read back against the show, on ``ERROR_SAMPLES``
        points per piece and at every knot.
    flown : PiecewiseTrajectory
        What the vehicle would fly: the polynomials read back from the file.
    report : FeasibilityReport or None
        ``check(flown, vehicle, flown_yaw)``, if a vehicle was given.
    yaw_tolerance : float, rad
    max_yaw_error : float, rad
        Largest yaw error of the file read back against the show's yaw (same points).
    flown_yaw : PiecewiseYaw or None
        The yaw the vehicle would fly: the file's yaw polynomials.
    uncertified : str or None
        Why the show is not certified (the caller's verdict, or the check of what flies), None if
        it is. An uncertified show is written only with ``force=True``, and then says so in the file.
    written : bool
        Whether ``path`` was written (False: uncertified and not forced; nothing is left there).
    """

    path: Path
    n_pieces: int
    uploads: int
    tolerance: float
    fit_error: float
    max_error: float
    flown: PiecewiseTrajectory
    report: FeasibilityReport | None
    yaw_tolerance: float = DEFAULT_YAW_TOLERANCE
    max_yaw_error: float = 0.0
    flown_yaw: PiecewiseYaw | None = None
    uncertified: str | None = None
    written: bool = True

    @property
    def feasible(self) -> bool | None:
        return None if self.report is None else self.report.feasible

    @property
    def within_tolerance(self) -> bool:
        """Position and yaw both within their tolerances."""
        return self.max_error <= self.tolerance and self.max_yaw_error <= self.yaw_tolerance

    def as_dict(self) -> dict[str, Any]:
        return {"path": str(self.path), "n_pieces": self.n_pieces, "uploads": self.uploads,
                "tolerance": self.tolerance, "fit_error": self.fit_error, "max_error": self.max_error,
                "yaw_tolerance": self.yaw_tolerance, "max_yaw_error": self.max_yaw_error,
                "within_tolerance": self.within_tolerance, "uncertified": self.uncertified,
                "written": self.written,
                "report": None if self.report is None else self.report.as_dict()}

    def __str__(self) -> str:
        state = ("" if self.uncertified is None else
                 " (UNCERTIFIED, written with --force: the file says so)" if self.written else
                 " NOT WRITTEN: the show is not certified (--force writes it, marked UNCERTIFIED)")
        lines = [f"Crazyflie trajectory {self.path}{state}: {self.n_pieces} pieces of degree "
                 f"{CRAZYFLIE_DEGREE}, largest position error {self.max_error * 1e3:.3g} mm "
                 f"(tolerance {self.tolerance * 1e3:.3g} mm), largest yaw error "
                 f"{self.max_yaw_error * 1e3:.3g} mrad (tolerance {self.yaw_tolerance * 1e3:.3g} mrad)"]
        if self.uploads > 1:
            lines.append(f"  needs {self.uploads} uploads: the firmware holds {CRAZYFLIE_MAX_PIECES} "
                         f"pieces at once (split the show or loosen the tolerance)")
        else:
            lines.append(f"  fits one upload (<= {CRAZYFLIE_MAX_PIECES} pieces)")
        if self.report is not None:
            lines.append("  as flown (read back from the file): " + str(self.report).replace("\n", "\n  "))
        return "\n".join(lines)


def export_crazyflie(trajectory: Any, path: str | Path, vehicle: Vehicle | None = None,
                     yaw: Any = None, tolerance: float = DEFAULT_TOLERANCE,
                     yaw_tolerance: float = DEFAULT_YAW_TOLERANCE, *, force: bool = False,
                     uncertified: str | None = None, envelope: Any = None) -> CrazyflieExport:
    """Fit, write, read back and check a show in the Crazyflie piecewise-polynomial format.

    Parameters
    ----------
    trajectory : Choreography or trajectory
    path : str or Path
        The CSV to write.
    vehicle : Vehicle, optional
        Certify the flown polynomials for this vehicle, in its ``yaw_convention``. The firmware's
        controllers build the attitude from the heading (controller_mellinger.c: ``y_axis_desired
        = normalize(z_axis_desired x x_c_des)``), which is what ``Vehicle.preset("crazyflie2")``
        assumes (``yaw_convention = "heading"``, with its motors' lag); a vehicle with
        ``"euler_zyx"`` certifies the paper's attitude instead, not the one the file is flown with.
    yaw : float or yaw object, optional
        Yaw, rad (default: the show's own yaw, else 0).
    tolerance : float
        Largest position error of the fit, m.
    yaw_tolerance : float
        Largest yaw error of the fit, rad.
    force : bool
        Write the file even when the show is not certified; it then carries an ``# UNCERTIFIED``
        comment line after its header (which every reader skips).
    uncertified : str, optional
        The caller's reason why the show is not certified (e.g. its :class:`ShowReport` is
        infeasible); the check of what flies can add one.
    envelope : Envelope, optional
        Certify what flies within it too (:class:`~quadopt.checking.Envelope`; for a show the one
        it was certified against, :func:`quadopt.shows.show_envelope`).

    Returns
    -------
    CrazyflieExport
        ``written`` says whether ``path`` holds the file: without ``force`` an uncertified show is
        fitted and checked but not written.
    """
    source, yaw = _as_path(trajectory, yaw)
    # read back from a scratch copy: the file at ``path`` is written only once its verdict is known
    fit, flown, fyaw = fit_as_flown(source, yaw, tolerance, yaw_tolerance)
    path = Path(path)
    err = yaw_err = 0.0
    for p, fy in zip(flown.pieces(), fyaw.pieces()):
        t = np.linspace(p.t0, p.t0 + p.duration, ERROR_SAMPLES + 1)
        ref = source.derivatives(t, 0)[0]
        err = max(err, float(np.max(np.linalg.norm(p.derivatives(t, 0)[0] - ref, axis=1))))
        yaw_err = max(yaw_err, float(np.max(np.abs(fy.derivatives(t, 0)[0]
                                                   - yaw.derivatives(t, 0)[0]))))
    vehicle = None if vehicle is None else as_vehicle(vehicle)  # a Vehicle or a preset name
    report = None if vehicle is None else check(flown, vehicle, fyaw, envelope=envelope)
    if uncertified is None and report is not None and not report.feasible:
        uncertified = "as flown (the file read back): " + why_infeasible(report)
    written = uncertified is None or bool(force)
    if written:
        note = None if uncertified is None else (
            f"UNCERTIFIED: quadopt did not certify this trajectory"
            f"{'' if vehicle is None else ' on ' + vehicle.name}: {uncertified}. "
            "Written with --force; flying it may saturate the rotors.")
        write_crazyflie_csv(fit, path, note)
    return CrazyflieExport(path, fit.n_pieces, fit.uploads, tolerance, fit.max_error, err, flown,
                           report, yaw_tolerance, yaw_err, fyaw, uncertified, written)
