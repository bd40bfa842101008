"""Sagittal weight model V(6)–V(12) against independent derivations."""

import numpy as np
import pytest

from armweight import ArmweightError
from armweight.models import (
    STANDARD_GRAVITY,
    equivalent_mass,
    interaction_force,
    interaction_force_jacobian,
    interaction_torque,
    phi_of_q,
    rotation_z,
    weight_torque,
)

G = STANDARD_GRAVITY


def test_force_is_the_torque_equilibrium_about_the_human_elbow():
    # V(7) derived again with 3-D vectors: a force F normal to the robot link (along y_r),
    # applied at l_i along the human segment x_h, balances the weight m_f g at x_g along x_h
    # about the human elbow axis z_0.
    rng = np.random.default_rng(0)
    for _ in range(50):
        q, phi = rng.uniform(-1.5, 0.7), rng.uniform(-0.5, 0.5)
        m_f, x_g, l_i = rng.uniform(1, 2.5), rng.uniform(0.1, 0.2), rng.uniform(0.12, 0.25)
        x_h = rotation_z(q + phi) @ [1.0, 0.0, 0.0]
        y_r = rotation_z(q) @ [0.0, 1.0, 0.0]
        weight = np.array([0.0, -m_f * G, 0.0])
        torque_weight = np.cross(x_g * x_h, weight)[2]
        torque_per_newton = np.cross(l_i * x_h, y_r)[2]
        F_equilibrium = -torque_weight / torque_per_newton
        m_eq = equivalent_mass(m_f, x_g, l_i)
        assert interaction_force(q, m_eq, phi) == pytest.approx(F_equilibrium, rel=1e-12)


def test_force_matches_the_printed_form_of_v7():
    q = np.linspace(-1.5, 0.7, 101)
    phi = 0.21
    printed = 1.93 * G * np.cos(q + phi) / np.cos(phi)
    np.testing.assert_allclose(interaction_force(q, 1.93, phi), printed, rtol=1e-13, atol=1e-13)


def test_no_jm_model_is_v9_over_l():
    q = np.linspace(-1.5, 0.7, 11)
    l = 0.31
    # V(9): τ_i,wjm = l m_eq g cos q.
    np.testing.assert_allclose(
        interaction_torque(q, 2.0, 0.0, l=l), l * 2.0 * G * np.cos(q), rtol=1e-14
    )


def test_weight_torque_v6_and_its_zero():
    q = np.linspace(-1.5, 0.7, 11)
    tau = weight_torque(q, mass=1.6, com=0.17, phi=0.2)
    np.testing.assert_allclose(tau, -1.6 * G * 0.17 * np.cos(q + 0.2), rtol=1e-14)
    # The forearm hangs with no torque when q + φ_h = -π/2.
    assert weight_torque(-np.pi / 2 - 0.2, mass=1.6, com=0.17, phi=0.2) == pytest.approx(
        0, abs=1e-14
    )


def test_support_level_scales_the_torque_v12():
    q = np.linspace(-1.5, 0.7, 7)
    full = interaction_torque(q, 1.93, 0.21, l=0.3)
    np.testing.assert_allclose(interaction_torque(q, 1.93, 0.21, l=0.3, alpha=0.4), 0.4 * full)
    np.testing.assert_array_equal(interaction_torque(q, 1.93, 0.21, l=0.3, alpha=0.0), 0.0)


@pytest.mark.parametrize("alpha", [-0.1, 1.5, np.nan])
def test_support_level_outside_0_1_is_refused(alpha):
    with pytest.raises(ArmweightError, match="alpha must be in"):
        interaction_torque(0.0, 1.93, 0.21, l=0.3, alpha=alpha)


@pytest.mark.parametrize("l", [0.0, -0.2, np.inf])
def test_lever_arm_must_be_positive(l):
    with pytest.raises(ArmweightError, match="lever arm"):
        interaction_torque(0.0, 1.93, 0.21, l=l)


def test_phi_polynomial_matches_numpy_polyval():
    q = np.linspace(-1.5, 0.7, 9)
    coeffs = (0.2, -0.05, 0.03)
    np.testing.assert_allclose(phi_of_q(q, coeffs), np.polyval(coeffs[::-1], q), rtol=1e-14)
    np.testing.assert_array_equal(phi_of_q(q, 0.21), np.full_like(q, 0.21))


@pytest.mark.parametrize("coeffs", [(), (0.21,), (0.2, 0.1), (0.2, -0.1, 0.05)])
def test_jacobian_matches_central_differences(coeffs):
    q = np.linspace(-1.5, 0.7, 23)
    params = np.array([1.93, *coeffs])

    def force(p):
        phi = phi_of_q(q, p[1:]) if p.size > 1 else 0.0
        return interaction_force(q, p[0], phi)

    analytic = interaction_force_jacobian(q, params[0], params[1:])
    numeric = np.empty_like(analytic)
    for k in range(params.size):
        step = np.zeros_like(params)
        step[k] = 1e-6
        numeric[:, k] = (force(params + step) - force(params - step)) / 2e-6
    np.testing.assert_allclose(analytic, numeric, rtol=1e-7, atol=1e-7)


def test_equivalent_mass_refuses_a_zero_lever():
    with pytest.raises(ArmweightError, match="l_i must be positive"):
        equivalent_mass(1.6, 0.17, 0.0)
