"""Clock alignment: one file's clock mapped onto another's by a sync pulse both recorded.

A robot usually sends a pulse (or a train of pulses) to an analog input of the EMG system and
logs when it sent it. :func:`rising_edges` finds the pulse's rising edges in each recording;
:func:`clock_map` fits the line that maps one clock onto the other through matched edges:
``t_ref = offset_s + (1 + drift) · t`` (offset only with a single edge).
"""

from dataclasses import dataclass

import numpy as np

from armweight.errors import ArmweightError

__all__ = ["ClockMap", "clock_map", "rising_edges"]


@dataclass(frozen=True)
class ClockMap:
    """``t_ref = offset_s + (1 + drift) · t``: a clock mapped onto the reference clock.

    Attributes
    ----------
    offset_s : float
        The reference clock's time at the other clock's zero [s].
    drift : float
        Relative rate error of the other clock (dimensionless; 1e-4 = 100 ppm); 0 with one edge.
    n_edges : int
        Matched edges used.
    residual_s : float
        Largest |error| of the fit over the matched edges [s] (0 with one or two edges).
    """

    offset_s: float
    drift: float
    n_edges: int
    residual_s: float

    def apply(self, t, *, epoch_s=0.0, to_epoch_s=0.0):
        """The reference clock's times of times ``t`` [s] after ``epoch_s``, after
        ``to_epoch_s`` (epochs keep unix times' precision: they are subtracted first).

        Parameters
        ----------
        t : array_like
            Times [s] after ``epoch_s`` on this clock.
        epoch_s, to_epoch_s : float, optional
            This clock's epoch and the reference clock's time the result counts from [s].

        Returns
        -------
        numpy.ndarray
        """
        t = np.asarray(t, dtype=float)
        if self.offset_s == 0.0 and self.drift == 0.0:
            return (epoch_s - to_epoch_s) + t
        start = self.offset_s + (1.0 + self.drift) * epoch_s - to_epoch_s
        return start + (1.0 + self.drift) * t

    def to_dict(self) -> dict:
        """The map as a JSON-ready dict."""
        return {
            "offset_s": self.offset_s,
            "drift": self.drift,
            "n_edges": self.n_edges,
            "residual_s": self.residual_s,
        }


def rising_edges(time_s, values, *, name="sync") -> np.ndarray:
    """Times of the rising edges of a pulse channel, interpolated between samples.

    Parameters
    ----------
    time_s : array_like, shape (n,)
        Sample times [s].
    values : array_like, shape (n,)
        The pulse (any unit): low, then high during each pulse.
    name : str, optional
        The channel, for the error message.

    Returns
    -------
    numpy.ndarray
        Times [s] where the signal crosses the level half-way between its low (1st percentile)
        and high (99th percentile) levels upward, linearly interpolated between the two samples
        around the crossing.

    Raises
    ------
    ArmweightError
        If the channel is flat (no edge) or never rises.

    Examples
    --------
    >>> rising_edges([0.0, 1.0, 2.0, 3.0], [0.0, 0.0, 1.0, 1.0]).tolist()
    [1.5]
    """
    t = np.asarray(time_s, dtype=float)
    v = np.asarray(values, dtype=float)
    finite = np.isfinite(v) & np.isfinite(t)
    t, v = t[finite], v[finite]
    if v.size < 2:
        raise ArmweightError(f"sync channel '{name}' has fewer than 2 samples")
    low, high = np.percentile(v, [1.0, 99.0])
    if not high > low:
        raise ArmweightError(
            f"sync channel '{name}' has no edge (it is flat at {low:g}); "
            "check that it recorded the pulse"
        )
    level = 0.5 * (low + high)
    up = np.flatnonzero((v[:-1] < level) & (v[1:] >= level))
    if up.size == 0:
        raise ArmweightError(f"sync channel '{name}' never rises through {level:g}: no edge")
    fraction = (level - v[up]) / (v[up + 1] - v[up])
    return t[up] + fraction * (t[up + 1] - t[up])


def clock_map(reference_edges, edges, *, name="sync") -> ClockMap:
    """The line mapping a clock onto the reference clock through their matched edges.

    Parameters
    ----------
    reference_edges : array_like
        Edge times on the reference clock [s] (:func:`rising_edges`).
    edges : array_like
        The same pulses' edge times on the other clock [s].
    name : str, optional
        What is aligned, for the error message.

    Returns
    -------
    ClockMap

    Notes
    -----
    The first edges are matched to each other, which gives the offset; each later edge is
    then matched to the nearest reference edge within a quarter of the shortest interval
    between reference edges, and the line is the least-squares fit through the pairs. With a
    single pair, only the offset is known (``drift`` 0).

    Examples
    --------
    >>> m = clock_map([10.0, 20.0, 30.0], [0.0, 10.001, 20.002])
    >>> round(m.offset_s, 6), round(m.drift * 1e6, 1)
    (10.0, -100.0)
    """
    ref = np.sort(np.asarray(reference_edges, dtype=float))
    other = np.sort(np.asarray(edges, dtype=float))
    if ref.size == 0 or other.size == 0:
        raise ArmweightError(f"{name}: no sync edge to align on")
    offset = ref[0] - other[0]
    pairs = [(ref[0], other[0])]
    if ref.size > 1 and other.size > 1:
        window = 0.25 * float(np.min(np.diff(ref)))
        for t in other[1:]:
            k = int(np.argmin(np.abs(ref - (t + offset))))
            if abs(ref[k] - (t + offset)) < window and k > 0:
                pairs.append((ref[k], t))
    r, o = np.array(pairs).T
    if r.size == 1:
        return ClockMap(float(offset), 0.0, 1, 0.0)
    slope, intercept = np.polyfit(o, r, 1)
    residual = float(np.max(np.abs(intercept + slope * o - r)))
    return ClockMap(float(intercept), float(slope - 1.0), int(r.size), residual)
