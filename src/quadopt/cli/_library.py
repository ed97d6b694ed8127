"""``quadopt library``: every named primitive, its parameters and units, and its size at a tempo."""

from __future__ import annotations

import argparse

import numpy as np

from quadopt.cli._common import EXIT_OK, envelope_json, envelope_words, optional_module, print_json
from quadopt.cli._tempo import tempo_envelope


def cmd_library(args: argparse.Namespace) -> int:
    """Every named primitive with its parameters and units; with --bpm the largest sizes there."""
    from quadopt.physics.vehicle import as_vehicle
    from quadopt.trajectories.builders import BUILDERS, UNITS

    library = optional_module("shows.library")
    answers = {}
    vehicle = envelope = None
    if args.bpm is not None:
        vehicle = as_vehicle(args.vehicle, "--vehicle")
        envelope = tempo_envelope(args.envelope, vehicle)  # the same question as `quadopt tempo`
        answers = {a.name: a for a in library.what_at_tempo(vehicle, args.bpm, args.beats_per_period,
                                                             envelope=envelope)}
    entries = []
    for name, b in BUILDERS.items():
        params = [{"name": p, "unit": UNITS.get(p, ""), "required": p not in b.defaults,
                   **({"default": np.asarray(b.defaults[p]).tolist()} if p in b.defaults else {})}
                  for p in b.parameters]
        entry = {"name": name, "size": b.size, "description": b.description.replace("``", ""),
                 "parameters": params}
        if name in answers:
            entry["max_size"] = answers[name].max_size
            entry["omega_rad_s"] = answers[name].omega
        entries.append(entry)
    if args.json:
        print_json({"command": "library", "bpm": args.bpm, "beats_per_period": args.beats_per_period,
                     "vehicle": None if vehicle is None else vehicle.name,
                     "envelope": envelope_json(envelope), "primitives": entries})
        return EXIT_OK
    print("named primitives (problem files: builder = NAME or library = NAME; Python: "
          "quadopt.library.build(NAME, ...))")
    for e in entries:
        print(f"\n  {e['name']}: {e['description']}")
        for p in e["parameters"]:
            given = "required" if p["required"] else f"default {p['default']}"
            size = "  (size)" if p["name"] == e["size"] else ""
            print(f"    {p['name']:<13} {p['unit']:<32} {given}{size}")
        if "max_size" in e:
            print(f"    at {args.bpm:g} bpm, {args.beats_per_period:g} beats per period (omega = "
                  f"{e['omega_rad_s']:.4g} rad/s) on {vehicle.name}: {e['size']} <= {e['max_size']:.4g} "
                  "(certified by the checker)")
    if args.bpm is not None:
        print(f"\n(the sizes keep the {envelope_words(envelope)})")
    else:
        print("\n(add --bpm BPM for the largest size of each at that tempo, certified)")
    return EXIT_OK

