"""Weight models: how a user's arm weight appears at the robot, and the robot's own dynamics.

- :mod:`~armweight.models.sagittal`: the sagittal elbow with joint misalignment, V(6)–V(12);
- :mod:`~armweight.models.misalignment`: the reduction of a 3-D misaligned segment to the
  vertical plane of the link, V(1)–V(5);
- :mod:`~armweight.models.robot`: the robot-dynamics compensation of V(14);
- :mod:`~armweight.models.anthropometry`: segment tables (de Leva 1996, Winter 2009).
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
