"""``quadopt tempo``: the largest size of every library primitive at a tempo, or per tempo section
of a song."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

from quadopt.cli._common import EXIT_OK, Fail, envelope_json, envelope_words, optional_module, print_json


def _tempo_in_range(library: Any, bpm: float, beats_per_period: float) -> None:
    """The tempo's omega must be one a primitive can have (quadopt.trajectories.fourier.OMEGA_RANGE)."""
    from quadopt.trajectories.fourier import OMEGA_RANGE

    if not (math.isfinite(beats_per_period) and beats_per_period > 0):
        raise Fail(f"--beats-per-period {beats_per_period:g}: expected a number of beats > 0")
    omega = library.tempo_omega(bpm, beats_per_period)
    if not OMEGA_RANGE[0] <= omega <= OMEGA_RANGE[1]:
        lo, hi = (w * 60.0 * beats_per_period / (2.0 * math.pi) for w in OMEGA_RANGE)
        raise Fail(f"tempo {bpm:g} bpm: expected {lo:.3g} to {hi:.3g} bpm at {beats_per_period:g} beats "
                    f"per period (omega {omega:.3g} rad/s is outside [{OMEGA_RANGE[0]:g}, "
                    f"{OMEGA_RANGE[1]:g}] rad/s)")


def _tempo_or_song(text: str) -> float | None:
    """The tempo if ``text`` is a number of beats per minute, None if it names a song."""
    try:
        bpm = float(text)
    except ValueError:
        return None
    if not (math.isfinite(bpm) and bpm > 0):
        raise Fail(f"tempo = {text!r}: expected beats per minute > 0, or a song file")
    return bpm


def _answers_json(answers: Any) -> list[dict[str, Any]]:
    return [{"name": a.name, "size_parameter": a.size_parameter, "max_size_m": a.max_size,
             "omega_rad_s": a.omega, "binding": a.binding} for a in answers]


def _print_answers(answers: Any) -> None:
    print(f"  {'primitive':<16} {'size':<10} {'largest':>10}    binding")
    print("  " + "-" * 72)
    for a in answers:
        unit = "x" if a.size_parameter == "scale" else "m"  # a scale multiplies the shape as given
        print(f"  {a.name:<16} {a.size_parameter:<10} {a.max_size:>10.4f} {unit}  {a.binding}")


def tempo_envelope(name: str, vehicle: Any) -> Any:
    """The envelope of ``quadopt tempo --envelope NAME`` (and ``library --bpm``): ``"show"`` (the
    default: "what may I do at this tempo?" is a show designer's question) the vehicle preset's
    cited limits and Skybrush's show defaults, ``"vehicle"`` the preset's alone, ``"none"`` no
    envelope (the paper's answer, the rotor limits alone). The motion limits only: the library's
    primitives are centred at the origin, and a show certifies where they fly.

    The Python API (:func:`quadopt.shows.library.what_at_tempo`) keeps ``envelope=None`` as its
    default, the paper's library; there is no problem-file tempo task to keep in step."""
    if name == "none":
        return None
    from quadopt.physics.envelope import Envelope

    env = Envelope.preset(vehicle.name)
    return (env.merged(Envelope.show_defaults()) if name == "show" else env).motion()



def cmd_tempo(args: argparse.Namespace) -> int:
    from quadopt.physics.vehicle import as_vehicle

    library = optional_module("shows.library")
    vehicle = as_vehicle(args.vehicle, "--vehicle")
    bpm = _tempo_or_song(args.tempo)
    if bpm is None:
        return _tempo_of_song(args, library, vehicle)
    _tempo_in_range(library, bpm, args.beats_per_period)
    envelope = tempo_envelope(args.envelope, vehicle)
    answers = library.what_at_tempo(vehicle, bpm, args.beats_per_period, envelope=envelope)
    if args.json:
        print_json({"command": "tempo", "bpm": bpm, "beats_per_period": args.beats_per_period,
                     "vehicle": vehicle.name, "envelope": envelope_json(envelope),
                     "answers": _answers_json(answers)})
        return EXIT_OK
    omega = answers[0].omega if answers else float("nan")
    print(f"{bpm:g} bpm, {args.beats_per_period:g} beats per period: omega = {omega:.4g} rad/s "
          f"on {vehicle.name}; {envelope_words(envelope)}")
    _print_answers(answers)
    print("(every size certified by the checker at this tempo; cached, see quadopt.shows.library)")
    return EXIT_OK


def _tempo_of_song(args: argparse.Namespace, library: Any, vehicle: Any) -> int:
    """`quadopt tempo SONG`: the answers at the fastest tempo of each of the song's tempo sections."""
    song = optional_module("music").analyse(args.tempo)
    envelope = tempo_envelope(args.envelope, vehicle)
    per_section = [library.what_at_tempo(vehicle, s.bpm_max, args.beats_per_period, envelope=envelope)
                   for s in song.sections]
    if args.json:
        print_json({"command": "tempo", "song": song.path, "tempo_bpm": song.tempo,
                     "beats_per_period": args.beats_per_period, "vehicle": vehicle.name,
                     "envelope": envelope_json(envelope),
                     "sections": [{**s.as_dict(), "answered_at_bpm": s.bpm_max, "answers": _answers_json(a)}
                                  for s, a in zip(song.sections, per_section)]})
        return EXIT_OK
    print(f"{Path(song.path).name}: mean tempo {song.tempo:.2f} bpm, {len(song.sections)} tempo "
          f"section(s); {args.beats_per_period:g} beats per period on {vehicle.name}")
    for i, (s, answers) in enumerate(zip(song.sections, per_section)):
        print(f"section {i}: {s.start:.2f}-{s.end:.2f} s, beats {s.first_beat}-"
              f"{s.first_beat + s.n_beats - 1}, {s.bpm_min:.2f}-{s.bpm_max:.2f} bpm ({s.kind.value}); "
              f"sizes at its fastest, {s.bpm_max:.2f} bpm (omega = {answers[0].omega:.4g} rad/s)")
        _print_answers(answers)
    print("(every size certified by the checker at the tempo it names; a section's slower beats are "
          "certified for a show by `quadopt show`)")
    return EXIT_OK

