"""Control laws stepped at the device's control rate.

Every law has ``step(q=, dq=, F=, dt=) -> tau`` and ``reset()``, and carries its own safety
(:mod:`armweight.control.laws`): transparent mode, BC V(13), FFTF V(15) and FFCM V(16)–V(17),
with the support level α of V(12), over the robot-dynamics compensation V(14). Build them from
parameter files with :func:`make_law`, the stable entry point.
"""

from armweight.control.factory import (
    LAW_NAMES,
    make_law,
    read_feedforward,
    read_robot,
    read_support,
)
from armweight.control.laws import Feedforward, ForceLaw, SupportModel
from armweight.control.transparent import TransparentLaw
from armweight.models.robot import RobotCompensation

__all__ = [
    "LAW_NAMES",
    "Feedforward",
    "ForceLaw",
    "RobotCompensation",
    "SupportModel",
    "TransparentLaw",
    "make_law",
    "read_feedforward",
    "read_robot",
    "read_support",
]
