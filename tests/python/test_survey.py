"""survey(): the same anchors and statistics as `dcoupling survey`, and exact ranges from a
known layout give that layout back (a numpy oracle: pairwise distances and the gauge)."""
import json
import os
import signal
import threading
import time

import numpy as np
import pytest

import dcoupling
from conftest import SOURCE_DIR, read_columns, uwb_columns

DATA = SOURCE_DIR / "data" / "uwb-planar"


def cli_survey(cli, tmp_path, *args):
    cli("survey", "--ranges", DATA / "dynamic_mid_ranges.csv", "--out", tmp_path / "a.csv",
        "--summary", tmp_path / "s.json", *args)
    with open(tmp_path / "s.json") as f:
        return read_columns(tmp_path / "a.csv"), json.load(f)


WITHOUT_CERES = pytest.mark.skipif("ceres" not in dcoupling.SURVEY_SOLVERS,
                                   reason="built without Ceres (DCOUPLING_WITH_CERES=OFF or not found)")


@pytest.mark.parametrize("solver", [pytest.param("ceres", marks=WITHOUT_CERES), "schur"])
@pytest.mark.parametrize("with_prior", [False, True], ids=["gauge", "prior"])
def test_same_anchors_and_statistics_as_the_cli(cli, tmp_path, with_prior, solver):
    args = ["--anchor-height", 1.044, "--tag-height", 0.964, "--epochs", "0:300", "--solver", solver]
    prior = None
    if with_prior:
        args += ["--prior", DATA / "anchors.csv"]
        prior = {k: v for k, v in uwb_columns("anchors.csv").items()}
    want_anchors, want = cli_survey(cli, tmp_path, *args)
    anchors, path, summary = dcoupling.survey(uwb_columns("dynamic_mid_ranges.csv"), anchor_height=1.044,
                                              tag_height=0.964, epochs="0:300", prior=prior, solver=solver)
    # The anchors CSV: same columns first, same numbers to the last bit (shortest round-trip text).
    assert list(anchors)[:len(want_anchors)] == list(want_anchors) == ["anchor_id", "x", "y", "z"]
    assert anchors["anchor_id"].tolist() == want_anchors["anchor_id"]
    for axis in "xyz":
        assert [v.hex() for v in anchors[axis].tolist()] == [float(v).hex() for v in want_anchors[axis]]
    # The summary: every key, equal values, except the file names and the wall time.
    assert list(summary) == list(want)
    for key in ("ranges", "frame", "seconds"):
        summary.pop(key), want.pop(key)
    assert summary == want
    assert [e["std_x"] for e in want["anchor_estimates"]] == anchors["std_x"].tolist()
    # The path: one row per (epoch, tag), in the file's order of first appearance.
    assert len(path["x"]) == want["positions"] == 900
    assert path["epoch"].tolist()[:3] == [0, 0, 0] and path["tag_id"].tolist()[:3] == ["0", "1", "2"]
    assert np.all(path["z"] == 0.964)


def test_anchor_ranges_go_in_typed_with_the_file_readers_rules(cli, tmp_path):
    # Anchor-to-anchor ranges from the surveyed anchors' file: the same anchors as the command's
    # --anchor-ranges, to the last bit, and the summary says it used them.
    true = uwb_columns("anchors.csv")
    ids = [str(i) for i in true["anchor_id"]]
    pairs = [(a, b) for a in range(len(ids)) for b in range(a + 1, len(ids))][:6]
    aa = {"anchor_a": [ids[a] for a, _ in pairs], "anchor_b": [ids[b] for _, b in pairs],
          "range": [float(np.hypot(true["x"][a] - true["x"][b], true["y"][a] - true["y"][b])) for a, b in pairs]}
    (tmp_path / "aa.csv").write_text("anchor_a,anchor_b,range\n" + "".join(
        f"{a},{b},{r!r}\n" for a, b, r in zip(aa["anchor_a"], aa["anchor_b"], aa["range"])))
    want_anchors, want = cli_survey(cli, tmp_path, "--epochs", "0:200", "--anchor-ranges", tmp_path / "aa.csv")
    anchors, _, summary = dcoupling.survey(uwb_columns("dynamic_mid_ranges.csv"), epochs="0:200", anchor_ranges=aa)
    for axis in "xy":
        assert [v.hex() for v in anchors[axis].tolist()] == [float(v).hex() for v in want_anchors[axis]]
    for key in ("ranges", "frame", "seconds"):
        summary.pop(key), want.pop(key)
    assert summary == want
    # Bad rows are named by column and row, as the other side tables.
    bad = dict(aa, range=list(aa["range"]))
    bad["range"][2] = -1.0
    with pytest.raises(ValueError) as e:
        dcoupling.survey(uwb_columns("dynamic_mid_ranges.csv"), epochs="0:200", anchor_ranges=bad)
    assert (e.value.field, e.value.entries, e.value.expected, e.value.got) == (
        "anchor_ranges['range']", [2], "a finite number >= 0 (metres)", "-1")
    bad = dict(aa, anchor_b=["0"] + aa["anchor_b"][1:])
    with pytest.raises(ValueError) as e:
        dcoupling.survey(uwb_columns("dynamic_mid_ranges.csv"), epochs="0:200", anchor_ranges=bad)
    assert (e.value.field, e.value.entries, e.value.expected) == (
        "anchor_ranges['anchor_b']", [0], "an anchor other than anchor_a")
    bad = dict(aa, anchor_a=["nine"] + aa["anchor_a"][1:])
    with pytest.raises(ValueError, match=r"^anchor_ranges\['anchor_a'\]\[0\]: expected one of the anchors in the ranges"):
        dcoupling.survey(uwb_columns("dynamic_mid_ranges.csv"), epochs="0:200", anchor_ranges=bad)


def layout_ranges(anchors, path):
    """Exact ranges from every path point to every anchor, as ranges CSV columns."""
    p, m = len(anchors), len(path)
    r = np.linalg.norm(path[:, None, :] - anchors[None, :, :], axis=2)  # (m, p)
    return {"t": np.repeat(np.arange(m) * 0.1, p), "epoch": np.repeat(np.arange(m), p),
            "anchor_id": np.tile(np.arange(p), m), "tag_id": np.zeros(m * p, dtype=int), "range": r.ravel()}


def pairwise(points):
    return np.linalg.norm(points[:, None, :] - points[None, :, :], axis=2)


@pytest.mark.parametrize("dimension", [2, 3])
def test_exact_ranges_give_the_layout_back_in_the_gauge_frame(rng, dimension):
    anchors = rng.uniform(-6, 6, size=(6, dimension))
    path = rng.uniform(-4, 4, size=(60, dimension))
    prior = anchors + rng.normal(0, 0.3, size=anchors.shape) if dimension == 3 else None  # 3-D: see the docs
    got, got_path, summary = dcoupling.survey(layout_ranges(anchors, path), dimension=dimension, prior=prior)
    axes = "xyz"[:dimension]
    A = np.column_stack([got[a] for a in axes])
    P = np.column_stack([got_path[a] for a in axes])
    # Frame-independent: the same pairwise distances, anchors and path together.
    np.testing.assert_allclose(pairwise(np.vstack([A, P])), pairwise(np.vstack([anchors, path])), atol=1e-6)
    assert summary["residual_rms"] < 1e-6 and summary["ranges_rejected"] == 0 and summary["converged"]
    assert summary["ranges_used"] == 6 * 60 and summary["positions"] == 60
    if prior is None:
        # Gauge: anchor 0 at the origin, anchor 1 on +x, anchor 2 on the +y side.
        assert np.all(A[0] == 0) and A[1, 1] == 0 and A[1, 0] > 0 and A[2, 1] > 0
        assert got["std_x"][0] == 0 and got["std_y"][1] == 0
    else:
        # In the prior's frame: the proper superposition of the true layout on the prior.
        pc, qc = anchors.mean(axis=0), prior.mean(axis=0)
        U, _, Vt = np.linalg.svd((anchors - pc).T @ (prior - qc))
        D = np.eye(dimension)
        D[-1, -1] = np.sign(np.linalg.det(Vt.T @ U.T))
        R = Vt.T @ D @ U.T
        np.testing.assert_allclose(A, (anchors - pc) @ R.T + qc, atol=1e-6)
    assert got_path["epoch"].tolist() == list(range(60)) and np.allclose(got_path["t"], np.arange(60) * 0.1)


def test_bad_input_and_bad_data_raise_with_the_cli_messages():
    anchors = np.array([[0.0, 0.0], [5.0, 0.0], [0.0, 5.0], [5.0, 5.0]])
    path = np.column_stack([np.linspace(0, 4, 20), np.linspace(0.5, 1.0, 20) ** 2])
    ranges = layout_ranges(anchors, path)
    ranges["range"] = ranges["range"].copy()
    ranges["range"][5] = -1.0
    with pytest.raises(ValueError) as e:
        dcoupling.survey(ranges)
    assert str(e.value) == "ranges['range'][5]: expected a range >= 0, got -1"
    assert (e.value.field, e.value.entries) == ("ranges['range']", [5])
    straight = layout_ranges(anchors, np.column_stack([np.linspace(0, 4, 20), np.full(20, 1.0)]))
    with pytest.raises(ValueError, match=r"ranges: anchor '\d': expected ranges from tag positions that span 2-D"):
        dcoupling.survey(straight)
    # The settings' rules name Python's keywords (the command line's are its flags).
    with pytest.raises(ValueError) as e:
        dcoupling.survey(ranges, dimension=4)
    assert str(e.value) == "dimension: expected 2 or 3, got 4" and e.value.field == "dimension"
    with pytest.raises(ValueError, match="^anchor_height: expected only with dimension 2"):
        dcoupling.survey(ranges, dimension=3, anchor_height=1.0)
    with pytest.raises(ValueError, match="^loss: expected huber or cauchy"):
        dcoupling.survey(layout_ranges(anchors, path), loss="l2")
    with pytest.raises(ValueError, match="^solver: expected schur or ceres, got 'gauss'"):
        dcoupling.survey(layout_ranges(anchors, path), solver="gauss")
    with pytest.raises(ValueError) as e:
        dcoupling.survey(layout_ranges(anchors, path), loss_scale=-1.0)
    assert e.value.field == "loss_scale"


def test_default_solver_is_schur_and_ceres_only_in_a_build_with_it():
    anchors = np.array([[0.0, 0.0], [5.0, 0.0], [0.0, 5.0], [5.0, 5.0]])
    turn = np.linspace(0, 2 * np.pi, 30, endpoint=False)
    path = np.column_stack([2.5 + 1.5 * np.cos(turn), 2.5 + 1.0 * np.sin(turn)])
    assert dcoupling.SURVEY_SOLVERS[0] == "schur" and set(dcoupling.SURVEY_SOLVERS) <= {"schur", "ceres"}
    _, _, summary = dcoupling.survey(layout_ranges(anchors, path))
    assert summary["solver"] == "schur"
    if "ceres" in dcoupling.SURVEY_SOLVERS:
        _, _, summary = dcoupling.survey(layout_ranges(anchors, path), solver="ceres")
        assert summary["solver"] == "ceres" and summary["converged"]
    else:
        with pytest.raises(ValueError, match=r"^solver: expected schur \(this dcoupling was built without Ceres"):
            dcoupling.survey(layout_ranges(anchors, path), solver="ceres")


@pytest.mark.parametrize("delay", [0.5, 4.0], ids=["starts", "solve"])
def test_survey_stops_on_ctrl_c(rng, monkeypatch, delay):
    # Noisy ranges with outliers from 20000 positions: a survey of many seconds (about 30 s
    # here): its robust starting fixes take the first seconds, the solve the rest. SIGINT
    # `delay` after the call enters the library stops it soon after (0.03-0.2 s measured).
    # The bound is generous: this checks that it stops, it is not a speed test.
    anchors = rng.uniform(-20, 20, size=(16, 2))
    ranges = layout_ranges(anchors, rng.uniform(-15, 15, size=(20000, 2)))
    ranges["range"] = np.abs(ranges["range"] + rng.normal(0, 0.1, size=ranges["range"].shape))
    ranges["range"][::17] += 2.0
    fired = {}
    original = dcoupling._core._survey

    def interrupt():
        fired["at"] = time.monotonic()
        os.kill(os.getpid(), signal.SIGINT)

    def timed(*args):
        fired["timer"] = threading.Timer(delay, interrupt)
        fired["timer"].start()
        return original(*args)

    monkeypatch.setattr(dcoupling._core, "_survey", timed)
    try:
        with pytest.raises(KeyboardInterrupt):
            dcoupling.survey(ranges)
    finally:
        if "timer" in fired:
            fired["timer"].cancel()
    assert time.monotonic() - fired["at"] < 5.0
