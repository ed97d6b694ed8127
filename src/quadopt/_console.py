"""Text output shared by the front ends (:mod:`quadopt.cli` and :mod:`quadopt.demo`): a progress bar
on stderr, a sweep called with it when it takes one, and the coefficients a repair changed.

It sits beside them at the top layer so that neither imports the other's private helpers.
"""

from __future__ import annotations

import inspect
import math
import sys
from typing import Any, Callable

import numpy as np

__all__ = ["call_with_progress", "format_changes", "progress_bar"]


def progress_bar(enabled: bool, label: str) -> Callable[[int, int], None] | None:
    """A text progress bar on stderr, ``progress(done, total)``; None when disabled."""
    if not enabled:
        return None
    width = 28

    def update(done: int, total: int) -> None:
        frac = done / total if total else 1.0
        bar = "#" * int(round(frac * width))
        sys.stderr.write(f"\r{label} [{bar:<{width}}] {done}/{total}")
        if done >= total:
            sys.stderr.write("\n")
        sys.stderr.flush()

    return update


def call_with_progress(fn: Callable[..., Any], *args: Any, progress: Any = None, **kwargs: Any) -> Any:
    """Call a sweep, passing ``progress`` only if it takes one (it is optional in the contract)."""
    if progress is not None and "progress" in inspect.signature(fn).parameters:
        kwargs["progress"] = progress
    return fn(*args, **kwargs)


def format_changes(intent: Any, repaired: Any) -> str:
    """Which coefficients the repair changed, and by how much (m)."""
    lines = []
    if not math.isclose(intent.omega, repaired.omega, rel_tol=1e-12):
        lines.append(f"  omega {intent.omega:.6g} -> {repaired.omega:.6g} rad/s "
                     f"(period {intent.period:.4g} -> {repaired.period:.4g} s)")
    if not np.allclose(intent.a0, repaired.a0, rtol=0, atol=1e-9):
        lines.append(f"  a0 {np.round(intent.a0, 4).tolist()} -> {np.round(repaired.a0, 4).tolist()} m")
    n = max(intent.n_harmonics, repaired.n_harmonics)

    def row(p: Any, name: str, k: int) -> np.ndarray:
        m = getattr(p, name)
        return m[k] if k < m.shape[0] else np.zeros(3)

    for name in ("a", "b"):
        for k in range(n):
            u, v = row(intent, name, k), row(repaired, name, k)
            if not np.allclose(u, v, rtol=0, atol=1e-9):
                lines.append(f"  {name}{k + 1} {np.round(u, 4).tolist()} -> {np.round(v, 4).tolist()} m")
    return "\n".join(lines) if lines else "  (nothing changed)"
