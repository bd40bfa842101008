"""A law run open-loop over a recorded block, beside the torque the device applied.

:func:`replay_law` resets a law and steps it once per recorded sample on the logged ``q``,
``dq`` and ``F``, with ``dt`` the difference of consecutive ``t`` (the first step: the median
period). Its torque computed from sample k is compared with the recorded ``tau_motor`` of
sample k + ``delay``: a device applies the torque of one measurement ``delay`` periods later
(1 in :mod:`armweight.sim.loop`), and 0 before the law's first torque. On the block a law ran
under, with the same files and gains, the replay gives the logged torque to rounding; another
law shows the torque it would have commanded in the states the block went through (open loop:
under that law the user would have moved differently).
"""

import operator
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from armweight.errors import ArmweightError
from armweight.io import Recording, validate_recording

__all__ = ["AGREEMENT_NM", "ReplayResult", "replay_law"]

#: Largest |difference| [N·m] that counts as the recorded torque reproduced.
AGREEMENT_NM = 1e-9

_COLUMNS = ("t", "q", "dq", "F", "tau_motor")
_MODES = ("normal", "holding", "fallback")


def _delayed(torque: np.ndarray, delay: int) -> np.ndarray:
    """The torque applied at each sample: the one computed ``delay`` samples before, 0 first."""
    if delay == 0:
        return torque.copy()
    return np.concatenate([np.zeros(delay), torque[:-delay]])


@dataclass(frozen=True, eq=False)
class ReplayResult:
    """The torques a law would have commanded over a recording, beside the recorded ones.

    Attributes
    ----------
    frame : pandas.DataFrame
        One row per sample: ``t`` [s], ``tau_recorded_Nm`` (the recorded ``tau_motor``),
        ``tau_law_Nm`` (the law's torque applied at that sample, computed ``delay`` samples
        before; 0 before the first), ``difference_Nm`` (law minus recorded), ``law_mode``
        (0 normal, 1 holding, 2 fallback) and ``saturated`` (1 where the law limited its
        torque), the last two after the law's step on that sample, as a block logs them.
    mae_Nm : float
        Mean |difference| [N·m].
    max_abs_Nm : float
        Largest |difference| [N·m].
    t_of_max_s : float
        ``t`` [s] of the largest |difference| (its first sample).
    within_share : float
        Share in [0, 1] of the samples with |difference| ≤ :data:`AGREEMENT_NM` (1e-9 N·m).
    mode_counts : dict
        ``"normal"``, ``"holding"``, ``"fallback"`` → number of samples after which the law was
        in that mode.
    first_fault : tuple of (float, str) or None
        ``t`` [s] of the first sample after which the law was not in its normal mode, and the
        law's ``reason``; None when it stayed normal.
    delay : int
        The loop delay [samples] the comparison assumed.
    tau_computed_Nm : numpy.ndarray, shape (n_samples,)
        The law's torque [N·m] computed from each sample, before the delay (``tau_law_Nm`` is it
        shifted by ``delay``): what :meth:`mae_at` and :meth:`best_delay` compare.
    """

    frame: pd.DataFrame = field(repr=False)
    mae_Nm: float
    max_abs_Nm: float
    t_of_max_s: float
    within_share: float
    mode_counts: dict
    first_fault: tuple[float, str] | None
    delay: int
    tau_computed_Nm: np.ndarray = field(repr=False)

    def mae_at(self, delay) -> float:
        """The MAE [N·m] against the recording had the loop delay been ``delay`` samples.

        Parameters
        ----------
        delay : int
            Loop delay [samples], ≥ 0 and shorter than the recording.

        Returns
        -------
        float
            Mean |difference| [N·m], without stepping the law again.
        """
        delay = _checked_delay(delay, len(self.tau_computed_Nm))
        recorded = self.frame["tau_recorded_Nm"].to_numpy()
        return float(np.mean(np.abs(_delayed(self.tau_computed_Nm, delay) - recorded)))

    def best_delay(self, *, max_delay=10) -> int | None:
        """A loop delay that fits the recording at least twice as well as :attr:`delay`.

        Parameters
        ----------
        max_delay : int, optional
            Largest delay tried [samples]: 0 to ``max_delay`` (at most the recording's length
            less one).

        Returns
        -------
        int or None
            The delay with the smallest MAE when that MAE is at most half of :attr:`mae_Nm`,
            else None (the assumed delay fits as well as any). A recording that fits another
            delay better was probably logged by a loop with that delay.
        """
        n = len(self.tau_computed_Nm)
        largest = min(_checked_delay(max_delay, name="max_delay"), n - 1)
        mae = {d: self.mae_at(d) for d in range(largest + 1)}
        best = min(mae, key=mae.get)
        if best != self.delay and mae[best] < 0.5 * self.mae_Nm:
            return best
        return None


def _checked_delay(delay, n=None, *, name="delay") -> int:
    """``delay`` as an int ≥ 0 (and < ``n`` when given), or an ArmweightError."""
    try:
        value = operator.index(delay)
    except TypeError:
        raise ArmweightError(
            f"{name} must be an integer number of samples, got {delay!r}"
        ) from None
    if value < 0 or (n is not None and value >= n):
        shorter = "" if n is None else f" and shorter than the recording ({n} samples)"
        raise ArmweightError(f"{name} must be ≥ 0{shorter}, got {value}")
    return value


def _checked_data(recording) -> pd.DataFrame:
    """The recording's table, with the replay's columns checked."""
    if isinstance(recording, pd.DataFrame):
        recording = Recording(recording)
    if not isinstance(recording, Recording):
        raise ArmweightError(
            f"recording must be a Recording or a pandas DataFrame, got {type(recording).__name__}"
        )
    protocol = recording.meta.protocol
    if protocol is not None and protocol.name != "block":
        raise ArmweightError(
            f"{recording.name} is a '{protocol.name}' recording; replay needs a block, "
            "recorded under a force law"
        )
    return validate_recording(recording.data, required=_COLUMNS, name=recording.name,
                              meta=recording.meta)  # fmt: skip


def _step_through(law, data):
    """The law stepped once per sample from reset: its torque [N·m], mode code and saturation
    after each step, and the first sample where it left the normal mode with its reason."""
    law.reset()
    n = len(data)
    torque = np.empty(n)
    mode = np.empty(n, dtype=np.int64)
    saturated = np.empty(n, dtype=np.int64)
    first_fault = None
    steps = np.diff(data["t"].to_numpy())
    periods = np.concatenate([[np.median(steps)], steps])
    inputs = zip(data["q"].tolist(), data["dq"].tolist(), data["F"].tolist(), periods.tolist(),
                 strict=True)  # fmt: skip
    for k, (q, dq, F, dt) in enumerate(inputs):
        torque[k] = law.step(q=q, dq=dq, F=F, dt=dt)
        mode[k] = law.mode_code
        saturated[k] = law.saturated
        if first_fault is None and mode[k] != 0:
            first_fault = (k, law.reason)
    return torque, mode, saturated, first_fault


def replay_law(recording, law, *, delay=1) -> ReplayResult:
    """Run ``law`` open-loop over a recorded block and compare it with the recorded torque.

    Parameters
    ----------
    recording : Recording or pandas.DataFrame
        A block (``armweight simulate block`` or a device's log) with the columns ``t`` [s],
        strictly increasing, ``q`` [rad], ``dq`` [rad/s], ``F`` [N] and ``tau_motor`` [N·m]:
        the angle, velocity and force the law received at each period and the torque the
        device applied. A recording of another protocol (its sidecar's) is refused.
    law : ForceLaw
        From :func:`~armweight.control.make_law`, with the files and gains to check; any
        object with ``reset()``, ``step(q=, dq=, F=, dt=) -> tau``, ``mode_code``,
        ``saturated`` and ``reason`` will do. It is reset first and left in its state after
        the last sample.
    delay : int, optional
        Loop delay of the recording [samples], ≥ 0 and shorter than the recording: the law's
        torque computed from sample k is compared with ``tau_motor`` of sample k + ``delay``
        (default 1, as :mod:`armweight.sim.loop` applies it).

    Returns
    -------
    ReplayResult
        The tidy ``frame`` of both torques, the MAE, the largest difference and when, the share
        within :data:`AGREEMENT_NM`, the modes reached and the first fault.

    Raises
    ------
    ArmweightError
        A missing or non-numeric column, a ``t`` that is not strictly increasing (a
        :class:`~armweight.errors.RecordingError`), a recording of another protocol, or a
        delay out of range.

    Examples
    --------
    A transparent law over five samples at 100 Hz (q rising at 10 rad/s) whose ``tau_motor``
    is that law's torque, applied one period later (the law's nominal period is the
    recording's, ``period_s=0.01``: at the default 1 ms every sample would be a fault):

    >>> import numpy as np
    >>> import pandas as pd
    >>> from armweight.control import make_law, replay_law
    >>> robot = {"kind": "robot_dynamics", "inertia_kgm2": 0.04, "gravity_cos_Nm": 1.8,
    ...          "gravity_sin_Nm": 0.0, "coulomb_Nm": 0.05, "viscous_Nms_rad": 0.04}
    >>> law = make_law("transparent", robot=robot, period_s=0.01)
    >>> q = np.linspace(0.0, 0.4, 5)
    >>> tau = [law.step(q=a, dq=10.0, F=0.0, dt=0.01) for a in q]
    >>> block = pd.DataFrame({"t": np.arange(5) * 0.01, "q": q, "dq": 10.0, "F": 0.0,
    ...                       "tau_motor": [0.0, *tau[:-1]]})
    >>> result = replay_law(block, law, delay=1)
    >>> result.max_abs_Nm, result.within_share, result.first_fault
    (0.0, 1.0, None)
    >>> result.mode_counts
    {'normal': 5, 'holding': 0, 'fallback': 0}
    >>> result.frame[["t", "tau_recorded_Nm", "tau_law_Nm"]].round(4)
          t  tau_recorded_Nm  tau_law_Nm
    0  0.00           0.0000      0.0000
    1  0.01           2.2500      2.2500
    2  0.02           2.2410      2.2410
    3  0.03           2.2141      2.2141
    4  0.04           2.1696      2.1696

    Compared on the same sample, the recording lags by one period, and says so:

    >>> late = replay_law(block, law, delay=0)
    >>> round(late.mae_Nm, 3), late.best_delay()
    (0.478, 1)
    """
    data = _checked_data(recording)
    delay = _checked_delay(delay, len(data))
    torque, mode, saturated, first_fault = _step_through(law, data)
    t = data["t"].to_numpy()
    recorded = data["tau_motor"].to_numpy()
    applied = _delayed(torque, delay)
    difference = applied - recorded
    frame = pd.DataFrame({
        "t": t,
        "tau_recorded_Nm": recorded,
        "tau_law_Nm": applied,
        "difference_Nm": difference,
        "law_mode": mode,
        "saturated": saturated,
    })  # fmt: skip
    size = np.abs(difference)
    worst = int(np.argmax(size))
    counts = np.bincount(mode, minlength=len(_MODES))
    return ReplayResult(
        frame=frame,
        mae_Nm=float(np.mean(size)),
        max_abs_Nm=float(size[worst]),
        t_of_max_s=float(t[worst]),
        within_share=float(np.count_nonzero(size <= AGREEMENT_NM) / size.size),
        mode_counts={m: int(c) for m, c in zip(_MODES, counts, strict=True)},
        first_fault=None if first_fault is None else (float(t[first_fault[0]]), first_fault[1]),
        delay=delay,
        tau_computed_Nm=torque,
    )
