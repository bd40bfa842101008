"""The settings of the laws: one schema across C++, C and Python (issue 25).

:class:`LawSettings` (the 1-DoF laws, :class:`~armweight.control.laws.ForceLaw`) and
:class:`ArmLawSettings` (the multi-DoF law, :class:`~armweight.control.arm.ArmLaw`) are frozen
dataclasses whose fields are, by name and default, those of the native core's structs
``armweight::LawSettings`` (``cpp/include/armweight/law.hpp``) and ``armweight::ArmLawSettings``
(``arm.hpp``); the C ABI's ``aw_settings`` and ``aw_arm_settings`` carry the same names. The
tests compare the fields and defaults with a default-constructed native struct, so that a
change on one side fails until the other follows.

The dataclasses check nothing themselves: :meth:`LawSettings.native` copies them into the
native struct field by field, by name, and the core's ``validate`` is the one check of every
field (finite and in its range), refusing a bad one with one line that names it,
``settings.<field> = <value>: must be ...``, raised here as :class:`~armweight.ArmweightError`.
"""

import math
import numbers
from dataclasses import dataclass, fields, replace
from typing import ClassVar

from armweight import _core
from armweight.errors import ArmweightError

__all__ = ["ArmLawSettings", "LawSettings"]

_FALLBACKS = ("zero", "transparent")


def _field_value(where, name, kind, value):
    """``value`` as the native field of ``kind`` takes it, or the one-line refusal."""
    if kind is bool:
        if isinstance(value, bool) or value in (0, 1):
            return bool(value)
        raise ArmweightError(f"{where}.{name} = {value!r}: must be True or False")
    if kind is int:
        if isinstance(value, numbers.Integral) and not isinstance(value, bool):
            return int(value)
        if isinstance(value, numbers.Real) and math.isfinite(value) and value == int(value):
            return int(value)
        raise ArmweightError(f"{where}.{name} = {value!r}: must be a whole number")
    if isinstance(value, numbers.Real) and not isinstance(value, bool):
        return float(value)
    raise ArmweightError(f"{where}.{name} = {value!r}: must be a number")


class _Settings:
    """What both settings share: the copy into the native struct and back, by field name."""

    _where: ClassVar[str]
    _native: ClassVar[type]

    def native(self):
        """The settings as the native core's struct, copied field by field by name.

        Returns
        -------
        armweight._core.LawSettings or armweight._core.ArmLawSettings

        Raises
        ------
        ArmweightError
            A field of the wrong type (one line naming it); the values themselves are checked
            by the core, in :meth:`validate` and when a law takes the settings.
        """
        out = self._native()
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "fallback":
                if value not in _FALLBACKS:
                    raise ArmweightError(
                        f"{self._where}.fallback = {value!r}: must be 'zero' or 'transparent'"
                    )
                value = getattr(_core.Fallback, value)
            else:
                value = _field_value(self._where, f.name, type(f.default), value)
            setattr(out, f.name, value)
        return out

    @classmethod
    def from_native(cls, native):
        """The settings of a native struct (a law's ``settings``), field by field by name.

        Parameters
        ----------
        native : armweight._core.LawSettings or armweight._core.ArmLawSettings
            The struct.

        Returns
        -------
        LawSettings or ArmLawSettings
        """
        values = {f.name: getattr(native, f.name) for f in fields(cls)}
        if "fallback" in values:
            values["fallback"] = values["fallback"].name
        return cls(**values)

    def validate(self):
        """Check every field with the native core's ``validate``: finite and in its range.

        Returns
        -------
        self

        Raises
        ------
        ArmweightError
            One line naming the first field at fault, ``settings.<field> = <value>: must be
            ...``.
        """
        native = self.native()
        try:
            _core.validate(native)
        except ValueError as error:
            raise ArmweightError(str(error)) from None
        return self

    def replace(self, **changes):
        """A copy with some fields changed (:func:`dataclasses.replace`).

        Parameters
        ----------
        **changes
            Field names and their new values.

        Returns
        -------
        LawSettings or ArmLawSettings

        Raises
        ------
        ArmweightError
            A name that is not a field.
        """
        unknown = sorted(set(changes) - {f.name for f in fields(self)})
        if unknown:
            known = ", ".join(f.name for f in fields(self))
            raise ArmweightError(f"unknown setting(s) {unknown}; known: {known}")
        return replace(self, **changes)


@dataclass(frozen=True)
class LawSettings(_Settings):
    """Gains, limits and safety of a 1-DoF law (``armweight::LawSettings``).

    Attributes
    ----------
    alpha : float
        Support level of V(12), in [0, 1].
    lever_m : float
        l [m] of the feedforward torques, in [0, 2]; < 0 (the default): the weight model's.
    kp : float
        Proportional gain [N·m per N of force error], ≥ 0.
    ki : float
        Integral gain [N·m/(N·s)], ≥ 0.
    torque_limit : float
        Largest |τ| [N·m], > 0.
    rate_limit : float
        Largest |dτ/dt| [N·m/s], > 0.
    force_range : float
        Largest plausible |F| [N], > 0: a reading at or beyond it is a fault.
    max_speed : float
        Largest plausible |q̇| [rad/s], > 0: a larger |q̇|, or a jump of q larger than
        ``max_speed · dt``, is a fault.
    stuck_samples : int
        Identical force readings in a row that mean a frozen sensor (0: no check).
    hold_samples : int
        Periods the last safe torque is held after a fault before the fallback.
    fallback : {"zero", "transparent"}
        Mode after a sustained fault: no torque, or the robot's own compensation only.
    partial : bool
        Partial support: while the elbow moves down faster than ``partial_speed_rad_s``, F̂
        keeps only ``partial_floor`` of itself (see :class:`~armweight.control.laws.ForceLaw`).
    partial_speed_rad_s : float
        Downward speed that reduces the support [rad/s], > 0 (checked with ``partial`` on).
    partial_floor : float
        Share of the support kept while moving down, in [0, 1] (checked with ``partial`` on).
    partial_time_s : float
        Time constant of the switch [s], ≥ 0 (checked with ``partial`` on).
    period_s : float
        Nominal control period [s], in (0, 1] (1 ms: V's 1 kHz loop).
    period_ratio : float
        A period dt outside [``period_s / period_ratio``, ``period_s · period_ratio``] is a
        fault [-], ≥ 1.
    q_min_rad, q_max_rad : float
        The joint's range [rad], within [−π, π]: an angle outside it is a fault. The default
        is the sagittal elbow's half-plane, q from the horizontal (V(2)): hanging straight
        down (−π/2) to pointing straight up (+π/2).

    Examples
    --------
    >>> settings = LawSettings(kp=0.2, torque_limit=10.0)
    >>> settings.native().torque_limit
    10.0
    >>> LawSettings(period_s=0.0).validate()  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    armweight.errors.ArmweightError: settings.period_s = 0: must be the nominal control period...
    """

    _where: ClassVar[str] = "settings"
    _native: ClassVar[type] = _core.LawSettings

    alpha: float = 1.0
    lever_m: float = -1.0
    kp: float = 0.3
    ki: float = 0.005
    torque_limit: float = 20.0
    rate_limit: float = 2000.0
    force_range: float = 130.0
    max_speed: float = 20.0
    stuck_samples: int = 250
    hold_samples: int = 50
    fallback: str = "zero"
    partial: bool = False
    partial_speed_rad_s: float = 0.3
    partial_floor: float = 0.25
    partial_time_s: float = 0.08
    period_s: float = 1e-3
    period_ratio: float = 4.0
    q_min_rad: float = -math.pi / 2
    q_max_rad: float = math.pi / 2


@dataclass(frozen=True)
class ArmLawSettings(_Settings):
    """Gains, limits and safety of the multi-DoF law (``armweight::ArmLawSettings``).

    The gains act on a torque error, in N·m per N·m: V's k_p = 0.3 N·m/N and k_i =
    0.005 N·m/(N·s) over its 0.15 m lever (:mod:`armweight.control.arm`).

    Attributes
    ----------
    alpha : float
        Support level in [0, 1], times the arm file's own per-segment levels.
    feedback : bool
        False: J's compensation alone (``feedforward``); True: V's feedback toward it (``bc``).
    kp : float
        Proportional gain on the torque error [N·m/N·m], ≥ 0.
    ki : float
        Integral gain [1/s], ≥ 0.
    torque_limit : float
        Largest |τ_j| over every joint [N·m], > 0; joint j's limit is the lower of it and the
        URDF's effort limit of that joint.
    rate_limit : float
        Largest |dτ_j/dt| [N·m/s], > 0.
    force_range : float
        Largest plausible |force| component at a cuff [N], > 0.
    max_speed : float
        Largest plausible |q̇_j| [rad/s], > 0, and |q_j jump| / dt.
    stuck_samples : int
        Identical wrench readings in a row that mean a frozen sensor (0: no check).
    hold_samples : int
        Periods the last safe torques are held after a fault before the fallback (zero added
        torque: the robot's own gravity compensation only).
    period_s : float
        Nominal control period [s], in (0, 1].
    period_ratio : float
        A period dt outside [``period_s / period_ratio``, ``period_s · period_ratio``] is a
        fault [-], ≥ 1.
    range_margin_rad : float
        Joint j's range is the URDF's [lower_j − margin, upper_j + margin] [rad], ≥ 0: an
        encoder at a hard stop reads a little beyond it.

    Examples
    --------
    >>> ArmLawSettings(kp=1.0).native().kp
    1.0
    """

    _where: ClassVar[str] = "arm settings"
    _native: ClassVar[type] = _core.ArmLawSettings

    alpha: float = 1.0
    feedback: bool = True
    kp: float = 2.0
    ki: float = 0.033
    torque_limit: float = 30.0
    rate_limit: float = 2000.0
    force_range: float = 150.0
    max_speed: float = 20.0
    stuck_samples: int = 250
    hold_samples: int = 50
    period_s: float = 1e-3
    period_ratio: float = 4.0
    range_margin_rad: float = 0.05
