"""What every command shares: exit codes, the one-line failure, loading a problem file for a
command, JSON and CSV output, the report table and verdict line a person reads."""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

EXIT_OK, EXIT_INFEASIBLE, EXIT_ERROR = 0, 1, 2


class Fail(Exception):
    """A one-line reason to stop with exit code 2."""


# -- output helpers --------------------------------------------------------------------------------
def jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist())
    if isinstance(x, (np.floating, float)):
        v = float(x)
        return v if math.isfinite(v) else (None if math.isnan(v) else ("inf" if v > 0 else "-inf"))
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x


def print_json(doc: dict[str, Any]) -> None:
    print(json.dumps(jsonable(doc), indent=2))


def write_csv(path: str, header: list[str], rows: Any) -> Path:
    p = Path(path)
    if p.parent and not p.parent.exists():
        p.parent.mkdir(parents=True, exist_ok=True)
    with p.open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for row in rows:
            # repr: the shortest text that reads back as the same float
            w.writerow([repr(float(v)) if isinstance(v, (float, np.floating)) else v for v in row])
    return p


def save(fig: Any, path: str) -> Path:
    from quadopt.plot.figures import save_figure

    return save_figure(fig, path)


def load(path: str, tasks: tuple[str, ...], command: str, margin: float | None = None,
         vehicle: str | None = None):
    """The problem file for ``command``; ``vehicle`` (``--vehicle``): a preset instead of the
    file's vehicle; ``margin`` (``--margin``): a reserve instead of the file's."""
    from quadopt.problem import load_problem

    problem = load_problem(path, vehicle)
    if margin is not None:  # --margin: the reserve for every limit, instead of the file's
        import dataclasses

        base = problem.vehicle if problem.margin is None else load_problem_vehicle(problem)
        problem = dataclasses.replace(problem, vehicle=base.with_margin(margin), margin=margin)
    if problem.task not in tasks:
        raise Fail(f"{path}: task = {problem.task!r}, but `quadopt {command}` needs a file with task "
                    + " or ".join(repr(t) for t in tasks))
    return problem


def load_problem_vehicle(problem: Any):
    """The problem's vehicle as its file writes it, before the file's ``margin``."""
    from quadopt.problem import parse_vehicle

    return parse_vehicle(problem.vehicle_table, problem.path, "vehicle")


def optional_module(name: str):
    import importlib

    try:
        return importlib.import_module(f"quadopt.{name}")
    except ImportError as e:
        raise Fail(f"quadopt.{name} is not available in this install ({e})") from e


# -- tables a person reads at a glance -------------------------------------------------------------
def format_report_table(report: Any) -> str:
    """The ten bounds of a :class:`~quadopt.FeasibilityReport` as a short table, worst marked."""
    binding = report.binding
    # "rotor 1 command max" (motor lag) is wider than the paper's "rotor 1 max"
    w = max([12] + [len(b.quantity + " " + b.bound) for b in report.bounds])
    lines = [f"  {'bound':<{w}} {'limit':>8} {'extreme':>9} {'margin':>9} {'at t [s]':>9}",
             "  " + "-" * (w + 39)]
    for b in report.bounds:
        flag = "  VIOLATED" if b.margin < 0 else ""
        if b is binding:
            flag += " <- worst" if b.margin < 0 else "  <- tightest"
        lines.append(f"  {b.quantity + ' ' + b.bound:<{w}} {b.limit:>8.3f} {b.value:>9.3f} "
                     f"{b.margin:>+9.3f} {b.time:>9.3f}{flag}")
    lines.append("  (m/s^2, mass-normalised; margin = slack to the limit, negative when violated)")
    return "\n".join(lines)


def verdict_line(report: Any) -> str:
    b = report.binding
    where = f"{b.quantity} {b.bound} at t = {b.time:.3f} s"
    env = getattr(report, "envelope", ())
    env_bad = sorted((m for m in env if not m.ok), key=lambda m: m.relative)
    if report.feasible:
        tail = f"; envelope binding: {report.envelope_binding.describe()}" if env else ""
        return f"verdict: FEASIBLE, margin {report.margin:+.3f} m/s^2 ({where}){tail}"
    if report.singular is None and b.margin >= 0 and env_bad:  # the rotors are fine: the envelope
        return "verdict: INFEASIBLE, " + "; ".join(m.describe() for m in env_bad)
    why = report.singular or f"{b.quantity} {b.bound} off by {-b.margin:.3f} m/s^2 at t = {b.time:.3f} s"
    return f"verdict: INFEASIBLE, {why}"


def header(problem: Any) -> str:
    v = problem.vehicle
    yaw = f"{problem.yaw:g} rad" if isinstance(problem.yaw, float) else "Fourier series"
    # the terms beyond the paper's rigid body and the attitude convention decide every number below
    extra = "".join(", " + t for t in v.beyond_paper(values=True))
    return (f"{problem.name}  ({problem.path})\nvehicle {v.name}: f_i in [{v.f_min:g}, {v.f_max:g}] m/s^2, "
            f"k = {v.k:g} m{extra}; yaw {yaw} ({v.yaw_convention})")



def envelope_kw(problem: Any) -> dict[str, Any]:
    """``envelope=`` for the library calls when the problem file has an ``[envelope]`` table."""
    env = getattr(problem, "envelope", None)
    return {} if env is None else {"envelope": env}


def envelope_json(envelope: Any) -> Any:
    """An envelope's limits for ``--json`` (None without one)."""
    import dataclasses

    return None if envelope is None else dataclasses.asdict(envelope)


def envelope_words(envelope: Any) -> str:
    """Which limits an answer respects, in words."""
    if envelope is None or envelope.empty:
        return "rotor limits only (the paper's answer; without --envelope none, Skybrush's show limits too)"
    return "rotor limits and the envelope: " + ", ".join(
        f"{q} {b} {lim:.4g}" for q, b, lim in envelope.limits())


def note(args: argparse.Namespace, text: str) -> None:
    # with --json, stdout carries only the document: notes go to stderr
    print(text, file=sys.stderr if getattr(args, "json", False) else sys.stdout)



def wants_progress(args: argparse.Namespace) -> bool:
    if getattr(args, "no_progress", False):
        return False
    return bool(getattr(args, "progress", False)) or sys.stderr.isatty()



def one_line(e: BaseException) -> str:
    return " ".join(str(e).split())
