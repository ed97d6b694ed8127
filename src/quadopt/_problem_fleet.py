"""The ``[[drones]]`` and ``[fleet]`` tables of a show file: several drones flying together.

Kept beside :mod:`quadopt.problem` (which calls :func:`parse_fleet`) so that the show's own
``[show]`` schema and the fleet's evolve apart. The schema is :data:`FLEET_TABLE_DOC`.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable

from quadopt.errors import InvalidInput, ProblemFileError

FLEET_TABLE_DOC = '''
Several drones (``task = "show"``)
----------------------------------

    [show]                         # the shared choreography (optional if every drone has its own)
    bpm = 120
    ...

    [fleet]                        # optional
    name = "crew"
    radii = [0.12, 0.12, 0.3]      # safety ellipsoid between any two drones, m (the default:
                                   # Crazyswarm's downwash ellipsoid) ...
    # min_distance = 0.4           # ... or a minimum distance, m (not both)
    takeoff_beats = 4              # take off from rest on the floor (default 0: start hovering)
    landing_beats = 4              # land back at rest on the floor (default 0: end hovering)
    ground = 0.0                   # floor height, m

    [[drones]]
    name = "cf1"
    position = [0, 0, 0]           # formation position, m, added to the shared show
    phase = 0.0                    # rad of each primitive's fundamental (optional)
    offset_beats = 0               # start this many beats late (optional)

    [[drones]]
    name = "cf2"
    takeoff_beats = 2              # per-drone overrides of [fleet]'s take-off, landing, ground
    [drones.show]                  # its own choreography: the [show] schema
    bpm = 120
    ...

Each drone is checked item by item (take-off and landing included) and every pair is certified
to stay outside the safety volume over the whole show. Unknown keys are errors.
'''

_FLEET_KEYS = {"name", "radii", "min_distance", "takeoff_beats", "landing_beats", "ground"}
_DRONE_KEYS = {"name", "position", "phase", "offset_beats", "takeoff_beats", "landing_beats",
               "ground", "show"}


def parse_fleet(fleet_table: Any, drones: Any, shared: Any, source: str, top_yaw: Any = 0.0):
    """Build a :class:`~quadopt.shows.fleet.Fleet` from a show file's tables.

    Parameters
    ----------
    fleet_table : dict or None
        ``[fleet]``.
    drones : list of dict or None
        ``[[drones]]``; None or missing: one drone flying the shared show.
    shared : Choreography or None
        The ``[show]`` choreography, if given.
    source : str
        The file, for messages.
    top_yaw : float
        The file's top-level constant yaw (given to every show that sets none).

    Raises
    ------
    ProblemFileError
        Naming the file and the key path (``drones[2].position``).
    """
    from quadopt.shows.fleet import Fleet

    def fail(path: str, message: str) -> ProblemFileError:
        return ProblemFileError(source, path, message)

    fleet_table = {} if fleet_table is None else fleet_table
    radii = _fleet_radii(fleet_table, fail)
    if drones is None:
        drones = [{"name": "drone"}]
    if not isinstance(drones, list) or not drones:
        raise fail("drones", "expected a non-empty array of tables ([[drones]])")
    defaults = {k: fleet_table[k] for k in ("takeoff_beats", "landing_beats", "ground")
                if k in fleet_table}
    out = [_parse_drone(i, raw, shared, defaults, source, top_yaw, fail) for i, raw in enumerate(drones)]
    try:
        return Fleet(tuple(out), name=str(fleet_table.get("name", "fleet")),
                     **({} if radii is None else {"radii": radii}))
    except (InvalidInput, ValueError, TypeError) as e:
        key = "radii" if "radii" in fleet_table else "min_distance"
        raise fail(f"fleet.{key}" if radii is not None or "radii" in str(e) else "drones", str(e)) from e


def _fleet_radii(fleet_table: Any, fail: Callable[[str, str], ProblemFileError]) -> Any:
    """``[fleet]``'s keys checked; its ``radii`` or ``min_distance`` (None: the default ellipsoid)."""
    if not isinstance(fleet_table, dict):
        raise fail("fleet", f"expected a table, got {type(fleet_table).__name__}")
    bad = sorted(set(fleet_table) - _FLEET_KEYS)
    if bad:
        raise fail(f"fleet.{bad[0]}", f"unknown key (expected one of {', '.join(sorted(_FLEET_KEYS))})")
    if "radii" in fleet_table and "min_distance" in fleet_table:
        raise fail("fleet.min_distance", "give radii or min_distance, not both")
    return fleet_table.get("radii", fleet_table.get("min_distance"))


def _parse_drone(i: int, raw: Any, shared: Any, defaults: dict[str, Any], source: str, top_yaw: Any,
                 fail: Callable[[str, str], ProblemFileError]):
    """``drones[i]`` as a :class:`~quadopt.shows.fleet.Drone`; ``defaults``: ``[fleet]``'s take-off,
    landing and ground."""
    from quadopt.problem._show import load_show
    from quadopt.shows.fleet import Drone

    path = f"drones[{i}]"
    if not isinstance(raw, dict):
        raise fail(path, f"expected a table, got {type(raw).__name__}")
    bad = sorted(set(raw) - _DRONE_KEYS)
    if bad:
        raise fail(f"{path}.{bad[0]}", f"unknown key (expected one of {', '.join(sorted(_DRONE_KEYS))})")
    if "show" in raw:
        chor = load_show(raw["show"], source, f"{path}.show")
    elif shared is not None:
        chor = shared
    else:
        raise fail(f"{path}.show", "missing: a drone flies [show] or its own [drones.show]")
    name = raw.get("name", f"drone{i}")
    if not isinstance(name, str) or not name or any(c in name for c in "/\\ "):
        raise fail(f"{path}.name", f"expected a name without spaces or slashes, got {name!r}")
    kwargs = {**defaults, **{k: raw[k] for k in ("position", "phase", "offset_beats",
                                                 "takeoff_beats", "landing_beats", "ground")
                             if k in raw}}
    for k, v in kwargs.items():
        if isinstance(v, bool) or (k != "position" and not isinstance(v, (int, float))):
            where = f"{path}.{k}" if k in raw else f"fleet.{k}"
            raise fail(where, f"expected a number, got {v!r}")
    try:
        return Drone(name, _with_yaw(chor, top_yaw), **kwargs)
    except InvalidInput as e:
        key = e.field.rsplit(".", 1)[-1]
        where = f"{path}.{key}" if key in raw or key not in defaults else f"fleet.{key}"
        raise fail(where, str(e)) from e


def _with_yaw(chor: Any, top_yaw: Any) -> Any:
    """The file's top-level constant yaw given to a show that sets none."""
    if isinstance(top_yaw, (int, float)) and top_yaw and not chor.yaw:
        return dataclasses.replace(chor, yaw=float(top_yaw))
    return chor
