"""Scenarios: the YAML loader's keys and messages, dicts through the same loader."""
import json
import re
from pathlib import Path

import numpy as np
import pytest

import dcoupling

FORMATION = """task: formation
formation: [[0, 0], [10, 0], [10, 10], [0, 10]]
start: {perturbation: 2}
controller: {gain: -5}
simulation: {dt: 0.05, duration: 2}
"""


def test_attributes_are_rows_as_points(tmp_path):
    path = tmp_path / "f.yaml"
    path.write_text(FORMATION)
    s = dcoupling.load_scenario(path)
    assert s.task == "formation" and s.law == "distance-coupled" and s.dimension == 2 and s.agent_count == 4
    assert s.formation.tolist() == [[0, 0], [10, 0], [10, 10], [0, 10]]
    np.testing.assert_array_equal(s.gain, -5 * np.eye(2))
    assert s.simulation["dt"] == 0.05 and s.simulation["steps"] == 40 and s.seed == 1
    assert s.pairs == "all" and s.anchors is None and s.noise == {"model": "none", "magnitude": 0.0}
    assert s.start["perturbation"] == 2 and s.start_positions.shape == (4, 2)
    assert s.source == str(path)


def stub_literal(name):
    """The names of the stub's `name = Literal[...]` line: text a type checker reads."""
    stub = (Path(dcoupling.__file__).parent / "__init__.pyi").read_text()
    literal = re.search(r"^" + name + r" = Literal\[(.*)\]$", stub, re.M)
    assert literal, f"__init__.pyi has no {name} = Literal[...] line"
    return tuple(re.findall(r'"([^"]+)"', literal.group(1)))


def test_the_stubs_law_names_are_the_librarys_list(cli, tmp_path):
    # The stub's Literal must spell exactly the library's list.
    assert stub_literal("FormationLaw") == dcoupling.FORMATION_LAWS
    assert dcoupling.FORMATION_LAWS[0] == "distance-coupled"
    # Each named law is one a scenario takes and `dcoupling new --law` writes a template for.
    for law in dcoupling.FORMATION_LAWS:
        path = tmp_path / (law + ".yaml")
        cli("new", "formation", "--law", law, "--out", path)
        scenario = dcoupling.load_scenario(path)
        assert scenario.law == law and scenario.controller["law"] == law
        # Scenario.controller is the law's keys as read: written back, it reads the same.
        again = dcoupling.scenario_from_dict({"task": "formation", "formation": scenario.formation.tolist(),
                                              "start": {"perturbation": 0}, "controller": plain(scenario.controller)})
        assert plain(again.controller) == plain(scenario.controller)
        for key in ("gain", "pairs"):
            assert plain(getattr(scenario, key)) == plain(scenario.controller.get(key))


def plain(value):
    """Scenario.controller's values as a dict for scenario_from_dict takes them."""
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    return value


def test_controller_is_the_laws_keys_as_read():
    s = dcoupling.scenario_from_dict({"task": "formation", "formation": [[0, 0], [1, 0], [0, 1]], "start": {"perturbation": 0},
                                      "controller": {"gain": -2, "pairs": [[0, 1], [1, 2]]}})
    assert list(s.controller) == ["law", "gain", "pairs"] and s.controller["law"] == "distance-coupled"
    np.testing.assert_array_equal(s.controller["gain"], -2 * np.eye(2))
    assert s.pairs == [(0, 1), (1, 2)] and s.edges is None
    s = dcoupling.scenario_from_dict({"task": "formation", "formation": [[0, 0], [1, 0], [0, 1]], "start": {"perturbation": 0},
                                      "controller": {"law": "gradient", "gain": 0.5, "edges": [[0, 2], [1, 2]]}})
    assert s.controller == {"law": "gradient", "gain": 0.5, "edges": [(0, 2), (1, 2)]}
    assert s.edges == [(0, 2), (1, 2)] and s.pairs is None and s.gain == 0.5
    homing = dcoupling.scenario_from_dict({"task": "homing", "anchors": [[0, 0], [4, 0], [0, 4]],
                                           "controller": {"gain": -1, "pairs": "reference"}, "agents": [{"start": [1, 1]}]})
    assert list(homing.controller) == ["gain", "pairs"] and homing.pairs == "reference"
    np.testing.assert_array_equal(homing.gain, -np.eye(2))


def test_the_stubs_body_names_are_the_librarys_list(cli, tmp_path):
    assert stub_literal("AgentBody") == dcoupling.AGENT_BODIES
    assert dcoupling.AGENT_BODIES[0] == "single-integrator"
    # Each named body is one a scenario takes; Scenario.agent_model is summary.json's.
    for body in dcoupling.AGENT_BODIES:
        model = {"dynamics": body, "max_speed": 1.5, "damping": 3, "offset": 0.2}
        if body != "double-integrator":
            del model["damping"]
        if body != "unicycle":
            del model["offset"]
        path = tmp_path / (body + ".yaml")
        path.write_text(FORMATION.replace("controller: {gain: -5}", "controller: {gain: -5}\nagent_model: " +
                                          json.dumps(model)))
        scenario = dcoupling.load_scenario(path)
        assert scenario.agent_model["dynamics"] == body and scenario.agent_model["max_speed"] == 1.5
        out = tmp_path / (body + "-run")
        cli("run", path, "--out", out, "--figures", "none")
        assert json.loads((out / "summary.json").read_text())["agent_model"] == scenario.agent_model


def test_input_error_has_the_cli_message(cli, tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(FORMATION.replace("controller: {gain: -5}", "controller: {gian: -5}"))
    with pytest.raises(dcoupling.InputError) as e:
        dcoupling.load_scenario(path)
    err = e.value
    assert isinstance(err, ValueError)
    assert (err.file, err.line, err.column) == (str(path), 4, 14)
    assert err.key == "controller.gian"
    done = cli("check", path, check=False)
    assert done.returncode == 2
    assert done.stderr.strip() == "error: " + str(err)


def test_input_error_without_the_cli(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(FORMATION.replace("dt: 0.05", "dt: -1"))
    with pytest.raises(dcoupling.InputError) as e:
        dcoupling.load_scenario(path)
    assert e.value.key == "simulation.dt" and e.value.line == 5
    assert str(e.value).startswith(f"{path}:5:") and "expected" in str(e.value)


def test_dict_goes_through_the_same_loader(tmp_path):
    path = tmp_path / "f.yaml"
    path.write_text(FORMATION)
    d = {"task": "formation", "formation": np.array([[0, 0], [10, 0], [10, 10], [0, 10]]),
         "start": {"perturbation": np.float64(2)}, "controller": {"gain": -5},
         "simulation": {"dt": 0.05, "duration": 2}}
    a = dcoupling.simulate(dcoupling.load_scenario(path))
    b = dcoupling.simulate(dcoupling.scenario_from_dict(d))
    assert a.positions.tolist() == b.positions.tolist()
    assert b.summary["scenario"] == "<dict>"


@pytest.mark.parametrize("change,key", [
    ({"controller": {"gain": -5, "pairs": [[0, 9]]}}, "controller.pairs[0][1]"),
    ({"simulation": {"dt": float("nan")}}, "simulation.dt"),
    ({"start": {"perturbation": 1, "positions": [[0, 0]] * 4}}, "start.perturbation"),
    ({"extra": 1}, "extra"),
])
def test_dict_errors_name_the_key(change, key):
    d = {"task": "formation", "formation": [[0, 0], [10, 0], [10, 10], [0, 10]], "start": {}, "controller": {"gain": -5}}
    d.update(change)
    with pytest.raises(dcoupling.InputError) as e:
        dcoupling.scenario_from_dict(d)
    assert e.value.key == key and e.value.file == "<dict>"


def test_homing_attributes():
    s = dcoupling.scenario_from_dict({
        "task": "homing", "anchors": [[0, 0], [4, 0], [0, 4]], "anchor_error": {"translation": [1, 2]},
        "controller": {"gain": -1, "pairs": {"reference": 1}}, "agents": [{"start": [1, 1]}]})
    assert s.anchors.tolist() == [[0, 0], [4, 0], [0, 4]]
    assert s.true_anchors.tolist() == [[1, 2], [5, 2], [1, 6]]
    assert s.starts.tolist() == [[1, 1]] and s.targets.tolist() == [[0, 0]]
    assert s.pairs == {"reference": 1} and s.formation is None


def test_noise_lists_the_range_faults():
    s = dcoupling.scenario_from_dict({
        "task": "homing", "anchors": [[-5, -5], [5, -5], [0, 5]], "controller": {"gain": -1},
        "agents": [{"start": [3, 4]}],
        "noise": {"model": "uniform", "magnitude": 0.05, "dropout": 0.1,
                  "outliers": {"probability": 0.05, "magnitude": [0.5, 3.0]}},
    })
    assert s.noise == {"model": "uniform", "magnitude": 0.05, "dropout": 0.1,
                       "outliers": {"probability": 0.05, "magnitude": (0.5, 3.0)}}


def test_dict_errors_have_no_line_of_a_text_never_seen():
    """The dict goes through JSON text, but a message names the key path, not a line and
    column of that text, and a str value is called a str, not text "with quotes"."""
    d = {"task": "formation", "formation": [[0, 0], [10, 0], [10, 10], [0, 10]], "controller": {"gain": float("nan")}}
    with pytest.raises(dcoupling.InputError) as e:
        dcoupling.scenario_from_dict(d)
    err = e.value
    assert (err.file, err.line, err.column, err.key) == ("<dict>", 0, 0, "controller.gain")
    assert str(err) == "<dict>: controller.gain: expected a finite number, got nan"
    d["controller"]["gain"] = "fast"
    with pytest.raises(dcoupling.InputError) as e:
        dcoupling.scenario_from_dict(d, name="mine")
    err = e.value
    assert (err.file, err.line, err.column, err.key) == ("mine", 0, 0, "controller.gain")
    assert str(err).startswith("mine: controller.gain: expected ") and "quotes" not in str(err), str(err)
    assert ":1" not in str(err) and ":2" not in str(err), str(err)
    # Errors found by the loader (not by the dict walk) lose their line too.
    d["controller"]["gain"] = -5
    d["simulation"] = {"dt": 0}
    with pytest.raises(dcoupling.InputError) as e:
        dcoupling.scenario_from_dict(d)
    assert (e.value.line, e.value.column, e.value.key) == (0, 0, "simulation.dt")
    assert str(e.value) == "<dict>: simulation.dt: " + e.value.message


def test_a_second_yaml_document_is_refused(tmp_path):
    path = tmp_path / "two.yaml"
    path.write_text(FORMATION + "---\n" + FORMATION)
    with pytest.raises(dcoupling.InputError) as e:
        dcoupling.load_scenario(path)
    assert e.value.line == FORMATION.count("\n") + 1 and "second" in str(e.value)
