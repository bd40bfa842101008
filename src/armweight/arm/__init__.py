"""Arm weight compensation on a multi-DoF robot described by a URDF (J).

The robot model (:class:`ArmRobot`: URDF and device file through
Pinocchio, frame placements and Jacobians), the Average method (:func:`average_segments`,
:class:`SegmentWeightModel`, J(1)–J(2)), and the Full (:func:`fit_full`, J(3)–J(4)) and
Equilibrium (:func:`fit_equilibrium`, J(5)–J(7)) fits, multi-DoF calibrations and the
``arm_weight`` file (:func:`identify_arm` and its :class:`ArmIdentification`,
:func:`load_arm_model`, ``armweight identify-arm``), the sensitivity analysis
(:func:`sensitivity_analysis`, ``armweight sensitivity``) and the cohort's choice of estimation
poses (:func:`select_estimation_poses`). The MuJoCo plant of the robot with a human arm is
:mod:`armweight.sim.armin`.
"""

from armweight.arm.average import ArmSegment, SegmentWeightModel, average_segments
from armweight.arm.calibrated import (
    EquilibriumFit,
    FullFit,
    fit_equilibrium,
    fit_full,
    measured_torque,
)
from armweight.arm.model import (
    ArmIdentification,
    ArmWeightModel,
    hold_means,
    identify_arm,
    load_arm_model,
    wrench_columns,
)
from armweight.arm.robot import SEGMENTS, ArmRobot, default_device
from armweight.arm.sensitivity import (
    SensitivityResult,
    select_estimation_poses,
    sensitivity_analysis,
)

__all__ = [
    "SEGMENTS",
    "ArmIdentification",
    "ArmRobot",
    "ArmSegment",
    "ArmWeightModel",
    "EquilibriumFit",
    "FullFit",
    "SegmentWeightModel",
    "SensitivityResult",
    "average_segments",
    "default_device",
    "fit_equilibrium",
    "fit_full",
    "hold_means",
    "identify_arm",
    "load_arm_model",
    "measured_torque",
    "select_estimation_poses",
    "sensitivity_analysis",
    "wrench_columns",
]
