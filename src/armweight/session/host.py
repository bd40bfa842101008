"""Run a protocol on a device in real time: the session host's Python side.

:func:`run_session` compiles the protocol (:mod:`armweight.session.protocols`), builds the
native controllers (the device's position mode and the session's law), starts the native
host's real-time thread (``cpp/src/host.cpp``) and, in this thread, drains its ring into the
recording (:class:`~armweight.session.recorder.SessionRecorder`) until the protocol ends, the
user stops it (Ctrl-C, SIGTERM: a ramp-out, then a complete recording up to the stop) or a
fault ends it. The sidecar keeps the protocol, the law, the device, the loop's timing figures
(period p50/p99.9/max, overruns, states lost) and why the session ended.
"""

import contextlib
import math
import signal
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from armweight import _core
from armweight.errors import ArmweightError
from armweight.io.protocol import Protocol
from armweight.io.recording import RecordingMeta
from armweight.session.schedule import CONTROLLERS, REFERENCES, check_schedule

__all__ = [
    "DeviceSpec",
    "SessionResult",
    "arm_controller",
    "arm_device",
    "column_names",
    "run_session",
    "sagittal_device",
]

#: Why a session ended, as the host reports it: the ones that leave a complete protocol.
COMPLETE = ("completed",)

#: Rows drained per call, and how often the drain runs [s]: the ring holds 65 s at 1 kHz.
_DRAIN_ROWS = 8192
_DRAIN_EVERY_S = 0.05

#: Integer columns of a session recording (labels and codes).
INTEGER_COLUMNS = ("pose", "movement", "segment", "cue", "phase", "law_mode", "saturated",
                   "fresh", "status", "state_sequence", "relaxed", "attempt")  # fmt: skip


@dataclass(frozen=True)
class DeviceSpec:
    """What the host must know of a device: its joints, channels, limits and rate.

    Attributes
    ----------
    kind : {"sagittal", "arm"}
        V's 1-DoF elbow (one force channel ``F``) or a multi-DoF arm (cuff wrenches).
    joint_names : tuple of str
        One per joint (``("q",)`` names the sagittal device's only joint ``q``).
    force_names : tuple of str
        One per force channel, as the recording names them (``("F",)``; ``<cuff>_fx``...).
    torque_limit_Nm : tuple of float
        The drives' limits [N·m], one per joint: the host never commands more.
    q_min_rad, q_max_rad : tuple of float
        The joints' range [rad]: beyond it by ``range_margin_rad`` the session ramps out.
    rate_hz : float
        The device's rate [Hz].
    description : str
        Written into the sidecar's ``device``.
    """

    kind: str
    joint_names: tuple
    force_names: tuple
    torque_limit_Nm: tuple
    q_min_rad: tuple
    q_max_rad: tuple
    rate_hz: float = 1000.0
    description: str = ""

    @property
    def joints(self) -> int:
        return len(self.joint_names)

    @property
    def forces(self) -> int:
        return len(self.force_names)


def sagittal_device(*, rate_hz=1000.0, torque_limit_Nm=20.0, q_range_rad=None, description=""):
    """The 1-DoF sagittal elbow device of V (defaults: the ABLE-like robot's limits).

    Parameters
    ----------
    rate_hz : float, optional
        The device's rate [Hz] (V: 1 kHz).
    torque_limit_Nm : float, optional
        The drive's torque limit [N·m].
    q_range_rad : tuple of float, optional
        The joint's range [rad]; default the ABLE-like robot's.
    description : str, optional

    Returns
    -------
    DeviceSpec
    """
    if q_range_rad is None:
        from armweight.sim.able import AbleRobot

        q_range_rad = AbleRobot().q_range_rad
    lo, hi = (float(v) for v in q_range_rad)
    return DeviceSpec(kind="sagittal", joint_names=("q",), force_names=("F",),
                      torque_limit_Nm=(float(torque_limit_Nm),), q_min_rad=(lo,),
                      q_max_rad=(hi,), rate_hz=float(rate_hz),
                      description=description or "sagittal elbow device")  # fmt: skip


def arm_device(robot=None, *, rate_hz=1000.0, description=""):
    """A multi-DoF arm device from its URDF and device file (default the ARMin-like robot).

    Its joints and their ranges and torque limits are the URDF's; its force channels are the
    two cuffs' wrenches, ``<cuff>_fx … <cuff>_tz`` in the device file's frames (upper arm,
    then forearm), as J's recordings name them.

    Parameters
    ----------
    robot : ArmRobot, optional
    rate_hz : float, optional
        The device's rate [Hz] (J's ARMin: 1800 Hz; the virtual device: 1 kHz).
    description : str, optional

    Returns
    -------
    DeviceSpec
    """
    from armweight.arm.robot import SEGMENTS, ArmRobot

    robot = robot or ArmRobot()
    model = robot.model
    forces = tuple(f"{robot.cuffs[segment]}_{axis}" for segment in SEGMENTS
                   for axis in ("fx", "fy", "fz", "tx", "ty", "tz"))  # fmt: skip
    return DeviceSpec(kind="arm", joint_names=tuple(robot.joint_names), force_names=forces,
                      torque_limit_Nm=tuple(float(v) for v in model.effortLimit),
                      q_min_rad=tuple(float(v) for v in model.lowerPositionLimit),
                      q_max_rad=tuple(float(v) for v in model.upperPositionLimit),
                      rate_hz=float(rate_hz),
                      description=description or f"{model.name} arm device")  # fmt: skip


def arm_controller(robot=None, *, support=None):
    """The arm's position mode (its URDF gravity plus PID), as J's protocols offline.

    Gains per joint from the torque limits: ``kp = 10 τ_max`` [N·m/rad], ``kd = 0.05 kp``,
    ``ki = 4 kp`` (:mod:`armweight.sim.arm_protocols`).

    Parameters
    ----------
    robot : ArmRobot, optional
        Default the shipped ARMin-like robot.
    support : str or armweight._core.ArmModel, optional
        None: the position mode; ``"zero"``: the robot transparent (J's active condition); a
        native arm model (:attr:`armweight.arm.model.ArmWeightModel.native`): that support.

    Returns
    -------
    armweight._core.ArmController
    """
    from armweight.arm.robot import ArmRobot

    robot = robot or ArmRobot()
    kp = 10.0 * np.asarray(robot.model.effortLimit, dtype=float)
    controller = _core.ArmController(str(robot.urdf), tuple(float(g) for g in robot.gravity),
                                     kp, 0.05 * kp, 4.0 * kp)  # fmt: skip
    if support is not None:
        controller.set_support(support)
    return controller


def column_names(layout: dict, device: DeviceSpec) -> list:
    """The recording's column names of the host's rows, in the host's order.

    A sagittal device's quantities keep the format's names (``q``, ``dq``, ``F``,
    ``tau_motor``); an arm's are suffixed by joint (``q_<joint>``) and its force channels named
    as the device names them (``<cuff>_fx``...).

    Parameters
    ----------
    layout : dict
        The host's row layout, name → (offset, size) (``armweight._core.Host.layout``).
    device : DeviceSpec

    Returns
    -------
    list of str
    """
    names = {
        "t": ["t"], "host_time": ["host_time"], "device_time": ["device_time"],
        "state_sequence": ["state_sequence"],
        "fresh": ["fresh"], "status": ["status"], "law_mode": ["law_mode"],
        "saturated": ["saturated"], "force_target": ["F_target"], "segment": ["segment"],
        "pose": ["pose"], "movement": ["movement"], "target": ["target"], "cue": ["cue"],
        "phase": ["phase"], "relaxed": ["relaxed"], "attempt": ["attempt"], "ramp": ["ramp"],
        "latency": ["latency_s"], "period": ["period_s"], "work": ["work_s"],
    }  # fmt: skip
    if device.kind == "sagittal":
        per_joint = {"q": ["q"], "dq": ["dq"], "tau_motor": ["tau_motor"], "tau": ["tau_cmd"],
                     "q_ref": ["reference_q"]}  # fmt: skip
    else:
        per_joint = {
            key: [f"{prefix}_{joint}" for joint in device.joint_names]
            for key, prefix in (("q", "q"), ("dq", "dq"), ("tau_motor", "tau_motor"),
                                ("tau", "tau_cmd"), ("q_ref", "reference_q"))
        }  # fmt: skip
    names.update(per_joint)
    names["force"] = list(device.force_names)
    out = [None] * sum(size for _, size in layout.values())
    for key, (offset, size) in layout.items():
        labels = names[key]
        if len(labels) != size:
            raise ArmweightError(f"host layout: {key} has {size} values, the device {len(labels)}")
        out[offset : offset + size] = labels
    return out


@dataclass(frozen=True)
class SessionResult:
    """What a session did.

    Attributes
    ----------
    path : pathlib.Path
        The recording written.
    reason : str
        Why it ended (``completed``, ``stop_requested``, ``watchdog``, ``emergency_stop``...).
    periods : int
        Periods run.
    counters, timing : dict
        The host's and its driver's counts; period, wake-up latency and work per period.
    notes : list of str
        What the system refused (real-time priority, locked memory).
    """

    path: Path
    reason: str
    periods: int
    counters: dict = field(default_factory=dict)
    timing: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)

    @property
    def complete(self) -> bool:
        """The protocol ran to its end."""
        return self.reason in COMPLETE


def _segment_tuples(segments, joints, rate_hz, controllers):
    """The host's segment tuples, the concatenated reference table, and the phase names."""
    tables, rows, phases, out = [], 0, [], []
    for s in segments:
        periods = round(s.duration_s * rate_hz)
        if s.phase not in phases:
            phases.append(s.phase)
        table_row = 0
        if s.reference == "table":
            table_row = rows
            tables.append(np.asarray(s.table, dtype=float))
            rows += periods
        controller = controllers[s.controller]
        check = s.check
        out.append((
            controller, periods, REFERENCES.index(s.reference), s.q_from is None,
            [float(v) for v in (s.q_from or ())], [float(v) for v in (s.q_to or ())], table_row,
            int(s.cue), int(s.pose), int(s.movement), float(s.target), phases.index(s.phase),
            float(s.hand_over_s), check is not None,
            round(check.extend_s * rate_hz) if check else 0, check.attempts if check else 1,
        ))  # fmt: skip
    table = np.concatenate(tables) if tables else np.zeros((0, 2 * joints))
    return out, np.ascontiguousarray(table, dtype=float), phases


class _Stop:
    """SIGINT and SIGTERM ask the host to ramp out; restored on exit."""

    def __init__(self, host):
        self.host, self.previous, self.signal = host, {}, None

    def __enter__(self):
        for sig in (signal.SIGINT, signal.SIGTERM):
            # Outside the main thread signals cannot be caught: the caller stops the host.
            with contextlib.suppress(ValueError):
                self.previous[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, signum, frame):
        self.signal = signum
        self.host.request_stop()

    def __exit__(self, *exc):
        for sig, handler in self.previous.items():
            signal.signal(sig, handler)
        return False


def run_session(
    segments,
    *,
    device: DeviceSpec,
    uri: str,
    out,
    controllers: dict,
    protocol: Protocol,
    protocol_name: str,
    law_name: str | None = None,
    meta: RecordingMeta | None = None,
    driver: str | None = None,
    watchdog_periods=20,
    ramp_in_s=1.0,
    ramp_out_s=0.5,
    range_margin_rad=0.05,
    connect_timeout_s=2.0,
    priority=80,
    progress=None,
    companions=(),
) -> SessionResult:
    """Drive a device through compiled segments in real time and record the session.

    Parameters
    ----------
    segments : list of Segment
        The compiled protocol (:func:`armweight.session.protocols.compile_protocol`).
    device : DeviceSpec
    uri : str
        The device: ``udp://HOST:PORT`` (the UDP device protocol), or what ``driver`` opens.
    out : str or os.PathLike
        The recording (``.parquet`` or ``.csv``); its journal ``<out>.journal`` is kept if the
        process dies, for ``armweight session recover``.
    controllers : dict
        ``{"position": ..., "law": ...}``: native controllers for the segments that name them
        (a position mode, a law of :func:`armweight.control.make_law`, an arm controller).
    protocol : Protocol
        Written into the sidecar (the recording's kind, its law).
    protocol_name : str
        The session protocol's name (``v-calibration``...).
    law_name : str, optional
        The law's name, written as the ``law`` column.
    meta : RecordingMeta, optional
        Other sidecar fields (``l_m``, ``subject``).
    driver : str, optional
        A driver library's path (armweight/device.h); default the built-in UDP driver.
    watchdog_periods : int, optional
        K: no fresh state for K periods ends the session with a ramp-out.
    ramp_in_s, ramp_out_s : float, optional
        The torque's ramps at the start and the end [s].
    range_margin_rad : float, optional
        How far beyond its range a joint may go before the session ramps out [rad].
    connect_timeout_s : float, optional
        The device must answer within this [s].
    priority : int, optional
        SCHED_FIFO priority of the loop (0: do not ask).
    progress : callable, optional
        ``progress(done_s, total_s, segment, phase)`` about once a second; ``total_s`` is the
        schedule's minimum with the checked holds' extensions so far [s].
    companions : iterable of Companion, optional
        What runs beside the loop (:mod:`armweight.session.companion`): each sees every row;
        what each returns at the end joins the sidecar's ``companions``. A
        :class:`~armweight.session.relaxation.RelaxationGate` among them enforces the
        protocol's checked holds; without one they run unchecked, which a note says
        (:func:`armweight.session.checks.plan_checks`).

    Returns
    -------
    SessionResult
    """
    from armweight.session.checks import plan_checks, planned_entry, verdicts_entry
    from armweight.session.companion import SessionContext, run_companions
    from armweight.session.recorder import SessionRecorder, journal_paths

    rate = float(device.rate_hz)
    companions = list(companions)
    segments, checks = plan_checks(segments, companions)
    check_schedule(segments, joints=device.joints, rate_hz=rate)
    needed = {s.controller for s in segments} - {"idle"}
    missing = sorted(needed - set(controllers))
    if missing:
        raise ArmweightError(
            f"the protocol needs a {missing[0]} controller: give --law (and its files)"
            if missing[0] == "law"
            else f"the protocol needs a {missing[0]} controller"
        )
    native = [controllers[name] for name in CONTROLLERS[1:] if name in needed]
    index = {"idle": -1} | {
        name: k for k, name in enumerate(n for n in CONTROLLERS[1:] if n in needed)
    }
    tuples, table, phases = _segment_tuples(segments, device.joints, rate, index)
    try:
        host = _core.Host(
            uri, driver, native, tuples, table, 1.0 / rate, device.joints, device.forces,
            list(device.torque_limit_Nm), list(device.q_min_rad), list(device.q_max_rad),
            float(range_margin_rad), int(watchdog_periods), float(ramp_in_s), float(ramp_out_s),
            1.5, float(connect_timeout_s), int(priority), True, 1 << 16, checks.stale_s,
        )  # fmt: skip
    except (ValueError, TypeError) as error:
        raise ArmweightError(str(error)) from None
    columns = column_names(host.layout, device)
    if protocol.name == "robot-excitation":
        # The robot alone: its force channels read no user, and a recording with an F column
        # claims one (identify-robot refuses it). They are kept, as sensor_<name>.
        columns = [f"sensor_{c}" if c in device.force_names else c for c in columns]
    meta = meta or RecordingMeta()
    extra = dict(meta.extra)
    extra["session"] = {
        "protocol": protocol_name,
        "device_uri": uri,
        "driver": driver or "udp",
        "phases": phases,
        "phases_note": "phase k names phases[k]; -1 is the ramp-out (no labels)",
        "columns_note": "tau_cmd: the host's command; tau_motor: the torque the device reports "
        "applying; reference_q: the position mode's reference (NaN outside it)",
    }
    if checks.holds:
        extra["relaxation"] = planned_entry(segments, rate_hz=rate, plan=checks)
    meta = RecordingMeta(
        sample_rate_hz=rate, l_m=meta.l_m, subject=meta.subject,
        device=meta.device or device.description, notes=meta.notes, protocol=protocol,
        extra=extra,
    )  # fmt: skip
    text = {"law": law_name} if law_name else None
    recorder = SessionRecorder(out, columns, meta=meta,
                               integer_columns=[c for c in INTEGER_COLUMNS if c in columns],
                               required=("t", "q", "F") if "F" in columns else ("t",),
                               constant_text=text)  # fmt: skip
    context = SessionContext(
        host=host, columns=tuple(columns), rate_hz=rate, phases=tuple(phases),
        segments=tuple(segments), out=Path(out), device=device, protocol_name=protocol_name,
        law_name=law_name, meta=meta,
    )  # fmt: skip
    beside = run_companions(companions, context)
    try:
        with recorder, _Stop(host), beside:
            host.start()
            last_report = time.monotonic()
            while True:
                finished = host.finished
                while (rows := host.drain(_DRAIN_ROWS)).shape[0]:
                    recorder.append(rows)
                    beside.rows(rows)
                beside.poll()
                if finished:
                    break
                if progress is not None and time.monotonic() - last_report >= 1.0:
                    last_report = time.monotonic()
                    segment = min(host.segment, len(segments) - 1)
                    # Checked holds extend the schedule: its minimum and the extensions so far.
                    total_s = (host.scheduled_periods + host.extended_periods) / rate
                    progress(host.periods / rate, total_s, segment, segments[segment].phase)
                time.sleep(_DRAIN_EVERY_S)
            host.join()
            reason = host.reason
            if host.periods == 0:
                raise _NeverStartedError(reason)
            summary = _summary(host, reason)
            if checks.note:
                summary["notes"].append(checks.note)
            extra = {"session_result": summary}
            if checks.holds:
                extra["relaxation"] = verdicts_entry(host.attempts, segments, rate_hz=rate,
                                                     plan=checks, reason=reason)  # fmt: skip
            if entries := beside.stop(reason):
                extra["companions"] = entries
            path = recorder.close(extra=extra)
    except _NeverStartedError as never:
        # Nothing was recorded: leave no journal behind, and say why in one line.
        for leftover in journal_paths(out):
            leftover.unlink(missing_ok=True)
        raise ArmweightError(_NEVER_STARTED.get(str(never), str(never)).format(uri=uri)) from None
    notes = summary["notes"]
    return SessionResult(path=Path(path), reason=reason, periods=summary["periods"],
                         counters=summary["counters"], timing=summary["timing"],
                         notes=notes)  # fmt: skip


class _NeverStartedError(Exception):
    """The loop ended before its first period (no device, another device)."""


_NEVER_STARTED = {
    "no_device": "no device answered at {uri} within the connect timeout: is it running "
    "(armweight device serve, or your robot's UDP target) and reachable?",
    "device_mismatch": "the device at {uri} reports other joint or force counts than the "
    "protocol's device: check --device and the protocol",
    "driver_error": "the driver failed on {uri} before the first period",
    "stop_requested": "stopped before the device answered at {uri}",
}


def _summary(host, reason) -> dict:
    """The sidecar's ``session_result``: why it ended, the counts, the timing figures."""
    return {
        "reason": reason,
        "complete": reason in COMPLETE,
        "periods": int(host.periods),
        "scheduled_periods": int(host.scheduled_periods),
        "extended_periods": int(host.extended_periods),
        "max_periods": int(host.max_periods),
        "boot_id": int(host.boot_id),
        "realtime_priority": bool(host.realtime_priority),
        "notes": [line for line in host.notes.splitlines() if line],
        "counters": {k: int(v) for k, v in host.counters.items()},
        "timing": {k: {n: _json_float(v) for n, v in d.items()} for k, d in host.timing.items()},
    }


def _json_float(value):
    value = float(value)
    return value if math.isfinite(value) else None


def print_progress(done_s, total_s, segment, phase, *, stream=None):
    """One line of progress: simulated-and-real seconds of the protocol done."""
    stream = stream or sys.stdout
    print(f"  {done_s:7.1f} / {total_s:.1f} s  segment {segment} ({phase})", file=stream)
