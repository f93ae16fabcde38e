"""The stable rotation band of a formation against roots computed here.

The distance-coupled law with C = alpha I in 2-D, linearised at R(theta) X_eq, has the
eigenvalues 0 (rigid motions), 2 alpha e^{+-i theta} (shears), 2 alpha cos(theta) (the
dilation) and alpha e^{+-i theta}, m - 3 pairs of them (docs/theory.md, "Rotated equilibria").
A double integrator with damping delta turns each lambda into the roots of
s^2 + delta s - lambda; the sampled loop (period T, delay d, zero-order hold) into the
eigenvalues of the lifted matrix built below from the exact hold. The oracle finds where the
largest real part (or modulus) crosses 0 (or 1) by bisection on numpy's roots; dcoupling
check --json must report the same band edges.
"""
import json
import math

import numpy as np
import pytest

SQUARE = "[[0, 0], [10, 0], [10, 10], [0, 10]]"
ALPHA = -5.0


def mode_eigenvalues(theta):
    """The transverse eigenvalues of the 4-agent square's loop at R(theta) X_eq (m - 3 = 1 pair of alpha)."""
    rotation = np.exp(1j * theta)
    return [2 * ALPHA * rotation, 2 * ALPHA * np.conj(rotation), 2 * ALPHA * math.cos(theta),
            ALPHA * rotation, ALPHA * np.conj(rotation)]


def continuous_margin(theta, damping=None):
    """Largest real part over the modes (single integrator: lambda; double: roots of s^2 + delta s - lambda)."""
    if damping is None:
        return max(np.real(mode_eigenvalues(theta)))
    return max(max(np.roots([1.0, damping, -lam]).real) for lam in mode_eigenvalues(theta))


def sampled_margin(theta, period, delay, damping=None):
    """Largest |z| - 1 of the lifted loop w_k = (z_k, u_{k-1}, .., u_{k-d}) over the modes."""
    if damping is None:  # z_{k+1} = z_k + T lambda z_{k-d}: z^d (z - 1) - T lambda
        worst = 0.0
        for lam in mode_eigenvalues(theta):
            coefficients = np.zeros(delay + 2, dtype=complex)
            coefficients[0], coefficients[1] = 1.0, -1.0
            coefficients[-1] += -period * lam
            worst = max(worst, max(abs(np.roots(coefficients))))
        return worst - 1.0
    e = math.exp(-damping * period)  # plant (x, v): x' = v, v' = u - delta v; exact hold
    phi = np.array([[1.0, (1.0 - e) / damping], [0.0, e]])
    gamma = np.array([(period - (1.0 - e) / damping) / damping, (1.0 - e) / damping])
    worst = 0.0
    for lam in mode_eigenvalues(theta):
        size = 2 + delay
        lifted = np.zeros((size, size), dtype=complex)
        gain = np.array([lam, 0.0])  # u = lambda x
        lifted[:2, :2] = phi
        if delay == 0:
            lifted = phi + np.outer(gamma, gain)
            lifted = lifted.astype(complex)
        else:
            lifted[:2, size - 1] = gamma  # the oldest queued command is applied
            lifted[2, :2] = gain  # the newest one is computed
            for j in range(3, size):
                lifted[j, j - 1] = 1.0
        worst = max(worst, max(abs(np.linalg.eigvals(lifted))))
    return worst - 1.0


def edge(margin, inside, outside):
    """Bisection (radians) between a stable and an unstable rotation."""
    assert margin(inside) < 0 < margin(outside)
    for _ in range(80):
        middle = 0.5 * (inside + outside)
        if margin(middle) < 0:
            inside = middle
        else:
            outside = middle
    return math.degrees(inside)


def check_json(cli, tmp_path, body, start="{perturbation: 0}", control="", dt=0.01):
    path = tmp_path / "f.yaml"
    path.write_text("task: formation\nseed: 1\nformation: " + SQUARE + "\nstart: " + start + "\n"
                    "controller: {law: distance-coupled, gain: -5}\n" + body +
                    f"simulation: {{integrator: rk4, dt: {dt}, duration: 1}}\n" + control)
    return json.loads(cli("check", "--json", path).stdout)


def test_single_integrator_band_is_cos_theta_positive(cli, tmp_path):
    band = check_json(cli, tmp_path, "")["prediction"]["stable_rotation_band"]
    # The ends sit where the dilation 2 alpha cos(theta) enters the classifier's marginal zone
    # (a cluster with the rigid zeros within ~sqrt(eps) |J|): 2e-5 deg from 90 today.
    assert band == pytest.approx([-90.0, 90.0], abs=1e-4)


def test_the_linearisation_at_a_rotated_equilibrium_has_the_derived_spectrum(cli, tmp_path):
    prediction = check_json(cli, tmp_path, "", start="{perturbation: 0, rotation: 30}")["prediction"]
    assert prediction["start_rotation"] == pytest.approx(30.0, abs=1e-9)
    got = [complex(*z) for z in prediction["at_start"]["eigenvalues"]]
    expected = mode_eigenvalues(math.radians(30.0)) + [0.0, 0.0, 0.0]
    assert len(got) == len(expected)
    for z in expected:  # each expected root matched to the nearest computed one not yet used
        nearest = min(range(len(got)), key=lambda i: abs(got[i] - z))
        assert abs(got[nearest] - z) < 1e-8, (z, got)
        got.pop(nearest)


def test_double_integrator_band_edges_are_the_roots_of_s2_cs_10e_itheta(cli, tmp_path):
    body = "agent_model: {dynamics: double-integrator, damping: 0.05}\n"
    margin = lambda t: continuous_margin(t, damping=0.05)
    upper = edge(margin, 0.0, math.radians(5.0))
    lower = -edge(lambda t: margin(-t), 0.0, math.radians(5.0))
    assert upper == pytest.approx(0.906, abs=1e-3)  # |mu| sin^2 = delta^2 cos, mu = 10: the shears decide
    band = check_json(cli, tmp_path, body)["prediction"]["stable_rotation_band"]
    assert band == pytest.approx([lower, upper], abs=1e-6)


def test_the_issue_start_is_outside_the_band_and_warned_about(cli, tmp_path):
    body = "agent_model: {dynamics: double-integrator, damping: 0.05}\n"
    document = check_json(cli, tmp_path, body, start="{perturbation: 0.5}")
    prediction = document["prediction"]
    theta = prediction["start_rotation"]
    assert theta == pytest.approx(1.80, abs=0.01)  # X(0) ~ R(theta) X_eq + r (the issue gives Psi = R^T: -1.80)
    assert prediction["verdict"] == "unstable"
    assert prediction["at"] == "start_equilibrium"
    # The largest real part there: the root of s^2 + 0.05 s + 10 e^{i theta} (0.02467 in the issue).
    expected = continuous_margin(math.radians(theta), damping=0.05)
    assert expected == pytest.approx(0.02467, abs=1e-4)
    assert prediction["largest_transverse_real_part"] == pytest.approx(expected, rel=1e-8)
    assert any("outside the band of stable rotations" in w for w in document["warnings"])


@pytest.mark.parametrize("period, delay, damping", [(0.1, 0, None), (0.05, 2, None), (0.0999, 1, None), (0.02, 1, 0.5)])
def test_sampled_band_edges_are_the_lifted_loops(cli, tmp_path, period, delay, damping):
    body = "" if damping is None else f"agent_model: {{dynamics: double-integrator, damping: {damping}}}\n"
    margin = lambda t: sampled_margin(t, period, delay, damping)
    reach = math.radians(89.0)
    upper = edge(margin, 0.0, reach)
    lower = -edge(lambda t: margin(-t), 0.0, reach)
    if damping is None and delay == 0:  # |1 - T |2 alpha| e^{i theta}| < 1 iff cos theta > T |alpha|
        assert upper == pytest.approx(math.degrees(math.acos(period * abs(ALPHA))), abs=1e-9)
    if period == 0.0999:  # T |2 alpha| = 0.999 < 1 at theta = 0: a tenth of a degree destabilises it
        assert upper < 0.1
    control = f"control: {{period: {period}, delay: {delay}}}\n"
    band = check_json(cli, tmp_path, body, control=control, dt=period)["prediction"]["stable_rotation_band"]
    assert band == pytest.approx([lower, upper], abs=1e-4)  # the classifier's marginal zone: ~3e-6 deg
