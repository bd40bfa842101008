"""What a session runs, from its options: the device, the compiled schedule, the controllers.

:func:`plan_session` turns what ``armweight session run`` is given (a protocol, a law and its
files, overrides, the lever arm, the participant) into a :class:`SessionPlan`, checked before
anything moves; :meth:`SessionPlan.run` hands it to :func:`armweight.session.host.run_session`.
``session run`` and the whole sessions (:mod:`armweight.whole.steps`) share this one path.
"""

from dataclasses import dataclass, field

from armweight.errors import ArmweightError
from armweight.io.protocol import Protocol
from armweight.io.recording import RecordingMeta

__all__ = ["SessionPlan", "plan_session", "position_mode", "result_lines"]

#: The laws a protocol's law steps may run (``arm``: an identify-arm model on an arm device).
LAWS = ("transparent", "bc", "fftf", "ffcm", "ffdyn", "arm")


@dataclass(frozen=True)
class SessionPlan:
    """One protocol ready to run on a device.

    Attributes
    ----------
    name : str
        The protocol's name (``v-calibration``...).
    description : str
        Its one-line description, with its source.
    produces : str
        The recording's kind (``calibration``, ``block``, ``robot-excitation``...).
    device : DeviceSpec
        What the host must know of the device.
    segments : list of Segment
        The compiled schedule.
    controllers : dict
        ``position`` and, when the protocol runs a law, ``law``: native controllers.
    law : str or None
        The law's name, when the protocol runs one.
    meta : RecordingMeta
        The sidecar's fields (``l_m``, ``subject``, ``notes``).
    """

    name: str
    description: str
    produces: str
    device: object
    segments: list
    controllers: dict
    law: str | None = None
    meta: RecordingMeta = field(default_factory=RecordingMeta)

    @property
    def duration_s(self) -> float:
        """The schedule's length [s] (approach included; the ramp-out not)."""
        return float(sum(s.duration_s for s in self.segments))

    def run(self, *, uri, out, companions=(), **options):
        """Run the plan on the device at ``uri``, recording into ``out``.

        Parameters
        ----------
        uri : str
            ``udp://HOST:PORT``, or what ``driver`` opens.
        out : str or os.PathLike
            The recording (``.parquet`` or ``.csv``).
        companions : iterable of Companion, optional
            What runs beside the loop (:mod:`armweight.session.companion`).
        **options
            The other keyword options of :func:`~armweight.session.host.run_session`
            (``driver``, ``watchdog_periods``, ``ramp_in_s``, ``ramp_out_s``, ``priority``,
            ``progress``).

        Returns
        -------
        SessionResult
        """
        from armweight.session.host import run_session

        return run_session(
            self.segments,
            device=self.device,
            uri=uri,
            out=out,
            controllers=self.controllers,
            protocol=Protocol(self.produces, law=self.law),
            protocol_name=self.name,
            law_name=self.law,
            meta=self.meta,
            companions=companions,
            **options,
        )


def position_mode(robot=None):
    """The sagittal device's position mode over its own V(14) compensation.

    Parameters
    ----------
    robot : str, os.PathLike or dict, optional
        A ``robot_dynamics`` file (``identify-robot``); default the ABLE-like robot's design
        values.

    Returns
    -------
    armweight.sim.protocols.PositionLaw
    """
    from armweight.sim.able import AbleRobot
    from armweight.sim.protocols import PositionLaw, nominal_compensation

    if robot is None:
        return PositionLaw(nominal_compensation(AbleRobot()))
    from armweight.control.factory import read_robot

    return PositionLaw(read_robot(robot))


def plan_session(protocol, *, law=None, params=None, robot=None, ff=None, alpha=1.0,
                 overrides=None, rate_hz=1000.0, l_m=None, subject=None, reading=None,
                 gains=None) -> SessionPlan:  # fmt: skip
    """Build and check what a protocol runs on a device, before anything moves.

    Parameters
    ----------
    protocol : str, os.PathLike or SessionProtocol
        A shipped name (``armweight session list``) or a TOML file.
    law : str, optional
        The law of the protocol's law steps (:data:`LAWS`); needed when it has some.
    params : str, os.PathLike or dict, optional
        The user's ``sagittal_weight`` file (sagittal laws) or ``arm_weight`` file (``arm``).
    robot : str, os.PathLike or dict, optional
        The robot's ``robot_dynamics`` file: the law's and the position mode's V(14); default
        the ABLE-like design values.
    ff : str, os.PathLike or dict, optional
        Feedforward terms (``learn-ff``).
    alpha : float, optional
        Support level of V(12).
    overrides : dict, optional
        Protocol parameters (:func:`~armweight.session.protocols.parse_overrides`).
    rate_hz : float, optional
        The device's rate [Hz], 100-10000.
    l_m : float, optional
        Lever arm l of V(8) [m], in (0, 2].
    subject : str, optional
        The participant's id: needed by every protocol with a user.
    reading : str, optional
        Arm protocols: how J's axis 3 maps to the robot's joints.
    gains : dict, optional
        Sagittal laws: keyword options of :func:`armweight.control.make_law` (``kp``, ``ki``,
        ``torque_limit``...).

    Returns
    -------
    SessionPlan

    Raises
    ------
    ArmweightError
        A rate or lever arm out of range, a law missing or refused, no subject.
    """
    from armweight.session.host import sagittal_device
    from armweight.session.protocols import compile_protocol, load_protocol

    protocol = load_protocol(protocol) if not hasattr(protocol, "produces") else protocol
    if not 100.0 <= rate_hz <= 10000.0:
        raise ArmweightError(f"--rate-hz {rate_hz:g}: give the device's rate, 100-10000 Hz")
    if l_m is not None and not 0.0 < l_m <= 2.0:
        raise ArmweightError(f"--l-m {l_m:g}: give the lever arm in metres, in (0, 2]")
    if protocol.device == "sagittal":
        device = sagittal_device(rate_hz=rate_hz)
        segments = compile_protocol(protocol, joints=1, rate_hz=rate_hz, overrides=overrides)
        controllers = {"position": position_mode(robot)}
    else:
        from armweight.arm.robot import ArmRobot
        from armweight.session.host import arm_controller, arm_device

        arm = ArmRobot()
        device = arm_device(arm, rate_hz=rate_hz)
        segments = compile_protocol(protocol, joints=device.joints, rate_hz=rate_hz,
                                    overrides=overrides, reading=reading,
                                    robot=arm)  # fmt: skip
        controllers = {"position": arm_controller(arm)}
    if any(s.controller == "law" for s in segments):
        controllers["law"] = _law(protocol, law, params=params, robot=robot, ff=ff, alpha=alpha,
                                  rate_hz=rate_hz, gains=gains,
                                  arm=None if protocol.device == "sagittal" else arm)  # fmt: skip
    if subject is None and protocol.produces != "robot-excitation":
        raise ArmweightError(
            f"give --subject ID (e.g. P01): {protocol.name}'s recording is grouped by participant "
            "in analyze, identify and learn-ff"
        )
    name = law if "law" in controllers else None
    meta = RecordingMeta(l_m=l_m, subject=subject,
                         notes=f"session {protocol.name} ({protocol.description})")  # fmt: skip
    return SessionPlan(name=protocol.name, description=protocol.description,
                       produces=protocol.produces, device=device, segments=segments,
                       controllers=controllers, law=name, meta=meta)  # fmt: skip


def _law(protocol, law, *, params, robot, ff, alpha, rate_hz, gains, arm):
    """The native controller of the protocol's law steps."""
    if law is None:
        raise ArmweightError(f"{protocol.name} runs a law: give --law (and its files)")
    if arm is None:
        from armweight.control import make_law

        return make_law(law, params=params, robot=robot, ff=ff, alpha=alpha,
                        period_s=1.0 / rate_hz, **(gains or {}))  # fmt: skip
    from armweight.session.host import arm_controller

    if law == "transparent":
        return arm_controller(arm, support="zero")
    if law == "arm":
        if params is None:
            raise ArmweightError("--law arm needs --params ARM.json (identify-arm)")
        from armweight.arm.model import ArmWeightModel
        from armweight.io import read_params

        if not isinstance(params, dict):
            params = read_params(params, kind="arm_weight")
        return arm_controller(arm, support=ArmWeightModel(params, arm).native)
    raise ArmweightError(
        f"--law {law}: on an arm device give transparent (J's active condition) "
        "or arm --params ARM.json (an identify-arm file: J(2), J(4), J(5))"
    )


def result_lines(result) -> list:
    """What ``session run`` prints at a session's end: the notes, then the loop's figures.

    Parameters
    ----------
    result : SessionResult

    Returns
    -------
    list of str
        ``note: ...`` per note, the ``ended: ...`` line (why, periods, period p50/p99.9/max,
        states lost, periods without one, overruns) and ``wrote PATH``.
    """
    period, c = result.timing["period"], result.counters
    return [
        *(f"note: {note}" for note in result.notes),
        f"ended: {result.reason} after {result.periods} periods; period p50 "
        f"{_ms(period['p50_s'])}, p99.9 {_ms(period['p999_s'])}, max {_ms(period['max_s'])}; "
        f"{c['lost']} states lost, {c['missed']} periods without one, {c['overruns']} overruns",
        f"wrote {result.path}",
    ]


def _ms(seconds):
    return "n/a" if seconds is None else f"{seconds * 1e3:.3f} ms"
