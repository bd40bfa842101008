"""The stable entry point of the control laws: :func:`make_law`.

``make_law(name, params="PARAMS.json", robot="ROBOT.json", ff="FF.json" or None, alpha=1.0,
**gains)`` builds one of the laws of V section 2.2 from the files the other commands write:

=============== ============================================================================
``transparent`` F̂ ≡ 0 over the robot compensation (``params`` is not needed)
``bc``          V(13): PI on the force error towards V(12), over V(14) without inertia
``fftf``        V(13) + V(15), the feedforward on the theoretical force (``ff`` needed)
``ffcm``        V(17) = V(13) + V(15) + V(16), both feedforward terms (``ff`` needed)
=============== ============================================================================

Files may be given as paths or as the dicts they hold. ``params`` is a ``sagittal_weight`` file
(``armweight identify``), ``robot`` a ``robot_dynamics`` file (``armweight identify-robot``),
``ff`` a ``feedforward`` file (``armweight learn-ff``). ``gains`` are the keyword options of
:class:`~armweight.control.laws.ForceLaw` (``kp``, ``ki``, ``torque_limit``, ``rate_limit``,
``force_range``, ``max_speed``, ``stuck_samples``, ``hold_samples``, ``fallback``, ``lever_m``).
"""

import inspect
from pathlib import Path

import numpy as np

from armweight.control.laws import Feedforward, ForceLaw, SupportModel
from armweight.errors import ArmweightError
from armweight.io.params import read_params
from armweight.models.robot import RobotCompensation

__all__ = ["LAW_NAMES", "make_law", "read_feedforward", "read_robot", "read_support"]

#: Names accepted by :func:`make_law`.
LAW_NAMES = ("transparent", "bc", "fftf", "ffcm")

_GAINS = tuple(
    name
    for name in inspect.signature(ForceLaw).parameters
    if name not in ("robot", "support", "feedforward", "alpha", "name")
)


def _load(source, kind):
    if isinstance(source, dict):
        if source.get("kind") != kind:
            raise ArmweightError(f"expected a '{kind}' parameter dict, got {source.get('kind')!r}")
        return source
    return read_params(Path(source), kind=kind)


def _parse(kind, source, build):
    try:
        return build()
    except (KeyError, TypeError, ValueError, AttributeError) as error:
        where = source if not isinstance(source, dict) else "the dict"
        detail = f"missing {error}" if isinstance(error, KeyError) else str(error)
        raise ArmweightError(f"{where}: not a usable '{kind}' file ({detail})") from None


def read_support(params, *, lever_m=None) -> SupportModel:
    """The weight model of a ``sagittal_weight`` file (path or dict).

    Parameters
    ----------
    params : str, os.PathLike or dict
        The ``sagittal_weight`` file of ``armweight identify``, or the dict it holds: ``m_eq_kg``
        [kg], ``phi_rad`` or ``phi_poly_rad`` [rad], ``l_m`` [m], ``model``.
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
    return _parse("sagittal_weight", params, lambda: _support(params, lever_m))


def _support(params, lever_m):
    p = _load(params, "sagittal_weight")
    lever = lever_m if lever_m is not None else p.get("l_m")
    if lever is None:
        raise ArmweightError(
            "the parameter file has no l_m (the recording had no sidecar lever arm): "
            "pass lever_m= (metres) to make_law"
        )
    phi = tuple(float(c) for c in np.atleast_1d(p.get("phi_poly_rad", p.get("phi_rad", 0.0))))
    if p.get("model") == "nojm":
        phi = (0.0,)
    return SupportModel(
        m_eq_kg=float(p["m_eq_kg"]),
        phi_poly_rad=phi,
        lever_m=float(lever),
        g=float(p.get("g_m_s2", SupportModel.g)),
    )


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
    r = _load(robot, "robot_dynamics")
    return _parse("robot_dynamics", robot, lambda: RobotCompensation(
        inertia_kgm2=float(r["inertia_kgm2"]),
        gravity_cos_Nm=float(r["gravity_cos_Nm"]),
        gravity_sin_Nm=float(r["gravity_sin_Nm"]),
        coulomb_Nm=float(r["coulomb_Nm"]),
        viscous_Nms_rad=float(r["viscous_Nms_rad"]),
        coulomb_velocity_rad_s=float(r.get("coulomb_velocity_rad_s", 0.02)),
    ))  # fmt: skip


def read_feedforward(ff) -> Feedforward:
    """The learned terms of a ``feedforward`` file (path or dict).

    Parameters
    ----------
    ff : str, os.PathLike or dict
        The ``feedforward`` file of ``armweight learn-ff``, or the dict it holds: its ``fftf``
        line (``slope``, ``intercept_N`` [N]) and ``ffcm`` line (``slope_N_rad`` [N/rad],
        ``intercept_N`` [N]); a stage not learned yet counts as zero.

    Returns
    -------
    Feedforward

    Raises
    ------
    ArmweightError
        Not a usable ``feedforward`` file.
    """
    f = _load(ff, "feedforward")

    def build():
        fftf, ffcm = f.get("fftf") or {}, f.get("ffcm") or {}
        return Feedforward(
            fftf_slope=float(fftf.get("slope", 0.0)),
            fftf_intercept_N=float(fftf.get("intercept_N", 0.0)),
            ffcm_slope_N_rad=float(ffcm.get("slope_N_rad", 0.0)),
            ffcm_intercept_N=float(ffcm.get("intercept_N", 0.0)),
        )

    return _parse("feedforward", ff, build)


def make_law(name, params=None, robot=None, ff=None, alpha=1.0, **gains) -> ForceLaw:
    """Build a control law from parameter files.

    Parameters
    ----------
    name : {"transparent", "bc", "fftf", "ffcm"}
    params : str, os.PathLike or dict, optional
        The user's ``sagittal_weight`` parameters (not needed for ``transparent``).
    robot : str, os.PathLike or dict
        The robot's ``robot_dynamics`` compensation.
    ff : str, os.PathLike or dict, optional
        ``feedforward`` terms, needed by ``fftf`` (its FFTF line) and ``ffcm`` (both lines).
    alpha : float, optional
        Support level of V(12) in [0, 1].
    **gains
        Options of :class:`~armweight.control.laws.ForceLaw`.

    Returns
    -------
    ForceLaw
        ``law.step(q=..., dq=..., F=..., dt=...) -> tau``.

    Examples
    --------
    >>> robot = {"kind": "robot_dynamics", "inertia_kgm2": 0.04, "gravity_cos_Nm": 1.8,
    ...          "gravity_sin_Nm": 0.0, "coulomb_Nm": 0.05, "viscous_Nms_rad": 0.04}
    >>> law = make_law("transparent", robot=robot)
    >>> round(law.step(q=0.0, dq=0.0, F=0.0, dt=1e-3), 3)
    1.8
    """
    if name not in LAW_NAMES:
        raise ArmweightError(f"unknown law {name!r}; choose one of {', '.join(LAW_NAMES)}")
    unknown = sorted(set(gains) - set(_GAINS))
    if unknown:
        raise ArmweightError(f"unknown option(s) {unknown}; known: {', '.join(_GAINS)}")
    if robot is None:
        raise ArmweightError(
            "robot= is required: the robot-dynamics file of `armweight identify-robot`"
        )
    compensation = read_robot(robot)
    if name == "transparent":
        return ForceLaw(compensation, None, None, alpha=alpha, name=name, **gains)
    if params is None:
        raise ArmweightError(f"law {name!r} needs params= (the file of `armweight identify`)")
    support = read_support(params, lever_m=gains.get("lever_m"))
    feedforward = None
    if name in ("fftf", "ffcm"):
        if ff is None:
            raise ArmweightError(f"law {name!r} needs ff= (the file of `armweight learn-ff`)")
        terms = read_feedforward(ff)
        if name == "fftf":
            terms = Feedforward(terms.fftf_slope, terms.fftf_intercept_N, 0.0, 0.0)
        else:
            stages = _load(ff, "feedforward")
            if not stages.get("fftf") or not stages.get("ffcm"):
                raise ArmweightError(
                    "law 'ffcm' is V(17): it needs both the FFTF and the FFCM lines in ff= "
                    "(learn the FFCM stage from FFTF blocks)"
                )
        feedforward = terms
    return ForceLaw(compensation, support, feedforward, alpha=alpha, name=name, **gains)
