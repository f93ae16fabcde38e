"""simulate() against numpy oracles written here: a homing Euler path, a formation Euler path."""
import numpy as np
import pytest

import dcoupling


def homing_dict(**over):
    d = {
        "task": "homing",
        "anchors": [[-5, -5], [5, -5], [0, 5], [6, 6]],
        "anchor_error": {"rotation": 30, "translation": [1, -2]},
        "controller": {"gain": -2.0, "pairs": "all"},
        "agents": [{"start": [3, 4], "target": [0, 0]}, {"start": [-6, 2], "target": [1, -1]}],
        "seed": 3,
        "simulation": {"integrator": "euler", "dt": 0.01, "duration": 1.5, "converged_below": 0},
    }
    d.update(over)
    return d


def rotation(deg):
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    return np.array([[c, -s], [s, c]])


def ls_estimate(believed, distances):
    """The least-squares position from all anchor pairs (the paper's K (h - b))."""
    p = len(believed)
    rows = [(i, j) for i in range(p) for j in range(i + 1, p)]
    A = np.array([-2.0 * (believed[i] - believed[j]) for i, j in rows])
    sq = np.sum(believed ** 2, axis=1)
    rhs = np.array([distances[i] ** 2 - distances[j] ** 2 - sq[i] + sq[j] for i, j in rows])
    return np.linalg.lstsq(A, rhs, rcond=None)[0]


def test_homing_euler_path_matches_oracle():
    s = dcoupling.scenario_from_dict(homing_dict())
    r = dcoupling.simulate(s)
    believed = np.array(homing_dict()["anchors"], dtype=float)
    true = believed @ rotation(30).T + np.array([1.0, -2.0])
    np.testing.assert_allclose(s.true_anchors, true, atol=1e-12)
    C, dt, steps = -2.0 * np.eye(2), 0.01, 150
    assert r.status == "max_time" and r.steps == steps
    assert r.t.shape == (steps + 1,) and r.positions.shape == (steps + 1, 2, 2)
    assert r.metric.shape == (steps + 1, 2) and r.recorded.all()
    np.testing.assert_allclose(r.t, np.arange(steps + 1) * dt, rtol=0, atol=1e-12)
    # t as trajectory.csv writes it: k dt rounded to 15 significant digits (0.35, not 0.35000000000000003).
    assert r.t.tolist() == [float("%.15g" % (k * dt)) for k in range(steps + 1)]
    assert r.t[35] == 0.35 and 35 * dt != 0.35
    equilibria = np.array(r.summary["prediction"]["equilibrium"])
    for k, agent in enumerate(homing_dict()["agents"]):
        x, target = np.array(agent["start"], float), np.array(agent["target"], float)
        for i in range(steps + 1):
            est = ls_estimate(believed, np.linalg.norm(true - x, axis=1))
            np.testing.assert_allclose(r.positions[i, k], x, rtol=1e-10, atol=1e-10)
            np.testing.assert_allclose(r.estimates[i, k], est, rtol=1e-10, atol=1e-10)
            assert r.metric[i, k] == pytest.approx(np.sum((x - equilibria[k]) ** 2), rel=1e-9, abs=1e-12)
            x = x + dt * C @ (est - target)


def test_homing_prediction_is_the_summarys():
    s = dcoupling.scenario_from_dict(homing_dict())
    p = dcoupling.predict(s)
    assert p == dcoupling.simulate(s).summary["prediction"]
    # C T^T for T = R(30): eigenvalues -2 e^{-+i 30 deg}.
    eig = sorted((complex(*z) for z in p["eigenvalues"]), key=lambda z: (z.real, z.imag))
    expected = sorted([-2 * np.exp(-1j * np.radians(30)), -2 * np.exp(1j * np.radians(30))], key=lambda z: (z.real, z.imag))
    np.testing.assert_allclose([z.real for z in eig], [z.real for z in expected], atol=1e-12)
    assert p["stable"] is True


def test_agents_that_stop_are_nan_after_their_last_sample():
    d = homing_dict(simulation={"dt": 0.01, "duration": 20, "converged_below": 1e-6})
    d["anchor_error"] = {"rotation": 0}
    d["agents"] = [{"start": [0.1, 0], "target": [0, 0]}, {"start": [8, 8], "target": [0, 0]}]
    r = dcoupling.simulate(dcoupling.scenario_from_dict(d))
    last = [np.flatnonzero(r.recorded[:, k])[-1] for k in range(2)]
    assert last[0] < last[1] == len(r.t) - 1
    assert np.isnan(r.positions[last[0] + 1:, 0]).all() and not np.isnan(r.positions[: last[0] + 1, 0]).any()
    s = r.summary["agents"]
    assert r.positions[last[0], 0].tolist() == s[0]["final"] and r.metric[last[0], 0] == s[0]["final_V"]


def formation_dict(**over):
    d = {
        "task": "formation",
        "formation": [[0, 0], [10, 0], [10, 10], [0, 10], [5, 14]],
        "start": {"perturbation": 3, "rotation": 20, "translation": [4, -2]},
        "controller": {"law": "distance-coupled", "gain": -1.5},
        "seed": 7,
        "simulation": {"dt": 0.02, "duration": 1.0, "converged_below": 0},
    }
    d.update(over)
    return d


def oracle_W(X, Y):
    """eq:formation_error: the sum of residual norms after the best proper rigid motion of X onto Y."""
    xc, yc = X.mean(axis=0), Y.mean(axis=0)
    U, _, Vt = np.linalg.svd((X - xc).T @ (Y - yc))
    D = np.eye(X.shape[1])
    D[-1, -1] = np.sign(np.linalg.det(Vt.T @ U.T))
    R = Vt.T @ D @ U.T
    return np.sum(np.linalg.norm((X - xc) @ R.T + yc - Y, axis=1))


def test_formation_euler_path_matches_oracle():
    s = dcoupling.scenario_from_dict(formation_dict())
    r = dcoupling.simulate(s)
    target = s.formation
    X = s.start_positions
    assert X.shape == (5, 2) and r.positions.shape == (51, 5, 2) and r.metric.shape == (51,)
    C, dt = -1.5 * np.eye(2), 0.02
    for i in range(51):
        # Agent k locates itself from its ranges to the others, the target formation as anchors.
        est = np.array([ls_estimate(target, np.linalg.norm(X - X[k], axis=1)) for k in range(5)])
        np.testing.assert_allclose(r.positions[i], X, rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(r.estimates[i], est, rtol=1e-9, atol=1e-9)
        assert r.metric[i] == pytest.approx(oracle_W(X, target), rel=1e-8, abs=1e-10)
        X = X + dt * (est - target) @ C.T
    assert r.summary["start"] == s.start_positions.tolist()


def test_seed_override_and_record_off():
    s = dcoupling.scenario_from_dict(formation_dict())
    a = dcoupling.simulate(s, seed=99)
    b = dcoupling.simulate(dcoupling.scenario_from_dict(formation_dict(seed=99)))
    assert a.positions.tolist() == b.positions.tolist() and a.summary["seed"] == 99
    assert dcoupling.simulate(s).positions.tolist() != a.positions.tolist()
    c = dcoupling.simulate(s, record=False)
    assert c.positions is None and c.summary["final_W"] == dcoupling.simulate(s).summary["final_W"]


def test_gradient_law_has_no_estimates():
    d = formation_dict(controller={"law": "gradient", "gain": 0.01})
    r = dcoupling.simulate(dcoupling.scenario_from_dict(d))
    assert r.estimates is None and r.positions.shape == (51, 5, 2)
    assert dcoupling.scenario_from_dict(d).gain == 0.01


def test_arrays_are_owned_and_writable():
    r = dcoupling.simulate(dcoupling.scenario_from_dict(formation_dict()))
    for a in (r.t, r.positions, r.estimates, r.metric):
        assert a.flags.c_contiguous and a.flags.writeable and a.flags.owndata is False  # handed over, not copied
        assert a.dtype == np.float64


def test_double_integrator_states_are_the_velocity_the_positions_follow():
    # Euler: x_{i+1} = x_i + dt v_i exactly, v from the recorded states (an identity, not a fit).
    s = dcoupling.scenario_from_dict(formation_dict(agent_model={"dynamics": "double-integrator", "damping": 3.0}))
    r = dcoupling.simulate(s)
    assert r.state_names == ["vx", "vy"] and r.states.shape == (51, 5, 2)
    np.testing.assert_array_equal(r.states[0], np.zeros((5, 2)))  # starts at rest
    np.testing.assert_allclose(r.positions[1:], r.positions[:-1] + 0.02 * r.states[:-1], rtol=0, atol=1e-12)
    assert np.abs(r.states[-1]).max() > 0.1
    h = dcoupling.simulate(dcoupling.scenario_from_dict(homing_dict(agent_model={"dynamics": "double-integrator",
                                                                                 "damping": 2.0})))
    assert h.state_names == ["vx", "vy"] and h.states.shape == h.positions.shape
    np.testing.assert_allclose(h.positions[1:], h.positions[:-1] + 0.01 * h.states[:-1], rtol=0, atol=1e-12)


def test_unicycle_heading_and_single_integrator_has_no_states():
    d = homing_dict(agent_model={"dynamics": "unicycle", "offset": 0.2})
    d["agents"][0]["heading"] = 90
    r = dcoupling.simulate(dcoupling.scenario_from_dict(d))
    assert r.state_names == ["heading"] and r.states.shape == r.metric.shape + (1,)
    assert r.states[0, 0, 0] == pytest.approx(90) and r.states[0, 1, 0] == 0
    # The heading turns toward the commanded motion: agent 0 leaves facing +y, its path bends.
    assert abs(r.states[-1, 0, 0] - 90) > 1
    plain = dcoupling.simulate(dcoupling.scenario_from_dict(homing_dict()))
    assert plain.states is None and plain.state_names == []


def test_homing_waypoints_switch_the_target_in_force():
    """agents[].waypoints through scenario_from_dict: the numpy Euler oracle switches target at t = 0.5."""
    d = homing_dict(agents=[{"start": [3, 4], "waypoints": [{"t": 0, "target": [0, 0]}, {"t": 0.5, "target": [2, 1]}]}])
    s = dcoupling.scenario_from_dict(d)
    r = dcoupling.simulate(s)
    believed = np.array(d["anchors"], dtype=float)
    true = believed @ rotation(30).T + np.array([1.0, -2.0])
    C, dt = -2.0 * np.eye(2), 0.01
    waypoints = r.summary["agents"][0]["waypoints"]
    assert [w["t"] for w in waypoints] == [0.0, 0.5]
    assert r.summary["agents"][0]["in_force"]["waypoint"] == 1
    x = np.array([3.0, 4.0])
    for i in range(r.steps + 1):
        k = 1 if i >= 50 else 0
        target = np.array(waypoints[k]["target"])
        equilibrium = np.array(waypoints[k]["equilibrium"])
        np.testing.assert_allclose(r.positions[i, 0], x, rtol=1e-10, atol=1e-10)
        assert r.metric[i, 0] == pytest.approx(np.sum((x - equilibrium) ** 2), rel=1e-9, abs=1e-12)
        x = x + dt * C @ (ls_estimate(believed, np.linalg.norm(true - x, axis=1)) - target)
    # The switch moved the equilibrium (so the V comparison above covers both targets).
    assert not np.allclose(waypoints[0]["equilibrium"], waypoints[1]["equilibrium"])


@pytest.mark.parametrize("seed,message", [
    (-1, "seed: expected a whole number from 0 to 18446744073709551615, got -1"),
    (2**64, "seed: expected a whole number from 0 to 18446744073709551615, got 18446744073709551616"),
    (1.5, "seed: expected a whole number, got 1.5"),
    ("7", "seed: expected a whole number, got '7'"),
])
def test_a_bad_seed_is_named(seed, message):
    s = dcoupling.scenario_from_dict(homing_dict())
    with pytest.raises(ValueError) as e:
        dcoupling.simulate(s, seed=seed)
    assert str(e.value) == message


def test_a_whole_seed_of_another_type_is_the_int():
    s = dcoupling.scenario_from_dict(formation_dict())  # a seeded start: the seed matters
    a = dcoupling.simulate(s, seed=7)
    assert dcoupling.simulate(s, seed=8).positions.tolist() != a.positions.tolist()
    for same in (np.uint64(7), np.int32(7), 7.0):
        np.testing.assert_array_equal(dcoupling.simulate(s, seed=same).positions, a.positions)


def test_safety_block_through_a_dict_and_its_record():
    # Four robots swapping across the centre: the record says none came within 2 radius.
    base = {
        "task": "homing",
        "anchors": [[-6, -6], [6, -6], [6, 6], [-6, 6]],
        "controller": {"gain": -1},
        "agents": [
            {"start": [2, 0], "target": [-2, 0.05]},
            {"start": [-2, 0], "target": [2, -0.05]},
            {"start": [0, 2], "target": [0.05, -2]},
            {"start": [0, -2], "target": [-0.05, 2]},
        ],
        "agent_model": {"max_speed": 1},
        "simulation": {"dt": 0.02, "duration": 8, "converged_below": 0.01},
    }
    plain = dcoupling.simulate(dcoupling.scenario_from_dict(base))
    assert plain.safety is None
    d = np.linalg.norm(plain.positions[:, :, None, :] - plain.positions[:, None, :, :], axis=-1)
    d[:, np.arange(4), np.arange(4)] = np.inf
    assert np.nanmin(d) < 0.4  # without the filter they pass closer than 2 radius
    safe = dcoupling.simulate(dcoupling.scenario_from_dict(dict(base, safety={"radius": 0.2, "margin": "auto"})))
    assert safe.safety["collisions"] == 0
    assert safe.safety["min_distance"] >= 0.4
    d = np.linalg.norm(safe.positions[:, :, None, :] - safe.positions[:, None, :, :], axis=-1)
    d[:, np.arange(4), np.arange(4)] = np.inf
    # The record also counts stopped agents where they stopped (NaN in positions): its minimum is at most this.
    assert np.nanmin(d) >= safe.safety["min_distance"] - 1e-9
    assert safe.summary["safety"]["collisions"] == 0
    with pytest.raises(Exception, match="safety.gamma"):
        dcoupling.scenario_from_dict(dict(base, safety={"radius": 0.2, "gamma": 500}))
