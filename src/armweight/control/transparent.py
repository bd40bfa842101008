"""Transparent mode: a PI on the normal interaction force towards zero, V section 2.2.

``τ = τ_comp(q, q̇) + k_p (0 − F) + k_i ∫ (0 − F) dt``: the "transparent" control mode of V
(minimise F) over the compensation of the robot's dynamics V(14) without its inertial term. It is
:class:`~armweight.control.laws.ForceLaw` without a weight model, with the same safety.
"""

from armweight.control.laws import ForceLaw
from armweight.models.robot import RobotCompensation

__all__ = ["TransparentLaw"]


class TransparentLaw(ForceLaw):
    """Force-feedback transparency with robot-dynamics compensation and built-in safety.

    Parameters
    ----------
    robot : RobotCompensation
        V(14) parameters (its inertia is not used: V omits it in control).
    **options
        Gains, limits and safety settings of :class:`~armweight.control.laws.ForceLaw`.

    Examples
    --------
    >>> law = TransparentLaw(RobotCompensation(gravity_cos_Nm=1.8))
    >>> round(law.step(q=0.0, dq=0.0, F=0.0, dt=1e-3), 3)
    1.8
    """

    def __init__(self, robot: RobotCompensation, **options):
        options.setdefault("name", "transparent")
        super().__init__(robot, None, None, **options)
