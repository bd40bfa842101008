"""Weight models: how a user's arm weight appears at the robot.

Sagittal elbow with joint misalignment (:mod:`armweight.models.sagittal`, V(6)–V(12)) and the
reduction of a 3-D misaligned segment to the vertical plane of the link
(:mod:`armweight.models.misalignment`, V(1)–V(5)).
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
