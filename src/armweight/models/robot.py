"""Compensation of the robot's own dynamics, V(14), for a 1-DoF elbow.

``τ_comp = M q̈ + a cos q + b sin q + τ_C · tanh(q̇ / ω_C) + ν q̇``: inertia, gravity of the link
(the cos/sin pair covers a centre of mass off the link axis), Coulomb friction with a smooth
zero crossing (``sign`` would chatter on a noisy velocity) and viscous friction. V leaves the
inertial term out in control because the numerically differentiated acceleration is too noisy;
:meth:`RobotCompensation.torque` therefore takes the acceleration only when asked. The torque is
computed by the native core (``cpp/src/law.cpp``), the same code the laws run.
"""

from dataclasses import asdict, dataclass

from armweight import _core
from armweight._structs import native_struct

__all__ = ["RobotCompensation"]


@dataclass(frozen=True)
class RobotCompensation:
    """Parameters of V(14) for one joint (SI units, rad).

    Attributes
    ----------
    inertia_kgm2 : float
        ``M``, link plus reflected rotor inertia [kg·m²].
    gravity_cos_Nm, gravity_sin_Nm : float
        ``a`` and ``b`` of the gravity torque to supply, ``a cos q + b sin q`` [N·m].
    coulomb_Nm : float
        ``τ_C`` [N·m].
    viscous_Nms_rad : float
        ``ν`` [N·m·s/rad].
    coulomb_velocity_rad_s : float
        ``ω_C``, the velocity scale of the smooth Coulomb zero crossing [rad/s].
    """

    inertia_kgm2: float = 0.0
    gravity_cos_Nm: float = 0.0
    gravity_sin_Nm: float = 0.0
    coulomb_Nm: float = 0.0
    viscous_Nms_rad: float = 0.0
    coulomb_velocity_rad_s: float = 0.02

    def torque(self, q: float, dq: float, ddq: float = 0.0) -> float:
        """Motor torque that cancels the robot's dynamics at (q, q̇, q̈), V(14) [N·m].

        Examples
        --------
        >>> RobotCompensation(gravity_cos_Nm=1.8).torque(0.0, 0.0)
        1.8
        """
        return _core.robot_torque(self.native(), q, dq, ddq)

    def native(self) -> "_core.RobotCompensation":
        """The parameters as the native core's ``RobotCompensation``, copied field by field by
        name."""
        return native_struct(self, _core.RobotCompensation())

    def to_dict(self) -> dict:
        """The parameters as a dict."""
        return asdict(self)
