"""What the benchmarks share: the machine they ran on, and the median time of a call."""

from __future__ import annotations

import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Callable


def machine() -> str:
    """``nproc N, <CPU model>, Python X.Y.Z (platform)``."""
    cpu = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"nproc {os.cpu_count()}, {cpu}, Python {platform.python_version()} ({sys.platform})"


def median_time(fn: Callable[[], Any], repeats: int) -> float:
    """The median wall time of ``fn()`` over ``repeats`` calls, s, after one call that warms its
    caches (compiled kernels, solvers)."""
    fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)
def process_env(src: Path | str) -> dict[str, str]:
    """The environment of a timed whole process with ``src`` first on the path: as a user's
    install runs it, with its bytecode cached (``PYTHONDONTWRITEBYTECODE``, set in some sessions,
    would make every process compile quadopt's modules again, ~0.17 s here), kept in a temporary
    directory so that the source tree stays clean; no display for matplotlib."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env["PYTHONPATH"] = str(src)
    env["MPLBACKEND"] = "Agg"
    env["PYTHONPYCACHEPREFIX"] = str(Path(tempfile.gettempdir()) / "quadopt-bench-pyc")
    return env
