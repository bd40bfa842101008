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

The user's muscle torque comes from a model of :mod:`armweight.sim.human`, stepped at the same
rate.

The loop runs in the native core (``armweight._core.Loop``, ``cpp/src/sim.cpp``), stepping
MuJoCo through its C API with no return to Python per period: a law built by
:func:`armweight.control.make_law` and the device's position mode are native too. Any other
object with ``step(q=, dq=, F=, dt=)`` also works, called back once per period (slower). The
sensor's noise, drift and tare residual are drawn here from the seeded generator, per stretch.

A MuJoCo error inside the loop (an arena overflow, an invalid option) raises
:class:`~armweight.errors.ArmweightError` with one line, ``MuJoCo error at t = … s: <MuJoCo's
message>``; the process goes on, and the plant runs again after :meth:`ClosedLoop.start`.
MuJoCo's warnings (``mjData.warning``) are counted per kind: :attr:`ClosedLoop.mujoco_warnings`,
which the protocols write in the recording's sidecar.
"""

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from armweight import _core
from armweight.errors import ArmweightError, check_seed
from armweight.executor import report_progress

__all__ = ["ClosedLoop", "SimulationLog", "mujoco_warnings"]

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


def _column_index(layout) -> dict:
    """Each logged column's index in a row of the native loop (its ``layout`` of sections)."""
    sections = {
        "t": "t",
        "q": "q",
        "dq": "dq",
        "F": "force",
        "tau_cmd": "tau_cmd",
        "tau_motor": "tau_motor",
        "theta_h": "human_position",
        "F_true": "force_true",
        "tau_muscle": "human_torque",
        "flexor_drive": "human_drive",
        "law_mode": "law_mode",
        "saturated": "saturated",
        "F_target": "force_target",
    }
    index = {name: layout[section][0] for name, section in sections.items()}
    index["extensor_drive"] = layout["human_drive"][0] + 1
    return {column: index[column] for column in _COLUMNS}


def mujoco_warnings(*loops) -> dict:
    """MuJoCo's warnings counted by native loops, summed: mjtWarning name → count.

    Parameters
    ----------
    *loops : armweight._core.Loop
        The loops of a recording (usually one).

    Returns
    -------
    dict
        The non-zero counts only, e.g. ``{"mjWARN_BADQACC": 3}``; ``{}`` when MuJoCo warned of
        nothing. Names from MuJoCo's ``mjtWarning``.
    """
    total: dict = {}
    for loop in loops:
        for name, count in loop.mujoco_warnings.items():
            total[name] = total.get(name, 0) + int(count)
    return dict(sorted(total.items()))


def run_native(loop, *args):
    """``loop.run(*args)`` with its errors as :class:`ArmweightError` (one line)."""
    try:
        return loop.run(*args)
    except (ValueError, _core.MujocoError) as error:
        raise ArmweightError(str(error)) from None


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
        A native law (:func:`armweight.control.make_law`, the position mode of
        :mod:`armweight.sim.protocols`), or any object with ``step(q=, dq=, F=, dt=) -> tau``
        (and optionally ``reset()``, ``mode_code``, ``saturated``, ``last_target``), called
        back from the native loop once per period.
    human : RelaxedUser or PointingUser
        The user's motor control (:mod:`armweight.sim.human`).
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
        if not isinstance(human, _core.Human):
            raise ArmweightError(
                "the loop's user must be a model of armweight.sim.human (RelaxedUser or "
                f"PointingUser), got {type(human).__name__}"
            )
        self.plant, self.law, self.human = plant, law, human
        self.rate_hz = float(rate_hz)
        self.dt = 1.0 / rate_hz
        self.substeps = substeps
        self.delay_samples = int(delay_samples)
        self.encoder_resolution_rad = float(encoder_resolution_rad)
        try:
            # The loop keeps the native plant alive, and the native plant MuJoCo's model and
            # data.
            native_plant = _core.AblePlant(plant.model, plant.data, plant.native_addresses())
            self._native = _core.Loop(
                native_plant,
                self.dt,
                substeps,
                self.delay_samples,
                self.encoder_resolution_rad,
                float(velocity_cutoff_hz),
                [plant.robot.sensor.channel()],
            )
        except ValueError as error:
            raise ArmweightError(str(error)) from None
        self._column_index = _column_index(self._native.layout)
        self._sensor_rng = np.random.default_rng([seed, 1])
        self.log = SimulationLog(columns={c: [] for c in _COLUMNS})
        self._label_values: dict = {}
        self._faults: list = []
        self._period = 0
        self._started = False

    def inject_force_reading(self, first_period: int, n_periods: int, force_N: float) -> None:
        """Make the force sensor read ``force_N`` for ``n_periods`` from ``first_period``.

        A sensor fault (a spike, a stuck or disconnected channel) to test a law's safety; the
        periods count from :meth:`start`. The sensor's own state goes on underneath.

        Parameters
        ----------
        first_period, n_periods : int
        force_N : float
            The reading [N]; NaN is refused (it means "no fault" to the loop).
        """
        if np.isnan(force_N):
            raise ArmweightError("an injected force reading must not be NaN")
        if int(first_period) != first_period or first_period < 0 or n_periods < 0:
            raise ArmweightError("inject_force_reading needs whole periods ≥ 0")
        self._faults.append((int(first_period), int(first_period) + int(n_periods),
                             float(force_N)))  # fmt: skip

    def start(self, q0: float) -> None:
        """Reset the plant at rest at ``q0``, the sensor, the law and the user."""
        self.plant.reset(q0)
        tare = float(self._sensor_rng.standard_normal())
        self.human.reset()
        try:
            self._native.start(self.law, self.human, np.array([tare]))
        except ValueError as error:
            raise ArmweightError(str(error)) from None
        self._period = 0
        self._started = True

    def _override(self, n):
        """The injected readings of the next ``n`` periods (NaN elsewhere), or None."""
        if not self._faults:
            return None
        values = np.full(n, np.nan)
        for first, stop, force in self._faults:
            lo, hi = max(first - self._period, 0), min(stop - self._period, n)
            if lo < hi:
                values[lo:hi] = force
        return values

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
        table = np.empty((n, self._native.columns))
        sensor_draws = self._sensor_rng.standard_normal((n, 2))
        human_draws = self.human.draws(n)
        run_native(self._native, self.law, self.human, n, sensor_draws, human_draws,
                   self._override(n), table)  # fmt: skip
        self._period += n
        for column, j in self._column_index.items():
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

    @property
    def mujoco_warnings(self) -> dict:
        """MuJoCo's warnings since the loop was made: mjtWarning name → count (non-zero only).

        A warning does not stop the run (MuJoCo prints the first of each kind); these counts
        go into the recording's sidecar, so that none is lost.
        """
        return mujoco_warnings(self._native)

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
