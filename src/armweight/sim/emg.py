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

__all__ = ["MUSCLES", "synthesize_emg"]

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
    rng = np.random.default_rng([seed, 3])
    t_emg = np.arange(t[0], t[-1], 1.0 / rate_hz)
    drives = {
        "flexor": np.interp(t_emg, t, np.asarray(flexor_drive, dtype=float)),
        "extensor": np.interp(t_emg, t, np.asarray(extensor_drive, dtype=float)),
    }
    sos = signal.butter(4, [30.0, 300.0], btype="bandpass", fs=rate_hz, output="sos")
    channels = {}
    for muscle, (group, share) in MUSCLES.items():
        carrier = signal.sosfilt(sos, rng.standard_normal(t_emg.size))
        carrier /= carrier.std()
        gain = gain_V[0] * np.exp(gain_V[1] * rng.standard_normal())
        excitation = np.clip(share * drives[group], 0.0, 1.0) + tonic
        floor = noise_floor_V * rng.standard_normal(t_emg.size)
        channels[f"emg_{muscle}"] = gain * excitation * carrier + floor
    return t_emg, channels
