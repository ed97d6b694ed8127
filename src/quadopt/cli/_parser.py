"""The argparse parser of ``quadopt``: its commands, options, help and examples."""

from __future__ import annotations

import argparse
from typing import Any, Callable

from quadopt.cli._check import cmd_check
from quadopt.cli._fly import cmd_fig7, cmd_fly
from quadopt.cli._library import cmd_library
from quadopt.cli._music import cmd_beats
from quadopt.cli._optimise import cmd_boundary, cmd_map, cmd_repair
from quadopt.cli._plot import cmd_demo, cmd_plot
from quadopt.cli._show import cmd_show
from quadopt.cli._tempo import cmd_tempo
from quadopt.physics.vehicle import PRESETS

_EPILOG = {
    "check": """example:
  quadopt check problems/fig1_check.toml
  quadopt check problems/fig1_check.toml --json
  quadopt check problems/repair_fig1_fast.toml -o rotors.png --csv inputs.csv""",
    "boundary": """example:
  quadopt boundary problems/boundary_side_to_side.toml
  quadopt boundary problems/fig5_circle.toml --csv boundary.csv -o boundary.svg""",
    "map": """example:
  quadopt map problems/fig4_side_to_side.toml -o fig4.png
  quadopt map problems/fig6_circle_k_inf.toml --csv fig6.csv --json""",
    "repair": """example:
  quadopt repair problems/repair_fig1_fast.toml -o repaired.toml
  quadopt check repaired.toml          # the output is itself a problem file
  quadopt repair problems/repair_side_to_side.toml --figure repair.png --json""",
    "plot": """example:
  quadopt plot problems/fig1_check.toml -o fig1.pdf
  quadopt plot problems/fig5_circle.toml            # writes fig5_circle.png here""",
    "show": """example:
  quadopt show problems/show_three_primitives.toml
  quadopt show problems/show_three_primitives.toml --csv samples.csv -o crazyflie.csv
  quadopt show my_show.toml --repair --margin 0.2 -o crazyflie.csv
  quadopt show my_show.toml --lengthen-transitions --max-beats 8
  quadopt show my_show.toml -o crazyflie.csv --force   # write it even if not certified""",
    "library": """example:
  quadopt library                       # every named primitive, its parameters and units
  quadopt library --bpm 120 --vehicle crazyflie2 --json""",
    "tempo": """example:
  quadopt tempo 120                     # what may I do at 120 bpm on the Table I vehicle, in a show?
  quadopt tempo 120 --envelope none     # the paper's answer: the rotor limits alone
  quadopt tempo 96 --vehicle crazyflie2 --beats-per-period 2 --json
  quadopt tempo problems/drum_loop_ramp.wav   # per tempo section of a song (quadopt[music])""",
    "beats": """example:
  quadopt beats problems/drum_loop_ramp.wav          # tempo, bars, tempo sections
  quadopt beats song.flac --json                     # every beat time, for scripts
  quadopt beats song.ogg -o beats.png                # onsets, beat grid, tempo over time""",
    "fly": """example:
  quadopt fly problems/fig1_check.toml                  # rotorpy, quadopt's controller
  quadopt fly problems/show_three_primitives.toml --json
  quadopt fly problems/repair_fig1_fast.toml --controller rotorpy_se3 -o flight.png
exit codes: 0 no motor command clipped, 1 some clipped, 2 bad input or no simulator""",
    "fig7": """example:
  quadopt fig7 problems/fig7_crazyflie.toml -o fig7.png
  quadopt fig7 problems/fig7_crazyflie.toml --json --workers 1""",
    "demo": """example:
  quadopt demo                  # writes ./quadopt-demo/*.png and summary.md
  quadopt demo -o /tmp/demo""",
}


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``quadopt`` and its commands, each with its options, help and example."""
    parser = argparse.ArgumentParser(
        prog="quadopt",
        description="Can a quadrotor fly this motion primitive, and if not, what is the nearest one it "
                    "can? (Schoellig et al., ACC 2011.) Every command reads a problem file "
                    "(TOML; schema: docs/problem-files.md).",
        epilog="exit codes: 0 feasible or done, 1 infeasible, 2 bad input or solver failure\n\n"
               "examples:\n  quadopt demo\n  quadopt check problems/fig1_check.toml\n"
               "  quadopt map problems/fig4_side_to_side.toml -o fig4.png\n"
               "  quadopt repair problems/repair_fig1_fast.toml -o repaired.toml",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    from quadopt import __version__

    parser.add_argument("--version", action="version", version=f"quadopt {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    _add_check(sub)
    _add_optimisers(sub)
    _add_plot(sub)
    _add_show(sub)
    _add_library(sub)
    _add_music(sub)
    _add_flight(sub)
    _add_demo(sub)
    return parser


def _add_check(sub: Any) -> None:
    """``check``: the certified verdict on a primitive."""
    p = _command(sub, "check",
                 "Certify a primitive over its whole interval: thrust (eq. 18) and rotors (eq. 12).",
                 cmd_check)
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.add_argument("-o", "--output", metavar="FIG", help="figure: path, rotor forces, thrust "
                                                          "(.png, .svg, .pdf)")
    p.add_argument("--csv", metavar="CSV", help="write t, position, thrust and rotor forces")


def _add_optimisers(sub: Any) -> None:
    """``boundary``, ``map`` and ``repair``: the optimisers on a problem file."""
    p = _command(sub, "boundary",
                 "Largest feasible amplitude per frequency: thrust and single-rotor boundaries.",
                 cmd_boundary)
    p.add_argument("--json", action="store_true", help="print the curves as JSON")
    p.add_argument("-o", "--output", metavar="FIG", help="figure of the boundaries (.png, .svg, .pdf)")
    p.add_argument("--csv", metavar="CSV", help="write omega, thrust limit, motor limit")
    _progress_options(p)

    p = _command(sub, "map",
                 "Feasibility over amplitude x frequency, as in the paper's Figs. 4-6.", cmd_map)
    p.add_argument("--json", action="store_true", help="print the map as JSON")
    p.add_argument("-o", "--output", metavar="FIG", help="figure of the map (.png, .svg, .pdf)")
    p.add_argument("--csv", metavar="CSV", help="write amplitude, omega, class (0/1/2) per cell")
    _progress_options(p)

    p = _command(sub, "repair",
                 "Find the nearest feasible primitive to the intent (certified by the checker).",
                 cmd_repair)
    p.add_argument("-o", "--output", metavar="TOML", help="write the repaired primitive as a problem "
                                                           "file (task = check)")
    p.add_argument("--figure", metavar="FIG", help="figure: intent beside repair (.png, .svg, .pdf)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")


def _add_plot(sub: Any) -> None:
    """``plot``: the figure of a problem file's task."""
    p = _command(sub, "plot",
                 "Draw the figure of a problem file's task.", cmd_plot)
    p.add_argument("-o", "--output", metavar="FIG", help="figure path (.png, .svg, .pdf); default "
                                                          "FILE's name with .png, here")
    _progress_options(p)


def _add_show(sub: Any) -> None:
    """``show``: a choreography or a fleet."""
    p = _command(sub, "show",
                 "Check a choreography: every segment, every transition, and the whole show.",
                 cmd_show)
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.add_argument("--repair", action="store_true",
                   help="repair the whole show until every item is certified (tempo and each "
                        "segment's figure kept; transitions lengthened) or say what is impossible")
    p.add_argument("--free-repair", action="store_true",
                   help="as --repair, but segments get the nearest primitive in RMS, which may "
                        "change their figure (the report says so)")
    p.add_argument("--lengthen-transitions", action="store_true",
                   help="only lengthen infeasible transitions, lead-in and lead-out (whole beats)")
    p.add_argument("--max-beats", type=int, default=16, metavar="N",
                   help="longest a lengthened transition may become, beats (default 16)")
    p.add_argument("--shift-later", action="store_true",
                   help="lengthened transitions push later segments later (default: their beats "
                        "are taken from the segment before, so later segments keep their beats)")
    p.add_argument("--margin", type=float, default=0.0, metavar="M",
                   help="slack to keep from every rotor limit, m/s^2: the show is checked (and "
                        "repaired) against [f_min + M, f_max - M] (default 0)")
    p.add_argument("--force", action="store_true",
                   help="write -o even if the show is not certified (the file then says so)")
    p.add_argument("--csv", metavar="CSV", help="write samples of the show's nominal inputs (CSV)")
    p.add_argument("-o", "--output", metavar="CSV", help="export the show as Crazyflie piecewise "
                                                          "polynomials (CSV), fitted and re-checked; "
                                                          "for a fleet ([[drones]]) a folder: one "
                                                          "file per drone and manifest.json")
    p.add_argument("--tolerance", type=float, default=1e-3, metavar="M",
                   help="largest position error of the Crazyflie fit, m, in [1e-06, 0.1] "
                        "(default 0.001)")
    p.add_argument("--split", action="store_true",
                   help="a show longer than one upload (31 pieces): write it as parts of 15 pieces "
                        "with a plan (start times, upload order); without it such a show is refused")
    p.add_argument("--workers", type=int, default=0, metavar="N",
                   help="check a fleet's drones on N local processes (default: here, serially)")


def _add_tempo_envelope(p: Any) -> None:
    """``--envelope`` of ``tempo`` and ``library --bpm``: a show designer's question, so the show
    limits by default; ``none`` is the paper's answer (the rotor limits alone)."""
    p.add_argument("--envelope", choices=("show", "vehicle", "none"), default="show",
                   help="which motion limits a size must also keep: 'show' (the default) the "
                        "vehicle preset's cited limits (Crazyflie: the gyro's range) and Skybrush's "
                        "show defaults (8 m/s horizontal, 3 m/s vertical, 4 m/s^2); 'vehicle' the "
                        "preset's alone; 'none' the rotor limits alone, the paper's answer")


def _add_library(sub: Any) -> None:
    """``library`` and ``tempo``: the named primitives and their largest sizes at a tempo."""
    p = _command(sub, "library",
                 "List every named primitive with its parameters and units (and, with --bpm, "
                 "the largest size of each at that tempo).", cmd_library, file=False)
    p.add_argument("--bpm", type=float, default=None, help="tempo, beats per minute")
    p.add_argument("--beats-per-period", type=float, default=4.0,
                   help="beats in one period of each primitive (default 4)")
    p.add_argument("--vehicle", default="fma2011", help="vehicle preset (default fma2011)")
    _add_tempo_envelope(p)
    p.add_argument("--json", action="store_true", help="print the list as JSON")

    p = _command(sub, "tempo",
                 "What may I do at this tempo (or on this song)? The largest size of every library "
                 "primitive.", cmd_tempo, file=False)
    p.add_argument("tempo", metavar="BPM|SONG", help="tempo, beats per minute; or a song (WAV, FLAC, "
                                                      "OGG, MP3), answered per tempo section")
    p.add_argument("--beats-per-period", type=float, default=4.0,
                   help="beats in one period of each primitive (default 4)")
    p.add_argument("--vehicle", default="fma2011", help="vehicle preset (default fma2011)")
    _add_tempo_envelope(p)
    p.add_argument("--json", action="store_true", help="print the answers as JSON")


def _add_music(sub: Any) -> None:
    """``beats``: a song's tempo, beats and bars."""
    p = _command(sub, "beats",
                 "A song's tempo, beats, bars and tempo over time (needs quadopt[music]).",
                 cmd_beats, file=False)
    p.add_argument("song", metavar="SONG", help="audio file: WAV, FLAC, OGG; MP3 where libsndfile "
                                                "decodes it")
    p.add_argument("--beats-per-bar", type=int, default=None, help="the meter, if known (default: "
                                                                   "try 4 and 3)")
    p.add_argument("--json", action="store_true", help="print the analysis as JSON")
    p.add_argument("-o", "--output", metavar="FIG", help="figure: onsets, beat grid, tempo over time")


def _add_flight(sub: Any) -> None:
    """``fly`` and ``fig7``: flights in the simulator."""
    p = _command(sub, "fly",
                 "Fly a primitive or show in the simulator rotorpy: saturation and tracking error.",
                 cmd_fly)
    _flight_options(p, 3)
    p.add_argument("--series", action="store_true", help="with --json: include the time series")
    p.add_argument("-o", "--output", metavar="FIG", help="figure: intended vs flown path, rotor "
                                                          "commands against their limits")

    p = _command(sub, "fig7",
                 "The paper's Fig. 7 in simulation: the amplitude of 1-percent saturation per tempo "
                 "(a map file: its omegas are the tempos, its amplitudes the steps).", cmd_fig7)
    _flight_options(p, 2)
    p.add_argument("--workers", type=int, default=None, help="processes (default: one per core)")
    p.add_argument("-o", "--output", metavar="FIG", help="figure: onsets over the predicted regions")


def _add_demo(sub: Any) -> None:
    """``demo``: the paper reproduced."""
    p = _command(sub, "demo",
                 "Reproduce the paper (Figs. 1, 4-6) and a repair; write figures and a summary.",
                 cmd_demo, file=False)
    p.add_argument("-o", "--output", metavar="DIR", default="quadopt-demo",
                   help="output folder (default ./quadopt-demo)")
    _progress_options(p)


def _command(sub: Any, name: str, help_: str, fn: Callable[[argparse.Namespace], int],
             file: bool = True) -> argparse.ArgumentParser:
    """A command ``name`` running ``fn``; with ``file``, its problem file and ``--margin``."""
    p = sub.add_parser(name, help=help_, description=help_, epilog=_EPILOG[name],
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    if file:
        p.add_argument("file", metavar="FILE", help="problem file (.toml)")
        if name != "show":  # show has its own --margin (it also sets the repair's slack)
            p.add_argument("--margin", type=float, metavar="M", default=None,
                           help="reserve for feedback, m/s^2 per rotor: every limit narrowed by M "
                                "(overrides the file's margin)")
            # a show's drones carry their own vehicles
            p.add_argument("--vehicle", choices=tuple(PRESETS), default=None, metavar="PRESET",
                           help="fly the file's motion on this preset instead of its [vehicle] "
                                f"({', '.join(PRESETS)}; the file's margin still applies)")
    p.set_defaults(func=fn)
    return p


def _progress_options(p: argparse.ArgumentParser) -> None:
    """``--progress`` / ``--no-progress`` of a command that sweeps."""
    g = p.add_mutually_exclusive_group()
    g.add_argument("--progress", action="store_true", help="progress bar on stderr (default: when "
                                                            "stderr is a terminal)")
    g.add_argument("--no-progress", action="store_true", help="no progress bar")


def _flight_options(p: argparse.ArgumentParser, periods: int) -> None:
    """The simulator options of ``fly`` and ``fig7``."""
    p.add_argument("--periods", type=int, default=periods,
                   help=f"periods of a primitive to fly (default {periods})")
    p.add_argument("--dt", type=float, default=None, help="simulator step, s")
    p.add_argument("--controller", choices=("quadopt", "rotorpy_se3"), default="quadopt",
                   help="quadopt's feedforward SE(3) controller (default) or rotorpy's SE3Control")
    p.add_argument("--no-aero", action="store_true", help="no rotor drag in the simulator")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    _progress_options(p)
