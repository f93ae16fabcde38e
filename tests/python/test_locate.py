"""locate() on the shipped UWB recording: the same rows and numbers as `dcoupling locate`."""
import csv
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
    assert list(positions) == list(want)
    for name, values in want.items():
        if name == "tag_id":
            assert positions[name].tolist() == values
        elif name == "epoch":
            assert positions[name].tolist() == [int(v) for v in values]
        else:
            assert [float(v).hex() if v else "nan" for v in values] == [
                "nan" if math.isnan(v) else v.hex() for v in positions[name].tolist()]
    assert summary["fixes"]["located"] == len(want["x"]) > 0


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


def test_bad_range_is_an_input_error():
    anchors = np.array([[0.0, 0.0], [5.0, 0.0], [0.0, 5.0]])
    with pytest.raises(dcoupling.InputError) as e:
        dcoupling.locate(anchors, {"t": [0, 0, 0], "anchor_id": [0, 1, 2], "range": [1.0, -2.0, 1.0]})
    assert e.value.key == "range" and e.value.line == 3
