"""Weight-support control laws of V section 2.2, with the safety every law carries.

All laws share one structure, V(17):

    τ = k_p (F̂ − F) + k_i ∫ (F̂ − F) dt + τ_comp(q, q̇) + τ_FF,τ + τ_FF,q

- ``F̂(q) = α m_eq g cos(q + φ_h(q)) / cos φ_h(q)``: the target force, V(7) scaled by the support
  level α of V(12) (``F̂ ≡ 0``: the transparent mode);
- the PI acts on the force error in newtons and gives N·m, as in the authors' ABLE program
  (k_p = 0.1–0.5, a weak k_i = 0.001–0.01). V(13) writes it on the torque error
  ``τ̂_i − τ_i = l (F̂ − F)``; the two differ by the constant lever arm l;
- ``τ_comp`` is V(14) without its inertial term, as V does (the numerically differentiated
  acceleration is too noisy);
- BC (V(13)) has no feedforward; FFTF adds ``τ_FF,τ = l (K_FF,τ F̂ + F_FF,τ0)`` (V(15), the line
  of the tracking error against the theoretical force, V Fig. 3a); FFCM adds
  ``τ_FF,q = l (K_FF,q q + F_FF,q0)`` as well (V(16), the line against q, V Fig. 3b).

Safety, inside ``step``: the integral stops growing while the output saturates (anti-windup);
the output is limited in magnitude and in rate; a NaN or infinite input, a period ``dt`` off
the nominal ``period_s`` by more than ``period_ratio``, a force beyond the sensor's range, an
angle outside [``q_min_rad``, ``q_max_rad``], a jump of the angle or a velocity no joint can
make, or a force reading frozen for ``stuck_samples`` periods holds the last safe torque for
``hold_samples`` periods, then
switches to the fallback mode (``"zero"``: no torque; ``"transparent"``: the robot's own
compensation only, so that it neither drops nor pushes), kept until :meth:`reset`. ``mode``
(``"normal"``, ``"holding"``, ``"fallback"``) and ``reason`` say what happened.

The laws run in the native core (``cpp/src/law.cpp``, the one implementation, also behind the
C ABI of ``armweight/armweight.h``): :class:`ForceLaw` is the native law, built from the
parameter classes below and a :class:`~armweight.control.settings.LawSettings`; its ``step``
allocates nothing, throws nothing and takes bounded time.
``tests/data/law_vectors`` holds the reference behaviour both are tested against.
"""

from dataclasses import dataclass, fields

from armweight import _core
from armweight._structs import native_struct
from armweight.control.settings import LawSettings
from armweight.errors import ArmweightError
from armweight.models.robot import RobotCompensation
from armweight.models.sagittal import STANDARD_GRAVITY

__all__ = ["Feedforward", "ForceLaw", "SupportModel"]


@dataclass(frozen=True)
class SupportModel:
    """The identified weight model a law tracks, V(7) and V(12).

    Attributes
    ----------
    m_eq_kg : float
        Equivalent mass [kg].
    phi_poly_rad : tuple
        φ_h(q) polynomial coefficients [rad, rad/rad, ...]; ``(0.0,)`` without JM.
    lever_m : float
        l of V(8): robot axis to slider [m].
    g : float
        Gravity [m/s²].
    offset_N : float
        Constant offset of the force sensor [N]: an untared sensor reads V(7) + ``offset_N``,
        and the law subtracts it from every reading (``armweight identify --offset``).
    """

    m_eq_kg: float
    phi_poly_rad: tuple = (0.0,)
    lever_m: float = 0.18
    g: float = STANDARD_GRAVITY
    offset_N: float = 0.0

    def force(self, q: float) -> float:
        """V(7) at one angle q [rad]: the force [N] the robot carries (the native core's),
        without the sensor's offset.

        Parameters
        ----------
        q : float
            Robot angle from the horizontal [rad].

        Returns
        -------
        float

        Examples
        --------
        >>> round(SupportModel(m_eq_kg=1.93, phi_poly_rad=(0.21,)).force(0.0), 3)
        18.927
        """
        return _core.support_force(self.native(), q)

    def native(self) -> "_core.SupportModel":
        """The model as the native core's ``SupportModel``, copied field by field by name."""
        return native_struct(self, _core.SupportModel(), phi_poly_rad=list(self.phi_poly_rad))


@dataclass(frozen=True)
class Feedforward:
    """Learned feedforward terms, in force units (the torque is ``l`` times them).

    Attributes
    ----------
    fftf_slope, fftf_intercept_N : float
        V(15): ``l (fftf_slope · F̂ + fftf_intercept_N)``.
    ffcm_slope_N_rad, ffcm_intercept_N : float
        V(16): ``l (ffcm_slope_N_rad · q + ffcm_intercept_N)``.
    ffdyn_intercept_N, ffdyn_slope_N_rad : float
        FFDYN's c₀ [N] and c_q [N/rad]: the part of FFCM's force deficit linear in q.
    ffdyn_accel_Ns2_rad, ffdyn_rate_s : float
        FFDYN's K_a [N·s²/rad] on the smoothed acceleration and K_d [s] on the smoothed rate of
        F̂ (the inertia and the delay).
    ffdyn_cutoff_hz : float
        Corner of the smoothing of both derivatives [Hz]; 0: no FFDYN term.
    ffdyn_kp : float
        k_p of the loop FFDYN's deficit was observed under [N·m/N]: the law adds
        ``l (1 + ffdyn_kp / l) (c₀ + c_q q + K_a a + K_d dF̂/dt)``.
    """

    fftf_slope: float = 0.0
    fftf_intercept_N: float = 0.0
    ffcm_slope_N_rad: float = 0.0
    ffcm_intercept_N: float = 0.0
    ffdyn_intercept_N: float = 0.0
    ffdyn_slope_N_rad: float = 0.0
    ffdyn_accel_Ns2_rad: float = 0.0
    ffdyn_rate_s: float = 0.0
    ffdyn_cutoff_hz: float = 0.0
    ffdyn_kp: float = 0.0

    def native(self) -> "_core.Feedforward":
        """The terms as the native core's ``Feedforward``, copied field by field by name."""
        return native_struct(self, _core.Feedforward())


class ForceLaw(_core.ForceLaw):
    """V(17) with the weight model, the feedforward terms and the safety of the module notes.

    Parameters
    ----------
    robot : RobotCompensation
        V(14) (its inertia is not used).
    support : SupportModel, optional
        The weight model; None for the transparent mode (F̂ ≡ 0).
    feedforward : Feedforward, optional
        Learned terms; None for BC.
    settings : LawSettings, optional
        Gains, limits and safety to start from (default :class:`LawSettings`'s defaults);
        ``options`` change single fields of it.
    name : str, optional
        Label of the law (``transparent``, ``bc``, ``fftf``, ``ffcm``, ``ffdyn``).
    **options
        Fields of :class:`~armweight.control.settings.LawSettings` by name, with its defaults
        and units: ``alpha`` (support level of V(12), 1), ``lever_m`` (l [m] of the
        feedforward torques; None or absent: the weight model's), ``kp`` (0.3 N·m/N), ``ki``
        (0.005 N·m/(N·s)), ``torque_limit`` (20 N·m), ``rate_limit`` (2000 N·m/s),
        ``force_range`` (130 N), ``max_speed`` (20 rad/s: a larger |q̇|, or a larger jump of q
        in one period, is a fault), ``stuck_samples`` (250 equal force readings: a frozen
        sensor; 0 disables), ``hold_samples`` (50 periods held after a fault before the
        fallback), ``fallback`` (``"zero"`` or ``"transparent"``), ``partial`` (False),
        ``partial_speed_rad_s`` (0.3 rad/s), ``partial_floor`` (0.25), ``partial_time_s``
        (0.08 s), ``period_s`` (1e-3 s, the nominal period), ``period_ratio`` (4: a dt outside
        [period_s / 4, 4 period_s] is a fault), ``q_min_rad`` and ``q_max_rad`` (−π/2 and π/2:
        an angle outside is a fault).

        Partial support is V's conclusion: full support "helps patients accelerate upward but
        hinders accelerating downward"; a partial support "that activates only when it helps
        to reduce muscular effort, could be more suitable". While the elbow moves down faster
        than ``partial_speed_rad_s``, F̂ keeps only ``partial_floor`` of itself; the share goes
        back to 1 above half that speed (hysteresis) and follows a first-order lag of
        ``partial_time_s``, so the torque changes smoothly, within the rate limit.

    Attributes
    ----------
    settings : LawSettings
        The settings in force (``alpha``: the level a :meth:`set_alpha` ramp moves to). Each
        of its fields also reads as an attribute of the law (``law.kp``), but ``alpha`` (the
        level applied now) and ``lever_m`` (the lever in use, the model's by default).

    Raises
    ------
    ArmweightError
        An unknown option, or parameters or settings that cannot work (one line naming the
        field: ``settings.<field> = <value>: must be ...``).

    Examples
    --------
    >>> law = ForceLaw(RobotCompensation(gravity_cos_Nm=1.8), kp=0.2, period_s=2e-3)
    >>> law.settings.period_s, law.kp
    (0.002, 0.2)
    >>> ForceLaw(RobotCompensation(), torque_limit=float("nan"))
    Traceback (most recent call last):
    ...
    armweight.errors.ArmweightError: settings.torque_limit = nan: must be a finite number > 0 [N m]
    """

    def __init__(
        self,
        robot: RobotCompensation,
        support: SupportModel | None = None,
        feedforward: Feedforward | None = None,
        *,
        settings: LawSettings | None = None,
        name="law",
        **options,
    ):
        settings = _law_settings(settings, options)
        try:
            super().__init__(
                robot.native(),
                support.native() if support is not None else None,
                feedforward.native() if feedforward is not None else None,
                settings.native(),
            )
        except ValueError as error:
            raise ArmweightError(str(error)) from None
        self.robot, self.support, self.feedforward = robot, support, feedforward
        self.name = name

    @property
    def settings(self) -> LawSettings:
        """The settings in force, as a :class:`LawSettings`."""
        return LawSettings.from_native(super().settings)

    def __getattr__(self, name):
        # The settings' fields as read-only attributes (law.kp): one spelling, LawSettings's.
        if name in _SETTING_NAMES:
            return getattr(self.settings, name)
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def set_settings(self, settings: LawSettings) -> None:
        """New gains, limits and safety from the next period on, with the state kept.

        The integral, the torque commanded last and the mode are kept (a bumpless change); a
        changed ``alpha`` applies at once (:meth:`set_alpha` ramps it).

        Parameters
        ----------
        settings : LawSettings
            The new settings, checked field by field; on error the law is unchanged.

        Raises
        ------
        ArmweightError
            Settings that cannot work (one line naming the field).
        """
        if not isinstance(settings, LawSettings):
            raise ArmweightError(f"set_settings takes a LawSettings, got {type(settings).__name__}")
        try:
            super().set_settings(settings.native())
        except ValueError as error:
            raise ArmweightError(str(error)) from None

    def set_alpha(self, alpha: float, *, ramp_s: float = 0.0) -> None:
        """Move the support level to ``alpha``, linearly over ``ramp_s`` of normal periods.

        Parameters
        ----------
        alpha : float
            The new support level of V(12), in [0, 1].
        ramp_s : float, optional
            Duration of the ramp [s] (0: at the next period; the torque stays rate-limited).

        Raises
        ------
        ArmweightError
            alpha outside [0, 1] or a negative or non-finite ramp.

        Examples
        --------
        >>> law = ForceLaw(RobotCompensation(), SupportModel(m_eq_kg=1.93))
        >>> law.set_alpha(0.5, ramp_s=0.01)
        >>> for _ in range(5):
        ...     _ = law.step(q=0.0, dq=0.0, F=0.0, dt=1e-3)
        >>> round(law.alpha, 12), law.settings.alpha
        (0.75, 0.5)
        """
        try:
            super().set_alpha(float(alpha), float(ramp_s))
        except (ValueError, TypeError) as error:
            raise ArmweightError(str(error).splitlines()[0]) from None


_SETTING_NAMES = frozenset(f.name for f in fields(LawSettings)) - {"alpha", "lever_m"}


def _law_settings(settings, options) -> LawSettings:
    """``settings`` (default :class:`LawSettings`'s defaults) with ``options`` set by name;
    ``lever_m=None`` means the weight model's lever (< 0 in the core)."""
    if settings is None:
        settings = LawSettings()
    elif not isinstance(settings, LawSettings):
        raise ArmweightError(f"settings must be a LawSettings, got {type(settings).__name__}")
    if "lever_m" in options:
        lever_m = options["lever_m"]
        if lever_m is not None and not lever_m >= 0:  # the core reads < 0 as "the model's"
            raise ArmweightError(f"lever_m must be ≥ 0 m (None: the weight model's), got {lever_m}")
        options = {**options, "lever_m": -1.0 if lever_m is None else lever_m}
    return settings.replace(**options)
