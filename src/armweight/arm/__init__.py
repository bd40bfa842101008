"""Arm weight compensation on a multi-DoF robot described by a URDF (J).

In progress (issue 5): the robot model (:class:`ArmRobot`: URDF and device file through
Pinocchio, frame placements and Jacobians) and the Average method (:func:`average_segments`,
:class:`SegmentWeightModel`, J(1)–J(2)). Full, Equilibrium, the sensitivity analysis,
``armweight identify-arm`` and ``load_arm_model`` are still to come.
"""

from armweight.arm.average import ArmSegment, SegmentWeightModel, average_segments
from armweight.arm.robot import SEGMENTS, ArmRobot, default_device

__all__ = [
    "SEGMENTS",
    "ArmRobot",
    "ArmSegment",
    "SegmentWeightModel",
    "average_segments",
    "default_device",
]
