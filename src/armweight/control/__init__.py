"""Control laws stepped at the device's control rate.

Every law has ``step(q=, dq=, F=, dt=) -> tau`` and ``reset()``. For now: the transparent mode
(:class:`TransparentLaw`, a force PI towards zero over the robot-dynamics compensation V(14)).
"""

from armweight.control.robot import RobotCompensation
from armweight.control.transparent import TransparentLaw

__all__ = ["RobotCompensation", "TransparentLaw"]
