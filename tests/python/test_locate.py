"""locate() on the shipped UWB recording: the same rows and numbers as `dcoupling locate`."""
import csv
import json
import math

import numpy as np
import pytest

import dcoupling


def read_columns(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header = rows[0]
    return {name: [r[k] for r in rows[1:]] for k, name in enumerate(header)}


def load(source_dir):
    anchors = read_columns(source_dir / "data" / "uwb-planar" / "anchors.csv")
    ranges = read_columns(source_dir / "data" / "uwb-planar" / "dynamic_mid_ranges.csv")
    anchor_cols = {"anchor_id": np.array(anchors["anchor_id"])}
    for axis in "xyz":
        anchor_cols[axis] = np.array([float(v) for v in anchors[axis]])
    range_cols = {}
    for name, values in ranges.items():
        if name in ("anchor_id", "tag_id"):
            range_cols[name] = np.array(values)
        elif name == "epoch":
            range_cols[name] = np.array([int(v) for v in values])
        else:
            range_cols[name] = np.array([float(v) if v else math.nan for v in values])
    return anchor_cols, range_cols


def test_same_rows_as_the_cli(cli, source_dir, tmp_path):
    anchors, ranges = load(source_dir)
    out = tmp_path / "positions.csv"
    done = cli("locate", "--anchors", source_dir / "data/uwb-planar/anchors.csv",
               "--ranges", source_dir / "data/uwb-planar/dynamic_mid_ranges.csv", "--height", 0.964,
               "--epochs", "0:200", "--refine")
    out.write_text(done.stdout)
    want = read_columns(out)
    positions, summary = dcoupling.locate(anchors, ranges, height=0.964, epochs="0:200", refine=True)
    assert_same_columns(positions, want)
    assert summary["fixes"]["located"] == len(want["x"]) > 0


def assert_same_columns(positions, want):
    assert list(positions) == list(want)
    for name, values in want.items():
        if name in ("tag_id", "robust", "rejected_anchors"):
            assert positions[name].tolist() == values
        elif name in ("epoch", "rejected"):
            assert positions[name].dtype == np.int64 and positions[name].tolist() == [int(v) for v in values]
        else:
            assert [float(v).hex() if v else "nan" for v in values] == [
                "nan" if math.isnan(v) else v.hex() for v in positions[name].tolist()], name


@pytest.mark.parametrize("mode", ["track", "smooth"])
def test_tracking_gives_the_cli_rows(cli, source_dir, tmp_path, mode):
    # With injected NLOS ranges, so the gate rejects some (the `rejected` column is not all 0).
    anchors, ranges = load(source_dir)
    args = ["locate", "--anchors", source_dir / "data/uwb-planar/anchors.csv", "--ranges",
            source_dir / "data/uwb-planar/dynamic_mid_ranges.csv", "--height", 0.964, "--epochs", "100:400",
            "--" + mode, "--inject-nlos", 0.05, "--nlos-seed", 7, "--process-noise", 0.4, "--gate", 2.5,
            "--summary", tmp_path / "summary.json"]
    out = tmp_path / "positions.csv"
    out.write_text(cli(*args).stdout)
    want = read_columns(out)
    positions, summary = dcoupling.locate(anchors, ranges, height=0.964, epochs="100:400", track=mode == "track",
                                          smooth=mode == "smooth", inject_nlos=0.05, nlos_seed=7, process_noise=0.4,
                                          gate=2.5)
    assert {"vx", "vy", "cov_xx", "cov_xy", "cov_yy", "rejected", "err"} <= set(positions)
    assert_same_columns(positions, want)
    assert positions["rejected"].sum() > 0
    with open(tmp_path / "summary.json") as f:
        want_summary = json.load(f)
    assert want_summary.pop("ranges") == str(source_dir / "data/uwb-planar/dynamic_mid_ranges.csv")
    assert summary.pop("ranges") == "ranges"
    assert summary.pop("bytes") == 0 and want_summary.pop("bytes") > 0  # columns have no bytes: no text between
    assert summary == want_summary and summary["mode"] == mode


def test_track_follows_a_constant_velocity_tag_with_exact_ranges():
    # A numpy oracle: the tag moves at v = (0.3, -0.2) m/s from (1, 3); exact ranges every
    # 0.1 s. The filter's position and velocity converge to the truth.
    anchors = np.array([[0.0, 0.0], [6.0, 0.0], [6.0, 5.0], [0.0, 5.0], [3.0, -1.0]])
    t = np.arange(200) * 0.1
    v = np.array([0.3, -0.2])
    path = np.array([1.0, 3.0]) + t[:, None] * v
    r = np.linalg.norm(path[:, None, :] - anchors[None, :, :], axis=2)
    ranges = {"t": np.repeat(t, 5), "anchor_id": np.tile(np.arange(5), 200), "range": r.ravel(),
              "gt_x": np.repeat(path[:, 0], 5), "gt_y": np.repeat(path[:, 1], 5)}
    positions, summary = dcoupling.locate(anchors, ranges, track=True)
    assert len(positions["x"]) == 200 and summary["mode"] == "track"
    np.testing.assert_allclose(positions["t"], t)
    late = slice(100, None)
    np.testing.assert_allclose(positions["x"][late], path[late, 0], atol=2e-3)
    np.testing.assert_allclose(positions["y"][late], path[late, 1], atol=2e-3)
    np.testing.assert_allclose(positions["vx"][late], v[0], atol=2e-2)
    np.testing.assert_allclose(positions["vy"][late], v[1], atol=2e-2)
    np.testing.assert_allclose(positions["err"], np.hypot(positions["x"] - path[:, 0], positions["y"] - path[:, 1]),
                               atol=1e-12)
    assert np.all(positions["rejected"] == 0)
    # The covariance shrinks as ranges come in and stays positive definite.
    det = positions["cov_xx"] * positions["cov_yy"] - positions["cov_xy"] ** 2
    assert np.all(positions["cov_xx"] > 0) and np.all(det > 0) and positions["cov_xx"][-1] < positions["cov_xx"][0]
    smoothed, summary = dcoupling.locate(anchors, ranges, smooth=True)
    assert np.abs(smoothed["err"]).mean() <= np.abs(positions["err"]).mean()
    # Smoothed fixes keep the filter's covariance unless asked for the smoother's own,
    # which is never larger (RTS) and here smaller once the track has history.
    assert summary["smooth_covariance"] == summary["smoothed_covariance"] == "filtered"
    np.testing.assert_array_equal(smoothed["cov_xx"], positions["cov_xx"])
    rts, summary = dcoupling.locate(anchors, ranges, smooth=True, smooth_covariance="rts")
    assert summary["smooth_covariance"] == summary["smoothed_covariance"] == "rts"
    np.testing.assert_array_equal(rts["x"], smoothed["x"])
    assert np.all(rts["cov_xx"] <= smoothed["cov_xx"] + 1e-15) and rts["cov_xx"][100] < smoothed["cov_xx"][100]
    with pytest.raises(ValueError, match="smooth_covariance"):
        dcoupling.locate(anchors, ranges, smooth=True, smooth_covariance="white")


def test_tracking_options_are_checked():
    anchors = np.array([[0.0, 0.0], [5.0, 0.0], [0.0, 5.0]])
    ranges = {"t": [0, 0, 0], "anchor_id": [0, 1, 2], "range": [1.0, 4.5, 4.5]}
    with pytest.raises(ValueError, match="refine"):
        dcoupling.locate(anchors, ranges, refine=True, track=True)
    with pytest.raises(ValueError, match=r"^nlos_extra: expected MIN:MAX with 0 <= MIN <= MAX \(metres\), got 3:1$"):
        dcoupling.locate(anchors, ranges, inject_nlos=0.1, nlos_extra=(3.0, 1.0))
    # The command line's rules, from the same place (LocateRequest::validate), in Python's spelling.
    with pytest.raises(ValueError, match="^nlos_seed: expected only with inject_nlos"):
        dcoupling.locate(anchors, ranges, nlos_seed=3)
    with pytest.raises(ValueError, match="^smooth_covariance: expected only with smooth"):
        dcoupling.locate(anchors, ranges, track=True, smooth_covariance="rts")
    with pytest.raises(ValueError, match="^gate: expected a finite number >= 0"):
        dcoupling.locate(anchors, ranges, track=True, gate=-1)


def test_structured_array_and_plain_anchor_array():
    # Three anchors around a tag at (1, 2), exact ranges: the position comes back.
    anchors = np.array([[0.0, 0.0], [5.0, 0.0], [0.0, 5.0], [5.0, 5.0]])
    tag = np.array([1.0, 2.0])
    r = np.linalg.norm(anchors - tag, axis=1)
    ranges = np.zeros(4, dtype=[("t", float), ("anchor_id", int), ("range", float)])
    ranges["anchor_id"] = np.arange(4)
    ranges["range"] = r
    positions, summary = dcoupling.locate(anchors, ranges)
    assert positions["x"][0] == pytest.approx(1.0, abs=1e-12) and positions["y"][0] == pytest.approx(2.0, abs=1e-12)
    assert summary["fixes"]["located"] == 1


def test_bad_range_names_the_column_and_the_row():
    anchors = np.array([[0.0, 0.0], [5.0, 0.0], [0.0, 5.0]])
    with pytest.raises(ValueError) as e:
        dcoupling.locate(anchors, {"t": [0, 0, 0], "anchor_id": [0, 1, 2], "range": [1.0, -2.0, 1.0]})
    assert str(e.value) == "ranges['range'][1]: expected a range >= 0, got -2"
    assert (e.value.field, e.value.entries, e.value.expected, e.value.got) == (
        "ranges['range']", [1], "a range >= 0", "-2")


def test_anchor_geometry_messages_name_the_python_keywords():
    # The CLI's geometry checks, shared (io::locate_settings), with Python's spelling.
    flat = np.array([[0.0, 0.0, 1.0], [5.0, 0.0, 1.0], [0.0, 5.0, 1.0], [5.0, 5.0, 1.0]])
    ranges = {"t": [0, 0, 0, 0], "anchor_id": [0, 1, 2, 3], "range": [3.0, 4.0, 4.0, 5.0]}
    with pytest.raises(ValueError, match=r"give the tag height with height Z .* or dimension 2"):
        dcoupling.locate(flat, ranges)
    stacked = np.array([[0.0, 0.0, 0.0], [5.0, 0.0, 1.0], [0.0, 5.0, 2.0], [0.0, 0.0, 3.0]])
    with pytest.raises(ValueError, match=r"anchors '0' \(0, 0, 0\) and '3' \(0, 0, 3\): expected anchors distinct "
                                         r"in the x-y plane \(height solves"):
        dcoupling.locate(stacked, ranges, height=0.5)


def test_calibrate_gives_the_cli_table_and_its_pattern_the_cli_track(cli, source_dir, tmp_path):
    # calibrate() writes what `dcoupling calibrate --pattern heading` writes, to the last bit,
    # and locate(bias=that, track=True) with the pattern options gives the rows of the command
    # with the file; on the held-out half the pattern lowers the error (the CLI test pins the
    # figure: 0.0634 m).
    anchors, ranges = load(source_dir)
    data = source_dir / "data/uwb-planar"
    done = cli("calibrate", "--anchors", data / "anchors.csv", "--ranges", data / "dynamic_mid_ranges.csv",
               "--height", 0.964, "--epochs", "0:645", "--pattern", "heading")
    table = tmp_path / "bias.csv"
    table.write_text(done.stdout)
    want = read_columns(table)
    bias, summary = dcoupling.calibrate(anchors, ranges, height=0.964, epochs="0:645", pattern="heading")
    assert list(bias) == ["anchor_id", "tag_id", "bias", "n", "mad"]
    assert bias["anchor_id"].tolist() == want["anchor_id"] and bias["tag_id"].tolist() == want["tag_id"]
    assert [float(v).hex() for v in want["bias"]] == [v.hex() for v in bias["bias"].tolist()]
    assert bias["n"].tolist() == [int(v) for v in want["n"]]
    assert sum(a.startswith("@") for a in bias["anchor_id"]) == 4 * len(summary["patterns"]) == 12
    assert np.isnan(bias["mad"][-1]) and summary["pairs"] == len(bias["bias"]) - 12
    assert summary["truth_model"] and summary["pattern_skipped"] == []
    assert all(p["rms_after"] < p["rms_before"] for p in summary["patterns"])

    for options, keywords in [((), {}),
                              (("--pattern-below", "off", "--pattern-min-speed", 0.2, "--pattern-jacobian", "off"),
                               {"pattern_below": "off", "pattern_min_speed": 0.2, "pattern_jacobian": False})]:
        out = tmp_path / "positions.csv"
        out.write_text(cli("locate", "--anchors", data / "anchors.csv", "--ranges", data / "dynamic_mid_ranges.csv",
                           "--height", 0.964, "--epochs", "645:", "--bias", table, "--track", *options).stdout)
        positions, located = dcoupling.locate(anchors, ranges, height=0.964, epochs="645:", bias=bias, track=True,
                                              **keywords)
        assert_same_columns(positions, read_columns(out))
        assert located["bearing_pattern"]["tags"] == 3
    constants = {key: column[:-12] for key, column in bias.items()}
    plain, _ = dcoupling.locate(anchors, ranges, height=0.964, epochs="645:", bias=constants, track=True)
    patterned, _ = dcoupling.locate(anchors, ranges, height=0.964, epochs="645:", bias=bias, track=True)
    rmse = lambda p: float(np.sqrt(np.nanmean(p["err"] ** 2)))  # noqa: E731
    assert rmse(patterned) < rmse(plain) - 0.002 and rmse(patterned) < 0.065


def test_calibrate_options_and_errors_are_checked(source_dir):
    anchors, ranges = load(source_dir)
    with pytest.raises(ValueError, match="pattern: expected None or 'heading'"):
        dcoupling.calibrate(anchors, ranges, height=0.964, pattern="yaw")
    with pytest.raises(ValueError, match="pattern_harmonics"):
        dcoupling.calibrate(anchors, ranges, height=0.964, pattern="heading", pattern_harmonics=3)
    with pytest.raises(ValueError, match="pattern_below"):
        dcoupling.locate(anchors, ranges, height=0.964, track=True, pattern_below="keep")
    # The request's rules (CalibrateRequest.validate, as for the command line), named as the keyword.
    for options, field in [({"dimension": 4}, "dimension"), ({"pattern_min_speed": -1.0}, "pattern_min_speed"),
                           ({"height": 1e300}, "height"), ({"pattern_harmonics": (2, 1)}, "pattern_harmonics")]:
        with pytest.raises(ValueError) as error:
            dcoupling.calibrate(anchors, ranges, **{"height": 0.964, **options})
        assert error.value.field == field, str(error.value)
    # No truth in the window: the command's message, naming the input.
    no_truth = {key: column for key, column in ranges.items() if not key.startswith("gt_")}
    with pytest.raises(ValueError, match="ranges"):
        dcoupling.calibrate(anchors, no_truth, height=0.964)
    # Nothing moving fast enough to fit a pattern.
    with pytest.raises(ValueError, match="bearing pattern: expected fixes moving faster than 100"):
        dcoupling.calibrate(anchors, ranges, height=0.964, epochs="0:200", pattern="heading", pattern_min_speed=100)
    both, summary = dcoupling.calibrate(anchors, ranges, height=0.964, epochs="0:430", pattern="heading",
                                        pattern_harmonics=(1, 2))
    assert len(summary["patterns"]) == 3 and summary["epochs"] > 0


def test_a_nan_range_is_named_not_an_empty_field():
    anchors = np.array([[0.0, 0.0], [5.0, 0.0], [0.0, 5.0]])
    with pytest.raises(ValueError) as e:
        dcoupling.locate(anchors, {"t": [0, 0, 0], "anchor_id": [0, 1, 2], "range": [1.0, np.nan, 1.0]})
    assert str(e.value) == "ranges['range'][1]: expected a finite number, got nan"
    with pytest.raises(ValueError, match=r"anchors\['y'\]\[2\]: expected a finite number, got inf"):
        dcoupling.locate(np.array([[0.0, 0.0], [5.0, 0.0], [0.0, np.inf]]),
                         {"t": [0, 0, 0], "anchor_id": [0, 1, 2], "range": [1.0, 2.0, 1.0]})
    # NaN truth stays what it was: no truth on that row.
    positions, _ = dcoupling.locate(anchors, {"t": [0, 0, 0], "anchor_id": [0, 1, 2], "range": [5.0, 5.0, 5.0],
                                              "gt_x": [np.nan] * 3, "gt_y": [np.nan] * 3})
    assert len(positions["x"]) == 1
    assert "err" not in positions or np.isnan(positions["err"]).all()


def test_tdoa_same_rows_as_the_cli(cli, source_dir, tmp_path):
    anchors, _ = load(source_dir)
    simulated = tmp_path / "tdoa.csv"
    done = cli("locate", "--anchors", source_dir / "data/uwb-planar/anchors.csv",
               "--ranges", source_dir / "data/uwb-planar/dynamic_mid_ranges.csv", "--simulate", "tdoa",
               "--epochs", "0:100", "--inject-nlos", 0.05)
    simulated.write_text(done.stdout)
    text = read_columns(simulated)
    ranges = {name: np.array(values) if name in ("anchor_a", "anchor_b", "tag_id")
              else np.array([int(v) for v in values]) if name == "epoch"
              else np.array([float(v) for v in values]) for name, values in text.items()}
    for track in (False, True):
        args = ["--track"] if track else []
        done = cli("locate", "--anchors", source_dir / "data/uwb-planar/anchors.csv", "--ranges", simulated,
                   "--tdoa", "--height", 0.964, *args)
        out = tmp_path / "positions.csv"
        out.write_text(done.stdout)
        want = read_columns(out)
        positions, summary = dcoupling.locate(anchors, ranges, height=0.964, tdoa=True, track=track)
        assert_same_columns(positions, want)
        assert summary["measurements"] == "tdoa" and summary["fixes"]["located"] == len(want["x"]) > 0
    with pytest.raises(ValueError, match="bias"):
        dcoupling.locate(anchors, ranges, height=0.964, tdoa=True,
                         bias={"anchor_id": ["0"], "tag_id": ["0"], "bias": [0.1]})


@pytest.mark.parametrize("mode", ["track", "smooth", "smooth-lag"])
def test_rigid_body_gives_the_cli_rows(cli, source_dir, tmp_path, mode):
    # rigid_body= is --rigid-body: the trolley's three tags as one pose, bit for bit the command's rows.
    anchors, ranges = load(source_dir)
    data = source_dir / "data/uwb-planar"
    offsets = read_columns(data / "tag_offsets_body.csv")
    body = {"tag_id": np.array(offsets["tag_id"]), "x_body": np.array([float(v) for v in offsets["x_body"]]),
            "y_body": np.array([float(v) for v in offsets["y_body"]])}
    out = tmp_path / "positions.csv"
    out.write_text(cli("locate", "--anchors", data / "anchors.csv", "--ranges", data / "dynamic_mid_ranges.csv",
                       "--height", 0.964, "--epochs", "100:300", *(["--smooth", "--smooth-lag", 0.5] if mode == "smooth-lag"
                                                                   else ["--" + mode]), "--inject-nlos", 0.05,
                       "--rigid-body", data / "tag_offsets_body.csv").stdout)
    positions, summary = dcoupling.locate(anchors, ranges, height=0.964, epochs="100:300", track=mode == "track",
                                          smooth=mode != "track", inject_nlos=0.05, rigid_body=body,
                                          smooth_lag=0.5 if mode == "smooth-lag" else None)
    assert_same_columns(positions, read_columns(out))
    assert summary["rigid_body"]["tags"] == 3
    with pytest.raises(ValueError, match="^rigid_body: expected only with track or smooth"):
        dcoupling.locate(anchors, ranges, height=0.964, rigid_body=body)


def test_whole_recording_default_options_bit_for_bit(cli, source_dir, tmp_path):
    # The largest shipped recording, every epoch, the defaults (robust single-epoch fixes with their
    # verdict columns): the rows of `dcoupling locate` to the bit, whether the ids come as text or
    # as integers (both are the file's text: '3' is 3).
    anchors, ranges = load(source_dir)
    data = source_dir / "data/uwb-planar"
    want = read_columns_text(cli("locate", "--anchors", data / "anchors.csv", "--ranges",
                                 data / "dynamic_mid_ranges.csv", "--height", 0.964).stdout)
    positions, summary = dcoupling.locate(anchors, ranges, height=0.964)
    assert {"robust", "rejected_anchors", "err"} <= set(positions) and len(want["x"]) == 3873
    assert_same_columns(positions, want)
    as_integers = dict(ranges, anchor_id=ranges["anchor_id"].astype(np.int64), tag_id=ranges["tag_id"].astype(int))
    as_integers["epoch"] = ranges["epoch"].astype(np.float64)  # whole numbers as floats are taken
    numbered, _ = dcoupling.locate({"anchor_id": anchors["anchor_id"].astype(int), "x": anchors["x"],
                                    "y": anchors["y"], "z": anchors["z"]}, as_integers, height=0.964)
    assert_same_columns(numbered, want)
    # Float ids are their shortest text, as a file holds them: 3.0 is '3' (the anchors' ids stay integers).
    as_floats = dict(as_integers, anchor_id=ranges["anchor_id"].astype(np.float64))
    floated, _ = dcoupling.locate({"anchor_id": anchors["anchor_id"].astype(int), "x": anchors["x"],
                                   "y": anchors["y"], "z": anchors["z"]}, as_floats, height=0.964)
    assert_same_columns(floated, want)


def read_columns_text(text):
    rows = list(csv.reader(text.splitlines()))
    return {name: [r[k] for r in rows[1:]] for k, name in enumerate(rows[0])}


def test_skip_bad_counts_bad_columns_as_the_cli_counts_bad_lines(cli, tmp_path):
    # The same table as a file and as columns: every kind of bad row the columns can hold.
    anchors = np.array([[0.0, 0.0], [4.0, 0.0], [0.0, 3.0], [4.0, 3.0]])
    rows = [(0, 0, "0", 2.5), (0, 0, "1", 2.9), (0, 0, "2", 2.2), (0, 0, "3", 3.1),
            (1, 1, "0", -1.0), (1, 1, "9", 2.0), (1, 1, "1", 2.0), (1, 1, "1", 2.1), (1, 1, "2", 2.4),
            (1, 1, "3", 2.6), (math.nan, 1, "3", 2.6), (0.5, 0, "2", 1.0), (2, 2, "0", math.inf)]
    names = ("t", "epoch", "anchor_id", "range")
    (tmp_path / "anchors.csv").write_text("anchor_id,x,y\n" + "".join(
        f"{k},{x!r},{y!r}\n" for k, (x, y) in enumerate(anchors)))
    (tmp_path / "ranges.csv").write_text(",".join(names) + "\n" + "".join(
        ",".join("" if isinstance(v, float) and math.isnan(v) else repr(v) if isinstance(v, float) else str(v)
                 for v in row) + "\n" for row in rows))
    cli("locate", "--anchors", tmp_path / "anchors.csv", "--ranges", tmp_path / "ranges.csv", "--skip-bad",
        "--summary", tmp_path / "summary.json")
    want = json.loads((tmp_path / "summary.json").read_text())
    columns = {name: np.array([row[k] for row in rows]) for k, name in enumerate(names)}
    columns["t"] = columns["t"].astype(float)
    columns["range"] = columns["range"].astype(float)
    columns["epoch"] = columns["epoch"].astype(int)
    with pytest.warns(UserWarning, match=r"ranges\['range'\]\[4\]: expected a range >= 0, got -1 \(row skipped\)"):
        _, summary = dcoupling.locate(anchors, columns, skip_bad=True)
    assert summary["rows"] == want["rows"]
    assert summary["rows"]["bad_by_reason"] == {"bad_range": 2, "bad_time": 1, "duplicate_anchor": 1,
                                                "out_of_order": 1, "unknown_anchor": 1}
    assert summary["fixes"] == want["fixes"]


def test_bad_columns_name_the_argument():
    anchors = np.array([[0.0, 0.0], [5.0, 0.0], [0.0, 5.0]])
    good = {"t": [0, 0, 0], "anchor_id": [0, 1, 2], "range": [1.0, 2.0, 1.0]}
    with pytest.raises(ValueError, match=r"^ranges\['range'\]: expected numbers, got dtype <U1$"):
        dcoupling.locate(anchors, dict(good, range=["a", "b", "c"]))
    with pytest.raises(ValueError, match=r"^ranges\['epoch'\]\[2\]: expected an integer, got 1.5$"):
        dcoupling.locate(anchors, dict(good, epoch=[0.0, 0.0, 1.5]))
    with pytest.raises(ValueError, match=r"^ranges: expected the columns t, anchor_id, range .*, got no 'range'$"):
        dcoupling.locate(anchors, {"t": [0, 0, 0], "anchor_id": [0, 1, 2]})
    with pytest.raises(ValueError, match=r"^anchors\['anchor_id'\]\[1\]: expected each anchor id once, got '0' again"):
        dcoupling.locate({"anchor_id": [0, 0, 2], "x": [0.0, 5.0, 0.0], "y": [0.0, 0.0, 5.0]}, good)


def test_weights_and_bias_columns_give_the_cli_rows(cli, source_dir, tmp_path):
    # Unequal weights and a bias table handed over as columns (no CSV text): the CLI's rows to the bit.
    anchors, ranges = load(source_dir)
    data = source_dir / "data/uwb-planar"
    sigma = [0.05, 0.08, 0.12, 0.07, 0.2, 0.09, 0.06, 0.15]
    (tmp_path / "w.csv").write_text("anchor_id,sigma\n" + "".join(f"{k},{s!r}\n" for k, s in enumerate(sigma)))
    bias, _ = dcoupling.calibrate(anchors, ranges, height=0.964, epochs="0:645")
    (tmp_path / "bias.csv").write_text(cli("calibrate", "--anchors", data / "anchors.csv", "--ranges",
                                           data / "dynamic_mid_ranges.csv", "--height", 0.964, "--epochs", "0:645").stdout)
    want = read_columns_text(cli("locate", "--anchors", data / "anchors.csv", "--ranges", data / "dynamic_mid_ranges.csv",
                                 "--height", 0.964, "--epochs", "645:900", "--refine", "--weights", tmp_path / "w.csv",
                                 "--bias", tmp_path / "bias.csv").stdout)
    positions, summary = dcoupling.locate(anchors, ranges, height=0.964, epochs="645:900", refine=True,
                                          weights={"anchor_id": np.arange(8), "sigma": np.array(sigma)}, bias=bias)
    assert summary["bias"] and len(want["x"]) > 0
    assert_same_columns(positions, want)
    with pytest.raises(ValueError, match=r"^weights\['anchor_id'\]\[7\]: expected each anchor once, got anchor '0' again "
                                         r"\(first on row 0\)$"):
        dcoupling.locate(anchors, ranges, refine=True, weights={"anchor_id": [0, 1, 2, 3, 4, 5, 6, 0], "sigma": sigma})
    bad = dict(bias, bias=bias["bias"].copy())
    bad["bias"][3] = np.inf
    with pytest.raises(ValueError, match=r"^bias\['bias'\]\[3\]: expected a finite number, got inf$") as e:
        dcoupling.locate(anchors, ranges, height=0.964, bias=bad)
    assert e.value.entries == [3]
