"""kabsch() against a numpy SVD oracle written here: proper rotations only."""
import numpy as np
import pytest

import dcoupling
from conftest import random_rotation


def oracle_kabsch(P, Q):
    """The proper rotation R and t minimising sum |R p_k + t - q_k|^2 (points as rows)."""
    pc, qc = P.mean(axis=0), Q.mean(axis=0)
    H = (P - pc).T @ (Q - qc)
    U, _, Vt = np.linalg.svd(H)
    D = np.eye(len(pc))
    D[-1, -1] = np.sign(np.linalg.det(Vt.T @ U.T))
    R = Vt.T @ D @ U.T
    t = qc - R @ pc
    W = np.sum(np.linalg.norm(P @ R.T + t - Q, axis=1))
    return R, t, W


@pytest.mark.parametrize("n", [2, 3, 4])
def test_matches_oracle_on_noisy_rigid_motions(rng, n):
    for _ in range(10):
        Q = rng.uniform(-10, 10, size=(7, n))
        R0 = random_rotation(rng, n)
        P = (Q - rng.uniform(-3, 3, size=n)) @ R0 + rng.normal(0, 0.1, size=Q.shape)
        R, t, W = dcoupling.kabsch(P, Q)
        Ro, to, Wo = oracle_kabsch(P, Q)
        assert R.shape == (n, n) and t.shape == (n,)
        np.testing.assert_allclose(R, Ro, atol=1e-9)
        np.testing.assert_allclose(t, to, atol=1e-9)
        assert W == pytest.approx(Wo, rel=1e-9)
        assert np.linalg.det(R) == pytest.approx(1.0)


def test_exact_motion_is_recovered_with_zero_error(rng):
    Q = rng.uniform(-10, 10, size=(5, 3))
    R0 = random_rotation(rng, 3)
    t0 = rng.uniform(-3, 3, size=3)
    P = (Q - t0) @ R0  # so R0 P + t0 = Q row-wise
    R, t, W = dcoupling.kabsch(P, Q)
    np.testing.assert_allclose(R, R0, atol=1e-12)
    np.testing.assert_allclose(t, t0, atol=1e-12)
    assert W < 1e-12


def test_a_mirror_image_gets_a_proper_rotation_not_a_reflection(rng):
    Q = rng.uniform(-10, 10, size=(6, 2))
    P = Q * np.array([-1.0, 1.0])  # reflected: the best reflection would give W = 0
    R, t, W = dcoupling.kabsch(P, Q)
    assert np.linalg.det(R) == pytest.approx(1.0)
    _, _, Wo = oracle_kabsch(P, Q)
    assert W == pytest.approx(Wo, rel=1e-9) and W > 1.0


def test_shapes_are_checked():
    with pytest.raises(ValueError, match=r"points: expected an array of shape \(3, 2\).*got shape \(4, 2\)"):
        dcoupling.kabsch(np.zeros((4, 2)), np.eye(3, 2))
    with pytest.raises(ValueError, match=r"points: expected an array of shape \(count, 2\).*got shape \(3, 3\)"):
        dcoupling.kabsch(np.zeros((3, 3)), np.eye(3, 2))
