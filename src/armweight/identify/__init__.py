"""Identification: from calibration recordings to weight parameters with their uncertainty.

Holds (:mod:`armweight.identify.plateaus`)
------------------------------------------
find_holds             -- the holds of a recording, from its ``pose`` labels when it has them
detect_holds           -- static holds from the angle's velocity, trimmed (Holds, HOLD_COLUMNS)
local_velocity         -- angular velocity: the slope of a centred moving line through q(t)

A user's sagittal weight, V(10)–V(11) (:mod:`armweight.identify.sagittal`)
--------------------------------------------------------------------------
identify_sagittal      -- (m_eq, φ_h) with and without joint misalignment (SagittalIdentification)
fit_sagittal           -- V(7) fitted to the holds, pose-level CIs (SagittalFit, POSE_COLUMNS)

The robot's own dynamics, V(14) (:mod:`armweight.identify.robot`)
-----------------------------------------------------------------
identify_robot         -- V(14) fitted to a run of the robot alone (RobotFit, ROBOT_PARAMETERS)
newey_west_covariance  -- the Newey–West covariance of its least-squares coefficients

J's multi-DoF methods (Average, Full, Equilibrium) are in :mod:`armweight.arm`.
"""

from armweight.identify.plateaus import (
    HOLD_COLUMNS,
    Holds,
    detect_holds,
    find_holds,
    local_velocity,
)
from armweight.identify.sagittal import (
    POSE_COLUMNS,
    SagittalFit,
    SagittalIdentification,
    fit_sagittal,
    identify_sagittal,
)

__all__ = [
    "HOLD_COLUMNS",
    "POSE_COLUMNS",
    "Holds",
    "SagittalFit",
    "SagittalIdentification",
    "detect_holds",
    "find_holds",
    "fit_sagittal",
    "identify_sagittal",
    "local_velocity",
]
