"""Benchmark: the proven checker (issue 12) beside the checkers before it, in the same run.

Baselines, each the whole package of a commit exported from git (``git archive``) and timed in its
own process on the same machine, physics and compiler:

- ``PRE_PROOF_COMMIT``: the checker before the proof (a grid, Hermite estimates and Newton on the
  four worst cells per bound: no proof);
- ``PARTIAL_PROOF_COMMIT``: the proof of the thrust and rotor-force rows only (the motor-lag
  command rows, the singularity monitors and the envelope sampled and Newton-polished; a heading
  vehicle enclosed in numpy).

Cases: the README's ordinary paths, the issue's reproducer (seven near-equal minima of rotor 1
within 1.4e-8 m/s^2 of f_min), the stock Crazyflie 2.x (heading yaw, 72 ms motor lag) and a show
envelope. A case a baseline cannot run (no motor lag or envelope then) is "n/a". Writes
``benchmarks/results/proof.md``. Run: ``.venv/bin/python benchmarks/bench_proof.py``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tarfile
import tempfile
from io import BytesIO
from pathlib import Path

from _common import machine

PRE_PROOF_COMMIT = "1e66ad0"  # main just before the proof: the same APIs, the old search
PARTIAL_PROOF_COMMIT = "1a70c31"  # main before the merge: thrust and rotor rows proven
REPEATS = 20
ROOT = Path(__file__).resolve().parent.parent

#: Runs in a child process with one version of quadopt on its path; prints one JSON line per case.
CHILD = r"""
import json, math, statistics, sys, time
import numpy as np
import quadopt as q

REPEATS = int(sys.argv[1])
fma = q.Vehicle.preset("fma2011")

def cases():
    rng = np.random.default_rng(3)
    w = 8 / 7
    period = 2 * math.pi / w
    a = np.zeros((10, 3))
    a[6, 0], a[0, 0], a[9, 1] = 0.30513213229178926, 1e-6, 1e-13
    yield "Fig. 1 (N = 3, T = 10 s, feasible)", lambda: (q.figure1(), fma, 0.0, {})
    yield "Fig. 1 sped up to T = 4 s (infeasible)", lambda: (q.figure1().with_omega(2 * np.pi / 4), fma,
                                                             0.0, {})
    yield "random N = 3, T = 2 s", lambda: (
        q.FourierPrimitive(np.pi, [0, 0, 2], 0.08 * rng.normal(size=(3, 3)), 0.08 * rng.normal(size=(3, 3))),
        fma, 0.0, {})
    yield "circle A = 0.5 m, 4 rad/s, Fourier yaw", lambda: (q.circle(0.5, 4.0), fma,
                                                             q.FourierYaw(4.0, 0.1, [0.3], [0.2]), {})
    yield "issue 12 reproducer (N = 10)", lambda: (q.FourierPrimitive(w, [0, 0, 3], a, np.zeros((10, 3)),
                                                                      t0=13 / 60 * period, duration=period),
                                                   fma, 0.0, {})
    yield "crazyflie2 (heading, lag): Fig. 1 at 3 rad/s, 0.12 m", lambda: (
        q.figure1().with_omega(3.0).scaled(0.12), q.Vehicle.preset("crazyflie2"), 0.0, {})
    yield "Fig. 1 with the show envelope (Skybrush defaults, floor)", lambda: (
        q.figure1(), fma, 0.0, {"envelope": q.Envelope.show_defaults(ground=-5.0)})

def median_time(fn):
    fn()
    times = []
    for _ in range(REPEATS):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)

for name, make in cases():
    try:
        p, vehicle, yaw, kw = make()
        r = q.check(p, vehicle, yaw, **kw)
        t = median_time(lambda: q.check(p, vehicle, yaw, **kw))
    except Exception as e:  # a version without motor lag or an envelope
        print(json.dumps({"name": name, "error": f"{type(e).__name__}: {e}"[:80]}))
        continue
    lowers = [getattr(b, "lower", None) for b in r.bounds]
    gap = max((b.margin - b.lower for b in r.bounds if getattr(b, "lower", None) is not None
               and math.isfinite(b.lower)), default=None)
    proven = sum(1 for x in lowers if x is not None and math.isfinite(x))
    env = getattr(r, "envelope", ())
    env_proven = sum(1 for m in env if math.isfinite(getattr(m, "lower", -math.inf)))
    e = getattr(r, "effort", None)
    print(json.dumps({"name": name, "ms": t * 1e3, "margin": r.margin, "feasible": bool(r.feasible),
                      "gap": gap, "proven": f"{proven}/{len(r.bounds)}"
                      + (f" + {env_proven}/{len(env)} env" if env else ""),
                      "effort": None if e is None else [e.samples, e.cells, e.newton_iterations,
                                                        e.enclosure_splits, e.enclosures]}))
"""


def exported(commit: str, into: Path) -> Path | None:
    """The ``src`` folder of a commit, exported into a temporary folder; None when git cannot."""
    try:
        data = subprocess.run(["git", "archive", commit, "src"], cwd=ROOT, capture_output=True,
                              check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return None
    with tarfile.open(fileobj=BytesIO(data)) as tar:
        tar.extractall(into / commit, filter="data")
    return into / commit / "src"


def run(src: Path) -> dict[str, dict]:
    env = dict(os.environ, PYTHONPATH=str(src))
    out = subprocess.run([sys.executable, "-c", CHILD, str(REPEATS)], env=env, capture_output=True,
                         text=True, check=True).stdout
    rows = [json.loads(line) for line in out.splitlines() if line.startswith("{")]
    return {r["name"]: r for r in rows}


def _same_rows(old: dict | None, new: dict) -> bool:
    """A baseline compares only when it ran and checked the same bounds (a version without motor
    lag checks ten where the lagging vehicle has eighteen)."""
    return bool(old) and "error" not in old and old["proven"].split("/")[1].split()[0] == \
        new["proven"].split("/")[1].split()[0]


def cell(r: dict | None) -> str:
    if r is None or "error" in r:
        return "n/a"
    return f"{r['ms']:.2f} ms"


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        now = run(ROOT / "src")
        base = {c: (run(s) if (s := exported(c, Path(tmp))) else {})
                for c in (PRE_PROOF_COMMIT, PARTIAL_PROOF_COMMIT)}
    rows = []
    for name, r in now.items():
        if "error" in r:
            continue
        pre, part = base[PRE_PROOF_COMMIT].get(name), base[PARTIAL_PROOF_COMMIT].get(name)
        pre, part = (x if _same_rows(x, r) else None for x in (pre, part))
        ratio = f"{r['ms'] / pre['ms']:.1f}x" if pre else "n/a"
        ratio_part = f"{r['ms'] / part['ms']:.2f}x" if part else "n/a"
        verdict = "FEASIBLE" if r["feasible"] else "infeasible"
        pre_verdict = ("n/a" if not pre or "error" in pre else
                       f"{pre['margin']:+.3e} ({'FEASIBLE' if pre['feasible'] else 'infeasible'})")
        gap = "n/a" if r["gap"] is None else f"{r['gap']:.1e}"
        rows.append(f"| {name} | {r['ms']:.2f} ms | {cell(pre)} | {ratio} | {cell(part)} | {ratio_part} | "
                    f"{pre_verdict} | {r['margin']:+.3e} ({verdict}); bounds proven {r['proven']}, "
                    f"margin - proven bound <= {gap} | {' / '.join(map(str, r['effort']))} |")
    text = "\n".join([
        "# Proven checker beside the checkers before it (issue 12)", "",
        f"Machine: {machine()}. Medians of {REPEATS} calls per case, each version in its own process, "
        "one run.", "",
        f"Baselines: `check` of commit {PRE_PROOF_COMMIT} (grid + Newton on 4 cells per bound, no proof) "
        f"and of {PARTIAL_PROOF_COMMIT} (thrust and rotor-force rows proven; command rows, monitors and "
        "envelope sampled; heading vehicles enclosed in numpy).", "",
        "| path | proven (now) | no proof | cost ratio | partial proof | ratio to partial | "
        "no-proof verdict | verdict now | effort now: samples / cells / Newton / splits / enclosures |",
        "|---|---:|---:|---:|---:|---:|---|---|---|", *rows, ""])
    out = Path(__file__).parent / "results" / "proof.md"
    out.parent.mkdir(exist_ok=True)
    out.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
