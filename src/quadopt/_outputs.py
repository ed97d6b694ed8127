"""The files a command writes: every path validated before any work, every file written atomically.

A command that fails must leave nothing behind (``quadopt check --csv d.csv -o f.xyz`` used to write
``d.csv`` and then fail on the figure's extension), and a file it writes must never be seen half
written. :class:`Outputs` therefore checks each requested path up front (its kind by extension, not
the input file, not a folder or a device, no two outputs on one path), has each file written to a
temporary name in the same folder, and renames them all into place only when the command succeeds.
"""

from __future__ import annotations

import os
import stat
import tempfile
from pathlib import Path
from typing import Any, Callable

from quadopt.errors import QuadoptError

#: Extensions of each kind of output (figures: what :func:`quadopt.plot.save_figure` writes).
KINDS = {"figure": (".png", ".svg", ".pdf"), "toml": (".toml",), "csv": None}


class OutputError(QuadoptError, ValueError):
    """An output path that cannot be written as asked; the message names the option and the path."""


class Outputs:
    """Validate output paths, stage the files, and commit them all at once.

    Parameters
    ----------
    inputs : iterable of str
        Files the command reads: no output may overwrite one of them.
    note : callable, optional
        Called with ``"wrote PATH"`` for each file once it is in place.
    """

    def __init__(self, inputs: Any = (), note: Callable[[str], None] | None = None):
        self.inputs = [Path(p) for p in inputs if p]
        self.note = note
        self.claimed: dict[Path, str] = {}
        self.staged: list[tuple[Path, Path, str]] = []

    def path(self, option: str, value: str | None, kind: str) -> Path | None:
        """The validated output path of ``option`` (None when the option was not given)."""
        if value is None:
            return None
        p = Path(value)
        allowed = KINDS[kind]
        if allowed is not None and p.suffix.lower() not in allowed:
            raise OutputError(f"{option} {value}: expected a file name ending in {', '.join(allowed)}"
                              + (" (the repair is written as a problem file)" if kind == "toml" else ""))
        for src in self.inputs:
            if _same(p, src):
                raise OutputError(f"{option} {value}: this is the input file; write to another name")
        key = p.resolve()
        if key in self.claimed:
            raise OutputError(f"{option} {value}: the same file as {self.claimed[key]}")
        try:
            info = p.stat()
        except FileNotFoundError:
            info = None
        except OSError as e:
            raise OutputError(f"{option} {value}: cannot write there ({e.strerror or e})") from e
        if info is not None and not stat.S_ISREG(info.st_mode):
            raise OutputError(f"{option} {value}: exists and is not a regular file")
        parent = _existing_parent(p)
        if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
            raise OutputError(f"{option} {value}: cannot create a file in {parent}")
        self.claimed[key] = option
        return p

    def write(self, path: Path | None, writer: Callable[[Path], Any], what: str = "") -> Any:
        """Stage ``path``: ``writer(tmp)`` writes a temporary file beside it (same extension)."""
        if path is None:
            return None
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp_name = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=f".tmp{path.suffix}",
                                        dir=path.parent)
        os.close(fd)
        tmp = Path(tmp_name)
        self.staged.append((tmp, path, what))
        return writer(tmp)

    def commit(self) -> None:
        """Move every staged file into place (each rename is atomic) and report it."""
        for tmp, path, what in self.staged:
            os.replace(tmp, path)
            if self.note is not None:
                self.note(f"wrote {path}{' ' + what if what else ''}")
        self.staged = []

    def discard(self) -> None:
        for tmp, _, _ in self.staged:
            try:
                tmp.unlink()
            except FileNotFoundError:
                pass
        self.staged = []

    def __enter__(self) -> "Outputs":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.discard()  # whatever was not committed (an error, or exit code 2) is removed


def _same(a: Path, b: Path) -> bool:
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return a.resolve() == b.resolve()


def _existing_parent(p: Path) -> Path:
    parent = p.resolve().parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    return parent
