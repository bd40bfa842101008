"""Static plateau (hold) detection in raw calibration recordings.

A calibration moves the robot between held poses (V section 2.1, "Identification protocol"); the
weight model V(7) is valid only in the holds, where inertial, viscous and muscle terms vanish.
Without labels, holds are found from the angle alone:

1. the angular velocity is the slope of a least-squares line through ``q(t)`` over a centred
   window of ``smooth_s`` (a local linear regression on the actual time stamps, so jitter of an
   OS-paced loop does not bias it, and encoder noise of σ rad gives a velocity noise of about
   ``σ·√12 / (smooth_s^1.5 · √rate)``: 3.5e-4 rad/s for σ = 1e-4 rad at 1 kHz and 0.1 s);
2. samples with ``|q̇| < velocity_threshold`` are still; gaps in stillness shorter than
   ``merge_gap_s`` (an encoder glitch, a bumped cable) are closed;
3. still runs of at least ``min_hold_s`` are holds, and ``trim_start_s`` / ``trim_end_s`` are
   cut from their ends, where force still settles after the move and the next move may start.

With a ``pose`` column (−1 while moving) the labels define the holds instead; they are trimmed
the same way (set the trims to 0 to use labelled samples as they are).
"""

import itertools
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from armweight.errors import IdentificationError

__all__ = ["HOLD_COLUMNS", "Holds", "detect_holds", "find_holds", "local_velocity"]

#: Columns of :attr:`Holds.table`.
HOLD_COLUMNS = (
    "hold",
    "label",
    "t_start_s",
    "t_end_s",
    "duration_s",
    "n_samples",
    "q_mean_rad",
    "q_std_rad",
    "F_mean_N",
    "F_std_N",
)

# Sample times closer than this are one instant [s]: far below any sample period (≥ 0.1 ms).
_TIME_SLACK_S = 1e-9

# A trimmed hold with fewer samples than this cannot give a mean and a spread.
_MIN_SAMPLES = 10


@dataclass(frozen=True)
class Holds:
    """Holds found in a recording.

    Attributes
    ----------
    table : pandas.DataFrame
        One row per hold, in time order, with the columns of :data:`HOLD_COLUMNS`: ``hold``
        (0, 1, ...), ``label`` (the ``pose`` label, or −1 when detected), time span, duration
        and sample count of the samples kept after trimming, mean and standard deviation of
        ``q`` [rad] and ``F`` [N] over them.
    sample_hold : numpy.ndarray of int
        For every sample of the recording, the ``hold`` it belongs to, or −1 (moving, trimmed).
    method : str
        ``"labels"`` or ``"velocity"``.
    settings : dict
        The detection settings used.
    n_trimmed_away : int
        Holds found but dropped because fewer than 10 samples remained after trimming.
    """

    table: pd.DataFrame
    sample_hold: np.ndarray
    method: str
    settings: dict = field(default_factory=dict)
    n_trimmed_away: int = 0

    @property
    def n_holds(self) -> int:
        """Number of holds."""
        return len(self.table)

    @property
    def mask(self) -> np.ndarray:
        """Boolean mask of the samples inside (trimmed) holds."""
        return self.sample_hold >= 0

    @property
    def span_rad(self) -> float:
        """Range of the hold angles, ``max − min`` of ``q_mean_rad`` [rad]."""
        if self.table.empty:
            return 0.0
        return float(self.table["q_mean_rad"].max() - self.table["q_mean_rad"].min())


def local_velocity(t, q, *, window_s=0.1):
    """Angular velocity as the slope of a centred moving least-squares line through q(t).

    Parameters
    ----------
    t : array_like, shape (n,)
        Time [s], strictly increasing.
    q : array_like, shape (n,)
        Angle [rad].
    window_s : float, optional
        Window length [s]; converted to an odd number of samples from the median interval.

    Returns
    -------
    numpy.ndarray, shape (n,)
        q̇ [rad/s]. Near the ends the edge samples are repeated to fill the window.

    Examples
    --------
    >>> t = np.arange(0.0, 1.0, 0.001)
    >>> bool(np.allclose(local_velocity(t, 0.3 * t)[100:-100], 0.3))
    True
    """
    t = np.asarray(t, dtype=float)
    q = np.asarray(q, dtype=float)
    dt = float(np.median(np.diff(t)))
    width = max(3, 2 * round(window_s / dt / 2) + 1)
    half = width // 2

    def mean(x):
        # Centred moving mean; the ends repeat the edge sample, as ``mode="nearest"`` would.
        padded = np.concatenate([np.full(half, x[0]), x, np.full(half, x[-1])])
        csum = np.concatenate([[0.0], np.cumsum(padded)])
        return (csum[width:] - csum[:-width]) / width

    def slope(tc, qc):
        mt, mq = mean(tc), mean(qc)
        cov = mean(tc * qc) - mt * mq
        var = mean(tc * tc) - mt * mt
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(var > 0, cov / var, 0.0)

    # Running sums lose precision over hours of data: work in chunks, each with its own time
    # origin and angle offset, and margins of half a window so that no window is cut.
    out = np.empty_like(q)
    chunk = 1 << 16
    for start in range(0, q.size, chunk):
        stop = min(start + chunk, q.size)
        lo, hi = max(0, start - half), min(q.size, stop + half)
        part = slope(t[lo:hi] - t[start], q[lo:hi] - q[start])
        out[start:stop] = part[start - lo : start - lo + (stop - start)]
    return out


def _runs(flags):
    """Start and stop (exclusive) indices of the runs of True in a boolean array."""
    padded = np.concatenate([[False], flags, [False]]).astype(np.int8)
    edges = np.flatnonzero(np.diff(padded))
    return edges[0::2], edges[1::2]


def _close_gaps(flags, max_gap):
    """Set to True the runs of False shorter than ``max_gap`` samples between two True runs."""
    flags = flags.copy()
    starts, stops = _runs(~flags)
    for start, stop in zip(starts, stops, strict=True):
        if start > 0 and stop < flags.size and stop - start <= max_gap:
            flags[start:stop] = True
    return flags


def detect_holds(
    t,
    q,
    F=None,
    *,
    pose=None,
    velocity_threshold=0.01,
    min_hold_s=1.0,
    trim_start_s=0.5,
    trim_end_s=0.2,
    smooth_s=0.1,
    merge_gap_s=0.05,
) -> Holds:
    """Find the static holds of a calibration recording.

    Parameters
    ----------
    t : array_like, shape (n,)
        Time [s], strictly increasing.
    q : array_like, shape (n,)
        Robot elbow angle [rad].
    F : array_like, shape (n,), optional
        Interaction force [N], summarised per hold when given.
    pose : array_like of int, shape (n,), optional
        Pose labels (−1 while moving); when given they define the holds.
    velocity_threshold : float, optional
        Largest |q̇| of a still sample [rad/s].
    min_hold_s : float, optional
        Shortest still run accepted as a hold, before trimming [s].
    trim_start_s, trim_end_s : float, optional
        Time cut from the beginning and the end of each hold [s].
    smooth_s : float, optional
        Window of the velocity estimate [s] (see :func:`local_velocity`).
    merge_gap_s : float, optional
        Gaps in stillness up to this long inside a hold are ignored [s].

    Returns
    -------
    Holds

    Examples
    --------
    >>> from armweight.sim import synthetic_calibration
    >>> rec = synthetic_calibration(n_poses=5, seed=0)
    >>> detect_holds(rec.t, rec.q, rec.F).n_holds
    5
    """
    t = np.asarray(t, dtype=float)
    q = np.asarray(q, dtype=float)
    F = None if F is None else np.asarray(F, dtype=float)
    settings = {
        "velocity_threshold_rad_s": velocity_threshold,
        "min_hold_s": min_hold_s,
        "trim_start_s": trim_start_s,
        "trim_end_s": trim_end_s,
        "smooth_s": smooth_s,
        "merge_gap_s": merge_gap_s,
    }
    if min(velocity_threshold, min_hold_s, smooth_s) <= 0 or min(trim_start_s, trim_end_s) < 0:
        raise IdentificationError(
            "hold detection settings must be positive (trims may be 0); see `armweight identify -h`"
        )
    dt = float(np.median(np.diff(t)))

    if pose is not None:
        pose = np.asarray(pose)
        method = "labels"
        segments = []
        starts, stops = _runs(pose >= 0)
        for start, stop in zip(starts, stops, strict=True):
            # A label change without a −1 between two poses splits the run.
            cuts = np.flatnonzero(np.diff(pose[start:stop])) + start + 1
            bounds = np.concatenate([[start], cuts, [stop]])
            segments += [(a, b, int(pose[a])) for a, b in itertools.pairwise(bounds)]
    else:
        method = "velocity"
        velocity = local_velocity(t, q, window_s=smooth_s)
        still = _close_gaps(np.abs(velocity) < velocity_threshold, round(merge_gap_s / dt))
        starts, stops = _runs(still)
        segments = [
            (a, b, -1)
            for a, b in zip(starts, stops, strict=True)
            if t[b - 1] - t[a] + dt >= min_hold_s
        ]

    sample_hold = np.full(t.size, -1, dtype=np.int64)
    rows = []
    trimmed_away = 0
    for start, stop, label in segments:
        # A sample exactly trim_start_s after the first (or trim_end_s before the last) is
        # kept: sample times are k·dt in floating point, and without the nanosecond's slack
        # that sample fell on either side of the bound by its rounding alone.
        keep = (t >= t[start] + trim_start_s - _TIME_SLACK_S) & (
            t <= t[stop - 1] - trim_end_s + _TIME_SLACK_S
        )
        keep[:start] = False
        keep[stop:] = False
        index = np.flatnonzero(keep)
        if index.size < _MIN_SAMPLES:
            trimmed_away += 1
            continue
        hold = len(rows)
        sample_hold[index] = hold
        f = F[index] if F is not None else np.full(index.size, np.nan)
        rows.append(
            {
                "hold": hold,
                "label": label,
                "t_start_s": t[index[0]],
                "t_end_s": t[index[-1]],
                "duration_s": t[index[-1]] - t[index[0]] + dt,
                "n_samples": index.size,
                "q_mean_rad": q[index].mean(),
                "q_std_rad": q[index].std(ddof=1),
                "F_mean_N": f.mean(),
                "F_std_N": f.std(ddof=1),
            }
        )
    table = pd.DataFrame(rows, columns=list(HOLD_COLUMNS))
    table = table.astype({"hold": "int64", "label": "int64", "n_samples": "int64"})
    return Holds(
        table=table,
        sample_hold=sample_hold,
        method=method,
        settings=settings,
        n_trimmed_away=trimmed_away,
    )


def find_holds(recording, *, use_labels=True, **settings) -> Holds:
    """Holds of a :class:`~armweight.io.Recording`, from its ``pose`` labels when it has them.

    Parameters
    ----------
    recording : Recording
        A sagittal recording.
    use_labels : bool, optional
        Use the ``pose`` column when present; False always detects from velocity.
    **settings
        Passed to :func:`detect_holds`.

    Returns
    -------
    Holds
    """
    pose = recording.pose if use_labels else None
    return detect_holds(recording.t, recording.q, recording.F, pose=pose, **settings)
