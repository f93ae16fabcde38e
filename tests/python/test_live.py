"""dcoupling.Live: the live runtime's step API in process, against the estimator's maths and
against `dcoupling live` on the same lines (the same numbers, bit for bit)."""
import json
import os
import subprocess

import numpy as np
import pytest

import dcoupling

HOMING = {
    "task": "homing",
    "anchors": [[-5, -5], [5, -5], [0, 5]],
    "controller": {"gain": -5, "pairs": "all"},
    "agents": [{"start": [3, 4], "target": [0, 0]}, {"start": [-6, 2], "target": [1, -1]}],
    "simulation": {"integrator": "euler", "dt": 0.01, "duration": 1},
}


def test_exact_ranges_give_the_position_and_the_gain_times_the_error(rng):
    live = dcoupling.Live(dcoupling.scenario_from_dict(HOMING))
    anchors = np.array(HOMING["anchors"], float)
    assert (live.dimension, live.agent_count, live.anchor_count) == (2, 2, 3)
    for k in range(20):
        x = rng.uniform(-4, 4, 2)
        out = live.step(k % 2, 0.01 * k, np.linalg.norm(anchors - x, axis=1))
        target = np.array(HOMING["agents"][k % 2]["target"], float)
        assert out["status"] == "ok" and out["agent"] == k % 2 and out["ranges"] == 3
        np.testing.assert_allclose(out["estimate"], x, atol=1e-12)
        np.testing.assert_allclose(out["command"], -5.0 * (x - target), atol=1e-11)
        assert out["covariance"] is None


def test_too_few_ranges_hold_and_zero_commands_stop():
    live = dcoupling.Live(dcoupling.scenario_from_dict(HOMING))
    out = live.step(1, 0.0, [3.0, np.nan, np.nan])
    assert out["status"] == "held" and np.all(out["command"] == 0)  # the target held: no motion
    np.testing.assert_array_equal(out["estimate"], [1, -1])
    stopped = live.zero(0, 0.5, "stopped")
    assert stopped["status"] == "stopped" and np.all(stopped["command"] == 0)
    with pytest.raises(ValueError):
        live.step(0, 0.0, [1.0, 2.0])  # one range per anchor
    with pytest.raises(IndexError):
        live.step(2, 0.0, [1.0, 2.0, 3.0])


def test_tracking_reports_a_covariance():
    live = dcoupling.Live(dcoupling.scenario_from_dict(HOMING), track=True, range_sigma=0.05)
    anchors = np.array(HOMING["anchors"], float)
    x = np.array([1.5, -0.5])
    for k in range(30):
        out = live.step(0, 0.1 * k, np.linalg.norm(anchors - x, axis=1))
    assert out["covariance"].shape == (2, 2)
    np.testing.assert_allclose(out["estimate"], x, atol=1e-6)


def test_the_same_numbers_as_dcoupling_live(rng, tmp_path):
    binary = os.environ.get("DCOUPLING_BINARY")
    if not binary or not os.path.exists(binary):
        pytest.skip("the dcoupling binary is not available (DCOUPLING_BINARY)")
    path = tmp_path / "s.yaml"
    path.write_text(json.dumps(HOMING))  # JSON is YAML
    live = dcoupling.Live(dcoupling.load_scenario(str(path)))
    anchors = np.array(HOMING["anchors"], float)
    lines, expected = [], []
    for e in range(50):
        agent = e % 2
        ranges = np.linalg.norm(anchors - rng.uniform(-4, 4, 2), axis=1) + rng.normal(0, 0.05, 3)
        if e % 7 == 3:
            ranges[1] = np.nan  # a dropout: held
        for i, r in enumerate(ranges):
            if not np.isnan(r):
                lines.append(f"{e * 0.01!r},{e},{i},{agent},{r!r}")
        lines.append(f"{e * 0.01!r},{e},,{agent},")
        expected.append(live.step(agent, e * 0.01, ranges))
    done = subprocess.run([binary, "live", str(path)], input="\n".join(lines) + "\n", capture_output=True,
                          text=True, check=True)
    got = [json.loads(line) for line in done.stdout.splitlines()]
    assert len(got) == len(expected)
    for g, x in zip(got, expected):
        assert g["status"] == x["status"] and g["agent"] == x["agent"]
        assert g["estimate"] == list(x["estimate"]) and g["command"] == list(x["command"])
