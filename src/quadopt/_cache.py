"""Where quadopt keeps files it can rebuild: the compiled evaluator and the library's regions.

A bottom-level module (it imports nothing of quadopt), so that the physics layer and the shows
layer share one answer without importing each other.
"""

from __future__ import annotations

import os
from pathlib import Path


def cache_dir() -> Path:
    """``$QUADOPT_CACHE``, else ``$XDG_CACHE_HOME/quadopt``, else ``~/.cache/quadopt``.

    The directory is not created here; writers create it when they first need it.
    """
    env = os.environ.get("QUADOPT_CACHE")
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "quadopt"
