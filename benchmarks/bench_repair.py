"""Benchmark: repair of N = 3 intents, beside its old path (behind settings) and scipy.optimize SLSQP.

Ours: :func:`quadopt.repair` (tempo fixed): Clarabel thrust projection, an SQP (IPOPT as its
fallback) on the rotor limits refined with the checker's worst times, certified by the checker.
Beside it in the same run: the old path behind settings (IPOPT alone, the checker on every
refinement, the full polish: ``IPOPT_ONLY``). Baseline: SLSQP on the
same objective (Parseval) and the same sampled constraints (eqs. 12-13 at the repair's base sample
phases through the one copy of the physics, with exact CasADi Jacobians), from the intent. Both
answers are judged by :func:`quadopt.check` over the whole interval.

Writes ``benchmarks/results/repair.md``. Run: ``.venv/bin/python benchmarks/bench_repair.py``.
"""

from __future__ import annotations

import math
import statistics
import time
from pathlib import Path

import numpy as np
from _common import machine
from scipy.optimize import minimize

import quadopt as q
from quadopt.optimisation._coefficients import _base_phases
from quadopt.optimisation._constraints import sampled_limits
from quadopt.optimisation._repair import parseval_distance, repair
from quadopt.trajectories.fourier import as_yaw

REPEATS = 5  # timed runs per intent (after one warm-up run that builds and caches the solvers)
SLSQP_OPTIONS = {"maxiter": 500, "ftol": 1e-10}
VEHICLE = q.Vehicle.preset("fma2011")
#: The path at the session's start (817f7fe) behind settings: IPOPT alone, the checker on every
#: refinement, the polish to the width of its bracket.
IPOPT_ONLY = q.RepairSettings(rotor_solvers=("ipopt",), screen_refinements=False, polish_margin=0.0)


def intents() -> dict[str, q.FourierPrimitive]:
    out = {"Fig. 1 at T = 4 s": q.figure1().with_omega(2 * math.pi / 4),
           "Fig. 1 at T = 3 s": q.figure1().with_omega(2 * math.pi / 3)}
    rng = np.random.default_rng(2011)
    for i in range(6):
        shape = q.FourierPrimitive(2.0, [0, 0, 2.0], rng.normal(size=(3, 3)), rng.normal(size=(3, 3)))
        from quadopt.optimisation import max_amplitude

        out[f"random N = 3 #{i + 1} (2 x max amplitude)"] = shape.scaled(2 * max_amplitude(shape, VEHICLE))
    return out


def slsqp(intent: q.FourierPrimitive):
    """SLSQP on the repair's sampled problem: same phases, same limits, exact Jacobians."""
    import casadi as ca

    n = intent.n_harmonics
    phases = _base_phases(intent, as_yaw(0.0), omega_free=False)
    coef = ca.MX.sym("c", 2 * n, 3)
    lim = sampled_limits(VEHICLE, coef, intent.omega, phases, n, 0.0)
    g, lbg, ubg = lim.rows(VEHICLE, "motors")
    x = ca.vec(coef)
    fun = ca.Function("g", [x], [g, ca.jacobian(g, x)])
    c0 = np.vstack([intent.a, intent.b]).T.ravel()

    def cons(z):
        gv = np.asarray(fun(z)[0]).ravel()
        return np.concatenate([gv - lbg, ubg - gv])

    def cons_jac(z):
        jv = np.asarray(fun(z)[1])
        return np.vstack([jv, -jv])

    start = time.perf_counter()
    res = minimize(lambda z: 0.25 * np.sum((z - c0) ** 2), c0, jac=lambda z: 0.5 * (z - c0),
                   method="SLSQP", constraints=[{"type": "ineq", "fun": cons, "jac": cons_jac}],
                   options=SLSQP_OPTIONS)
    elapsed = time.perf_counter() - start
    c = res.x.reshape(3, 2 * n).T
    prim = q.FourierPrimitive(intent.omega, intent.a0, c[:n], c[n:])
    return elapsed, prim, res.success



def main() -> None:
    rows = []
    ours_all, base_all = [], []
    ipopt_all = []
    for name, intent in intents().items():
        paths = {"ours": q.RepairSettings(), "ipopt": IPOPT_ONLY}
        first, times, res = {}, {k: [] for k in paths}, {}
        for key, cfg in paths.items():
            t = time.perf_counter()
            repair(intent, VEHICLE, settings=cfg)
            first[key] = time.perf_counter() - t
        for _ in range(REPEATS):  # alternating, so that the machine's load falls on both alike
            for key, cfg in paths.items():
                t = time.perf_counter()
                res[key] = repair(intent, VEHICLE, settings=cfg)
                times[key].append(time.perf_counter() - t)
        ours, ipo = statistics.median(times["ours"]), statistics.median(times["ipopt"])
        ours_all.append(ours)
        ipopt_all.append(ipo)
        s_times = []
        for _ in range(REPEATS):
            st, s_prim, s_ok = slsqp(intent)
            s_times.append(st)
        base = statistics.median(s_times)
        base_all.append(base)
        s_rep = q.check(s_prim, VEHICLE)

        def judged(r) -> str:
            return f"{'yes' if q.check(r.primitive, VEHICLE).feasible else 'NO'} ({r.status})"

        r, ri = res["ours"], res["ipopt"]
        rows.append(f"| {name} | {ours * 1e3:.0f} ({first['ours'] * 1e3:.0f} first) | {r.distance:.4f} | "
                    f"{judged(r)} | {ipo * 1e3:.0f} ({first['ipopt'] * 1e3:.0f} first) | "
                    f"{ri.distance:.4f} | {judged(ri)} | "
                    f"{base * 1e3:.0f} | {parseval_distance(intent, s_prim):.4f} | "
                    f"{'yes' if s_rep.feasible else 'no'} (margin {s_rep.margin:+.3g} m/s^2"
                    f"{'' if s_ok else ', SLSQP failed'}) |")
        print(rows[-1], flush=True)
    table = [
        "# Repair benchmark (N = 3, tempo fixed, Table I vehicle)",
        "",
        f"Machine: {machine()}. Median of {REPEATS} runs after one warm-up run (which builds the "
        "CasADi solvers; its time is in brackets), the two repair paths alternating. Ours: the "
        "rotor stage by the SQP (sqpmethod with DAQP), IPOPT as its fallback. "
        "Beside it: the old path behind settings (`rotor_solvers=(\"ipopt\",)`, "
        "`screen_refinements=False`, `polish_margin=0`), and "
        "scipy.optimize SLSQP on the repair's base sampled problem (same phases, same limits, exact "
        "CasADi Jacobians) from the intent. Every answer is judged by the checker over the whole "
        "interval.",
        "",
        "| intent | repair ms | distance m | passes checker | old path ms | distance m | "
        "passes checker | SLSQP ms | SLSQP distance m | SLSQP passes checker |",
        "|---|---|---|---|---|---|---|---|---|---|",
        *rows,
        "",
        f"Median over intents: repair {statistics.median(ours_all) * 1e3:.0f} ms, old path "
        f"{statistics.median(ipopt_all) * 1e3:.0f} ms, SLSQP {statistics.median(base_all) * 1e3:.0f} ms.",
        "",
    ]
    out = Path(__file__).parent / "results" / "repair.md"
    out.parent.mkdir(exist_ok=True)
    out.write_text("\n".join(table))
    print("\n".join(table))


if __name__ == "__main__":
    main()
