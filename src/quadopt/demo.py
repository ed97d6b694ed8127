"""``quadopt demo``: the paper reproduced in one command, and a repair.

1. checks the Fig. 1 primitive on the Table I vehicle (figure: path, rotor forces, thrust);
2. reproduces Figs. 4-6: feasibility maps of the side-to-side motion and the circle (k = 0.016 m and
   k = inf) with the thrust and single-rotor boundaries drawn over them;
3. speeds the Fig. 1 primitive up to T = 4 s, where it is infeasible, and repairs it with the tempo
   kept (figure: intent beside repair; the repaired primitive as a problem file);
4. writes ``summary.md`` with the numbers, and says where everything is.

The grids are moderate so that the demo runs in seconds; the problem files in ``problems/`` carry
the finer grids of the figures.
"""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

from quadopt._console import call_with_progress, format_changes, progress_bar
from quadopt._outputs import Outputs
from quadopt.checking._feasibility import check
from quadopt.errors import QuadoptError
from quadopt.physics.vehicle import G, Vehicle
from quadopt.trajectories.builders import circle, figure1, side_to_side

__all__ = ["DemoResult", "FIGURE_CASES", "run_demo"]

#: Amplitude (m) and frequency (rad/s) ranges of Figs. 4-6 (see problems/fig4_side_to_side.toml for
#: why: the thrust boundary A W^2 = 21.9 m/s^2 crosses 1 m at 4.7 rad/s, the rotor boundaries peel
#: away above about 6 rad/s).
AMPLITUDES = np.linspace(0.0, 1.0, 26)
OMEGAS = np.linspace(2.0, 20.0, 28)
BOUNDARY_OMEGAS = np.linspace(2.0, 20.0, 37)
#: Frequencies at which the summary prints the two boundaries.
SUMMARY_OMEGAS = (4.0, 8.0, 12.0)
#: The sped-up Fig. 1 primitive the demo repairs, s.
REPAIR_PERIOD = 4.0


@dataclasses.dataclass(frozen=True)
class FigureCase:
    """One of the paper's feasibility figures: a unit shape on a vehicle."""

    name: str
    title: str
    shape: Any
    vehicle: str


FIGURE_CASES = (
    FigureCase("fig4_side_to_side", "Fig. 4: side-to-side", side_to_side(1.0, 1.0), "fma2011"),
    FigureCase("fig5_circle", "Fig. 5: circle, k = 0.016 m", circle(1.0, 1.0), "fma2011"),
    FigureCase("fig6_circle_k_inf", "Fig. 6: circle, k = inf", circle(1.0, 1.0), "fma2011_k_inf"),
)


@dataclasses.dataclass(frozen=True)
class DemoResult:
    """What the demo wrote.

    Attributes
    ----------
    out_dir : Path
    files : tuple of Path
        Every file written (figures, the repaired problem file, summary.md).
    summary : str
        The text of summary.md.
    failures : tuple of str
        Steps that could not run, each with its reason (empty when all ran).
    """

    out_dir: Path
    files: tuple[Path, ...]
    summary: str
    failures: tuple[str, ...] = ()

    @property
    def ok(self) -> bool:
        return not self.failures


@dataclasses.dataclass
class _Run:
    """The demo's state while it runs: where it writes (every file staged by ``outputs``), what it
    wrote, what could not run."""

    out: Path
    say: Callable[[str], Any]
    progress: bool
    outputs: Outputs
    files: list[Path] = dataclasses.field(default_factory=list)
    failures: list[str] = dataclasses.field(default_factory=list)

    def save(self, fig: Any, name: str) -> None:
        from quadopt.plot import save_figure

        self.outputs.write(self.out / name, lambda p: save_figure(fig, p), None)
        self.files.append(self.out / name)

    def write_text(self, name: str, text: str) -> Path:
        path = self.out / name
        self.outputs.write(path, lambda p: p.write_text(text, encoding="utf-8"), None)
        self.files.append(path)
        return path

    def skip(self, step: str, reason: str, said: str = "") -> None:
        """``step`` could not run for ``reason`` (``said`` put before it on the echoed line)."""
        self.failures.append(reason)
        self.say(f"{step}: {said}{reason}")


def run_demo(out_dir: str | Path = "quadopt-demo", *, progress: bool = False,
             echo: Callable[[str], Any] | None = None, outputs: Outputs | None = None) -> DemoResult:
    """Run the demo into ``out_dir`` (created if needed).

    Parameters
    ----------
    out_dir : path
        Output folder.
    progress : bool
        Progress bars on stderr for the sweeps.
    echo : callable, optional
        Called with one line of text per step (the CLI passes ``print``).
    outputs : Outputs, optional
        Stages every file; the caller commits them (the CLI: only when the command succeeds).
        Without it the files are staged here and all put in place at the end: a demo that fails
        with an exception leaves no file, and none is ever seen half written.
    """
    if outputs is not None:
        return _run_demo(Path(out_dir), progress, echo, outputs)
    with Outputs() as own:
        result = _run_demo(Path(out_dir), progress, echo, own)
        own.commit()
    return result


def _run_demo(out: Path, progress: bool, echo: Callable[[str], Any] | None, outputs: Outputs) -> DemoResult:
    run = _Run(out, echo or (lambda _line: None), progress, outputs)
    md: list[str] = ["# quadopt demo", "",
                     "Schoellig, Hehn, Lupashin, D'Andrea, \"Feasibility of Motion Primitives for "
                     "Choreographed Quadrocopter Flight\", ACC 2011, reproduced.", ""]
    table1 = Vehicle.preset("fma2011")
    start = time.perf_counter()
    md += _fig1_step(run, table1)
    md += _maps_step(run, table1)
    md += _repair_step(run, table1)
    md += [f"Demo time: {time.perf_counter() - start:.1f} s."]
    if run.failures:
        md += ["", "## Not run", ""] + [f"- {f}" for f in run.failures]
    summary = "\n".join(md) + "\n"
    run.write_text("summary.md", summary)
    run.say(f"wrote {len(run.files)} files to {out.resolve()}/ (start with summary.md)")
    return DemoResult(out, tuple(run.files), summary, tuple(run.failures))


def _fig1_step(run: _Run, table1: Vehicle) -> list[str]:
    """1. The Fig. 1 primitive checked on the Table I vehicle; its lines of the summary."""
    from quadopt.plot import plot_check

    prim = figure1()
    report = check(prim, table1)
    run.save(plot_check(prim, table1, 0.0, report, title="Fig. 1 primitive"), "fig1_check.png")
    b = report.binding
    run.say(f"Fig. 1 primitive: {'FEASIBLE' if report.feasible else 'INFEASIBLE'}, margin "
            f"{report.margin:+.3f} m/s^2 ({b.quantity} {b.bound} at t = {b.time:.2f} s)")
    return ["## Fig. 1 primitive (T = 10 s) on the Table I vehicle", "",
            f"**{'FEASIBLE' if report.feasible else 'INFEASIBLE'}**, smallest slack "
            f"{report.margin:+.3f} m/s^2: {b.describe()}.", "",
            f"- collective thrust margin {report.thrust_margin:+.3f} m/s^2 (eq. 18)",
            f"- single-rotor margin {report.motor_margin:+.3f} m/s^2 (eq. 12)", "",
            "![Fig. 1](fig1_check.png)", ""]


def _maps_step(run: _Run, table1: Vehicle) -> list[str]:
    """2. Figs. 4-6: a feasibility map with its boundaries per :data:`FIGURE_CASES`; the summary's
    table of boundaries at :data:`SUMMARY_OMEGAS`."""
    md = ["## Figs. 4-6: feasible amplitudes and frequencies", "",
          f"Thrust boundary (eqs. 22, 32): A W^2 = sqrt(f_max^2 - g^2) = "
          f"{math.sqrt(table1.thrust_max**2 - G**2):.2f} m/s^2. Largest feasible amplitude, m:", "",
          "| figure | " + " | ".join(f"thrust @ {w:g} rad/s | rotors @ {w:g} rad/s"
                                      for w in SUMMARY_OMEGAS) + " |",
          "|---|" + "---|" * (2 * len(SUMMARY_OMEGAS))]
    try:
        from quadopt.optimisation import feasibility_map, trace_boundary
        from quadopt.plot.maps import plot_feasibility_map
    except ImportError as e:
        run.skip("Figs. 4-6", f"Figs. 4-6 need quadopt.boundary and quadopt.plot.maps ({e})", "skipped, ")
        return md
    for case in FIGURE_CASES:
        vehicle = Vehicle.preset(case.vehicle)
        bar = progress_bar(run.progress, case.name)
        fmap = call_with_progress(feasibility_map, case.shape, vehicle, AMPLITUDES, OMEGAS,
                                  progress=bar)
        curve = call_with_progress(trace_boundary, case.shape, vehicle, BOUNDARY_OMEGAS,
                                   progress=progress_bar(run.progress, case.name + " boundary"))
        ax = plot_feasibility_map(AMPLITUDES, OMEGAS, np.asarray(fmap), boundary=curve,
                                  title=f"{case.title} ({vehicle.name})")
        run.save(ax.figure, f"{case.name}.png")
        cells = [f"{np.interp(w, curve.omegas, curve.thrust_limit):.3f} | "
                 f"{np.interp(w, curve.omegas, curve.motor_limit):.3f}" for w in SUMMARY_OMEGAS]
        md.append(f"| {case.title} | " + " | ".join(cells) + " |")
        run.say(f"{case.title}: map {len(AMPLITUDES)} x {len(OMEGAS)}, "
                f"{int(np.sum(np.asarray(fmap) == 0))} feasible cells; wrote {case.name}.png")
    md += ["", "Interpolated from the traced boundaries. Figs. 5 and 6 differ only in k: "
           "holding the Euler yaw at 0 on a banked circle takes yaw torque "
           "(w_z = -sin(roll) pitch_rate != 0).", ""]
    return md + [f"![{c.title}]({c.name}.png)" for c in FIGURE_CASES] + [""]


def _repair_step(run: _Run, table1: Vehicle) -> list[str]:
    """3. The Fig. 1 primitive sped up to :data:`REPAIR_PERIOD`, repaired with the tempo kept."""
    intent = figure1().with_omega(2 * math.pi / REPAIR_PERIOD)
    intent_report = check(intent, table1)
    md = [f"## Fig. 1 primitive sped up to T = {REPAIR_PERIOD:g} s, repaired (tempo kept)", "",
          f"Intent: **{'FEASIBLE' if intent_report.feasible else 'INFEASIBLE'}**, "
          f"{intent_report.binding.describe()}.", ""]
    try:
        from quadopt.optimisation import repair
    except ImportError as e:
        run.skip("repair", f"the repair needs quadopt.repair ({e})", "skipped, ")
        return md
    try:
        result = repair(intent, table1, fixed=("omega",))
    except QuadoptError as e:
        run.skip("repair", f"the repair failed: {e}")
        return md
    return md + _repair_outputs(run, table1, intent, intent_report, result)


def _repair_outputs(run: _Run, table1: Vehicle, intent: Any, intent_report: Any, result: Any) -> list[str]:
    """The repair's figure and problem file; its lines of the summary."""
    from quadopt.plot import plot_repair
    from quadopt.problem import problem_to_toml

    run.save(plot_repair(intent, result.primitive, table1, 0.0,
                         title=f"Fig. 1 primitive at T = {REPAIR_PERIOD:g} s: intent and repair",
                         intent_report=intent_report, repaired_report=result.report),
             "fig1_fast_repair.png")
    toml_path = run.write_text("fig1_fast_repaired.toml", problem_to_toml(
        result.primitive, table1, 0.0, task="check",
        title=f"Fig. 1 primitive at T = {REPAIR_PERIOD:g} s (repaired)",
        comment=f"Written by `quadopt demo`: status {result.status}, distance "
                f"{result.distance:.6g} m from the intent."))
    verdict = "FEASIBLE" if result.feasible else "INFEASIBLE"
    run.say(f"repair of Fig. 1 at T = {REPAIR_PERIOD:g} s: {result.status}, {verdict}, "
            f"distance {result.distance:.4f} m, margin {result.report.margin:+.3f} m/s^2")
    if not result.feasible:
        run.failures.append(f"the repair did not certify (status {result.status})")
    return [f"Repair: status `{result.status}`, certified **{verdict}** "
            f"(margin {result.report.margin:+.3f} m/s^2), distance {result.distance:.4f} m, "
            f"{result.iterations} iterations, {result.solve_time:.2f} s.", "",
            "What changed:", "", "```", format_changes(intent, result.primitive), "```", "",
            "![repair](fig1_fast_repair.png)", "",
            f"The repaired primitive is `{toml_path.name}`: `quadopt check {toml_path.name}`.",
            ""]
