"""Weight models: how a user's arm weight appears at the robot, and the robot's own dynamics.

Sagittal elbow with joint misalignment, V(6)–V(12) (:mod:`armweight.models.sagittal`)
--------------------------------------------------------------------------------------
weight_torque              -- gravity torque of the forearm and hand about the human elbow, V(6)
interaction_force          -- the normal cuff force that carries that weight, V(7)
interaction_force_jacobian -- its derivatives in m_eq and the φ_h(q) coefficients (for the fit)
interaction_torque         -- robot torque that carries a fraction α of the weight, V(8), V(12)
equivalent_mass            -- m_eq = m_f x_g / l_i, V(10)
phi_of_q                   -- the misalignment polynomial φ_h(q) = Σ c_k q^k [rad]
STANDARD_GRAVITY           -- g = 9.80665 m/s²

Misalignment in 3-D, V(1)–V(5) (:mod:`armweight.models.misalignment`)
---------------------------------------------------------------------
reduce_to_vertical_plane   -- V(2)–V(4)'s φ_r, φ_h, ψ_h from 3-D directions (PlanarReduction)
segment_direction          -- the segment's direction from those angles: the inverse
vertical_plane_frame       -- V(1)'s frame: y_0 up, the robot link in the plane (x_0, y_0)
rotation_y, rotation_z     -- elementary rotations, the forms of V(19)–V(22)
weight_torque_about_axis   -- gravity torque of a point mass about an axis, (p × m g) · axis

Robot dynamics, V(14) (:mod:`armweight.models.robot`)
-----------------------------------------------------
RobotCompensation          -- inertia, gravity and friction terms of a 1-DoF elbow, SI units

Anthropometry (:mod:`armweight.models.anthropometry`)
-----------------------------------------------------
segment_table              -- de Leva (1996) Table 4 entry of an arm segment (SegmentTable)
DE_LEVA_1996, WINTER_2009  -- the tables, each value traceable to its published table
DE_LEVA_STATURE_M          -- de Leva's mean statures, which scale the segment lengths
"""

from armweight.models.misalignment import (
    PlanarReduction,
    reduce_to_vertical_plane,
    rotation_y,
    rotation_z,
    segment_direction,
    vertical_plane_frame,
    weight_torque_about_axis,
)
from armweight.models.robot import RobotCompensation
from armweight.models.sagittal import (
    STANDARD_GRAVITY,
    equivalent_mass,
    interaction_force,
    interaction_force_jacobian,
    interaction_torque,
    phi_of_q,
    weight_torque,
)

__all__ = [
    "STANDARD_GRAVITY",
    "PlanarReduction",
    "RobotCompensation",
    "equivalent_mass",
    "interaction_force",
    "interaction_force_jacobian",
    "interaction_torque",
    "phi_of_q",
    "reduce_to_vertical_plane",
    "rotation_y",
    "rotation_z",
    "segment_direction",
    "vertical_plane_frame",
    "weight_torque",
    "weight_torque_about_axis",
]
