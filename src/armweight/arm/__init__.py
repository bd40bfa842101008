"""Arm weight compensation on a multi-DoF robot described by a URDF, J.

The robot (:mod:`armweight.arm.robot`)
--------------------------------------
ArmRobot                -- URDF and device file through Pinocchio: placements, Jacobians, cuffs
default_device          -- the shipped ARMin-like 5-DoF URDF and its device file
SEGMENTS                -- J's two segments: the upper arm, and the forearm with the hand

Average, J(1)–J(2) (:mod:`armweight.arm.average`)
-------------------------------------------------
average_segments        -- masses and centres of mass from de Leva or Winter (ArmSegment)
SegmentWeightModel      -- point masses carried by the cuffs, J(1)–J(4): Average's and Full's

Full and Equilibrium, J(3)–J(7) (:mod:`armweight.arm.calibrated`)
-----------------------------------------------------------------
fit_full                -- mass and 3-D centre of mass per segment from two poses, J(3) (FullFit)
fit_equilibrium         -- a vertical support force per cuff from one pose, J(7) (EquilibriumFit)
measured_torque         -- the joint torques of the measured cuff wrenches, J(6)

Calibrations and the ``arm_weight`` file (:mod:`armweight.arm.model`)
---------------------------------------------------------------------
identify_arm            -- one method fitted to a multi-DoF calibration (ArmIdentification)
load_arm_model          -- an ``arm_weight`` file on a robot, ``torque(q)`` (ArmWeightModel)
hold_means              -- mean joint angles and cuff wrenches of each labelled hold
wrench_columns          -- the six wrench column names of a cuff frame

Sensitivity, J "Sensitivity analysis" (:mod:`armweight.arm.sensitivity`)
------------------------------------------------------------------------
sensitivity_analysis    -- temporal and spatial sensitivity of Equilibrium and Full estimates
gravity_loadings        -- which poses load the arm alike (the same gravity in the cuff frames)
select_estimation_poses -- the cohort's Equilibrium pose and Full pose pair (J's P1, P2)
SensitivityResult       -- the tables of the analysis

The commands are ``armweight identify-arm`` and ``armweight sensitivity``; the MuJoCo plant of
the robot with a human arm is :mod:`armweight.sim.armin`.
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
    gravity_loadings,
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
    "gravity_loadings",
    "hold_means",
    "identify_arm",
    "load_arm_model",
    "measured_torque",
    "select_estimation_poses",
    "sensitivity_analysis",
    "wrench_columns",
]
