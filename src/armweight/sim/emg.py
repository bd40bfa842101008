"""Synthetic surface EMG of the elbow muscles from the neural drives of the motor model.

Surface EMG is modelled, as is usual for synthetic test signals, as band-limited Gaussian noise
whose amplitude follows the muscle's excitation: ``emg_m(t) = G_m · (u_m(t) + u_0) · n_m(t) +
w_m(t)``, with ``u_m`` the drive of the muscle's group (flexors: brachioradialis and biceps
brachii; extensors: triceps long and lateral heads) scaled by a per-muscle share, ``n_m``
unit-variance noise band-passed to the surface-EMG band (a 4th-order Butterworth, 30–300 Hz
corners, so that a 20–450 Hz analysis band contains it), ``G_m`` a per-muscle gain (electrode
placement, skin), ``u_0`` a small tonic level and ``w_m`` the amplifier's white noise floor.
The sampling rate is 2 kHz, as the Cometa Wave Plus of V.
"""

import numpy as np
from scipy import signal

from armweight.errors import ArmweightError

__all__ = [
    "ARM_MUSCLES",
    "J_MUSCLES",
    "MUSCLES",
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


def synthesize_emg(
    t, flexor_drive, extensor_drive, *, rate_hz=2000.0, gain_V=(5e-4, 0.3), tonic=0.01,
    noise_floor_V=5e-6, seed=0,
):  # fmt: skip
    """Synthesise four EMG channels from the flexor and extensor drives.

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
    # The gains first, and each muscle's noise from a stream of its own: a record one sample
    # longer (the last time stamp rounded the other way) must not redraw the gains.
    gains = gain_V[0] * np.exp(gain_V[1] * np.random.default_rng([seed, 3]).standard_normal(
        len(MUSCLES)))  # fmt: skip
    # Samples over [t[0], t[-1]], counted so that float noise in t[-1] cannot add or drop one.
    n = int(np.floor((t[-1] - t[0]) * rate_hz + 1e-6)) + 1
    t_emg = t[0] + np.arange(n) / rate_hz
    drives = {
        "flexor": np.interp(t_emg, t, np.asarray(flexor_drive, dtype=float)),
        "extensor": np.interp(t_emg, t, np.asarray(extensor_drive, dtype=float)),
    }
    sos = signal.butter(4, [30.0, 300.0], btype="bandpass", fs=rate_hz, output="sos")
    channels = {}
    for k, (muscle, (group, share)) in enumerate(MUSCLES.items()):
        rng = np.random.default_rng([seed, 3, k])
        carrier = signal.sosfilt(sos, rng.standard_normal(t_emg.size))
        carrier /= carrier.std()
        gain = gains[k]
        excitation = np.clip(share * drives[group], 0.0, 1.0) + tonic
        floor = noise_floor_V * rng.standard_normal(t_emg.size)
        channels[f"emg_{muscle}"] = gain * excitation * carrier + floor
    return t_emg, channels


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
