"""The compiled evaluator's cache survives damage (issue 12): every case runs in a fresh process
with its own cache folder, as a user's next run would meet it."""

from __future__ import annotations

import os
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).parent.parent
#: A build takes a few seconds; a hang (a compiler that never returns) is what this guards against.
TIMEOUT_S = 240
CC = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")

#: Check a primitive, print whether the compiled evaluator was used and the verdict's margin.
PROBE = """
import quadopt as q
from quadopt.physics import _kernel
r = q.check(q.figure1(), "fma2011"); r2 = q.check(q.circle(0.5, 2.0), "fma2011")
print("compiled" if _kernel.kernel(3) is not None else "numpy", repr(r.margin))
"""


def probe(cache: Path, **env: str) -> subprocess.CompletedProcess:
    full = dict(os.environ, QUADOPT_CACHE=str(cache), PYTHONPATH=str(ROOT / "src"), **env)
    full.pop("QUADOPT_BACKEND", None)
    return subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, env=full,
                          timeout=TIMEOUT_S)


def libraries(cache: Path) -> list[Path]:
    return sorted(cache.glob("quadopt_rb_*.so"))


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> tuple[Path, str]:
    """A cache with a good library, and the reference margin it gives."""
    assert CC is not None, "no C compiler (cc, gcc or $CC): the compiled evaluator cannot be tested"
    cache = tmp_path_factory.mktemp("cache")
    r = probe(cache)
    assert r.returncode == 0 and r.stdout.startswith("compiled"), r.stderr
    assert len(libraries(cache)) == 1
    return cache, r.stdout.split()[1]


def fresh(built, tmp_path: Path) -> tuple[Path, Path, str]:
    cache = tmp_path / "cache"
    shutil.copytree(built[0], cache)
    return cache, libraries(cache)[0], built[1]


def assert_rebuilt(cache: Path, margin: str, r: subprocess.CompletedProcess) -> None:
    assert r.returncode == 0, r.stderr  # not SIGBUS (-7), not AttributeError
    assert r.stdout.split() == ["compiled", margin], (r.stdout, r.stderr)
    assert r.stderr.count("is damaged") == 1, r.stderr
    assert len(libraries(cache)) == 1
    assert probe(cache).stderr == ""  # the rebuilt file is trusted silently next time


@pytest.mark.parametrize("damage", ["truncate", "empty", "garbage", "flip"])
def test_a_damaged_cached_library_is_rebuilt_not_mapped(built, tmp_path, damage):
    cache, lib, margin = fresh(built, tmp_path)
    data = lib.read_bytes()
    lib.chmod(lib.stat().st_mode | stat.S_IWUSR)
    new = {"truncate": data[: len(data) // 3], "empty": b"", "garbage": os.urandom(len(data)),
           "flip": data[:-100] + bytes(b ^ 0xFF for b in data[-100:])}[damage]
    lib.write_bytes(new)
    assert_rebuilt(cache, margin, probe(cache))


def test_a_library_without_quadopts_symbols_is_rebuilt(built, tmp_path):
    """Even with a checksum that matches its bytes (a foreign library under the right name)."""
    cache, lib, margin = fresh(built, tmp_path)
    src = tmp_path / "other.c"
    src.write_text("int something_else(void) { return 1; }\n")
    other = tmp_path / "other.so"
    subprocess.run([CC, "-shared", "-fPIC", str(src), "-o", str(other)], check=True, timeout=TIMEOUT_S)
    from quadopt.physics._kernel_cache import _digest

    key = lib.stem.split("_")[2]
    lib.unlink()
    shutil.copy(other, cache / f"quadopt_rb_{key}_{_digest(other)}.so")
    assert_rebuilt(cache, margin, probe(cache))


def test_a_compiler_that_never_returns_is_stopped_and_numpy_is_used_said_once(tmp_path):
    hang = tmp_path / "cc"
    hang.write_text("#!/bin/sh\nsleep 1000\n")
    hang.chmod(0o755)
    r = probe(tmp_path / "cache", CC=str(hang), QUADOPT_CC_TIMEOUT="2")
    assert r.returncode == 0 and r.stdout.startswith("numpy"), r.stderr
    assert r.stderr.count("QUADOPT_CC_TIMEOUT") == 1, r.stderr  # two checks, one message
    assert not list((tmp_path / "cache").glob("quadopt-build-*"))  # its folder is gone too


def test_a_failing_compiler_says_once_that_numpy_is_used(tmp_path):
    r = probe(tmp_path / "cache", CC=shutil.which("false") or "/bin/false")
    assert r.returncode == 0 and r.stdout.startswith("numpy"), r.stderr
    assert r.stderr.count("uses numpy") == 1, r.stderr


def test_the_folder_of_a_killed_build_is_removed_by_the_next(built, tmp_path):
    cache, lib, margin = fresh(built, tmp_path)
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()  # a pid that has exited
    stale = cache / f"quadopt-build-{dead.pid}-abc"
    stale.mkdir()
    (stale / "rb.c").write_text("/* half written */")
    lib.unlink()  # forces a build
    r = probe(cache)
    assert r.returncode == 0 and r.stdout.split() == ["compiled", margin], r.stderr
    assert not stale.exists()
    assert not list(cache.glob("quadopt-build-*"))


#: The probe with the source generator disabled: only a cached source can give the evaluator.
PROBE_NO_TRACE = """
from quadopt.physics import _kernel
def traced(orders):
    raise AssertionError("the evaluator's source was traced again")
_kernel._source = traced
""" + PROBE


def probe_no_trace(cache: Path) -> subprocess.CompletedProcess:
    full = dict(os.environ, QUADOPT_CACHE=str(cache), PYTHONPATH=str(ROOT / "src"))
    full.pop("QUADOPT_BACKEND", None)
    return subprocess.run([sys.executable, "-c", PROBE_NO_TRACE], capture_output=True, text=True,
                          env=full, timeout=TIMEOUT_S)


def test_a_new_process_reads_the_cached_source_instead_of_tracing_the_physics(built, tmp_path):
    cache, _, margin = fresh(built, tmp_path)
    assert len(list(cache.glob("quadopt_rb_*.c"))) == 1
    r = probe_no_trace(cache)
    assert r.returncode == 0 and r.stdout.split() == ["compiled", margin], (r.stdout, r.stderr)


@pytest.mark.parametrize("damage", ["truncate", "garbage"])
def test_a_damaged_cached_source_is_generated_again(built, tmp_path, damage):
    cache, _, margin = fresh(built, tmp_path)
    (src,) = cache.glob("quadopt_rb_*.c")
    text = src.read_text()
    src.write_text(text[: len(text) // 2] if damage == "truncate" else "int x = ;\n" + text)
    first = probe_no_trace(cache)  # the damaged file is not compiled and trusted: tracing is needed
    assert first.returncode != 0 and "traced again" in first.stderr, first.stderr
    assert first.stderr.count("is damaged") == 1, first.stderr
    r = probe(cache)
    assert r.returncode == 0 and r.stdout.split() == ["compiled", margin], (r.stdout, r.stderr)
    assert len(list(cache.glob("quadopt_rb_*.c"))) == 1
    assert probe_no_trace(cache).returncode == 0  # the source written again is read next time


def test_native_flags_ask_the_compiler_once_and_remember_a_no(tmp_path, monkeypatch):
    """-march=native only where the compiler takes it; the answer is kept in the cache, so a new
    process does not run the compiler again (the probe costs ~10 ms of every process start)."""
    from quadopt.physics import _kernel_cache as kc

    calls = tmp_path / "calls"
    cc = tmp_path / "cc"
    cc.write_text(f"#!/bin/sh\necho x >> {calls}\nexit 1\n")
    cc.chmod(0o755)
    monkeypatch.setattr(kc, "_NATIVE", {})
    assert kc.native_flags(str(cc), tmp_path / "cache") == []
    assert [p.read_text() for p in (tmp_path / "cache").glob("cc_native_*")] == ["0"]
    monkeypatch.setattr(kc, "_NATIVE", {})  # as a new process
    assert kc.native_flags(str(cc), tmp_path / "cache") == []
    assert calls.read_text().count("x") == 1
    monkeypatch.setenv("QUADOPT_NATIVE", "0")
    monkeypatch.setattr(kc, "_NATIVE", {})
    assert kc.native_flags("cc", tmp_path / "cache") == []
