"""Both papers' EMG pipelines over one recording, as ``armweight emg`` runs them.

:func:`emg_pipelines` runs V's (band-pass, centre, rectify, normalise by each muscle's
maximum, envelope: :func:`~armweight.signals.emg.v_envelopes`) and J's (the linear envelope,
SRE, and its mean over the middle 2/3: :func:`~armweight.signals.emg.linear_envelope`,
:func:`~armweight.signals.emg.j_sre`) on the same raw EMG, with each paper's settings.
"""

from dataclasses import dataclass

import pandas as pd

from armweight.signals._container import Signals
from armweight.signals.emg import j_sre, linear_envelope, v_envelopes

__all__ = ["EMG_SUMMARY_COLUMNS", "EmgPipelines", "emg_pipelines"]

#: Columns of :attr:`EmgPipelines.summary`.
EMG_SUMMARY_COLUMNS = (
    "muscle",
    "max_rectified_V",
    "v_envelope_peak",
    "v_envelope_rms",
    "sre_mean_V",
    "n_samples",
    "n_sre_samples",
)


@dataclass(frozen=True, eq=False)
class EmgPipelines:
    """V's normalised envelope and J's SRE of one recording's EMG.

    Attributes
    ----------
    v_envelope : Signals
        V's normalised envelope per muscle (dimensionless).
    sre : Signals
        J's smooth rectified EMG per muscle [V].
    maxima : dict
        Muscle → the maximum of the rectified EMG over the recording [V] (V's normaliser;
        V takes it over a subject's whole experiment: pass every block to
        :func:`~armweight.signals.emg.v_envelopes` for that).
    summary : pandas.DataFrame
        One row per muscle, :data:`EMG_SUMMARY_COLUMNS`: the maximum, the envelope's peak and
        RMS over the recording, J's mean SRE over the middle 2/3 and the sample counts.
    """

    v_envelope: Signals
    sre: Signals
    maxima: dict
    summary: pd.DataFrame

    def to_frame(self) -> pd.DataFrame:
        """``t`` [s], ``v_env_<muscle>`` and ``sre_<muscle>`` [V], one row per sample."""
        frame = self.v_envelope.to_frame(prefix="v_env_")
        return frame.join(self.sre.to_frame(prefix="sre_", time=None))


def emg_pipelines(emg, *, low_hz=20.0, high_hz=450.0, envelope_hz=10.0, sre_hz=6.0):
    """V's and J's EMG pipelines on one recording.

    Parameters
    ----------
    emg : Signals
        Raw EMG [V], one channel per muscle.
    low_hz, high_hz : float, optional
        The band-pass of both pipelines [Hz] (V: 20–450 Hz, 4th-order Butterworth).
    envelope_hz : float, optional
        V's envelope low-pass [Hz] (10 Hz, 5th order).
    sre_hz : float, optional
        J's linear-envelope low-pass [Hz] (6 Hz, 2nd order: ours, J gives none).

    Returns
    -------
    EmgPipelines

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> raw = Signals(rng.standard_normal((6000, 1)), rate_hz=2000.0, channels=("biceps",))
    >>> result = emg_pipelines(raw)
    >>> list(result.to_frame().columns)
    ['t', 'v_env_biceps', 'sre_biceps']
    >>> int(result.summary.loc[0, "n_sre_samples"])
    4000
    """
    (envelope,), maxima = v_envelopes([emg], low_hz=low_hz, high_hz=high_hz, cutoff_hz=envelope_hz)
    sre = linear_envelope(emg, low_hz=low_hz, high_hz=high_hz, cutoff_hz=sre_hz)
    means = j_sre(emg, low_hz=low_hz, high_hz=high_hz, cutoff_hz=sre_hz)
    data = envelope.data
    summary = pd.DataFrame(
        {
            "muscle": list(emg.channels),
            "max_rectified_V": [maxima[c] for c in emg.channels],
            "v_envelope_peak": data.max(axis=0),
            "v_envelope_rms": (data**2).mean(axis=0) ** 0.5,
            "sre_mean_V": means["sre"].to_numpy(),
            "n_samples": emg.n_samples,
            "n_sre_samples": means["n_samples"].to_numpy(),
        }
    )
    return EmgPipelines(envelope, sre, maxima, summary)
