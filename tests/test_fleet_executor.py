"""The fleet check on an executor: a local process pool and a Dask cluster give the serial report."""

from __future__ import annotations

import math
from concurrent.futures import ProcessPoolExecutor

import pytest

from quadopt import Vehicle
from quadopt.shows import Choreography, Segment
from quadopt.shows.fleet import Drone, Fleet, run_fleet
from quadopt.shows.library import build

CF = Vehicle.preset("crazyflie2")


def _fleet() -> Fleet:
    sway = Segment(build("side_to_side", omega=1.0, amplitude=0.3, direction=(1, 0, 0),
                         centre=(0, 0, 1.2)), 4, periods=1)
    ring = Segment(build("circle", omega=1.0, radius=0.4, centre=(0, 0, 1.2)), 8, periods=1)
    # lead-in and lead-out: the take-off rises to a hover, not straight into the sway (matching
    # the sway's snap from rest over 8 beats swings the path 0.9 m sideways)
    show = Choreography((sway, ring), 100, transition_beats=4, lead_in_beats=4, lead_out_beats=4)
    return Fleet(tuple(Drone(f"cf{i}", show, position=(1.2 * (i % 3), 1.2 * (i // 3), 0.0),
                             phase=math.pi * (i % 2), takeoff_beats=8, landing_beats=8)
                       for i in range(6)))


@pytest.fixture(scope="module")
def serial():
    return run_fleet(_fleet(), CF)


def test_a_process_pool_gives_the_serial_report(serial):
    with ProcessPoolExecutor(max_workers=2) as pool:
        parallel = run_fleet(_fleet(), CF, executor=pool)
    assert parallel.as_dict() == serial.as_dict()  # bit for bit: the same checks, elsewhere


def test_a_dask_cluster_gives_the_serial_report(serial):
    import distributed  # the `dask` extra, installed by `make test`: a missing one fails here

    # in-process workers keep the test quick and quiet; the executor interface is the same one a
    # multi-machine cluster's Client.get_executor() gives
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        parallel = run_fleet(_fleet(), CF, executor=client.get_executor())
    assert parallel.as_dict() == serial.as_dict()
    assert serial.feasible and len(serial.drones) == 6


def test_the_warmed_local_pool_gives_the_serial_report(serial):
    # what `quadopt show --workers N` uses: workers that load the compiled checker before their
    # first task, started by "spawn" too (macOS, Windows; Linux's default from Python 3.14)
    import multiprocessing

    from quadopt.errors import InvalidInput
    from quadopt.shows.fleet import local_pool, warm_worker

    with local_pool(2, CF) as pool:
        assert run_fleet(_fleet(), CF, executor=pool).as_dict() == serial.as_dict()
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=1, mp_context=ctx, initializer=warm_worker,
                             initargs=("crazyflie2",)) as pool:
        assert run_fleet(_fleet(), CF, executor=pool).as_dict() == serial.as_dict()
    with pytest.raises(InvalidInput, match="workers"):
        local_pool(0)
