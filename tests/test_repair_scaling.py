"""The repair's scaling guard (quadopt.optimisation._scaling): the grid screen that spares it a
check only ever rejects what the checker rejects, and the guard's answer is the unscreened one."""

from __future__ import annotations

import math

import numpy as np
import pytest

from quadopt import Vehicle, check, figure1
from quadopt.optimisation import _scaling
from quadopt.optimisation._bracket import Checker
from quadopt.optimisation._settings import DEFAULT_REPAIR
from quadopt.trajectories.fourier import as_yaw

FMA = Vehicle.preset("fma2011")


@pytest.mark.parametrize("period", [4.0, 3.0, 2.5])
def test_the_screen_rejects_only_what_the_checker_rejects(period):
    intent = figure1().with_omega(2 * math.pi / period)
    checker = Checker(FMA, as_yaw(0.0))
    screened = 0
    for c in np.linspace(0.0, 1.0, 41):
        prim = intent.scaled(float(c))
        if _scaling._certainly_violated(prim, checker, DEFAULT_REPAIR):
            screened += 1
            assert not check(prim, FMA).feasible, c
    assert screened > 0  # the screen is exercised: the intents fail beyond some scale


@pytest.mark.parametrize(("period", "distance"), [(4.0, 0.2431), (4.0, 0.05), (3.0, 0.6740), (3.0, 0.9)])
def test_the_guard_answers_as_without_the_screen(monkeypatch, period, distance):
    intent = figure1().with_omega(2 * math.pi / period)
    screened = _scaling._scaling_guard(intent, Checker(FMA, as_yaw(0.0)), distance, DEFAULT_REPAIR)
    monkeypatch.setattr(_scaling, "_certainly_violated", lambda *args: False)
    plain = _scaling._scaling_guard(intent, Checker(FMA, as_yaw(0.0)), distance, DEFAULT_REPAIR)
    assert screened[0] == plain[0]
    assert (screened[1] is None) == (plain[1] is None)
    if plain[1] is not None:
        assert screened[1].margin == plain[1].margin
