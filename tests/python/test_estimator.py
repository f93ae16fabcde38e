"""Estimator against a numpy oracle: the paper's literal least squares A x = h - b."""
import numpy as np
import pytest

import dcoupling
from conftest import random_rotation


def literal_pairs(p, pairs):
    if pairs == "all":
        return [(i, j) for i in range(p) for j in range(i + 1, p)]
    if pairs == "reference":
        return [(0, j) for j in range(1, p)]
    return list(pairs)


def oracle_estimate(anchors, distances, pairs="all"):
    """Each pair (i, j) of |x - a|^2 = d^2 subtracted: -2 (a_i - a_j) . x = d_i^2 - d_j^2 - |a_i|^2 + |a_j|^2."""
    rows = literal_pairs(len(anchors), pairs)
    A = np.array([-2.0 * (anchors[i] - anchors[j]) for i, j in rows])
    sq = np.sum(anchors ** 2, axis=1)
    rhs = np.array([distances[i] ** 2 - distances[j] ** 2 - sq[i] + sq[j] for i, j in rows])
    return np.linalg.lstsq(A, rhs, rcond=None)[0], A


@pytest.mark.parametrize("n,p", [(2, 3), (2, 8), (3, 4), (3, 9)])
@pytest.mark.parametrize("pairs", ["all", "reference", [(0, 1), (1, 2), (2, 0), (0, 3), (3, 1)]])
def test_estimate_matches_least_squares_oracle(rng, n, p, pairs):
    if not isinstance(pairs, str) and (p < 4 or n == 3):
        pytest.skip("the explicit pair list is written for 4+ anchors in 2-D")
    anchors = rng.uniform(-10, 10, size=(p, n))
    est = dcoupling.Estimator(anchors, pairs=pairs)
    for _ in range(5):
        x = rng.uniform(-20, 20, size=n)
        d = np.linalg.norm(anchors - x, axis=1) + rng.uniform(-0.5, 0.5, size=p)  # noisy: LS, not exact
        expected, A = oracle_estimate(anchors, d, pairs)
        np.testing.assert_allclose(est.estimate(d), expected, rtol=1e-9, atol=1e-9)
    # Exact distances recover the point.
    x = rng.uniform(-20, 20, size=n)
    np.testing.assert_allclose(est.estimate(np.linalg.norm(anchors - x, axis=1)), x, rtol=1e-9, atol=1e-9)
    eig = np.linalg.eigvalsh(A.T @ A)
    assert est.condition_number == pytest.approx(eig[-1] / eig[0], rel=1e-6)


def test_weights_and_offset_are_the_affine_map(rng):
    anchors = rng.uniform(-5, 5, size=(6, 2))
    est = dcoupling.Estimator(anchors)
    assert est.weights.shape == (2, 6) and est.offset.shape == (2,)
    d = rng.uniform(1, 10, size=6)
    np.testing.assert_allclose(est.weights @ d ** 2 + est.offset, est.estimate(d), rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(est.anchors, anchors)
    assert est.dimension == 2 and est.anchor_count == 6 and est.pairs == "all"


def test_batch_is_row_by_row_and_layout_free(rng):
    anchors = rng.uniform(-5, 5, size=(8, 3))
    est = dcoupling.Estimator(anchors, pairs="reference")
    D = rng.uniform(1, 10, size=(1000, 8))
    X = est.estimate(D)
    assert X.shape == (1000, 3) and X.dtype == np.float64
    for k in (0, 1, 499, 999):
        assert X[k].tolist() == est.estimate(D[k]).tolist()  # bit for bit
    # Fortran order, a strided view, float32 and a nested list give the same numbers.
    assert est.estimate(np.asfortranarray(D)).tolist() == X.tolist()
    wide = np.zeros((1000, 16))
    wide[:, ::2] = D
    assert est.estimate(wide[:, ::2]).tolist() == X.tolist()
    assert est.estimate(D[:3].tolist()).tolist() == X[:3].tolist()
    D32 = D.astype(np.float32)
    assert est.estimate(D32).tolist() == est.estimate(D32.astype(np.float64)).tolist()
    assert est.estimate(np.empty((0, 8))).shape == (0, 3)


def test_large_batch_runs_the_interruptible_path(rng):
    # Beyond 65536 rows the batch runs on a worker thread in chunks: same numbers.
    anchors = rng.uniform(-5, 5, size=(8, 2))
    est = dcoupling.Estimator(anchors)
    D = rng.uniform(1, 10, size=(200_000, 8))
    X = est.estimate(D)
    expected = D ** 2 @ est.weights.T + est.offset
    np.testing.assert_allclose(X, expected, rtol=1e-12, atol=1e-9)
    assert X[150_000].tolist() == est.estimate(D[150_000]).tolist()


@pytest.mark.parametrize("bad,shape", [(np.ones(3), "(3,)"), (np.ones((2, 5)), "(2, 5)"), (np.ones((2, 2, 4)), "(2, 2, 4)")])
def test_wrong_distance_shapes_name_the_argument(bad, shape):
    est = dcoupling.Estimator([[0, 0], [1, 0], [0, 1], [1, 1]])
    with pytest.raises(ValueError) as e:
        est.estimate(bad)
    assert "distances" in str(e.value) and "(4,)" in str(e.value) and shape in str(e.value)


def test_bad_anchors_and_pairs():
    with pytest.raises(ValueError, match=r"anchors: expected an array of shape .*got shape \(4,\)"):
        dcoupling.Estimator([1, 2, 3, 4])
    with pytest.raises(ValueError, match="collinear|affinely|degenerate|rank|condition"):
        dcoupling.Estimator([[0, 0], [1, 1], [2, 2]])
    with pytest.raises(ValueError, match=r"pairs\[1\]: expected an anchor index in \[0, 2\], got 3"):
        dcoupling.Estimator([[0, 0], [1, 0], [0, 1]], pairs=[(0, 1), (1, 3)])
    with pytest.raises(ValueError, match="pairs: expected 'all', 'reference'"):
        dcoupling.Estimator([[0, 0], [1, 0], [0, 1]], pairs="some")
    est = dcoupling.Estimator([[0, 0], [1, 0], [0, 1]], pairs={"reference": 2})
    assert est.pairs == {"reference": 2}


def test_rotated_anchors_rotate_the_estimate(rng):
    # A frame-free identity: rotating anchors and point together rotates the estimate.
    anchors = rng.uniform(-5, 5, size=(5, 3))
    R = random_rotation(rng, 3)
    d = rng.uniform(2, 8, size=5)
    x = dcoupling.Estimator(anchors).estimate(d)
    y = dcoupling.Estimator(anchors @ R.T).estimate(d)
    np.testing.assert_allclose(y, R @ x, rtol=1e-9, atol=1e-9)
