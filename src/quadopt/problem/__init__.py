"""Problem files: a vehicle, a primitive, a yaw and a task, in TOML (the schema: docs/problem-files.md).

A problem file is read with the standard library's :mod:`tomllib` and validated strictly: an unknown
key, a wrong type or a missing field raises :class:`~quadopt.errors.ProblemFileError` naming the
file, the key path (``primitive.a[2]``) and what was expected. :func:`problem_to_toml` writes a file
that :func:`load_problem` reads back (``quadopt repair -o`` uses it).

The parsers of the pieces (:func:`parse_vehicle`, :func:`parse_primitive`, :func:`parse_yaw`,
:func:`parse_grid`, :func:`load_show` for the ``[show]`` table) are public so that other readers
report errors the same way. Private modules: ``_reader`` (typed access with key paths), ``_parts``
(the pieces), ``_show`` (the ``[show]`` table), ``_problem`` (the file as a whole), ``_writer``.
"""

from quadopt.problem._parts import (
    BUILDERS,
    MAX_GRID,
    REPAIR_FIXABLE,
    REPAIR_WEIGHTS,
    parse_grid,
    parse_primitive,
    parse_vehicle,
    parse_yaw,
)
from quadopt.problem._problem import (
    TASKS,
    BoundaryOptions,
    CheckOptions,
    MapOptions,
    Problem,
    RepairOptions,
    load_problem,
    loads_problem,
    parse_problem,
)
from quadopt.problem._show import load_show
from quadopt.problem._writer import (
    dump_toml,
    primitive_to_table,
    problem_to_toml,
    vehicle_to_table,
    yaw_to_table,
)

__all__ = [
    "BUILDERS", "MAX_GRID", "REPAIR_FIXABLE", "REPAIR_WEIGHTS", "TASKS", "BoundaryOptions", "CheckOptions",
    "MapOptions", "Problem", "RepairOptions", "dump_toml", "load_problem", "load_show", "loads_problem",
    "parse_grid", "parse_primitive", "parse_problem", "parse_vehicle", "parse_yaw", "primitive_to_table",
    "problem_to_toml", "vehicle_to_table", "yaw_to_table",
]
