"""Shared fixtures: the source tree, the dcoupling binary (CLI parity tests), seeded data."""
import os
import pathlib
import subprocess

import numpy as np
import pytest

SOURCE_DIR = pathlib.Path(os.environ.get("DCOUPLING_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2]))


@pytest.fixture
def source_dir():
    return SOURCE_DIR


@pytest.fixture
def cli():
    """Runs `dcoupling ARGS...`; skips when the binary was not built (DCOUPLING_BINARY)."""
    binary = os.environ.get("DCOUPLING_BINARY")
    if not binary or not os.path.exists(binary):
        pytest.skip("the dcoupling binary is not available (DCOUPLING_BINARY)")

    def run(*args, check=True):
        done = subprocess.run([binary, *map(str, args)], capture_output=True, text=True)
        if check and done.returncode != 0:
            raise AssertionError(f"dcoupling {' '.join(map(str, args))} exited {done.returncode}:\n{done.stderr}")
        return done

    return run


@pytest.fixture
def rng(request):
    """A generator seeded by the test's name, so every test is reproducible on its own."""
    seed = sum(ord(c) for c in request.node.name)
    return np.random.default_rng(seed)


def random_rotation(rng, n):
    """A uniformly random proper rotation (det +1), n x n."""
    q, r = np.linalg.qr(rng.standard_normal((n, n)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


def read_columns(path):
    """A CSV file as {column: list of text}."""
    import csv
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return {name: [r[k] for r in rows[1:]] for k, name in enumerate(rows[0])}


def uwb_columns(name):
    """data/uwb-planar/NAME as numpy columns (ids as text, epochs as int, NaN for empty cells)."""
    import math
    columns = {}
    for key, values in read_columns(SOURCE_DIR / "data" / "uwb-planar" / name).items():
        if key in ("anchor_id", "tag_id"):
            columns[key] = np.array(values)
        elif key == "epoch":
            columns[key] = np.array([int(v) for v in values])
        else:
            columns[key] = np.array([float(v) if v else math.nan for v in values])
    return columns
