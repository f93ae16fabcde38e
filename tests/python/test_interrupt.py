"""Ctrl-C stops long calls: SIGINT during simulate()/sweep()/locate() raises KeyboardInterrupt soon
after, instead of running to the end (minutes here). The bound is generous: this checks
that the call stops, it is not a speed test."""
import os
import signal
import threading
import time

import numpy as np
import pytest

import dcoupling

LONG_FORMATION = {
    "task": "formation", "formation": [[0, 0], [10, 0], [10, 10], [0, 10], [5, 15], [15, 5]],
    "start": {"perturbation": 3}, "controller": {"gain": -1},
    "noise": {"model": "uniform", "magnitude": 0.1},  # noisy: W never drops below 0
    "simulation": {"dt": 0.001, "duration": 1.0e5, "converged_below": 0, "record_every": 1000000},
}
LONG_HOMING = {
    "task": "homing", "anchors": [[-5, -5], [5, -5], [0, 5]], "controller": {"gain": -1},
    "agents": [{"start": [3, 4]}] * 8, "noise": {"model": "gaussian", "magnitude": 0.1},
    "simulation": {"dt": 0.001, "duration": 1.0e5, "converged_below": 0, "record_every": 1000000},
}


def interrupted_after(call, delay=0.3):
    timer = threading.Timer(delay, os.kill, (os.getpid(), signal.SIGINT))
    start = time.monotonic()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            call()
    finally:
        timer.cancel()
    return time.monotonic() - start


@pytest.mark.parametrize("scenario", [LONG_FORMATION, LONG_HOMING], ids=["formation", "homing"])
def test_simulate_stops_on_ctrl_c(scenario):
    s = dcoupling.scenario_from_dict(scenario)
    assert interrupted_after(lambda: dcoupling.simulate(s)) < 10.0
    # The module is usable afterwards.
    short = dict(scenario, simulation={"dt": 0.01, "duration": 0.1})
    assert dcoupling.simulate(dcoupling.scenario_from_dict(short)).steps == 10


def test_sweep_stops_on_ctrl_c():
    s = dcoupling.scenario_from_dict(dict(LONG_FORMATION, simulation={"dt": 0.001, "duration": 100, "converged_below": 0}))
    assert interrupted_after(lambda: dcoupling.sweep(s, rotations=(0, 360, 1), trials=1000, threads=2)) < 10.0


def long_ranges(epochs):
    """Exact ranges from one tag on a circle to four anchors, `epochs` epochs: numpy columns."""
    anchors = np.array([[-10.0, -10.0], [10.0, -10.0], [10.0, 10.0], [-10.0, 10.0]])
    t = np.arange(epochs) * 0.01
    path = np.column_stack([5 * np.cos(t), 5 * np.sin(t)])
    ranges = {"t": np.repeat(t, 4), "epoch": np.repeat(np.arange(epochs), 4), "anchor_id": np.tile(np.arange(4), epochs),
              "tag_id": np.zeros(4 * epochs, dtype=np.int64),
              "range": np.linalg.norm(np.repeat(path, 4, axis=0) - np.tile(anchors, (epochs, 1)), axis=1)}
    return anchors, ranges


@pytest.mark.parametrize("options", [{}, {"smooth": True}], ids=["single-epoch", "smoothed"])
def test_locate_stops_on_ctrl_c(options):
    # 2 * 10^6 epochs: several seconds of fixes (and a whole-track smoother) at least; SIGINT
    # 0.3 s in stops the reading of the columns (the pipeline polls every 4096 rows).
    anchors, ranges = long_ranges(2_000_000)
    assert interrupted_after(lambda: dcoupling.locate(anchors, ranges, **options)) < 10.0
    # The module is usable afterwards: the same call on a short prefix.
    short = {key: column[:400] for key, column in ranges.items()}
    positions, summary = dcoupling.locate(anchors, short, **options)
    assert len(positions["x"]) == 100 and summary["epochs"]["in_window"] == 100


def test_calls_from_several_threads_run_and_agree():
    # One call occupies the shared worker; the others get threads of their own.
    # 1e5 noisy steps: long enough to take the worker path (short runs stay on the calling thread).
    s = dcoupling.scenario_from_dict(dict(LONG_FORMATION, simulation={"dt": 0.001, "duration": 100, "converged_below": 0}))
    expected = [dcoupling.simulate(s, seed=k, record=False).summary["final"] for k in range(4)]
    got = [None] * 4

    def run(k):
        got[k] = dcoupling.simulate(s, seed=k, record=False).summary["final"]

    threads = [threading.Thread(target=run, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert got == expected
