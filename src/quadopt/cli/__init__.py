"""The ``quadopt`` command: check, trace boundaries, map, repair, plot and show problem files.

Exit codes: 0 feasible or done, 1 infeasible, 2 bad input or solver failure; every failure prints a
one-line reason on stderr. ``--json`` prints one JSON document on stdout for scripts.

One private module per command group (``_check``, ``_optimise``: boundary, map, repair; ``_plot``:
plot, demo; ``_show``: show and fleets; ``_library``, ``_tempo``, ``_music``: beats; ``_fly``: fly,
fig7), the shared output helpers in ``_common``, the argparse parser in ``_parser`` and ``main`` (paths
validated, failures turned into one line) in ``_main``. A new command: its module, its
``_add_<group>`` in ``_parser``, and its output options in ``_main._OUTPUT_OPTIONS``.
"""

from quadopt.cli._check import cmd_check
from quadopt.cli._common import (
    EXIT_ERROR,
    EXIT_INFEASIBLE,
    EXIT_OK,
    format_report_table,
    load_problem_vehicle,
)
from quadopt.cli._fly import cmd_fig7, cmd_fly, format_flight_table
from quadopt.cli._library import cmd_library
from quadopt.cli._main import main
from quadopt.cli._music import cmd_beats
from quadopt.cli._optimise import (
    MAP_GLYPHS,
    cmd_boundary,
    cmd_map,
    cmd_repair,
    format_boundary_table,
    format_map,
)
from quadopt.cli._parser import build_parser
from quadopt.cli._plot import cmd_demo, cmd_plot, make_figure
from quadopt.cli._show import cmd_show
from quadopt.cli._tempo import cmd_tempo

__all__ = ["EXIT_ERROR", "EXIT_INFEASIBLE", "EXIT_OK", "MAP_GLYPHS", "build_parser", "cmd_beats",
           "cmd_boundary", "cmd_check", "cmd_demo", "cmd_fig7", "cmd_fly", "cmd_library", "cmd_map",
           "cmd_plot", "cmd_repair", "cmd_show", "cmd_tempo", "format_boundary_table",
           "format_flight_table", "format_map", "format_report_table", "load_problem_vehicle",
           "main", "make_figure"]
