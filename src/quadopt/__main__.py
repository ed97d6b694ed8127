"""`python -m quadopt`: the command line (see quadopt.cli)."""

from quadopt.cli import main

raise SystemExit(main())
