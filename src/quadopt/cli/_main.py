"""``main``: parse, validate every output path, run the command, turn every failure into one line."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

from quadopt.cli._common import EXIT_ERROR, EXIT_OK, Fail, note, one_line
from quadopt.cli._parser import build_parser
from quadopt.errors import InvalidInput, QuadoptError, SolverFailed


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit code (0 feasible/done, 1 infeasible, 2 error)."""
    parser = build_parser()
    try:
        args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    except SystemExit as e:  # argparse has printed the usage and its one-line reason
        return int(e.code) if isinstance(e.code, int) else EXIT_ERROR
    from quadopt._outputs import Outputs

    with Outputs([getattr(args, a, None) for a in ("file", "song")],
                 note=lambda text: note(args, text)) as out:
        code = _run(args, out)
        if code != EXIT_ERROR:  # a command that fails leaves no file behind
            out.commit()
        return code


#: The output options of each command: (attribute, option, kind of file); validated before any work.
_OUTPUT_OPTIONS = {
    "check": (("csv", "--csv", "csv"), ("output", "-o", "figure")),
    "boundary": (("csv", "--csv", "csv"), ("output", "-o", "figure")),
    "map": (("csv", "--csv", "csv"), ("output", "-o", "figure")),
    "repair": (("output", "-o", "toml"), ("figure", "--figure", "figure")),
    "plot": (("output", "-o", "figure"),),
    "show": (("csv", "--csv", "csv"),),  # -o is a Crazyflie file or, for a fleet, a folder
    "beats": (("output", "-o", "figure"),),
    "fly": (("output", "-o", "figure"),),
    "fig7": (("output", "-o", "figure"),),
    "demo": (("output", "-o", "folder"),),
}


def _run(args: argparse.Namespace, out: Any) -> int:
    """Validate the output paths, run the command, and turn every failure into one line on stderr."""
    try:
        if args.command == "plot" and args.output is None:
            args.output = f"{Path(args.file).stem}.png"
        for attr, option, kind in _OUTPUT_OPTIONS.get(args.command, ()):
            setattr(args, attr, out.path(option, getattr(args, attr, None), kind))
        args.out = out
        return args.func(args)
    except Fail as e:
        print(f"quadopt: error: {e}", file=sys.stderr)
    except SolverFailed as e:
        print(f"quadopt: solver failed: {one_line(e)}", file=sys.stderr)
    except QuadoptError as e:
        # a library error met while running a file names the file too (a file error already does)
        where = getattr(args, "file", None)
        named = where and isinstance(e, InvalidInput) and not str(e).startswith(where)
        prefix = f"{where}: " if named else ""
        print(f"quadopt: error: {prefix}{one_line(e)}", file=sys.stderr)
    except BrokenPipeError:  # `quadopt ... | head`: the reader has gone, nothing to report
        try:
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except (OSError, ValueError):  # stdout is not a real file (captured in tests)
            pass
        return EXIT_OK
    except OSError as e:
        print(f"quadopt: error: {e.filename or ''}: {e.strerror or e}", file=sys.stderr)
    except (RecursionError, MemoryError) as e:
        print(f"quadopt: error: {getattr(args, 'file', '') or args.command}: the input is too large or "
              f"too deeply nested ({type(e).__name__})", file=sys.stderr)
    except Exception as e:  # a bug: still one line and exit 2, with the traceback on request
        if os.environ.get("QUADOPT_DEBUG"):
            raise
        print(f"quadopt: internal error in `quadopt {args.command}` on {getattr(args, 'file', '') or '-'}"
              f": {type(e).__name__}: {one_line(e)[:300]} (please report it; QUADOPT_DEBUG=1 shows the "
              f"traceback)", file=sys.stderr)
    return EXIT_ERROR

