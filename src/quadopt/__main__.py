"""`python -m quadopt`: the command line (see quadopt.cli)."""

from .cli import main

raise SystemExit(main())
