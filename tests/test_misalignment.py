"""Reduction of a misaligned 3-D segment to the vertical plane of the link, V(1)–V(5)."""

import numpy as np
import pytest

from armweight import ArmweightError
from armweight.models import (
    STANDARD_GRAVITY,
    reduce_to_vertical_plane,
    rotation_y,
    rotation_z,
    segment_direction,
    vertical_plane_frame,
    weight_torque,
    weight_torque_about_axis,
)


def _random_setup(rng):
    gravity = rng.normal(size=3)
    gravity *= STANDARD_GRAVITY / np.linalg.norm(gravity)
    link = rng.normal(size=3)
    return link, gravity


def test_frame_of_v1_is_orthonormal_right_handed_and_contains_the_link():
    rng = np.random.default_rng(1)
    for _ in range(20):
        link, gravity = _random_setup(rng)
        x0, y0, z0 = vertical_plane_frame(link, gravity=gravity)
        basis = np.stack([x0, y0, z0])
        np.testing.assert_allclose(basis @ basis.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(basis) == pytest.approx(1.0)
        np.testing.assert_allclose(y0, -gravity / np.linalg.norm(gravity), atol=1e-12)
        assert link @ z0 == pytest.approx(0.0, abs=1e-12)


def test_rotation_matrices_are_those_of_v19_v21():
    a = 0.3
    np.testing.assert_allclose(
        rotation_z(a), [[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]]
    )
    np.testing.assert_allclose(
        rotation_y(a), [[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]]
    )


def test_reduction_inverts_the_construction_of_v4():
    rng = np.random.default_rng(2)
    for _ in range(50):
        link, gravity = _random_setup(rng)
        frame = vertical_plane_frame(link, gravity=gravity)
        phi_r = np.arctan2(link @ frame[1], link @ frame[0])
        phi_h, psi_h = rng.uniform(-0.6, 0.6), rng.uniform(-1.2, 1.2)
        x_h = segment_direction(phi_r, phi_h, psi_h, frame)
        reduced = reduce_to_vertical_plane(link, x_h, gravity=gravity)
        assert reduced.phi_r == pytest.approx(phi_r, abs=1e-12)
        assert reduced.phi_h == pytest.approx(phi_h, abs=1e-12)
        assert reduced.psi_h == pytest.approx(psi_h, abs=1e-12)


def test_reduction_is_vectorised_over_poses():
    rng = np.random.default_rng(3)
    links = rng.normal(size=(5, 3))
    segments = links + 0.2 * rng.normal(size=(5, 3))
    batch = reduce_to_vertical_plane(links, segments)
    for k in range(5):
        single = reduce_to_vertical_plane(links[k], segments[k])
        assert batch.phi_h[k] == pytest.approx(single.phi_h, abs=1e-14)
        assert batch.psi_h[k] == pytest.approx(single.psi_h, abs=1e-14)


def test_weight_torque_does_not_depend_on_psi_for_a_given_projected_segment():
    # V(5): only the projection of the segment on the vertical plane matters. Keeping the
    # centre of mass's projection fixed, any ψ_h (moving it out of the plane) leaves the gravity
    # torque about the robot axis unchanged.
    mass, x_g_projected = 1.7, 0.16
    frame = vertical_plane_frame([1.0, 0.0, 0.0])
    z0 = frame[2]
    for phi_r in np.linspace(-1.4, 0.6, 7):
        phi_h = 0.21
        in_plane = x_g_projected * segment_direction(phi_r, phi_h, 0.0, frame)
        reference = weight_torque(phi_r, mass=mass, com=x_g_projected, phi=phi_h)
        for psi_h in np.linspace(-1.0, 1.0, 9):
            # the segment rotated by ψ_h with the same projection: length x_g / cos ψ_h.
            x_h = segment_direction(phi_r, phi_h, psi_h, frame)
            com = x_h * x_g_projected / np.cos(psi_h)
            np.testing.assert_allclose(com - (com @ z0) * z0, in_plane, atol=1e-12)
            torque = weight_torque_about_axis(com, mass, z0)
            assert torque == pytest.approx(reference, rel=1e-12)


def test_psi_only_rescales_the_model_so_phi_h_and_the_shape_in_q_do_not_change():
    # With the centre of mass at x_g along x_h, ψ_h shortens the in-plane lever to
    # x_g cos ψ_h: the torque is V(6) times cos ψ_h, so its shape in q, the angle where it
    # vanishes and the reduced φ_h are those of ψ_h = 0 (m_eq absorbs the factor).
    mass, x_g = 1.7, 0.16
    frame = vertical_plane_frame([1.0, 0.0, 0.0])
    q = np.linspace(-1.4, 0.6, 15)
    phi_h = 0.21
    shape_reference = np.cos(q + phi_h) / np.cos(phi_h)
    for psi_h in (-0.8, -0.3, 0.0, 0.4, 0.9):
        torque = np.array(
            [
                weight_torque_about_axis(
                    x_g * segment_direction(qk, phi_h, psi_h, frame), mass, frame[2]
                )
                for qk in q
            ]
        )
        expected = np.cos(psi_h) * weight_torque(q, mass=mass, com=x_g, phi=phi_h)
        np.testing.assert_allclose(torque, expected, rtol=1e-12)
        np.testing.assert_allclose(torque / torque[7] * shape_reference[7], shape_reference)
        x_r = rotation_z(q[3]) @ [1.0, 0.0, 0.0]
        x_r = x_r[0] * frame[0] + x_r[1] * frame[1]
        reduced = reduce_to_vertical_plane(x_r, segment_direction(q[3], phi_h, psi_h, frame))
        assert reduced.phi_h == pytest.approx(phi_h, abs=1e-12)


def test_a_vertical_link_is_refused_with_a_clear_message():
    with pytest.raises(ArmweightError, match="vertical"):
        vertical_plane_frame([0.0, 0.0, 1.0], gravity=[0.0, 0.0, -9.81])


@pytest.mark.parametrize("bad", [[0.0, 0.0, 0.0], [1.0, np.nan, 0.0], [1.0, 2.0]])
def test_bad_vectors_are_refused(bad):
    with pytest.raises(ArmweightError):
        reduce_to_vertical_plane(bad, [1.0, 0.0, 0.0])
