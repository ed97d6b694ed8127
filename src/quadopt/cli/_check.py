"""``quadopt check``: the certified verdict on a primitive, its table, CSV and figure."""

from __future__ import annotations

import argparse

import numpy as np

from quadopt.cli._common import (
    EXIT_INFEASIBLE,
    EXIT_OK,
    format_report_table,
    header,
    load,
    print_json,
    save,
    verdict_line,
    write_csv,
)


def cmd_check(args: argparse.Namespace) -> int:
    from quadopt import check, nominal_inputs
    from quadopt.checking._feasibility import BASE_SAMPLES_PER_FEATURE

    problem = load(args.file, ("check", "repair"), "check", args.margin, args.vehicle)
    samples = getattr(problem.options, "samples_per_feature", BASE_SAMPLES_PER_FEATURE)
    report = check(problem.primitive, problem.vehicle, problem.yaw, samples_per_feature=samples,
                   envelope=getattr(problem, "envelope", None))
    if args.json:
        print_json({"command": "check", "file": problem.path, "title": problem.name,
                     "report": report.as_dict()})
    else:
        print(header(problem))
        print(f"interval t = [{report.t0:.3f}, {report.t_end:.3f}] s")
        print(format_report_table(report))
        for m in getattr(report, "envelope", ()):
            print(f"  envelope: {m.describe()}")
        print(verdict_line(report))
    if args.csv:
        from quadopt.plot.figures import sample_times

        t = sample_times(problem.primitive)
        ni = nominal_inputs(problem.primitive, problem.vehicle, t, problem.yaw)
        pos = problem.primitive.derivatives(t, 0)[0]
        rows = np.column_stack([t, pos, ni.thrust, ni.motor_forces])
        args.out.write(args.csv, lambda p: write_csv(p, ["t_s", "x_m", "y_m", "z_m", "thrust_m_s2",
                                                           "f1_m_s2", "f2_m_s2", "f3_m_s2", "f4_m_s2"],
                                                      rows))
    if args.output:
        from quadopt.plot import plot_check

        fig = plot_check(problem.primitive, problem.vehicle, problem.yaw, report, title=problem.name)
        args.out.write(args.output, lambda p: save(fig, p))
    return EXIT_OK if report.feasible else EXIT_INFEASIBLE

