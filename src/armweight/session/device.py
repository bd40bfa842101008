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

Fault injection (seeded): a fraction of datagrams lost each way, a constant delay and periodic
delay spikes of the states, malformed datagrams among them, a device that goes silent after a
time, an emergency stop at a time.
"""

import math
from dataclasses import dataclass

import numpy as np

from armweight import _core
from armweight.errors import ArmweightError, check_seed

__all__ = ["DeviceFaults", "VirtualAble", "serve_able"]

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


class VirtualAble:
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
    seed : int, optional
        Seed of the sensor noise, the participant's variability and the injected faults.
    """

    def __init__(self, participant_seed, *, port=0, bind="127.0.0.1", rate_hz=1000.0,
                 faults=DeviceFaults(), q0=0.0, seed=0):  # fmt: skip
        from armweight.sim.able import AblePlant, AbleRobot
        from armweight.sim.human import PointingUser, RelaxedUser, sample_motor
        from armweight.sim.participant import sample_participant
        from armweight.sim.protocols import V_TARGETS_RAD

        check_seed(participant_seed)
        check_seed(seed)
        self.participant = sample_participant(int(participant_seed))
        self.robot = AbleRobot()
        self.plant = AblePlant(self.robot, self.participant, timestep=2.5e-4)
        substeps = round(1.0 / (rate_hz * self.plant.timestep))
        if substeps < 1 or abs(substeps * self.plant.timestep * rate_hz - 1.0) > 1e-9:
            raise ArmweightError(f"--rate-hz {rate_hz:g}: the period must be a multiple of 0.25 ms")
        self.rate_hz = float(rate_hz)
        self.faults = faults
        try:
            self.link = _core.DeviceLink(
                bind, int(port), 1, 1, [float(self.robot.torque_limit_Nm)], 1.0 / rate_hz, 0.02,
                float(faults.loss), faults.delay_ms * 1e-3, faults.spike_ms * 1e-3,
                float(faults.spike_every_s), float(faults.bad_packets),
                float(faults.silent_after_s), float(faults.estop_at_s), int(seed),
            )  # fmt: skip
        except (RuntimeError, ValueError) as error:
            raise ArmweightError(str(error)) from None
        self._native_plant = _core.AblePlant(self.plant.model, self.plant.data,
                                             self.plant.native_addresses())  # fmt: skip
        # The device's own measurement chain, as the offline loop's (armweight.sim.loop); the
        # wire brings the delay, so the loop adds none.
        self._loop = _core.Loop(self._native_plant, 1.0 / rate_hz, substeps, 0,
                                2 * np.pi / (16384 * 70.7), 50.0,
                                [self.robot.sensor.channel()])  # fmt: skip
        self._sensor_rng = np.random.default_rng([seed, 1])
        self._relaxed = RelaxedUser(seed=seed)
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

    @property
    def port(self) -> int:
        """The UDP port the device listens on."""
        return int(self.link.port)

    @property
    def lever_arm_m(self) -> float:
        """l of V(8): robot axis to the cuff's slider at q = 0 [m], as an experimenter measures."""
        return float(self.participant.geometry(0.0, rail_offset_m=self.robot.rail_offset_m).s)

    def _follow_cue(self) -> None:
        """Switch the participant's behaviour when the host's cue changed."""
        if self.link.cue_changes == self._cue_changes:
            return
        self._cue_changes = self.link.cue_changes
        cue = int(self.link.cue)
        led = cue - 16
        if 0 <= led < len(self._led_theta):
            if self._pointing is None:
                self._pointing = self._make_pointing(self.plant.theta_h)
                self._pointing.reset()
            self._user = self._pointing
            # The LED lit when the command carrying it arrived (its time on the device).
            self._pointing.set_target(float(self.link.cue_time), self._led_theta[led])
        else:
            self._user = self._relaxed

    def run(self, duration_s=math.inf, *, stop=lambda: False) -> None:
        """Serve in real time for ``duration_s`` seconds or until ``stop()`` is true."""
        periods = math.inf if math.isinf(duration_s) else round(duration_s * self.rate_hz)
        done = 0
        while done < periods and not stop():
            n = int(min(_CHUNK, periods - done))
            draws = self._sensor_rng.standard_normal((n, 2))
            human = self._user.draws(n)
            try:
                self._loop.run(self.link, self._user, n, draws, human, None, None)
            except RuntimeError as error:
                raise ArmweightError(f"the virtual device stopped: {error}") from None
            done += n
            self._follow_cue()

    @property
    def counters(self) -> dict:
        """What the device's end of the wire counted."""
        return dict(self.link.counters)


def serve_able(participant_seed, *, port=0, bind="127.0.0.1", rate_hz=1000.0,
               faults=DeviceFaults(), duration_s=math.inf, seed=0, announce=print):  # fmt: skip
    """Serve the virtual ABLE-like device until Ctrl-C (or ``duration_s``).

    Parameters
    ----------
    participant_seed : int
    port, bind, rate_hz, faults, seed
        As :class:`VirtualAble`.
    duration_s : float, optional
        Serve this long [s] (inf: until interrupted).
    announce : callable, optional
        Called with the one line that gives the device's address.

    Returns
    -------
    dict
        The device's counters when it stopped.
    """
    device = VirtualAble(participant_seed, port=port, bind=bind, rate_hz=rate_hz,
                         faults=faults, seed=seed)  # fmt: skip
    announce(
        f"listening on udp://{bind}:{device.port} (plant able, participant {participant_seed}, "
        f"l = {device.lever_arm_m:.4f} m, {rate_hz:g} Hz)"
    )
    try:
        device.run(duration_s)
    except KeyboardInterrupt:
        pass
    return device.counters
