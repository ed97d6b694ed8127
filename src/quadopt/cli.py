"""The quadopt command. Until the command-line issue lands: `quadopt demo` checks Fig. 1."""

from __future__ import annotations

import sys


def main(argv: list[str] | None = None) -> int:
    from . import Vehicle, check, figure1

    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] != ["demo"]:
        print("usage: quadopt demo", file=sys.stderr)
        return 2
    report = check(figure1(), Vehicle.preset("fma2011"))
    print("The Fig. 1 primitive on the Table I vehicle:")
    print(report)
    return 0 if report.feasible else 1
