"""``quadopt plot`` (the figure of a problem file's task) and ``quadopt demo``."""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from quadopt._console import call_with_progress, progress_bar
from quadopt.cli._common import (
    EXIT_ERROR,
    EXIT_OK,
    Fail,
    envelope_kw,
    load,
    optional_module,
    save,
    wants_progress,
)
from quadopt.cli._optimise import boundary_of, map_figure, paper_boundary_of, repair_of


def cmd_plot(args: argparse.Namespace) -> int:
    from quadopt.problem import TASKS

    problem = load(args.file, TASKS, "plot", args.margin, args.vehicle)
    fig = make_figure(problem, show_progress=wants_progress(args))
    args.out.write(args.output, lambda p: save(fig, p))
    return EXIT_OK


def make_figure(problem: Any, show_progress: bool = False):
    """The figure of a problem's task: check, boundary, map, repair (intent beside repair) or show."""
    from quadopt import plot

    if problem.task == "check":
        return plot.plot_check(problem.primitive, problem.vehicle, problem.yaw, title=problem.name)
    if problem.task == "boundary":
        b = boundary_of(problem, problem.options.omegas, show_progress)
        paper = paper_boundary_of(problem, problem.options.omegas, show_progress)
        return plot.plot_boundary(b, title=problem.name, paper_boundary=paper, vehicle=problem.vehicle).figure
    if problem.task == "map":
        boundary = optional_module("optimisation")
        o = problem.options
        fmap = call_with_progress(boundary.feasibility_map, problem.primitive, problem.vehicle,
                                   o.amplitudes, o.omegas, yaw=problem.yaw,
                                   progress=progress_bar(show_progress, "map"), **envelope_kw(problem))
        b = boundary_of(problem, o.omegas, show_progress) if o.boundary else None
        paper = paper_boundary_of(problem, o.omegas, show_progress) if o.boundary else None
        return map_figure(problem, np.asarray(fmap, dtype=int), b, paper)
    if problem.task == "repair":
        result = repair_of(problem)
        return plot.plot_repair(problem.primitive, result.primitive, problem.vehicle, problem.yaw,
                                title=problem.name, repaired_report=result.report)
    grid = getattr(problem.show, "grid", None)
    if grid is not None and grid.song is not None:
        # a show set to a song: the song's onsets and beats with the segments and their margins
        report = optional_module("shows").run_show(problem, problem.vehicle)
        return plot.plot_song(grid.song, report, title=problem.name)
    show_plot = getattr(plot, "plot_show_report", None)
    if show_plot is None:
        raise Fail("figures of a show need quadopt.plot.show, which is not available")
    out = show_plot(problem.show, problem.vehicle, title=problem.name)
    return getattr(out, "figure", out)



def cmd_demo(args: argparse.Namespace) -> int:
    from quadopt.demo import run_demo

    # its files are staged: they appear only when the command succeeds (exit 0)
    result = run_demo(args.output, progress=wants_progress(args), echo=print, outputs=args.out)
    return EXIT_OK if result.ok else EXIT_ERROR

