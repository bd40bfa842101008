"""V's EMG envelope made causal, a resting level, and the "relaxed" rule, sample by sample.

For a session that watches its user while it runs (V section 2.1: the experimenter checked "in
real-time that the participant was relaxed"). :class:`LiveEnvelope` is the V pipeline of
:mod:`armweight.signals.emg` (V section 2.3.2) run forward only, chunk by chunk, with each
filter's state carried between chunks: band-pass (Butterworth, order :data:`V_BAND_ORDER` per
edge, :data:`V_BAND_HZ`), full-wave rectification, low-pass (order :data:`V_ENVELOPE_ORDER` at
:data:`V_ENVELOPE_HZ`). Centring, V's step between band-pass and rectification, is implied: the
band-pass has no gain at 0 Hz, so its output has no mean to remove once its start transient has
passed (the offline version subtracts the mean only for what its end transients leave). The
envelope is in volts (the mean rectified EMG), not normalised by an experiment maximum, which a
live session does not know yet; :class:`RestingLevel` normalises it by the resting level.

The rule (:class:`RestingLevel`, :meth:`RestingLevel.relaxed`) is Hodges & Bui's onset rule
(1996): a muscle is active when the mean of its envelope over a window exceeds the resting
baseline's mean plus ``k`` standard deviations. Their windows were 10-50 ms and ``k`` 1-3; the
defaults here, 50 ms and ``k = 3``, are the most conservative of theirs against false onsets
(a choice). The baseline is the envelope over a window where the user is known to rest.

References
----------
V: Verdel D. et al. (2021) doi:10.1186/s12984-021-00972-8 (sections 2.1, 2.3.2).
Hodges P. W., Bui B. H. (1996) A comparison of computer-based methods for the determination of
onset of muscle contraction using electromyography. Electroencephalogr. Clin. Neurophysiol.
101(6):511-519. doi:10.1016/S0921-884X(96)95190-5
"""

from dataclasses import dataclass

import numpy as np
from scipy import signal

from armweight.errors import ArmweightError
from armweight.signals._filters import butter_sos
from armweight.signals.emg import V_BAND_HZ, V_BAND_ORDER, V_ENVELOPE_HZ, V_ENVELOPE_ORDER

__all__ = [
    "ONSET_MIN_S",
    "ONSET_SD",
    "ONSET_WINDOW_S",
    "LiveEnvelope",
    "OnsetFilter",
    "RestingLevel",
    "moving_mean",
]

#: Hodges & Bui (1996): onset when the windowed mean exceeds baseline mean + k SD; k = 3.
ONSET_SD = 3.0
#: Hodges & Bui (1996) compared windows of 10, 25 and 50 ms; the longest, 50 ms [s].
ONSET_WINDOW_S = 0.05
#: An exceedance counts as activity once it has lasted this long [s]: a choice. A resting
#: envelope crosses its mean + 3 SD for 10-50 ms every few seconds (the virtual participant's
#: whole V calibration: 659 of 17 911 verdicts at 100 Hz, in blips of 1-5), and each blip would
#: restart a 5 s hold; a user who tenses stays above it for far longer (seconds).
ONSET_MIN_S = 0.1


class LiveEnvelope:
    """V's envelope, causal: band-pass, rectify, 10 Hz low-pass, filter state carried.

    Parameters
    ----------
    channels : int
        Number of channels (muscles).
    rate_hz : float
        The EMG's sampling rate [Hz].

    Notes
    -----
    The band-pass's upper corner is V's 450 Hz, or 0.45 ``rate_hz`` for a stream slower than
    1000 Hz (a choice: below the Nyquist frequency with a margin). Chunked output equals
    one-shot ``scipy.signal.sosfilt`` output of the same design (``tests/test_emg_live.py``).

    Examples
    --------
    >>> import numpy as np
    >>> env = LiveEnvelope(1, rate_hz=2000.0)
    >>> x = np.random.default_rng(0).standard_normal((4000, 1))
    >>> y = np.vstack([env.push(x[:1000]), env.push(x[1000:])])
    >>> # E|x| = σ √(2/π), σ² ≈ 430/1000 of the unit variance in the band
    >>> round(float(y[2000:].mean()), 1)
    0.5
    """

    def __init__(self, channels, *, rate_hz):
        rate_hz = float(rate_hz)
        if not (np.isfinite(rate_hz) and rate_hz >= 100.0):
            raise ArmweightError(
                f"an EMG envelope at {rate_hz:g} Hz: give a stream of at least 100 Hz"
            )
        self.rate_hz = rate_hz
        self.channels = int(channels)
        high = min(V_BAND_HZ[1], 0.45 * rate_hz)
        self.band_hz = (V_BAND_HZ[0], high)
        self._band = butter_sos(V_BAND_ORDER, self.band_hz, rate_hz=rate_hz, btype="bandpass")
        self._low = butter_sos(V_ENVELOPE_ORDER, V_ENVELOPE_HZ, rate_hz=rate_hz, btype="lowpass")
        self._zi_band = np.zeros((self._band.shape[0], 2, self.channels))
        self._zi_low = np.zeros((self._low.shape[0], 2, self.channels))

    def push(self, x) -> np.ndarray:
        """The envelope of the next samples.

        Parameters
        ----------
        x : array_like, shape (n, channels)
            Raw EMG [V].

        Returns
        -------
        numpy.ndarray, shape (n, channels)
            The envelope [V].
        """
        x = np.asarray(x, dtype=float).reshape(-1, self.channels)
        band, self._zi_band = signal.sosfilt(self._band, x, axis=0, zi=self._zi_band)
        np.abs(band, out=band)
        envelope, self._zi_low = signal.sosfilt(self._low, band, axis=0, zi=self._zi_low)
        return envelope


def moving_mean(history, x, window):
    """The mean of the last ``window`` rows at each row of ``x``, ``history`` before it.

    Parameters
    ----------
    history : numpy.ndarray, shape (m, channels)
        The rows before ``x`` (at most ``window - 1`` are used).
    x : numpy.ndarray, shape (n, channels)
    window : int
        Rows per mean, ≥ 1.

    Returns
    -------
    means : numpy.ndarray, shape (n, channels)
        Over fewer rows where the history is shorter.
    history : numpy.ndarray
        The rows to pass as ``history`` with the next ``x``.
    """
    both = np.vstack([history[-(window - 1) :] if window > 1 else history[:0], x])
    lead = both.shape[0] - x.shape[0]
    total = np.vstack([np.zeros((1, both.shape[1])), np.cumsum(both, axis=0)])
    end = np.arange(lead + 1, both.shape[0] + 1)
    start = np.maximum(end - window, 0)
    means = (total[end] - total[start]) / (end - start)[:, None]
    return means, both[-(window - 1) :] if window > 1 else both[:0]


@dataclass(frozen=True)
class RestingLevel:
    """Each muscle's resting envelope, and the rule that says whether it is at rest.

    Attributes
    ----------
    mean_V, sd_V : numpy.ndarray, shape (channels,)
        The envelope's mean and standard deviation over the rest window [V].
    samples : int
        Envelope samples in the rest window.
    k : float
        The rule's multiple of ``sd_V`` (Hodges & Bui 1996: 1-3; default 3).
    """

    mean_V: np.ndarray
    sd_V: np.ndarray
    samples: int
    k: float = ONSET_SD

    @classmethod
    def from_envelope(cls, envelope, *, k=ONSET_SD) -> "RestingLevel":
        """The resting level of envelope samples taken while the user rested.

        Parameters
        ----------
        envelope : array_like, shape (n, channels)
            [V], n ≥ 2.
        k : float, optional
        """
        envelope = np.asarray(envelope, dtype=float)
        if envelope.ndim != 2 or envelope.shape[0] < 2:
            raise ArmweightError("a resting level needs at least two envelope samples")
        return cls(envelope.mean(axis=0), envelope.std(axis=0, ddof=1), envelope.shape[0], k)

    @property
    def threshold_V(self) -> np.ndarray:
        """Hodges & Bui's threshold, mean + k SD [V], per channel."""
        return self.mean_V + self.k * self.sd_V

    def relaxed(self, window_means) -> np.ndarray:
        """True where every channel's windowed mean is at most its threshold.

        Parameters
        ----------
        window_means : array_like, shape (n, channels)
            The envelope's mean over the last ``ONSET_WINDOW_S`` at each instant [V].

        Returns
        -------
        numpy.ndarray of bool, shape (n,)
        """
        return np.all(np.asarray(window_means) <= self.threshold_V, axis=1)


class OnsetFilter:
    """Activity only once the relaxed rule has failed for ``min_samples`` in a row.

    Chunk by chunk: the run of failing samples at a chunk's end carries into the next, so the
    output does not depend on how the stream was cut.

    Parameters
    ----------
    min_samples : int
        Consecutive samples the rule must fail before they count as not relaxed (≥ 1).

    Examples
    --------
    >>> f = OnsetFilter(3)
    >>> f.push(np.array([True, False, False, True])).tolist()
    [True, True, True, True]
    >>> f.push(np.array([False, False])).tolist() + f.push(np.array([False, True])).tolist()
    [True, True, False, True]
    """

    def __init__(self, min_samples: int):
        if int(min_samples) < 1:
            raise ArmweightError(f"an onset needs at least one sample, got {min_samples}")
        self.min_samples = int(min_samples)
        self._run = 0

    def push(self, relaxed) -> np.ndarray:
        """The rule's verdicts (True relaxed) with the short failures turned relaxed.

        Parameters
        ----------
        relaxed : array_like of bool, shape (n,)

        Returns
        -------
        numpy.ndarray of bool, shape (n,)
        """
        relaxed = np.asarray(relaxed, dtype=bool)
        if relaxed.size == 0:
            return relaxed.copy()
        index = np.arange(relaxed.size)
        last_relaxed = np.maximum.accumulate(np.where(relaxed, index, -1))
        # Failing samples in a row up to each one (0 where relaxed), the carried run included.
        run = np.where(last_relaxed < 0, index + 1 + self._run, index - last_relaxed)
        self._run = int(run[-1])
        return run < self.min_samples
