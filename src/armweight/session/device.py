"""The virtual device: the simulator's plant and virtual participant behind the UDP protocol.

:func:`serve_able` runs the ABLE-like elbow (:mod:`armweight.sim.able`) with a virtual
participant (:mod:`armweight.sim.participant`) in wall-clock real time, in the native loop,
with the wire as its law (``_core.DeviceLink``, ``cpp/src/device_link.cpp``): a host anywhere
on the network drives it exactly as it would drive a robot that speaks
``docs/device-protocol.md``. Like a real drive it zeroes its torque when commands stop for
longer than its watchdog (20 ms).

The participant follows the host's cues, as V's participants followed the experimenter and the
LEDs: ``relax`` (and no cue) leaves the arm relaxed in the robot; a lit target LED makes them
point at it (:class:`~armweight.sim.human.PointingUser`, with their own motor noise, reaction
times and adaptation, which carries over from one session to the next while the device runs).

The ABLE-like participant's surface EMG goes out as a Lab Streaming Layer outlet at 2 kHz, as
a Delsys Trigno's LSL app would publish it (:mod:`armweight.session.virtual_emg`), and the
participant can be told not to relax for a while (``tense``): they hold their own arm.

Fault injection (seeded): a fraction of datagrams lost each way, a constant delay and periodic
delay spikes of the states, malformed datagrams among them, a device that goes silent after a
time, an emergency stop at a time.
"""

import contextlib
import math
from dataclasses import dataclass

import numpy as np

from armweight import _core
from armweight.errors import ArmweightError, check_seed

__all__ = ["DeviceFaults", "VirtualAble", "VirtualArmin", "serve"]

#: Periods per native stretch: how often the cue is looked at (10 ms at 1 kHz).
_CHUNK = 10


@dataclass(frozen=True)
class DeviceFaults:
    """Faults the virtual device injects (all off by default).

    Attributes
    ----------
    loss : float
        Fraction of datagrams lost, each direction, in [0, 1).
    delay_ms : float
        Added to every state sent [ms].
    spike_ms, spike_every_s : float
        Every ``spike_every_s`` seconds, the states are held for ``spike_ms`` [ms].
    bad_packets : float
        Fraction of periods that also send a malformed datagram (short, oversized, another
        version, a flipped bit, by turns).
    silent_after_s : float
        The device stops sending states after this [s] of its own time (inf: never).
    estop_at_s : float
        The emergency stop is pressed at this time [s] (inf: never).
    """

    loss: float = 0.0
    delay_ms: float = 0.0
    spike_ms: float = 0.0
    spike_every_s: float = 0.0
    bad_packets: float = 0.0
    silent_after_s: float = math.inf
    estop_at_s: float = math.inf


def _link(joints, forces, torque_limits, *, port, bind, rate_hz, faults, seed):
    try:
        return _core.DeviceLink(
            bind, int(port), int(joints), int(forces), [float(v) for v in torque_limits],
            1.0 / rate_hz, 0.02, float(faults.loss), faults.delay_ms * 1e-3,
            faults.spike_ms * 1e-3, float(faults.spike_every_s), float(faults.bad_packets),
            float(faults.silent_after_s), float(faults.estop_at_s), int(seed),
        )  # fmt: skip
    except (RuntimeError, ValueError) as error:
        raise ArmweightError(str(error)) from None


class _VirtualDevice:
    """The native loop in stretches of a few periods, the participant following the cues."""

    def _follow_cue(self) -> None:
        if self.link.cue_changes == self._cue_changes:
            return
        self._cue_changes = self.link.cue_changes
        self._on_cue(int(self.link.cue), float(self.link.cue_time))

    #: The EMG outlet (:mod:`armweight.session.virtual_emg`), None without one.
    emg = None

    def _after_stretch(self, log) -> None:
        """After each stretch of periods (``log``: its rows, or None when nothing logs)."""

    def run(self, duration_s=math.inf, *, stop=lambda: False) -> None:
        """Serve in real time for ``duration_s`` seconds or until ``stop()`` is true."""
        periods = math.inf if math.isinf(duration_s) else round(duration_s * self.rate_hz)
        done = 0
        # The stretches' logged rows, for the EMG outlet (allocated once).
        logged = np.empty((_CHUNK, self._loop.columns)) if self.emg is not None else None
        while done < periods and not stop():
            n = int(min(_CHUNK, periods - done))
            draws = self._sensor_rng.standard_normal((n, self._sensor_width))
            human = self._draws(n)
            log = None if logged is None else logged[:n]
            try:
                self._loop.run(self.link, self._user, n, draws, human, None, log)
            except RuntimeError as error:
                raise ArmweightError(f"the virtual device stopped: {error}") from None
            done += n
            self._follow_cue()
            self._after_stretch(log)

    @property
    def port(self) -> int:
        """The UDP port the device listens on."""
        return int(self.link.port)

    @property
    def counters(self) -> dict:
        """What the device's end of the wire counted."""
        return dict(self.link.counters)


class VirtualAble(_VirtualDevice):
    """The ABLE-like elbow with its participant, behind the UDP device protocol.

    Parameters
    ----------
    participant_seed : int
        The virtual participant (:func:`~armweight.sim.participant.sample_participant`).
    port : int, optional
        UDP port (0: any free one, see :attr:`port`).
    bind : str, optional
        IPv4 address to listen on.
    rate_hz : float, optional
        The device's rate [Hz] (V: 1 kHz).
    faults : DeviceFaults, optional
    q0 : float, optional
        The robot's angle at start [rad].
    user : bool, optional
        False: the robot alone, no arm in it (for V(14)'s excitation, ``identify-robot``).
    seed : int, optional
        Seed of the sensor noise, the participant's variability, the EMG and the faults.
    emg : bool, optional
        Publish the participant's EMG as an LSL outlet (:mod:`armweight.session.virtual_emg`;
        needs the user).
    tense : tuple of float, optional
        ``(at_s, for_s)``: the participant does not relax from ``at_s`` seconds after the
        session's first enabled command, for ``for_s`` seconds: they hold their own arm where
        it is (a :class:`~armweight.sim.human.PointingUser` holding its current angle), which
        shows in the EMG and in the force at the cuff. Whatever the cues say meanwhile.
    """

    def __init__(self, participant_seed, *, port=0, bind="127.0.0.1", rate_hz=1000.0,
                 faults=DeviceFaults(), q0=0.0, seed=0, user=True, emg=False,
                 tense=None):  # fmt: skip
        from armweight.sim.able import AblePlant, AbleRobot
        from armweight.sim.human import PointingUser, RelaxedUser, sample_motor
        from armweight.sim.participant import sample_participant
        from armweight.sim.protocols import V_TARGETS_RAD

        check_seed(participant_seed)
        check_seed(seed)
        self.participant = sample_participant(int(participant_seed))
        self.robot = AbleRobot()
        self.has_user = bool(user)
        self.plant = AblePlant(self.robot, self.participant if user else None, timestep=2.5e-4)
        substeps = round(1.0 / (rate_hz * self.plant.timestep))
        if substeps < 1 or abs(substeps * self.plant.timestep * rate_hz - 1.0) > 1e-9:
            raise ArmweightError(f"--rate-hz {rate_hz:g}: the period must be a multiple of 0.25 ms")
        self.rate_hz = float(rate_hz)
        self.faults = faults
        self.link = _link(1, 1, [self.robot.torque_limit_Nm], port=port, bind=bind,
                          rate_hz=rate_hz, faults=faults, seed=seed)  # fmt: skip
        self._native_plant = _core.AblePlant(self.plant.model, self.plant.data,
                                             self.plant.native_addresses())  # fmt: skip
        # The device's own measurement chain, as the offline loop's (armweight.sim.loop); the
        # wire brings the delay, so the loop adds none.
        self._loop = _core.Loop(self._native_plant, 1.0 / rate_hz, substeps, 0,
                                2 * np.pi / (16384 * 70.7), 50.0,
                                [self.robot.sensor.channel()])  # fmt: skip
        self._sensor_rng = np.random.default_rng([seed, 1])
        self._sensor_width = 2
        self._relaxed = RelaxedUser(seed=seed) if user else RelaxedUser(sway_Nm=0.0)
        self._motor = sample_motor(self.participant.seed)
        self._make_pointing = lambda theta: PointingUser(self.participant, theta,
                                                         motor=self._motor, seed=seed)  # fmt: skip
        led = (V_TARGETS_RAD["T_bot"], V_TARGETS_RAD["T_mid"], V_TARGETS_RAD["T_up"])
        rail = self.robot.rail_offset_m
        self._led_theta = [float(self.participant.geometry(q, rail_offset_m=rail).theta_h)
                           for q in led]  # fmt: skip
        self._pointing = None
        self._user = self._relaxed
        self.plant.reset(float(q0))
        self._relaxed.reset()
        self._loop.start(self.link, self._relaxed,
                         np.array([self._sensor_rng.standard_normal()]))  # fmt: skip
        self._cue_changes = 0
        self._tense = None if tense is None else (float(tense[0]), float(tense[1]))
        if self._tense is not None and not (self._tense[0] >= 0.0 and self._tense[1] > 0.0):
            raise ArmweightError("--tense-at S must be ≥ 0 and --tense-for D > 0 [s]")
        if (emg or tense is not None) and not user:
            raise ArmweightError("--emg and --tense-at need a user: drop --no-user")
        self._enabled_at = None
        self._tensing = None
        if emg:
            from armweight.session.virtual_emg import EmgOutlet

            self.emg = EmgOutlet(self._loop.layout, int(participant_seed), port=self.port,
                                 seed=seed)  # fmt: skip

    def _after_stretch(self, log) -> None:
        """Publish the stretch's EMG; start and end the participant's tension."""
        if self.emg is not None:
            self.emg.push(log)
        if self._tense is None:
            return
        now = float(self.link.time)
        if self._enabled_at is None:
            if self.link.commanded:
                self._enabled_at = now
            return
        start = self._enabled_at + self._tense[0]
        if self._tensing is None and start <= now < start + self._tense[1]:
            # Not relaxed: holding their own arm where it is, from now.
            self._tensing = self._make_pointing(self.plant.theta_h)
            self._tensing.reset()
            self._user = self._tensing
        elif self._tensing is not None and now >= start + self._tense[1]:
            self._tensing = None
            self._tense = None  # once
            self._on_cue(int(self.link.cue), float(self.link.cue_time))

    @property
    def lever_arm_m(self) -> float:
        """l of V(8): robot axis to the cuff's slider at q = 0 [m], as an experimenter measures."""
        return float(self.participant.geometry(0.0, rail_offset_m=self.robot.rail_offset_m).s)

    def _draws(self, n):
        return self._user.draws(n)

    def _on_cue(self, cue, cue_time) -> None:
        """A lit LED: point at it (from when the command carrying it arrived); else relax."""
        if self._tensing is not None:
            return  # not relaxed, whatever the cue; the cue is followed when it ends
        led = cue - 16
        if self.has_user and 0 <= led < len(self._led_theta):
            if self._pointing is None:
                self._pointing = self._make_pointing(self.plant.theta_h)
                self._pointing.reset()
            self._user = self._pointing
            self._pointing.set_target(cue_time, self._led_theta[led])
        else:
            self._user = self._relaxed


class VirtualArmin(_VirtualDevice):
    """The ARMin-like arm with its participant (J), behind the UDP device protocol.

    Parameters
    ----------
    participant_seed : int
        The virtual participant (:func:`~armweight.sim.arm_participant.sample_arm_participant`).
    strap_pose : int, optional
        J's sensitivity pose (1-27) at which the user's arm is strapped in (default 14, P1):
        the robot starts there, braked.
    reading : str, optional
        How J's axis 3 maps to the robot (:data:`~armweight.sim.arm_protocols.POSE_READINGS`).
    port, bind, rate_hz, faults, seed
        As :class:`VirtualAble`.
    """

    def __init__(self, participant_seed, *, strap_pose=14, reading=None, port=0,
                 bind="127.0.0.1", rate_hz=1000.0, faults=DeviceFaults(), seed=0):  # fmt: skip
        from armweight.arm.robot import ArmRobot
        from armweight.sim import arm_protocols as ap
        from armweight.sim.arm_participant import sample_arm_participant
        from armweight.sim.armin import ArmPlant, WrenchSensor

        check_seed(participant_seed)
        check_seed(seed)
        if not 1 <= int(strap_pose) <= len(ap.J_SENSITIVITY_POSES_DEG):
            raise ArmweightError(f"--strap-pose {strap_pose}: give one of J's poses, 1-27")
        reading = ap.check_pose_reading(reading or ap.DEFAULT_POSE_READING)
        self.participant = sample_arm_participant(int(participant_seed))
        self.robot = ArmRobot()
        strap = ap.anatomical_to_joints(ap.J_SENSITIVITY_POSES_DEG[int(strap_pose) - 1],
                                        reading=reading)  # fmt: skip
        self.plant = ArmPlant(self.robot, self.participant, strap_pose=strap)
        substeps = round(1.0 / (rate_hz * self.plant.timestep))
        if substeps < 1 or abs(substeps * self.plant.timestep * rate_hz - 1.0) > 1e-9:
            raise ArmweightError(f"--rate-hz {rate_hz:g}: the period must be a multiple of 1 ms")
        self.rate_hz = float(rate_hz)
        limits = np.asarray(self.robot.model.effortLimit, dtype=float)
        nq = len(limits)
        self.link = _link(nq, 12, limits, port=port, bind=bind, rate_hz=rate_hz,
                          faults=faults, seed=seed)  # fmt: skip
        qpos, dof, actuators, ball, human_dof, hinges, sensors, upper_arm = (
            self.plant.native_addresses()
        )
        ints = [np.asarray(a, dtype=np.int64) for a in (qpos, dof, actuators)]
        self._native_plant = _core.ArmPlant(
            self.plant.model, self.plant.data, *ints, limits, ball,
            np.asarray(human_dof, dtype=np.int64), np.asarray(hinges, dtype=np.int64),
            np.asarray(sensors, dtype=np.int64), upper_arm,
        )  # fmt: skip
        # As J's protocols offline (armweight.sim.arm_protocols): ideal encoders and velocity,
        # each cuff's F/T sensor through the sensor chain; the wire brings the delay.
        channels = WrenchSensor().channels() * 2
        self._loop = _core.Loop(self._native_plant, 1.0 / rate_hz, substeps, 0, 0.0, 0.0,
                                channels)  # fmt: skip
        self._sensor_rng = np.random.default_rng([seed, 5])
        self._sensor_width = 2 * 12
        self._human_rng = np.random.default_rng([seed, 77])
        self._user = ap._Human(self.participant.tone_Nm * np.array(ap._TONE_SHARE),
                               self._human_rng).native  # fmt: skip
        self._user.relax()
        self._loop.start(self.link, self._user, self._sensor_rng.standard_normal(12))
        self._cue_changes = 0

    def _draws(self, n):
        return self._human_rng.standard_normal((n, 5))

    def _on_cue(self, cue, cue_time) -> None:
        """``hold``: hold the arm where it is (J's active and support conditions); else relax."""
        if cue == 2:
            quat, hinges, _ = self.plant.human_state()
            self._user.hold(np.ascontiguousarray(quat, dtype=float),
                            np.ascontiguousarray(hinges, dtype=float))  # fmt: skip
        else:
            self._user.relax()


def serve(plant, participant_seed, *, port=0, bind="127.0.0.1", rate_hz=1000.0,
          faults=DeviceFaults(), duration_s=math.inf, seed=0, strap_pose=14, user=True,
          emg=None, tense=None, announce=print):  # fmt: skip
    """Serve a virtual device until Ctrl-C (or ``duration_s``).

    Parameters
    ----------
    plant : {"able", "armin"}
        V's ABLE-like elbow or J's ARMin-like arm.
    participant_seed : int
    port, bind, rate_hz, faults, seed
        As :class:`VirtualAble`.
    strap_pose : int, optional
        The ARMin-like arm's strap pose (:class:`VirtualArmin`).
    user : bool, optional
        False: the ABLE-like robot alone, without the participant's arm.
    duration_s : float, optional
        Serve this long [s] (inf: until interrupted).
    emg : bool, optional
        The ABLE-like participant's EMG as an LSL outlet (default: with a user). The ARMin-like
        device publishes no EMG.
    tense : tuple of float, optional
        ``(at_s, for_s)``: the ABLE-like participant does not relax then (:class:`VirtualAble`).
    announce : callable, optional
        Called with the line that gives the device's address (and one with the EMG outlet's).

    Returns
    -------
    dict
        The device's counters when it stopped.
    """
    options = dict(port=port, bind=bind, rate_hz=rate_hz, faults=faults, seed=seed)
    if plant == "able":
        emg = user if emg is None else emg
        device = VirtualAble(participant_seed, user=user, emg=emg, tense=tense, **options)
        facts = f"l = {device.lever_arm_m:.4f} m" if user else "no user"
    elif plant == "armin":
        if emg or tense is not None:
            raise ArmweightError("--emg and --tense-at: only the ABLE-like device (--plant able)")
        device = VirtualArmin(participant_seed, strap_pose=strap_pose, **options)
        facts = f"strapped at J's pose {strap_pose}"
    else:
        raise ArmweightError(f"--plant {plant!r}: give able or armin")
    announce(
        f"listening on udp://{bind}:{device.port} (plant {plant}, participant "
        f"{participant_seed}, {facts}, {rate_hz:g} Hz)"
    )
    if device.emg is not None:
        announce(
            f"EMG on LSL: stream {device.emg.name} (type EMG, source_id {device.emg.source_id}, "
            f"4 channels, {device.emg.rate_hz:g} Hz, microvolts)"
        )
    with contextlib.suppress(KeyboardInterrupt):
        device.run(duration_s)
    return device.counters
