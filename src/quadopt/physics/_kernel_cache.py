"""The compiled evaluator's cache: build once, verify before every use, rebuild what is damaged.

A shared library is only as good as the file on disk. A truncated ``.so`` killed every later run
with SIGBUS (the loader maps pages that are not there), one without quadopt's symbols raised
AttributeError on every run, an empty or garbage one made every run fall back to numpy silently,
a compiler that never returned hung quadopt, and a process killed mid-compile left its temporary
folder behind. Here:

- the file name carries the SHA-256 of the library's own bytes (``quadopt_rb_<source>_<bytes>.so``),
  written by one atomic rename, and the bytes are hashed again before ``dlopen``: a damaged file
  is never mapped;
- after loading, every expected symbol must exist and a known answer must come out (the caller's
  ``known_answer``), else the file is removed and rebuilt;
- the compiler runs in its own process group with a time limit (:data:`COMPILE_TIMEOUT_S`,
  ``$QUADOPT_CC_TIMEOUT``) and is killed with its children when it overruns;
- build folders are named after the building process, and a folder whose process is gone is
  removed by the next build.
"""

from __future__ import annotations

import ctypes
import hashlib
import logging
import os
import shutil
import signal
import subprocess
import tempfile
from pathlib import Path
from typing import Callable, Sequence

log = logging.getLogger("quadopt.physics._kernel")

#: Seconds the C compiler may take (a normal build takes 2-10 s on the reference machine).
COMPILE_TIMEOUT_S = 120.0
_BUILD_PREFIX = "quadopt-build-"


class KernelUnavailable(Exception):
    """Why the compiled evaluator cannot be used (the caller falls back to numpy and says so once)."""


def _digest(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()[:16]


def _timeout() -> float:
    text = os.environ.get("QUADOPT_CC_TIMEOUT")
    if text is None:
        return COMPILE_TIMEOUT_S
    try:
        value = float(text)
    except ValueError:
        return COMPILE_TIMEOUT_S
    return value if value > 0 else COMPILE_TIMEOUT_S


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process: alive
        return True
    return True


def clean_stale_builds(cache: Path) -> list[Path]:
    """Remove build folders whose building process no longer exists; returns what was removed."""
    removed = []
    for d in cache.glob(_BUILD_PREFIX + "*"):
        try:
            pid = int(d.name[len(_BUILD_PREFIX):].split("-", 1)[0])
        except ValueError:
            continue
        if pid != os.getpid() and not _alive(pid) and d.is_dir():
            shutil.rmtree(d, ignore_errors=True)
            removed.append(d)
    return removed


def cpu_identity() -> str:
    """What a library built with ``-march=native`` is specialised to: the CPU's model and feature
    flags (Linux ``/proc/cpuinfo``), else the platform's name. Part of the cache key, so that a
    cache shared by machines of different CPUs never loads a library with instructions one lacks."""
    try:
        text = Path("/proc/cpuinfo").read_text(encoding="utf-8", errors="replace")
        keep = [ln for ln in text.splitlines() if ln.split(":")[0].strip() in ("model name", "flags")]
        return "\n".join(dict.fromkeys(keep))
    except OSError:
        import platform

        return platform.platform() + platform.processor()


_NATIVE: dict[str, list[str]] = {}


def native_flags(cc: str, cache: Path | None = None) -> list[str]:
    """``["-march=native"]`` when the compiler takes it and ``QUADOPT_NATIVE`` is not 0, else
    ``[]``: the vectorised kernels then use the CPU's widest vectors. The compiler is asked once
    (about 10 ms); the answer is kept per process and, keyed by the compiler's path and
    modification time, as a small file in ``cache``, so that a new process does not ask again."""
    if os.environ.get("QUADOPT_NATIVE", "1").strip() == "0":
        return []
    if cc in _NATIVE:
        return _NATIVE[cc]
    marker = None
    if cache is not None:
        path = shutil.which(cc) or cc
        try:
            stamp = f"{os.path.realpath(path)}\0{os.stat(path).st_mtime_ns}"
        except OSError:
            stamp = path
        marker = cache / f"cc_native_{hashlib.sha256(stamp.encode()).hexdigest()[:16]}"
        try:
            text = marker.read_text(encoding="utf-8").strip()
            if text in ("0", "1"):
                _NATIVE[cc] = ["-march=native"] if text == "1" else []
                return _NATIVE[cc]
        except (OSError, UnicodeDecodeError):
            pass
    try:
        # the compiler's own time limit and process group, as for a build: a compiler that never
        # returns is stopped with its children (a shell script's too) after QUADOPT_CC_TIMEOUT
        proc = subprocess.Popen([cc, "-march=native", "-E", "-x", "c", "-"], stdin=subprocess.DEVNULL,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                start_new_session=True)
        try:
            _NATIVE[cc] = ["-march=native"] if proc.wait(timeout=_timeout()) == 0 else []
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
            _NATIVE[cc] = []
    except (OSError, subprocess.SubprocessError):
        _NATIVE[cc] = []
    if marker is not None:
        try:
            cache.mkdir(parents=True, exist_ok=True)  # type: ignore[union-attr]
            tmp = marker.with_name(f"{marker.name}.{os.getpid()}.tmp")
            tmp.write_text("1" if _NATIVE[cc] else "0", encoding="utf-8")
            os.replace(tmp, marker)  # atomic: a reader sees the whole answer or none
        except OSError:
            pass
    return _NATIVE[cc]


def _compile(cc: str, src: str, workdir: Path, optimise: str = "-O2", flags: Sequence[str] = ()) -> Path:
    c_file = workdir / "rb.c"
    c_file.write_text(src)
    out = workdir / "rb.so"
    cmd = [cc, optimise, *flags, "-shared", "-fPIC", "-fno-math-errno", str(c_file), "-o", str(out), "-lm"]
    limit = _timeout()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)  # its own group: the children die with it
    try:
        _, err = proc.communicate(timeout=limit)
    except subprocess.TimeoutExpired as e:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        raise KernelUnavailable(f"the C compiler {cc} did not finish within {limit:g} s "
                                f"(QUADOPT_CC_TIMEOUT)") from e
    if proc.returncode != 0:
        raise KernelUnavailable(f"compiling the evaluator failed: {' '.join(err.split())[:300]}")
    return out


def _load(path: Path, symbols: Sequence[str], known_answer: Callable[[ctypes.CDLL], bool]) -> ctypes.CDLL:
    """dlopen ``path`` (its bytes already verified) and check its symbols and its known answer."""
    try:
        lib = ctypes.CDLL(str(path))
    except OSError as e:
        raise KernelUnavailable(f"{path.name} does not load ({e})") from e
    missing = [s for s in symbols if not hasattr(lib, s)]
    if missing:
        raise KernelUnavailable(f"{path.name} lacks the symbol {missing[0]}")
    if not known_answer(lib):
        raise KernelUnavailable(f"{path.name} gives a wrong answer on its known case")
    return lib


def cached_source(cache: Path, stem: str, recipe: Sequence[str], make: Callable[[], str]) -> str:
    """The C source named by ``recipe`` (the text of everything it is generated from), read from
    ``cache`` when it was written before, else ``make()``-d now and kept there.

    Generating a kernel's source means tracing the physics with CasADi (tens of ms); only its hash
    names the library. Keyed by what the source is made of, a new process reads the file instead.
    The file name carries the SHA-256 of the text too: a truncated or overwritten file is removed
    and the source generated again. A file that cannot be read or written is no error either.
    """
    key = hashlib.sha256("\0".join(recipe).encode()).hexdigest()[:16]
    for path in sorted(cache.glob(f"{stem}_{key}_*.c")) if cache.is_dir() else ():
        try:
            text = path.read_text(encoding="utf-8")
            if hashlib.sha256(text.encode()).hexdigest()[:16] == path.stem[len(f"{stem}_{key}_"):]:
                return text
        except (OSError, UnicodeDecodeError):
            pass
        log.warning("quadopt: the cached kernel source %s is damaged; generating it again", path)
        path.unlink(missing_ok=True)
    src = make()
    try:
        cache.mkdir(parents=True, exist_ok=True)
        path = cache / f"{stem}_{key}_{hashlib.sha256(src.encode()).hexdigest()[:16]}.c"
        tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
        tmp.write_text(src, encoding="utf-8")
        os.replace(tmp, path)  # atomic: a reader sees the whole file or none
    except OSError as e:
        log.debug("quadopt: the kernel source is not cached (%s)", e)
    return src


def _cached(cache: Path, key: str, stem: str = "quadopt_rb") -> list[Path]:
    return sorted(cache.glob(f"{stem}_{key}*.so"))


def compiled_library(src: str, cc: str, cache: Path, symbols: Sequence[str],
                     known_answer: Callable[[ctypes.CDLL], bool], stem: str = "quadopt_rb",
                     flags: Sequence[str] = ()) -> ctypes.CDLL:
    """The verified shared library compiled from ``src`` with ``cc``, from the cache or built now.

    Raises
    ------
    KernelUnavailable
        The compiler failed, timed out, or built a library that fails its checks.
    """
    extra = (" ".join(flags) + "\n" + cpu_identity()) if "-march=native" in flags else " ".join(flags)
    key = hashlib.sha256((src + cc + extra).encode()).hexdigest()[:16]
    if cache.is_dir():
        for path in _cached(cache, key, stem):
            want = path.stem[len(f"{stem}_{key}_"):]
            try:
                if path.stat().st_size > 0 and want and _digest(path) == want:
                    return _load(path, symbols, known_answer)
                reason = "its bytes do not match the checksum in its name (truncated or overwritten)"
            except (OSError, KernelUnavailable) as e:
                reason = str(e)
            log.warning("quadopt: the cached evaluator %s is damaged (%s); rebuilding it", path, reason)
            path.unlink(missing_ok=True)
    cache.mkdir(parents=True, exist_ok=True)
    clean_stale_builds(cache)
    workdir = Path(tempfile.mkdtemp(prefix=f"{_BUILD_PREFIX}{os.getpid()}-", dir=cache))
    try:
        built = _compile(cc, src, workdir, flags=flags)
        final = cache / f"{stem}_{key}_{_digest(built)}.so"
        lib = _load(built, symbols, known_answer)  # verified before anyone else can see it
        os.replace(built, final)  # atomic: concurrent builders agree, readers see whole files
        return lib
    finally:
        shutil.rmtree(workdir, ignore_errors=True)
