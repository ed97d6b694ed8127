"""The files a command writes: every path validated before any work, every file written atomically.

A command that fails must leave nothing behind (``quadopt check --csv d.csv -o f.xyz`` used to write
``d.csv`` and then fail on the figure's extension), and a file it writes must never be seen half
written. :class:`Outputs` therefore checks each requested path up front (its kind by extension, not
the input file, not a folder or a device, no two outputs on one path), has each file written to a
temporary name in the same folder (a folder of files into a temporary folder beside it), and renames
them all into place only when the command succeeds.
"""

from __future__ import annotations

import os
import shutil
import stat
import tempfile
from pathlib import Path
from typing import Any, Callable

from quadopt.errors import QuadoptError

#: Extensions of each kind of output file (figures: what :func:`quadopt.plot.save_figure` writes);
#: None: any. A folder of files is the kind ``"folder"`` of :meth:`Outputs.path`.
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
        # (temporary file or folder, where it goes, what to say or None for nothing)
        self.staged: list[tuple[Path, Path, str | None]] = []
        self.made: list[Path] = []  # folders made for staged files, removed again if left empty

    def path(self, option: str, value: str | None, kind: str) -> Path | None:
        """The validated output path of ``option`` (None when the option was not given).

        ``kind``: a key of :data:`KINDS`, or ``"folder"`` for a folder of files (made if needed).
        """
        if value is None:
            return None
        p = Path(value)
        allowed = KINDS.get(kind)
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
        if kind == "folder":
            if info is not None and not stat.S_ISDIR(info.st_mode):
                raise OutputError(f"{option} {value}: exists and is not a folder")
            parent = _existing_parent(p / "x")
            if not os.access(parent, os.W_OK | os.X_OK):
                raise OutputError(f"{option} {value}: cannot create files in {parent}")
        else:
            if info is not None and not stat.S_ISREG(info.st_mode):
                raise OutputError(f"{option} {value}: exists and is not a regular file")
            parent = _existing_parent(p)
            if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
                raise OutputError(f"{option} {value}: cannot create a file in {parent}")
        self.claimed[key] = option
        return p

    def write(self, path: Path | None, writer: Callable[[Path], Any], what: str | None = "") -> Any:
        """Stage ``path``: ``writer(tmp)`` writes a temporary file beside it (same extension).

        ``what`` is said after "wrote PATH" on commit; None says nothing (the command reports it).
        """
        if path is None:
            return None
        self._make(path.parent)
        fd, tmp_name = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=f".tmp{path.suffix}",
                                        dir=path.parent)
        os.close(fd)
        tmp = Path(tmp_name)
        self.staged.append((tmp, path, what))
        return writer(tmp)

    def write_folder(self, folder: Path, writer: Callable[[Path], Any], what: str | None = "") -> Any:
        """Stage the files ``writer(tmp)`` writes into a temporary folder ``tmp``; on commit each goes
        into ``folder`` (made if needed) under its own name, replacing a file of that name there."""
        self._make(folder.parent)
        tmp = Path(tempfile.mkdtemp(prefix=f".{folder.name}.", suffix=".tmp", dir=folder.parent))
        self.staged.append((tmp, folder, what))
        return writer(tmp)

    def drop(self, path: Path | None) -> None:
        """Unstage ``path``: the command decided not to write it after all."""
        keep = []
        for entry in self.staged:
            if entry[1] == path:
                _remove(entry[0])
            else:
                keep.append(entry)
        self.staged = keep

    def commit(self) -> None:
        """Move every staged file into place (each rename is atomic) and report it."""
        for tmp, path, what in self.staged:
            if tmp.is_dir():
                path.mkdir(parents=True, exist_ok=True)
                for f in sorted(tmp.iterdir()):
                    os.replace(f, path / f.name)
                    self._said(path / f.name, what)
                tmp.rmdir()
            else:
                os.replace(tmp, path)
                self._said(path, what)
        self.staged = []
        self.made = []

    def discard(self) -> None:
        for tmp, _, _ in self.staged:
            _remove(tmp)
        self.staged = []
        for folder in reversed(self.made):  # deepest first; a folder something else filled stays
            try:
                folder.rmdir()
            except OSError:
                pass
        self.made = []

    def _make(self, folder: Path) -> None:
        missing = []
        while not folder.exists() and folder != folder.parent:
            missing.append(folder)
            folder = folder.parent
        for f in reversed(missing):
            f.mkdir(exist_ok=True)
            self.made.append(f)

    def _said(self, path: Path, what: str | None) -> None:
        if self.note is not None and what is not None:
            self.note(f"wrote {path}{' ' + what if what else ''}")

    def __enter__(self) -> "Outputs":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.discard()  # whatever was not committed (an error, or exit code 2) is removed


def _remove(tmp: Path) -> None:
    if tmp.is_dir():
        shutil.rmtree(tmp, ignore_errors=True)
    else:
        try:
            tmp.unlink()
        except FileNotFoundError:
            pass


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
