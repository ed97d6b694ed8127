"""The named primitives: one registry for the Python API, the library and problem files.

Each builder returns a Fourier primitive (eq. 2) from named parameters: a size (m), the tempo
(omega, rad/s), a direction, a normal and a centre. ``quadopt.side_to_side``, ``quadopt.circle``,
``quadopt.figure1`` and ``quadopt.hover`` are these functions; :data:`BUILDERS` names them all, and
both ``builder = "..."`` and ``library = "..."`` in a problem file look the name up here (the two
keys are one registry: ``library`` is the older spelling inside ``[show]``).
:mod:`quadopt.shows.library` adds each sized primitive's feasible region for a vehicle.
"""

from __future__ import annotations

import dataclasses
import inspect
import math
from typing import Any, Callable

import numpy as np

from quadopt._validate import finite_array, finite_float
from quadopt.errors import InvalidInput
from quadopt.trajectories.fourier import OMEGA_RANGE, FourierPrimitive

__all__ = ["BUILDERS", "Builder", "build", "circle", "figure1", "figure_eight", "helix", "hover",
           "side_to_side", "vertical_bounce"]


# -- geometry helpers ---------------------------------------------------------------------------------
def _frame(field: str, direction: Any, normal: Any) -> np.ndarray:
    """Columns (u, v, n): u the direction projected into the plane normal to n, v = n x u."""
    n = _unit(f"{field}.normal", normal)
    d = _unit(f"{field}.direction", direction)
    u = d - (d @ n) * n
    if np.linalg.norm(u) < 1e-9:
        raise InvalidInput(f"{field}.direction", direction,
                           f"a 3-vector not parallel to the normal {n.tolist()}")
    u = u / np.linalg.norm(u)
    return np.column_stack([u, np.cross(n, u), n])


def _unit(field: str, direction: Any) -> np.ndarray:
    d = finite_array(field, direction, (3,))
    big = float(np.max(np.abs(d)))
    if big == 0:
        raise InvalidInput(field, direction, "a non-zero 3-vector")
    d = d / big  # first to the unit box: the norm of [1e308, 0, 0] (or of subnormals) stays finite
    return d / float(np.linalg.norm(d))


def _prim(omega: float, centre: Any, a: np.ndarray, b: np.ndarray, field: str) -> FourierPrimitive:
    # omega is validated by FourierPrimitive itself (the error names FourierPrimitive.omega)
    return FourierPrimitive(omega, finite_array(f"{field}.centre", centre, (3,)), a, b)


# -- the builders: canonical frame (u, v, n), then rotated --------------------------------------------
def side_to_side(amplitude: float, omega: float, direction=(1.0, 0.0, 0.0),
                 centre=(0.0, 0.0, 0.0)) -> FourierPrimitive:
    """``s = centre + A d cos(W t)`` along the unit direction d (eq. 19 for d = x)."""
    a_ = finite_float("side_to_side.amplitude", amplitude, nonnegative=True)
    d = _unit("side_to_side.direction", direction)
    return _prim(omega, centre, (a_ * d)[None, :], np.zeros((1, 3)), "side_to_side")


def circle(radius: float, omega: float, direction=(1.0, 0.0, 0.0), normal=(0.0, 0.0, 1.0),
           centre=(0.0, 0.0, 0.0)) -> FourierPrimitive:
    """``s = centre + R (u cos W t + v sin W t)``: starts at ``centre + R u``, turns positively
    about the normal (Sec. V-B for u = x, n = z)."""
    r = finite_float("circle.radius", radius, nonnegative=True)
    f = _frame("circle", direction, normal)
    return _prim(omega, centre, (r * f[:, 0])[None, :], (r * f[:, 1])[None, :], "circle")


def figure_eight(size: float, omega: float, direction=(1.0, 0.0, 0.0), normal=(0.0, 0.0, 1.0),
                 centre=(0.0, 0.0, 0.0)) -> FourierPrimitive:
    """A lemniscate-like figure eight: ``s = centre + S (u sin W t + (v / 2) sin 2 W t)``; two
    lobes along u, each S wide, S / 2 high."""
    s = finite_float("figure_eight.size", size, nonnegative=True)
    f = _frame("figure_eight", direction, normal)
    b = np.vstack([s * f[:, 0], 0.5 * s * f[:, 1]])
    return _prim(omega, centre, np.zeros((2, 3)), b, "figure_eight")


def vertical_bounce(amplitude: float, omega: float, centre=(0.0, 0.0, 0.0)) -> FourierPrimitive:
    """``z = centre_z + A cos(W t)``. Closed form: thrust ``g - A W^2 cos(W t)`` within
    ``[4 f_min, 4 f_max]`` (eq. 13) iff ``A W^2 <= min(g - 4 f_min, 4 f_max - g)``."""
    a_ = finite_float("vertical_bounce.amplitude", amplitude, nonnegative=True)
    return _prim(omega, centre, np.array([[0.0, 0.0, a_]]), np.zeros((1, 3)), "vertical_bounce")


def helix(radius: float, omega: float, height_ratio: float = 0.5, turns: int = 2,
          direction=(1.0, 0.0, 0.0), normal=(0.0, 0.0, 1.0),
          centre=(0.0, 0.0, 0.0)) -> FourierPrimitive:
    """Up and down a helix: ``turns`` circles of radius R per period while the height along the
    normal goes ``-H/2 .. +H/2 .. -H/2`` once (H = height_ratio R).

    ``s = centre + R (u cos(n W t) + v sin(n W t)) - (H / 2) n_axis cos(W t)``: harmonic n of
    the fundamental W, so one period T = 2 pi / W holds n turns (n = ``turns``).
    """
    r = finite_float("helix.radius", radius, nonnegative=True)
    h = finite_float("helix.height_ratio", height_ratio, nonnegative=True) * r
    if isinstance(turns, bool) or int(turns) != turns or turns < 1:
        raise InvalidInput("helix.turns", turns, "an integer >= 1")
    n = int(turns)
    f = _frame("helix", direction, normal)
    a = np.zeros((n, 3))
    b = np.zeros((n, 3))
    a[0] += -0.5 * h * f[:, 2]
    a[n - 1] += r * f[:, 0]
    b[n - 1] += r * f[:, 1]
    return _prim(omega, centre, a, b, "helix")


def figure1(scale: float = 1.0, omega: float = 2 * math.pi / 10.0, direction=(1.0, 0.0, 0.0),
            centre=(0.0, 0.0, 3.0)) -> FourierPrimitive:
    """The motion of the paper's Fig. 1 (N = 3, T = 10 s at the defaults): a1 = (0, 0, 1),
    a2 = (1, 0, 0), b3 = (0, 1, 0), times ``scale``, turned so that x points along the
    horizontal ``direction``."""
    s = finite_float("figure1.scale", scale, nonnegative=True)
    f = _frame("figure1", direction, (0.0, 0.0, 1.0))
    a = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]]) * s
    b = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 1.0, 0.0]]) * s
    return _prim(omega, centre, a @ f.T, b @ f.T, "figure1")


def hover(position=(0.0, 0.0, 0.0), duration: float = 1.0) -> FourierPrimitive:
    """Hover at ``position`` (m; N = 0, no oscillation) for ``duration`` seconds."""
    duration = finite_float("hover.duration", duration, positive=True)
    # N = 0: omega only names the period, so a very long or short hover keeps the nearest
    # allowed omega (the duration is what is checked)
    omega = min(max(2 * math.pi / duration, OMEGA_RANGE[0]), OMEGA_RANGE[1])
    return FourierPrimitive(omega, finite_array("hover.position", position, (3,)),
                            np.zeros((0, 3)), np.zeros((0, 3)), duration=duration)


#: Units of the named parameters, for listings (``quadopt library``) and messages.
UNITS = {"amplitude": "m", "radius": "m", "size": "m", "scale": "1 (times the Fig. 1 motion, m)",
         "omega": "rad/s", "direction": "3-vector", "normal": "3-vector", "centre": "m [x, y, z]",
         "position": "m [x, y, z]", "duration": "s", "height_ratio": "1 (height / radius)",
         "turns": "integer"}


@dataclasses.dataclass(frozen=True)
class Builder:
    """A named primitive.

    Attributes
    ----------
    name : str
    function : callable
        ``function(**parameters) -> FourierPrimitive``.
    size : str or None
        Name of the size parameter (m): the primitive is ``size * shape`` about its centre; None
        for hover, which has no size.
    parameters : tuple of str
        Every named parameter, size and omega included.
    defaults : dict
        The default of each optional parameter.
    description : str
    """

    name: str
    function: Callable[..., FourierPrimitive]
    size: str | None
    parameters: tuple[str, ...]
    defaults: dict[str, Any]
    description: str

    @property
    def builder(self) -> Callable[..., FourierPrimitive]:
        """The function (the name :class:`quadopt.shows.library.LibraryEntry` used)."""
        return self.function

    @property
    def required(self) -> tuple[str, ...]:
        return tuple(p for p in self.parameters if p not in self.defaults)

    def build(self, **params: Any) -> FourierPrimitive:
        """The primitive for these named parameters (defaults for the rest)."""
        for k in params:
            if k not in self.parameters:
                raise InvalidInput(f"{self.name}.{k}", params[k],
                                   f"one of the parameters {', '.join(self.parameters)}")
        for k in self.required:
            if k not in params:
                what = "the tempo, rad/s" if k == "omega" else f"the size of the {self.name}, m"
                raise InvalidInput(f"{self.name}.{k}", None, what)
        return self.function(**params)

    def shape(self, omega: float, **shape: Any) -> FourierPrimitive:
        """Unit size: ``max_amplitude(shape)`` is then the largest size, m."""
        if self.size is None:
            raise InvalidInput(f"{self.name}.size", None, "a primitive with a size (hover has none)")
        return self.build(omega=omega, **{self.size: 1.0}, **shape)


def _builder(fn: Callable[..., FourierPrimitive], size: str | None) -> Builder:
    sig = inspect.signature(fn).parameters
    defaults = {k: p.default for k, p in sig.items() if p.default is not inspect.Parameter.empty}
    return Builder(fn.__name__, fn, size, tuple(sig), defaults,
                   (fn.__doc__ or "").strip().splitlines()[0])


#: The one registry of named primitives, by name.
BUILDERS: dict[str, Builder] = {
    "side_to_side": _builder(side_to_side, "amplitude"),
    "circle": _builder(circle, "radius"),
    "figure_eight": _builder(figure_eight, "size"),
    "vertical_bounce": _builder(vertical_bounce, "amplitude"),
    "helix": _builder(helix, "radius"),
    "figure1": _builder(figure1, "scale"),
    "hover": _builder(hover, None),
}


def build(name: str, **params: Any) -> FourierPrimitive:
    """``build("circle", radius=0.5, omega=3.0)``: a named primitive."""
    try:
        entry = BUILDERS[name]
    except KeyError:
        raise InvalidInput("builder name", name, "one of " + ", ".join(BUILDERS)) from None
    return entry.build(**params)
