"""Identification: from calibration recordings to a user's weight parameters with uncertainty.

Static plateau detection (:mod:`armweight.identify.plateaus`) and the sagittal fit of V(10)–V(11)
with and without joint misalignment (:mod:`armweight.identify.sagittal`).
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
