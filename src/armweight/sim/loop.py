"""The closed loop: a control law driving the simulated device at its control rate.

A law is any object with ``step(q=, dq=, F=, dt=) -> tau`` (and optionally ``reset()``); the
loop calls it once per control period with what a real device measures, and applies its output
``delay_samples`` periods later (the transport delay of an OS-paced loop), saturated by the
motor. Between two calls MuJoCo steps at its finer internal time step. The plant never knows
which law drives it, and the law does not know it is simulated.

What the law receives, per control period:

- ``q``: the encoder angle, quantised to ``encoder_resolution_rad``;
- ``dq``: the backward difference of that angle, low-passed at ``velocity_cutoff_hz`` (the
  device's velocity estimate; V: "estimated by numerical derivation");
- ``F``: the sensor's normal force (:class:`~armweight.sim.able.ForceSensor`: its low-pass,
  noise, drifting bias and tare residual), V(7) sign.

The user's muscle torque comes from a human model with ``step(t=, theta=, dtheta=, dt=)``
returning ``(torque, flexor_drive, extensor_drive)``, stepped at the same rate.
"""

from collections import deque
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from armweight.errors import ArmweightError, check_seed
from armweight.executor import report_progress

__all__ = ["ClosedLoop", "SensorChain", "SimulationLog"]

_COLUMNS = (
    "t",
    "q",
    "dq",
    "F",
    "tau_cmd",
    "tau_motor",
    "theta_h",
    "F_true",
    "tau_muscle",
    "flexor_drive",
    "extensor_drive",
    "law_mode",
    "saturated",
    "F_target",
)


class SensorChain:
    """The measurement chain of the normal force, evaluated once per control period.

    Parameters
    ----------
    sensor : ForceSensor
        Its characteristics.
    rate_hz : float
        Sampling rate [Hz].
    rng : numpy.random.Generator
        Source of the noise, drift and tare residual.
    """

    def __init__(self, sensor, rate_hz, rng):
        self.sensor = sensor
        dt = 1.0 / rate_hz
        self._alpha = 1.0 - np.exp(-2.0 * np.pi * sensor.cutoff_hz * dt)
        self._drift_step = sensor.bias_drift_N_sqrt_s * np.sqrt(dt)
        self._rng = rng
        self._filtered = 0.0
        self._bias = 0.0

    def reset(self, force: float) -> None:
        """Start at rest on ``force`` with a fresh tare residual."""
        self._filtered = force
        self._bias = self.sensor.tare_error_N * self._rng.standard_normal()

    def draw(self, n: int) -> np.ndarray:
        """Random numbers for ``n`` readings (drawn in one call: the loop is hot)."""
        return self._rng.standard_normal((n, 2))

    def measure(self, force: float, noise) -> float:
        """One reading of the true normal force ``force`` [N], with a row of :meth:`draw`."""
        self._filtered += self._alpha * (force - self._filtered)
        self._bias += self._drift_step * noise[0]
        value = self._filtered + self._bias + self.sensor.noise_N * noise[1]
        limit = self.sensor.range_N
        return min(max(value, -limit), limit)


@dataclass
class SimulationLog:
    """Time series of a closed-loop run, one row per control period.

    Attributes
    ----------
    columns : dict
        Name → 1-D array: ``t`` [s], ``q`` [rad] and ``dq`` [rad/s] as measured, ``F`` [N] as
        measured, ``tau_cmd`` (the law's output) and ``tau_motor`` (applied, delayed and
        saturated) [N·m], and quantities a real device does not measure: ``theta_h`` [rad],
        ``F_true`` [N], ``tau_muscle`` [N·m], ``flexor_drive``/``extensor_drive`` (neural
        drives in [0, 1]); ``law_mode`` (the law's ``mode_code``: 0 normal, 1 holding, 2
        fallback), ``saturated`` (1 when the motor or the law clipped the torque) and
        ``F_target`` (the law's target force F̂ when it exposes ``last_target``, else NaN) [N].
    labels : dict
        Name → 1-D array of per-row annotations added by the protocol (the keyword labels of
        :meth:`ClosedLoop.run`, e.g. a movement or pose index, the law's name).
    """

    columns: dict = field(default_factory=dict)
    labels: dict = field(default_factory=dict)

    def to_pandas(self) -> pd.DataFrame:
        """All columns and labels as a DataFrame."""
        return pd.DataFrame({**self.columns, **self.labels})


class ClosedLoop:
    """A law, a plant, a sensor chain and a user, run period by period; resumable.

    Parameters
    ----------
    plant : AblePlant
    law : object
        Has ``step(q=, dq=, F=, dt=) -> tau``.
    human : object
        Has ``step(t=, theta=, dtheta=, dt=) -> (torque, flexor_drive, extensor_drive)``.
    rate_hz : float, optional
        Control rate [Hz] (V: 1 kHz).
    delay_samples : int, optional
        Periods between a measurement and the application of the torque computed from it.
    encoder_resolution_rad : float, optional
        Encoder quantum at the joint [rad]; default a 16 384-count motor encoder behind the
        70.7:1 transmission.
    velocity_cutoff_hz : float, optional
        Low-pass of the velocity estimate [Hz].
    seed : int, optional
        Seed of the sensor noise.
    """

    def __init__(
        self,
        plant,
        law,
        human,
        *,
        rate_hz=1000.0,
        delay_samples=1,
        encoder_resolution_rad=2 * np.pi / (16384 * 70.7),
        velocity_cutoff_hz=50.0,
        seed=0,
    ):
        if rate_hz <= 0:
            raise ArmweightError(f"the control rate must be positive, got {rate_hz} Hz")
        check_seed(seed)
        if int(delay_samples) != delay_samples or delay_samples < 0:
            raise ArmweightError(f"delay_samples must be an integer ≥ 0, got {delay_samples}")
        substeps = round(1.0 / (rate_hz * plant.timestep))
        if substeps < 1 or abs(substeps * plant.timestep * rate_hz - 1.0) > 1e-9:
            raise ArmweightError(
                f"the control period 1/{rate_hz:g} s must be a multiple of the MuJoCo time "
                f"step {plant.timestep:g} s"
            )
        self.plant, self.law, self.human = plant, law, human
        self.rate_hz = float(rate_hz)
        self.dt = 1.0 / rate_hz
        self.substeps = substeps
        self.delay_samples = int(delay_samples)
        self.encoder_resolution_rad = float(encoder_resolution_rad)
        self._velocity_alpha = 1.0 - np.exp(-2.0 * np.pi * velocity_cutoff_hz * self.dt)
        self.sensor = SensorChain(plant.robot.sensor, rate_hz, np.random.default_rng([seed, 1]))
        self.log = SimulationLog(columns={c: [] for c in _COLUMNS})
        self._label_values: dict = {}
        self._started = False

    def _encoder(self, q):
        step = self.encoder_resolution_rad
        return round(q / step) * step if step > 0 else q

    def start(self, q0: float) -> None:
        """Reset the plant at rest at ``q0``, the sensor, the law and the user."""
        self.plant.reset(q0)
        self.sensor.reset(self.plant.normal_force)
        for obj in (self.law, self.human):
            if hasattr(obj, "reset"):
                obj.reset()
        self._q_prev = self._encoder(self.plant.q)
        self._dq = 0.0
        self._pending = deque([0.0] * self.delay_samples)
        self._started = True

    def run(self, duration_s: float, **labels) -> None:
        """Advance by ``duration_s`` seconds, annotating the rows with ``labels``.

        Parameters
        ----------
        duration_s : float
            How long [s]; rounded to whole control periods.
        **labels
            Constant values for this stretch, e.g. ``target=0.52, movement=3``; a label not
            given here is NaN (or -1 for ``pose`` and ``movement``) in this stretch.
        """
        if not self._started:
            raise ArmweightError("call start(q0) before run()")
        n = round(duration_s * self.rate_hz)
        plant, law, human, sensor = self.plant, self.law, self.human, self.sensor
        dt, substeps, alpha = self.dt, self.substeps, self._velocity_alpha
        limit = plant.robot.torque_limit_Nm
        pending = self._pending
        rows = []
        append = rows.append
        noise = sensor.draw(n).tolist()
        has_mode = hasattr(law, "mode_code")
        has_saturated = hasattr(law, "saturated")
        has_target = hasattr(law, "last_target")
        for k in range(n):
            t = plant.time
            q = self._encoder(plant.q)
            self._dq += alpha * ((q - self._q_prev) / dt - self._dq)
            self._q_prev = q
            F_true = plant.normal_force
            F = sensor.measure(F_true, noise[k])
            tau_cmd = float(law.step(q=q, dq=self._dq, F=F, dt=dt))
            pending.append(tau_cmd)
            tau = pending.popleft()
            tau_motor = min(max(tau, -limit), limit) if tau == tau else 0.0
            mode = law.mode_code if has_mode else 0
            saturated = tau_motor != tau or (has_saturated and law.saturated)
            target = law.last_target if has_target else np.nan
            theta = plant.theta_h
            muscle, flexor, extensor = human.step(t=t, theta=theta, dtheta=plant.dtheta_h, dt=dt)
            append((t, q, self._dq, F, tau_cmd, tau_motor, theta, F_true, muscle, flexor,
                    extensor, mode, saturated, target))  # fmt: skip
            plant.advance(tau_motor, muscle, substeps)
        table = np.array(rows, dtype=float).reshape(n, len(_COLUMNS))
        for j, column in enumerate(_COLUMNS):
            self.log.columns[column].append(table[:, j])
        for name in set(self._label_values) | set(labels):
            default = -1 if name in ("pose", "movement") else np.nan
            value = labels.get(name, default)
            self._label_values.setdefault(name, [])
            done = sum(len(a) for a in self.log.columns["t"][:-1])
            have = sum(len(a) for a in self._label_values[name])
            if have < done:  # a label first seen now: fill the earlier rows
                self._label_values[name].append(np.full(done - have, default, dtype=object))
            self._label_values[name].append(np.full(n, value, dtype=object))
        # The study's progress bar counts simulated seconds (a no-op outside an executor).
        report_progress(n / self.rate_hz)

    def result(self) -> SimulationLog:
        """The whole log so far, concatenated."""
        columns = {c: np.concatenate(v) if v else np.empty(0) for c, v in self.log.columns.items()}
        labels = {}
        for name, parts in self._label_values.items():
            values = np.concatenate(parts)
            try:
                values = values.astype(float)
                if name in ("pose", "movement"):
                    values = values.astype(np.int64)
            except (TypeError, ValueError):
                values = values.astype(str)
            labels[name] = values
        return SimulationLog(columns=columns, labels=labels)
