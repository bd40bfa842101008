"""The stable entry point of the control laws: :func:`make_law`.

``make_law(name, params="PARAMS.json", robot="ROBOT.json", ff="FF.json" or None, alpha=1.0,
**gains)`` builds one of the laws of V section 2.2 from the files the other commands write:

=============== ============================================================================
``transparent`` F̂ ≡ 0 over the robot compensation (no ``params``, no ``ff``)
``bc``          V(13): PI on the force error towards V(12), over V(14) without inertia
``fftf``        V(13) + V(15), the feedforward on the theoretical force (``ff`` needed)
``ffcm``        V(17) = V(13) + V(15) + V(16), both feedforward terms (``ff`` needed)
``ffdyn``       V(17) + FFDYN (beyond V): FFCM's residual, its inertia and its delay, learned
                from FFCM blocks (:func:`~armweight.control.learning.learn_ffdyn`; ``ff``
                needed, with its ``ffdyn`` entry)
=============== ============================================================================

Files may be given as paths or as the dicts they hold. ``params`` is a ``sagittal_weight`` file
(``armweight identify``), ``robot`` a ``robot_dynamics`` file (``armweight identify-robot``),
``ff`` a ``feedforward`` file (``armweight learn-ff``). A law is given only the files it
reads: ``ff`` for ``bc`` or ``transparent``, or ``params`` for ``transparent``, is refused (as the
native core's ``make_law`` and the C ABI refuse them), so that a file meant for another law
cannot look as if it were used. ``gains`` are the fields of
:class:`~armweight.control.settings.LawSettings` but ``alpha`` (:data:`GAIN_NAMES`).
"""

import json
from dataclasses import fields
from pathlib import Path

from armweight import _core
from armweight.control.laws import Feedforward, ForceLaw, SupportModel
from armweight.control.settings import LawSettings
from armweight.errors import ArmweightError
from armweight.io.params import read_params
from armweight.models.robot import RobotCompensation

__all__ = ["GAIN_NAMES", "LAW_NAMES", "make_law", "read_feedforward", "read_robot", "read_support"]

#: Names accepted by :func:`make_law`.
LAW_NAMES = ("transparent", "bc", "fftf", "ffcm", "ffdyn")

#: The gain options of :func:`make_law`: the fields of
#: :class:`~armweight.control.settings.LawSettings` but ``alpha`` (``lever_m``, ``kp``, ``ki``,
#: ``torque_limit``, ``rate_limit``, ``force_range``, ``max_speed``, ``stuck_samples``,
#: ``hold_samples``, ``fallback``, ``partial``, ``partial_speed_rad_s``, ``partial_floor``,
#: ``partial_time_s``, ``period_s``, ``period_ratio``, ``q_min_rad``, ``q_max_rad``).
GAIN_NAMES = tuple(f.name for f in fields(LawSettings) if f.name != "alpha")


def _load(source, kind):
    if isinstance(source, dict):
        if source.get("kind") != kind:
            raise ArmweightError(f"expected a '{kind}' parameter dict, got {source.get('kind')!r}")
        return source
    return read_params(Path(source), kind=kind)


def _native(kind, source, read, *args):
    """Read a parameter file (path or dict) with the native core's reader: one reading of the
    files for devices (the C ABI) and for Python."""
    text = json.dumps(_load(source, kind), allow_nan=True)
    try:
        return read(text, *args)
    except ValueError as error:
        where = source if not isinstance(source, dict) else "the dict"
        raise ArmweightError(f"{where}: {error}") from None


def _from_native(cls, native, **converted):
    """The dataclass ``cls`` of a native struct, field by field by name."""
    return cls(**{f.name: converted.get(f.name, getattr(native, f.name)) for f in fields(cls)})


def read_support(params, *, lever_m=None) -> SupportModel:
    """The weight model of a ``sagittal_weight`` file (path or dict).

    Parameters
    ----------
    params : str, os.PathLike or dict
        The ``sagittal_weight`` file of ``armweight identify``, or the dict it holds: ``m_eq_kg``
        [kg], ``phi_rad`` or ``phi_poly_rad`` [rad], ``l_m`` [m], ``model`` and, from
        ``armweight identify --offset``, ``offset_N`` [N] (the sensor's offset, subtracted from
        every reading).
    lever_m : float, optional
        l of V(8), the robot axis to the slider [m]; default the file's ``l_m``.

    Returns
    -------
    SupportModel
        V(12)'s weight model (φ_h ≡ 0 for a ``nojm`` file).

    Raises
    ------
    ArmweightError
        Not a usable ``sagittal_weight`` file, or no lever arm from either source.
    """
    native = _native(
        "sagittal_weight", params, _core.read_support, -1.0 if lever_m is None else lever_m
    )
    return _from_native(SupportModel, native, phi_poly_rad=tuple(native.phi_poly_rad))


def read_robot(robot) -> RobotCompensation:
    """The V(14) compensation of a ``robot_dynamics`` file (path or dict).

    Parameters
    ----------
    robot : str, os.PathLike or dict
        The ``robot_dynamics`` file of ``armweight identify-robot``, or the dict it holds:
        ``inertia_kgm2`` [kg·m²], ``gravity_cos_Nm`` and ``gravity_sin_Nm`` [N·m],
        ``coulomb_Nm`` [N·m], ``viscous_Nms_rad`` [N·m·s/rad] and optionally
        ``coulomb_velocity_rad_s`` [rad/s] (default 0.02).

    Returns
    -------
    RobotCompensation

    Raises
    ------
    ArmweightError
        Not a usable ``robot_dynamics`` file.
    """
    return _from_native(RobotCompensation, _native("robot_dynamics", robot, _core.read_robot))


def read_feedforward(ff, *, law=None) -> Feedforward:
    """The learned terms of a ``feedforward`` file (path or dict).

    Parameters
    ----------
    ff : str, os.PathLike or dict
        The ``feedforward`` file of ``armweight learn-ff``, or the dict it holds: its ``fftf``
        line (``slope``, ``intercept_N`` [N]), ``ffcm`` line (``slope_N_rad`` [N/rad],
        ``intercept_N`` [N]) and ``ffdyn`` terms (``intercept_N``, ``slope_N_rad``,
        ``accel_Ns2_rad``, ``rate_s``, ``cutoff_hz``, ``kp``); a stage not learned yet counts
        as zero.
    law : {"fftf", "ffcm", "ffdyn"}, optional
        The law the terms are for: ``fftf`` (V(13) + V(15)) keeps the FFTF line only, ``ffcm``
        (V(17)) needs both lines and ignores FFDYN's terms, ``ffdyn`` needs all three; default
        every stage the file has.

    Returns
    -------
    Feedforward

    Raises
    ------
    ArmweightError
        Not a usable ``feedforward`` file.
    """
    return _from_native(Feedforward, _native("feedforward", ff, _core.read_feedforward, law or ""))


def make_law(name, params=None, robot=None, ff=None, alpha=1.0, **gains) -> ForceLaw:
    """Build a control law from parameter files.

    Parameters
    ----------
    name : {"transparent", "bc", "fftf", "ffcm", "ffdyn"}
    params : str, os.PathLike or dict, optional
        The user's ``sagittal_weight`` parameters: needed by every law but ``transparent``,
        which refuses them.
    robot : str, os.PathLike or dict
        The robot's ``robot_dynamics`` compensation.
    ff : str, os.PathLike or dict, optional
        ``feedforward`` terms, needed by ``fftf`` (its FFTF line), ``ffcm`` (both lines) and
        ``ffdyn`` (both lines and the ``ffdyn`` terms); refused by ``bc`` and ``transparent``.
    alpha : float, optional
        Support level of V(12) in [0, 1].
    **gains
        Fields of :class:`~armweight.control.settings.LawSettings` (:data:`GAIN_NAMES`), with
        their defaults: ``lever_m`` (None: the weight model's l [m]), ``kp`` (0.3 N·m/N),
        ``ki`` (0.005 N·m/(N·s)), ``torque_limit`` (20 N·m), ``rate_limit`` (2000 N·m/s),
        ``force_range`` (130 N), ``max_speed`` (20 rad/s), ``stuck_samples`` (250),
        ``hold_samples`` (50), ``fallback`` (``"zero"`` or ``"transparent"``), ``partial``
        (False), ``partial_speed_rad_s`` (0.3 rad/s), ``partial_floor`` (0.25),
        ``partial_time_s`` (0.08 s), ``period_s`` (the nominal period, 1e-3 s),
        ``period_ratio`` (4: a dt outside [period_s / 4, 4 period_s] is a fault),
        ``q_min_rad`` and ``q_max_rad`` (the joint's range, −π/2 and π/2 rad: an angle outside
        it is a fault).

    Returns
    -------
    ForceLaw
        ``law.step(q=..., dq=..., F=..., dt=...) -> tau``.

    Raises
    ------
    ArmweightError
        An unknown law or option, a missing, unusable or unused file, or settings that cannot
        work (one line).

    Examples
    --------
    >>> robot = {"kind": "robot_dynamics", "inertia_kgm2": 0.04, "gravity_cos_Nm": 1.8,
    ...          "gravity_sin_Nm": 0.0, "coulomb_Nm": 0.05, "viscous_Nms_rad": 0.04}
    >>> law = make_law("transparent", robot=robot, period_s=2e-3)
    >>> round(law.step(q=0.0, dq=0.0, F=0.0, dt=2e-3), 3)
    1.8
    >>> law.step(q=2.0, dq=0.0, F=0.0, dt=2e-3) and law.reason  # a fault: the torque held
    "joint angle outside the joint's range"
    """
    if name not in LAW_NAMES:
        raise ArmweightError(f"unknown law {name!r}; choose one of {', '.join(LAW_NAMES)}")
    unknown = sorted(set(gains) - set(GAIN_NAMES))
    if unknown:
        raise ArmweightError(f"unknown option(s) {unknown}; known: {', '.join(GAIN_NAMES)}")
    if robot is None:
        raise ArmweightError(
            "robot= is required: the robot-dynamics file of `armweight identify-robot`"
        )
    # The files a law does not read are refused, as by the core's make_law (params.cpp).
    if name == "transparent" and (params is not None or ff is not None):
        raise ArmweightError(
            "law 'transparent' takes no weight parameters and no feedforward file (F^ = 0): "
            "give params=None and ff=None, or choose bc, fftf, ffcm or ffdyn"
        )
    if name == "bc" and ff is not None:
        raise ArmweightError(
            "law 'bc' takes no feedforward file (V(13) alone): give ff=None, or choose fftf, "
            "ffcm or ffdyn to use its terms"
        )
    compensation = read_robot(robot)
    if name == "transparent":
        return ForceLaw(compensation, None, None, alpha=alpha, name=name, **gains)
    if params is None:
        raise ArmweightError(f"law {name!r} needs params= (the file of `armweight identify`)")
    support = read_support(params, lever_m=gains.get("lever_m"))
    feedforward = None
    if name in ("fftf", "ffcm", "ffdyn"):
        if ff is None:
            raise ArmweightError(f"law {name!r} needs ff= (the file of `armweight learn-ff`)")
        feedforward = read_feedforward(ff, law=name)
    return ForceLaw(compensation, support, feedforward, alpha=alpha, name=name, **gains)
