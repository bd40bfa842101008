"""V's and J's EMG steps written again with scipy alone, as the independent reference of the
tests of ``armweight emg`` (V section 2.3.2; J "EMG signal processing", armweight's stated
6 Hz 2nd-order envelope where J gives none)."""

import numpy as np
from scipy import signal


def v_envelope(x, fs, *, low=20.0, high=450.0, cutoff=10.0):
    """Band-pass (4th order), centre, rectify, divide by the maximum, low-pass (5th order)."""
    band = signal.butter(4, [low, high], btype="bandpass", fs=fs, output="sos")
    rectified = signal.sosfiltfilt(band, x, axis=0)
    rectified = np.abs(rectified - rectified.mean(axis=0))
    peak = rectified.max(axis=0)
    low_pass = signal.butter(5, cutoff, btype="lowpass", fs=fs, output="sos")
    return signal.sosfiltfilt(low_pass, rectified / peak, axis=0), peak


def j_sre(x, fs, *, low=20.0, high=450.0, cutoff=6.0):
    """Band-pass (4th order), rectify, low-pass (2nd order); the mean of the middle 2/3."""
    band = signal.butter(4, [low, high], btype="bandpass", fs=fs, output="sos")
    low_pass = signal.butter(2, cutoff, btype="lowpass", fs=fs, output="sos")
    sre = signal.sosfiltfilt(low_pass, np.abs(signal.sosfiltfilt(band, x, axis=0)), axis=0)
    cut = len(x) // 6
    return sre, sre[cut : len(x) - cut].mean(axis=0)
