"""Synthetic surface EMG of the elbow muscles from the neural drives of the motor model.

Surface EMG is modelled, as is usual for synthetic test signals, as band-limited Gaussian noise
whose amplitude follows the muscle's excitation: ``emg_m(t) = G_m · (u_m(t) + u_0) · n_m(t) +
w_m(t)``, with ``u_m`` the drive of the muscle's group (flexors: brachioradialis and biceps
brachii; extensors: triceps long and lateral heads) scaled by a per-muscle share, ``n_m``
unit-variance noise band-passed to the surface-EMG band (a 4th-order Butterworth, 30–300 Hz
corners, so that a 20–450 Hz analysis band contains it; scaled to unit RMS by the filter's
own gain, so that a stream needs no look-ahead), ``G_m`` a per-muscle gain (electrode
placement, skin), ``u_0`` a small tonic level and ``w_m`` the amplifier's white noise floor.
The sampling rate is 2 kHz, as the Cometa Wave Plus of V.
"""

import numpy as np
from scipy import signal

from armweight.errors import ArmweightError

__all__ = [
    "ARM_MUSCLES",
    "CARRIER_BAND_HZ",
    "CARRIER_ORDER",
    "J_MUSCLES",
    "MUSCLES",
    "EmgSynthesizer",
    "muscle_activations",
    "synthesize_arm_emg",
    "synthesize_emg",
]

#: Muscle → (group, share of the group's drive).
MUSCLES = {
    "brachioradialis": ("flexor", 0.8),
    "biceps": ("flexor", 1.0),
    "triceps_long": ("extensor", 0.9),
    "triceps_lateral": ("extensor", 1.0),
}


#: Corners of the carrier's band-pass [Hz] and its order (the module's docstring).
CARRIER_BAND_HZ = (30.0, 300.0)
CARRIER_ORDER = 4


def _unit_rms_scale(sos) -> float:
    """1 / the RMS of the band-pass's response to unit white noise: ``1 / ‖h‖₂``.

    The carrier ``n_m`` is normalised by this constant, not by a record's own standard
    deviation, so that a stream can be synthesised chunk by chunk (Parseval: white noise of
    unit variance through ``h`` has variance ``Σ h[k]²``). The impulse response of the
    30-300 Hz band-pass has decayed below 1e-12 of its peak well within 2 s at 2 kHz.
    """
    impulse = np.zeros(8192)
    impulse[0] = 1.0
    return 1.0 / float(np.sqrt(np.sum(signal.sosfilt(sos, impulse) ** 2)))


class EmgSynthesizer:
    """The EMG synthesis of this module in streaming form: drives in, EMG out, chunk by chunk.

    The per-muscle gains are drawn once, each muscle's carrier and noise floor come from
    streams of their own, and the band-pass keeps its state between chunks: the samples of a
    record pushed in any number of chunks equal those of :func:`synthesize_emg` on the whole
    record (``tests/test_emg_stream.py``). The virtual device publishes its EMG with it; the
    offline protocols call :func:`synthesize_emg`, which pushes one chunk.

    Parameters
    ----------
    t0 : float
        Time of the first EMG sample, the first drive sample's [s].
    rate_hz : float, optional
        EMG sampling rate [Hz] (2 kHz, V's Cometa Wave Plus; a Trigno's 1926 Hz works too).
    gain_V : tuple, optional
        Median amplitude at full drive [V] and log-normal spread of the per-muscle gains.
    tonic : float, optional
        Tonic excitation added to every drive (the resting level's source).
    noise_floor_V : float, optional
        Standard deviation of the amplifier noise [V].
    seed : int, optional
        Seed of ``numpy.random.default_rng``.

    Attributes
    ----------
    muscles : tuple of str
        The channels' muscles, in :data:`MUSCLES` order (the columns of :meth:`push`'s values).
    gains : numpy.ndarray
        Each muscle's gain [V at full drive].
    """

    def __init__(self, *, t0, rate_hz=2000.0, gain_V=(5e-4, 0.3), tonic=0.01,
                 noise_floor_V=5e-6, seed=0):  # fmt: skip
        rate_hz = float(rate_hz)
        if not (np.isfinite(rate_hz) and rate_hz > 2.0 * CARRIER_BAND_HZ[1]):
            raise ArmweightError(
                f"EMG synthesis at {rate_hz:g} Hz: give a rate above {2 * CARRIER_BAND_HZ[1]:g} Hz"
            )
        self.rate_hz = rate_hz
        self.t0 = float(t0)
        self.tonic = float(tonic)
        self.noise_floor_V = float(noise_floor_V)
        self.muscles = tuple(MUSCLES)
        # The gains first, and each muscle's noise from streams of its own: a record one sample
        # longer (the last time stamp rounded the other way) must not redraw the gains.
        self.gains = gain_V[0] * np.exp(
            gain_V[1] * np.random.default_rng([seed, 3]).standard_normal(len(MUSCLES))
        )
        self._share = np.array([share for _, share in MUSCLES.values()])
        self._group = [group for group, _ in MUSCLES.values()]
        self._sos = signal.butter(CARRIER_ORDER, list(CARRIER_BAND_HZ), btype="bandpass",
                                  fs=rate_hz, output="sos")  # fmt: skip
        self._scale = _unit_rms_scale(self._sos)
        self._zi = np.zeros((len(MUSCLES), self._sos.shape[0], 2))
        self._carrier_rng = [np.random.default_rng([seed, 3, k]) for k in range(len(MUSCLES))]
        self._floor_rng = [np.random.default_rng([seed, 3, k, 1]) for k in range(len(MUSCLES))]
        self._next = 0  # index of the next EMG sample
        self._tail = (np.empty(0), np.empty(0), np.empty(0))  # the last two drive samples

    @property
    def samples(self) -> int:
        """EMG samples produced so far."""
        return self._next

    def push(self, t, flexor_drive, extensor_drive):
        """The EMG samples that the drives up to ``t[-1]`` determine.

        Parameters
        ----------
        t : array_like, shape (n,)
            Times of the drives [s], increasing, after those of the previous push.
        flexor_drive, extensor_drive : array_like, shape (n,)
            Neural drives in [0, 1].

        Returns
        -------
        t_emg : numpy.ndarray, shape (k,)
            The new samples' times, ``t0 + i / rate_hz`` up to ``t[-1]`` [s].
        values : numpy.ndarray, shape (k, 4)
            Their EMG [V], one column per muscle of :attr:`muscles`.
        """
        new = np.asarray(t, dtype=float)
        if new.size and self._tail[0].size and not new[0] > self._tail[0][-1]:
            raise ArmweightError(
                f"EMG synthesis: drives at t = {new[0]:g} s come after those up to "
                f"{self._tail[0][-1]:g} s; push them in time order"
            )
        t = np.concatenate([self._tail[0], new])
        flexor = np.concatenate([self._tail[1], np.asarray(flexor_drive, dtype=float)])
        extensor = np.concatenate([self._tail[2], np.asarray(extensor_drive, dtype=float)])
        if t.size == 0:
            return np.empty(0), np.empty((0, len(MUSCLES)))
        self._tail = (t[-2:], flexor[-2:], extensor[-2:])
        # Samples over [t0, t[-1]], counted so that float noise in t[-1] cannot add or drop one.
        end = int(np.floor((t[-1] - self.t0) * self.rate_hz + 1e-6)) + 1
        index = np.arange(self._next, max(end, self._next))
        self._next = max(end, self._next)
        t_emg = self.t0 + index / self.rate_hz
        drives = {"flexor": np.interp(t_emg, t, flexor), "extensor": np.interp(t_emg, t, extensor)}
        values = np.empty((index.size, len(MUSCLES)))
        for k in range(len(MUSCLES)):
            noise = self._carrier_rng[k].standard_normal(index.size)
            carrier, self._zi[k] = signal.sosfilt(self._sos, noise, zi=self._zi[k])
            excitation = np.clip(self._share[k] * drives[self._group[k]], 0.0, 1.0) + self.tonic
            floor = self.noise_floor_V * self._floor_rng[k].standard_normal(index.size)
            values[:, k] = self.gains[k] * excitation * self._scale * carrier + floor
        return t_emg, values


def synthesize_emg(
    t, flexor_drive, extensor_drive, *, rate_hz=2000.0, gain_V=(5e-4, 0.3), tonic=0.01,
    noise_floor_V=5e-6, seed=0,
):  # fmt: skip
    """Synthesise four EMG channels from the flexor and extensor drives.

    One chunk of :class:`EmgSynthesizer`: the same samples as the virtual device streams.

    Parameters
    ----------
    t : array_like, shape (n,)
        Times of the drives [s], increasing.
    flexor_drive, extensor_drive : array_like, shape (n,)
        Neural drives in [0, 1].
    rate_hz : float, optional
        EMG sampling rate [Hz].
    gain_V : tuple, optional
        Median amplitude at full drive [V] and log-normal spread of the per-muscle gains.
    tonic : float, optional
        Tonic excitation added to every drive.
    noise_floor_V : float, optional
        Standard deviation of the amplifier noise [V].
    seed : int, optional
        Seed of ``numpy.random.default_rng``.

    Returns
    -------
    t_emg : numpy.ndarray
        Sample times at ``rate_hz`` over the span of ``t`` [s].
    channels : dict
        ``emg_<muscle>`` → signal [V].
    """
    t = np.asarray(t, dtype=float)
    if t.size < 2:
        raise ArmweightError("EMG synthesis needs at least two drive samples")
    synth = EmgSynthesizer(t0=t[0], rate_hz=rate_hz, gain_V=gain_V, tonic=tonic,
                           noise_floor_V=noise_floor_V, seed=seed)  # fmt: skip
    t_emg, values = synth.push(t, flexor_drive, extensor_drive)
    return t_emg, {f"emg_{m}": values[:, k] for k, m in enumerate(synth.muscles)}


#: Shoulder and elbow muscles of the multi-DoF arm: strength at full activation [N·m] on the
#: anatomical torques (horizontal adduction, elevation, internal rotation, elbow flexion) of
#: :data:`armweight.sim.arm_protocols.HUMAN_TORQUE_COLUMNS`. J recorded six of them
#: (:data:`J_MUSCLES`); the others share the load, as muscles do, but have no electrode.
#: Directions follow the muscles' textbook actions; the strengths are plausible round
#: figures (modelling choices, not measurements).
ARM_MUSCLES = {
    "pectoralis_major": (30.0, 5.0, 10.0, 0.0),  # horizontal flexor (adductor)
    "upper_trapezius": (0.0, 15.0, 0.0, 0.0),  # shoulder (girdle) elevator
    "posterior_deltoid": (-25.0, 3.0, -8.0, 0.0),  # shoulder extensor, horizontal abductor
    "anterior_deltoid": (10.0, 30.0, 5.0, 0.0),  # shoulder flexor
    "biceps": (0.0, 5.0, 0.0, 30.0),  # elbow flexor
    "triceps_lateral": (0.0, 0.0, 0.0, -30.0),  # elbow extensor
    "middle_deltoid": (0.0, 35.0, 0.0, 0.0),
    "supraspinatus": (0.0, 15.0, 0.0, 0.0),
    "infraspinatus": (-5.0, 0.0, -20.0, 0.0),
    "subscapularis": (5.0, 0.0, 20.0, 0.0),
    "latissimus_dorsi": (-5.0, -25.0, 10.0, 0.0),
    "brachialis": (0.0, 0.0, 0.0, 35.0),
    "brachioradialis": (0.0, 0.0, 0.0, 15.0),
    "triceps_long": (0.0, -10.0, 0.0, -30.0),
}

#: J's six recorded muscles, in J's order (PM, UT, PD, AD, BB, LT).
J_MUSCLES = (
    "pectoralis_major",
    "upper_trapezius",
    "posterior_deltoid",
    "anterior_deltoid",
    "biceps",
    "triceps_lateral",
)


def muscle_activations(torques, *, tracking_weight=100.0) -> np.ndarray:
    """Static optimisation: muscle activations that produce the anatomical joint torques.

    Minimises ``Σ a_m² + W ‖R a − τ‖²`` over ``a ≥ 0`` (non-negative least squares on the
    stacked system), ``R`` the strengths of :data:`ARM_MUSCLES`; activations are clipped at 1.

    Parameters
    ----------
    torques : array_like, shape (4,) or (n, 4)
        Horizontal adduction, elevation, internal rotation and elbow flexion torques [N·m].
    tracking_weight : float, optional
        ``W`` [1/(N·m)²].

    Returns
    -------
    numpy.ndarray, shape (n_muscles,) or (n, n_muscles)
        In the order of :data:`ARM_MUSCLES`.

    Examples
    --------
    >>> a = muscle_activations([0.0, 0.0, 0.0, 6.0])
    >>> names = list(ARM_MUSCLES)
    >>> bool(a[names.index("biceps")] > 0 and a[names.index("triceps_lateral")] == 0)
    True
    """
    from scipy.optimize import nnls

    tau = np.asarray(torques, dtype=float)
    single = tau.ndim == 1
    tau = tau.reshape(-1, 4)
    R = np.array(list(ARM_MUSCLES.values())).T  # (4, n_muscles)
    root = np.sqrt(tracking_weight)
    A = np.vstack([root * R, np.eye(R.shape[1])])
    out = np.empty((tau.shape[0], R.shape[1]))
    rhs = np.zeros(A.shape[0])
    for k, row in enumerate(tau):
        rhs[:4] = root * row
        out[k] = nnls(A, rhs)[0]
    np.clip(out, 0.0, 1.0, out=out)
    return out[0] if single else out


def synthesize_arm_emg(activations, *, rate_hz=1500.0, gains=None, median_gain_V=5e-4,
                       tonic=0.01, noise_floor_V=5e-6, seed=0) -> dict:  # fmt: skip
    """Surface EMG of :data:`J_MUSCLES` from their activations, as :func:`synthesize_emg`.

    Parameters
    ----------
    activations : dict
        Muscle → activation in [0, 1] at ``rate_hz``, shape (n,), for each of J's muscles.
    rate_hz : float, optional
        EMG sampling rate [Hz] (J: 1500 Hz, Noraxon Telemyo DTS).
    gains : sequence of float, optional
        Relative electrode gain per muscle (default 1).
    median_gain_V, tonic, noise_floor_V : float, optional
        Amplitude at full activation [V], tonic activation, amplifier noise [V].
    seed : int or sequence of int, optional

    Returns
    -------
    dict
        ``emg_<muscle>`` → signal [V].
    """
    rng = np.random.default_rng(seed)
    gains = np.ones(len(J_MUSCLES)) if gains is None else np.asarray(gains, dtype=float)
    high = min(300.0, 0.45 * rate_hz)
    sos = signal.butter(4, [30.0, high], btype="bandpass", fs=rate_hz, output="sos")
    out = {}
    for muscle, gain in zip(J_MUSCLES, gains, strict=True):
        a = np.asarray(activations[muscle], dtype=float)
        carrier = signal.sosfilt(sos, rng.standard_normal(a.size))
        carrier /= max(carrier.std(), 1e-12)
        floor = noise_floor_V * rng.standard_normal(a.size)
        out[f"emg_{muscle}"] = median_gain_V * gain * (np.clip(a, 0, 1) + tonic) * carrier + floor
    return out
