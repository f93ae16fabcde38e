"""The same scenario through dcoupling.simulate / sweep and through the command line: the
same numbers to the last bit (CSV text parsed back, compared as float.hex)."""
import csv
import json

import numpy as np
import pytest

import dcoupling


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


def hexes(values):
    return [float(v).hex() for v in values]


def by_agent_rows(result, agent, with_estimates):
    """Result samples of one agent as trajectory.csv writes them: t, agent, coords, est_coords."""
    rows = []
    recorded = result.recorded[:, agent] if result.recorded is not None else np.ones(len(result.t), bool)
    for i in np.flatnonzero(recorded):
        row = [result.t[i], agent, *result.positions[i, agent]]
        if with_estimates:
            row += list(result.estimates[i, agent])
        rows.append(row)
    return rows


@pytest.mark.parametrize("example", ["formation.yaml", "formation_gradient.yaml", "homing.yaml", "homing_3d.yaml"])
def test_run_outputs_are_bit_identical(cli, source_dir, tmp_path, example):
    path = source_dir / "examples" / example
    cli("run", path, "--out", tmp_path)
    result = dcoupling.simulate(dcoupling.load_scenario(path))

    header, rows = read_csv(tmp_path / "trajectory.csv")
    with_estimates = any(h.startswith("est_") for h in header)
    assert with_estimates == (result.estimates is not None)
    m = result.positions.shape[1]
    expected = [r for k in range(m) for r in by_agent_rows(result, k, with_estimates)]
    rows = sorted(rows, key=lambda r: int(r[1]))  # the CLI streams in time order; stable within an agent
    assert len(rows) == len(expected)
    for got, want in zip(rows, expected):
        assert int(got[1]) == want[1]
        assert float(got[0]).hex() == want[0].hex()  # Result.t is rounded as the CLI writes t
        assert hexes(got[2:]) == hexes(want[2:])

    header, rows = read_csv(tmp_path / "metrics.csv")
    if header == ["t", "W"]:
        assert hexes(r[0] for r in rows) == hexes(result.t)
        assert hexes(r[1] for r in rows) == hexes(result.metric)
    else:
        assert header == ["t", "agent", "V"]
        want = [(result.t[i], k, result.metric[i, k]) for k in range(m) for i in np.flatnonzero(result.recorded[:, k])]
        rows = sorted(rows, key=lambda r: int(r[1]))
        assert [(float(t).hex(), int(k), float(v).hex()) for t, k, v in rows] == [
            (t.hex(), k, v.hex()) for t, k, v in want]

    with open(tmp_path / "summary.json") as f:
        summary = json.load(f)
    assert summary == result.summary  # same keys, same values (JSON numbers round-trip)
    assert result.time == summary["time"] == result.t[-1]
    assert list(summary) == list(result.summary)
    assert dcoupling.predict(dcoupling.load_scenario(path)) == summary.get("prediction")


@pytest.mark.parametrize("example,rotations,perturbations,vary", [
    ("homing.yaml", (-180, 180, 60), None, None),
    ("formation.yaml", (0, 180, 45), None, None),
    ("formation.yaml", None, (0, 10, 5), None),
    ("homing.yaml", (0, 90, 90), (0, 2, 1), None),
    # Scenario keys (--vary): gain -5 is stable, positive gains diverge; the noise axis
    # sweeps 0.15 as written (3 x 0.05 rounded) and the rotation axis comes first.
    ("homing.yaml", (0, 180, 180), None, {"controller.gain": (-5, 5, 5)}),
    ("homing.yaml", None, None, {"controller.gain": (-6, -2, 2), "noise.magnitude": (0, 0.15, 0.05)}),
    ("formation.yaml", None, (0, 10, 10), {"controller.gain": (-6, -2, 2)}),
])
def test_sweep_counts_match_roa_csv(cli, source_dir, tmp_path, example, rotations, perturbations, vary):
    path = source_dir / "examples" / example
    args = ["sweep", path, "--trials", 6, "--threads", 2, "--out", tmp_path]
    if rotations:
        args += ["--rotations", ":".join(map(str, rotations))]
    if perturbations:
        args += ["--perturbations", ":".join(map(str, perturbations))]
    for key, (lo, hi, step) in (vary or {}).items():
        args += ["--vary", f"{key}={lo}:{hi}:{step}"]
    cli(*args)
    header, rows = read_csv(tmp_path / "roa.csv")
    columns = dcoupling.sweep(dcoupling.load_scenario(path), rotations=rotations, perturbations=perturbations,
                              trials=6, threads=1, vary=vary)
    if vary:
        assert set(vary) <= set(columns)
    assert list(columns) == header
    for k, name in enumerate(header):
        got = [r[k] for r in rows]
        if columns[name].dtype == bool:
            assert columns[name].astype(int).tolist() == [int(v) for v in got]
        elif columns[name].dtype.kind == "U":  # the verdict: stable | marginal | unstable
            assert columns[name].tolist() == got
        elif columns[name].dtype.kind == "i":
            assert columns[name].tolist() == [int(v) for v in got]
        else:
            assert hexes(columns[name]) == hexes(got)


SAFETY_SWAP = """task: homing
anchors: [[-6, -6], [6, -6], [6, 6], [-6, 6]]
controller: {gain: -1}
agents:
  - {start: [2, 0], target: [-2, 0]}
  - {start: [-2, 0], target: [2, 0]}
  - {start: [0, 2], target: [0, -2]}
  - {start: [0, -2], target: [0, 2]}
agent_model: {max_speed: 1}
simulation: {dt: 0.02, duration: 5, converged_below: 0.01}
safety: {radius: 0.2, gamma: 5, boundary: [[-4, -4], [4, 4]], neighbours: 3, deadlock: {time: 1}}
"""


def test_a_safety_sweep_returns_the_deadlock_and_collision_columns(cli, tmp_path):
    """roa.csv's deadlock/collision columns for a safety scenario, same counts as the command
    line: the exact symmetric swap pins at the centre at radius 0.2 (every trial deadlocks,
    none collides); at 2.2 the discs overlap from the start (every trial collides)."""
    path = tmp_path / "swap.yaml"
    path.write_text(SAFETY_SWAP)
    cli("sweep", path, "--vary", "safety.radius=0.2:2.2:2", "--trials", 2, "--figures", "none",
        "--out", tmp_path / "out")
    header, rows = read_csv(tmp_path / "out" / "roa.csv")
    columns = dcoupling.sweep(dcoupling.load_scenario(path), vary={"safety.radius": (0.2, 2.2, 2)},
                              trials=2, threads=2)
    assert list(columns) == header
    assert header[-4:] == ["deadlock_trials", "deadlock_rate", "collision_trials", "collision_rate"]
    for name in header[-4:]:
        kind = columns[name].dtype.kind
        assert kind == ("i" if name.endswith("_trials") else "f"), (name, columns[name].dtype)
        want = [int(r[header.index(name)]) if kind == "i" else float(r[header.index(name)]) for r in rows]
        assert columns[name].tolist() == want, name
    assert columns["deadlock_trials"].tolist() == [2, columns["deadlock_trials"][1]]
    assert columns["collision_trials"].tolist() == [0, 2]
    assert columns["collision_rate"].tolist() == [0.0, 1.0]
    assert np.array_equal(columns["deadlock_rate"], columns["deadlock_trials"] / columns["trials"])
    # Without the block: none of these columns (as roa.csv).
    no_safety = tmp_path / "plain.yaml"
    no_safety.write_text(SAFETY_SWAP.split("safety:")[0])
    assert "deadlock_trials" not in dcoupling.sweep(dcoupling.load_scenario(no_safety), rotations=(0, 0, 1),
                                                    trials=1)


def test_sweep_vary_on_a_dict_scenario():
    """A scenario built from a dict keeps its text, so its keys can be swept too; the values
    are the ones written (0.15, not 0.15000000000000002) and each value gets its own checks."""
    s = dcoupling.scenario_from_dict({
        "task": "homing", "anchors": [[-5, -5], [5, -5], [0, 5]],
        "controller": {"gain": -1}, "agents": [{"start": [3, 4]}],
        "simulation": {"dt": 0.01, "duration": 20, "converged_below": 1e-6, "diverged_above": 1e3},
    })
    columns = dcoupling.sweep(s, vary={"controller.gain": (-1, 1, 1), "agents[0].start[0]": (0, 0.15, 0.05)},
                              trials=2, threads=2)
    assert list(columns)[:2] == ["controller.gain", "agents[0].start[0]"]
    assert columns["controller.gain"].tolist() == [-1.0] * 4 + [0.0] * 4 + [1.0] * 4
    assert columns["agents[0].start[0]"].tolist() == [0.0, 0.05, 0.1, 0.15] * 3
    # u = C (x - x_eq): C = -I converges, C = +I diverges, C = 0 never moves.
    assert columns["converged"].tolist()[:4] == [2] * 4
    assert columns["diverged"].tolist()[8:] == [2] * 4
    assert columns["undecided"].tolist()[4:8] == [2] * 4
    with pytest.raises(dcoupling.InputError, match="simulation.dt"):
        dcoupling.sweep(s, vary={"simulation.dt": (0, 0.01, 0.01)}, trials=1)
    with pytest.raises(ValueError, match="vary"):
        dcoupling.sweep(s, vary={"controller..gain": (0, 1, 1)}, trials=1)



def test_sweep_refuses_fractional_trials_and_threads(source_dir):
    s = dcoupling.load_scenario(source_dir / "examples" / "homing.yaml")
    for keyword, value, message in [("trials", 1.5, "trials: expected a whole number, got 1.5"),
                                    ("trials", 0, "trials: expected a whole number from 1 to 2147483647, got 0"),
                                    ("threads", 2.5, "threads: expected a whole number, got 2.5"),
                                    ("seed", -3, "seed: expected a whole number from 0 to 18446744073709551615, got -3")]:
        with pytest.raises(ValueError) as e:
            dcoupling.sweep(s, rotations=(0, 90, 90), **{keyword: value})
        assert str(e.value) == message
    # A whole float is the int: the same counts as trials=2.
    a = dcoupling.sweep(s, rotations=(0, 90, 90), trials=2, threads=1)
    b = dcoupling.sweep(s, rotations=(0, 90, 90), trials=2.0, threads=1)
    assert a["trials"].tolist() == [2, 2] and b["converged"].tolist() == a["converged"].tolist()


def test_sweep_messages_speak_python(source_dir):
    """A Python caller is told about vary['KEY'], never the command line's --vary."""
    s = dcoupling.load_scenario(source_dir / "examples" / "homing.yaml")
    for vary, fragment in [({"seed": (1, 2, 1)}, "vary['seed']: expected a sweep parameter"),
                           ({"simulation.dt": (0, 0.01, 0.01)}, "(at vary['simulation.dt'] = 0)"),
                           ({"anchors": (0, 1, 1)}, "(for vary['anchors'])")]:
        with pytest.raises(ValueError) as e:
            dcoupling.sweep(s, vary=vary, trials=1)
        assert fragment in str(e.value) and "--vary" not in str(e.value), str(e.value)


@pytest.mark.parametrize("example,key", [("homing_waypoints.yaml", "agents[0].waypoints"),
                                         ("formation_schedule.yaml", "formation_schedule")])
def test_sweep_over_a_time_varying_target_names_the_key(cli, source_dir, tmp_path, example, key):
    """The same located refusal as `dcoupling sweep`, for rotations and for vary."""
    s = dcoupling.load_scenario(source_dir / "examples" / example)
    for axes in ({"rotations": (0, 90, 90)}, {"vary": {"simulation.dt": (0.01, 0.02, 0.01)}}):
        with pytest.raises(dcoupling.InputError) as e:
            dcoupling.sweep(s, trials=1, **axes)
        assert e.value.key == key and e.value.line > 0, str(e.value)
        assert "one fixed equilibrium" in str(e.value)
    done = cli("sweep", source_dir / "examples" / example, "--rotations", "0:90:90", "--trials", "1",
               "--out", tmp_path / "out", check=False)
    assert done.returncode == 2 and f": {key}: " in done.stderr
