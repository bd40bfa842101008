"""Surface-EMG processing: the pipelines of V section 2.3.2 and of J "EMG signal processing".

**V pipeline** (sagittal pointing, Verdel et al. 2021), one subject's whole experiment at once:

1. :func:`v_rectify` — band-pass 20–450 Hz (4th-order Butterworth, zero-phase), centre (remove
   each channel's mean), full-wave rectify;
2. :func:`experiment_maxima` — each muscle's maximum of the rectified signal over *every* block
   of the subject ("the maximal activity found during the experiment for each subject and each
   muscle");
3. :func:`v_envelope` — divide by that maximum and low-pass at 10 Hz (5th-order Butterworth,
   zero-phase): the normalised envelope (dimensionless, ≤ 1 in practice);
4. :func:`window_activity` — RMS and peak of the envelope per movement (or per static hold,
   V Fig. 10), with the flexor (brachioradialis, biceps) and extensor (triceps long and lateral
   heads) averages; :func:`agonist_burst` — the same in each movement's acceleration phase, with
   the agonist marked (V Fig. 11); :func:`remove_outliers` — the 3-SD rule on peaks, counted.

:func:`v_envelopes` runs steps 1–3 over the blocks of one subject.

**J pipeline** (static poses, Just et al. 2020): :func:`linear_envelope` (band-pass,
rectify, low-pass: the smooth rectified EMG, SRE), :func:`trim_ends` (1/6 of the samples at
each end dropped) and :func:`j_sre` (their composition and the mean per muscle, the input of
J(8)–J(10) in :mod:`armweight.evaluate.effort`).

Choices where the papers are silent are stated in each function and in ``docs/signals.md``.

References
----------
V: Verdel D. et al. (2021) doi:10.1186/s12984-021-00972-8 (section 2.3.2).
J: Just F. et al. (2020) doi:10.1186/s12984-020-00748-6 ("EMG signal processing").
"""

from types import MappingProxyType

import numpy as np
import pandas as pd

from armweight.errors import ArmweightError
from armweight.signals._container import Signals
from armweight.signals._filters import butter_sos, zero_phase
from armweight.signals._windows import resolve_windows, window_indices
from armweight.signals.kinematics import KINEMATICS_COLUMNS

__all__ = [
    "ACTIVITY_COLUMNS",
    "EXTENSORS",
    "FLEXORS",
    "GROUPS",
    "V_BAND_HZ",
    "V_BAND_ORDER",
    "V_ENVELOPE_HZ",
    "V_ENVELOPE_ORDER",
    "agonist_burst",
    "experiment_maxima",
    "j_sre",
    "linear_envelope",
    "remove_outliers",
    "trim_ends",
    "v_envelope",
    "v_envelopes",
    "v_rectify",
    "window_activity",
]

#: Elbow flexors of V (brachioradialis, biceps brachii), agonists of upward movements.
FLEXORS = ("brachioradialis", "biceps")
#: Elbow extensors of V (triceps brachii long and lateral heads), agonists of downward movements.
EXTENSORS = ("triceps_long", "triceps_lateral")
#: Group name → its muscles (read-only).
GROUPS = MappingProxyType({"flexors": FLEXORS, "extensors": EXTENSORS})
#: Value columns of :func:`window_activity`, after the windows' label columns.
ACTIVITY_COLUMNS = ("muscle", "rms", "peak", "n_samples")
#: V section 2.3.2: band-pass corners [Hz] and the Butterworth order per edge.
V_BAND_HZ = (20.0, 450.0)
V_BAND_ORDER = 4
#: V section 2.3.2: the envelope's low-pass cutoff [Hz] and its Butterworth order.
V_ENVELOPE_HZ = 10.0
V_ENVELOPE_ORDER = 5


def _signals(x, what):
    if not isinstance(x, Signals):
        raise ArmweightError(
            f"{what} takes a Signals (data, rate_hz, channels), got {type(x).__name__}; "
            "build one with Signals.from_frame(table, rate_hz=...)"
        )
    return x


# --------------------------------------------------------------------------------------------
# V pipeline
# --------------------------------------------------------------------------------------------


def v_rectify(emg, *, low_hz=V_BAND_HZ[0], high_hz=V_BAND_HZ[1], order=V_BAND_ORDER) -> Signals:
    """Band-pass, centre and full-wave rectify raw EMG (V section 2.3.2, first steps).

    Parameters
    ----------
    emg : Signals
        Raw EMG [V], one channel per muscle.
    low_hz, high_hz : float, optional
        Band-pass corners [Hz] (V: 20 and 450).
    order : int, optional
        Butterworth design order per edge (V: "fourth-order"), applied zero-phase
        (``sosfiltfilt``): −3.01 dB per pass at each corner, −6.02 dB in all.

    Returns
    -------
    Signals
        ``|bp(x) − mean(bp(x))|`` per channel [V], float64.

    Notes
    -----
    The mean is removed after the band-pass, as V lists the steps; the band-pass already has no
    gain at 0 Hz, so centring only removes what its end transients leave. The work is done in
    place on the filter's output: one new array.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> raw = Signals(rng.standard_normal((4000, 1)) + 3.0, rate_hz=2000.0, channels=("biceps",))
    >>> r = v_rectify(raw)
    >>> # offset gone; E|x| = σ √(2/π) with σ² ≈ 430/1000 of the unit variance left in the band
    >>> bool((r.data >= 0).all()), round(float(r.data.mean()), 1)
    (True, 0.5)
    """
    emg = _signals(emg, "v_rectify")
    sos = butter_sos(order, (low_hz, high_hz), rate_hz=emg.rate_hz, btype="bandpass")
    y = zero_phase(emg.data, sos, what=f"{low_hz}–{high_hz} Hz EMG band-pass")
    y -= y.mean(axis=0)
    np.abs(y, out=y)
    return emg.with_data(y)


def experiment_maxima(rectified) -> dict:
    """Each muscle's maximum over the whole experiment of one subject (V section 2.3.2).

    Parameters
    ----------
    rectified : Signals or sequence of Signals
        The rectified EMG (:func:`v_rectify`) of *every* block of one subject; all carry the
        same channels (in any order).

    Returns
    -------
    dict
        Channel → maximum [V], the normaliser of :func:`v_envelope`.

    Raises
    ------
    ArmweightError
        If the blocks do not carry the same channels, or a channel is zero everywhere.

    Notes
    -----
    V normalises "by the maximal activity found during the experiment for each subject and each
    muscle" *before* the envelope: the maximum is that of the rectified signal. The envelope
    filter is linear, so dividing before or after it is the same; only which maximum is taken
    matters.

    Examples
    --------
    >>> import numpy as np
    >>> a = Signals(np.array([[0.1, 2.0], [0.3, 1.0]]), rate_hz=1.0, channels=("b", "t"))
    >>> c = Signals(np.array([[0.2, 0.5], [0.5, 0.4]]), rate_hz=1.0, channels=("b", "t"))
    >>> experiment_maxima([a, c])
    {'b': 0.5, 't': 2.0}
    """
    blocks = [rectified] if isinstance(rectified, Signals) else list(rectified)
    if not blocks:
        raise ArmweightError("experiment_maxima needs at least one block of the subject")
    channels = _signals(blocks[0], "experiment_maxima").channels
    maxima = dict.fromkeys(channels, 0.0)
    for k, block in enumerate(blocks):
        _signals(block, "experiment_maxima")
        if set(block.channels) != set(channels):
            raise ArmweightError(
                f"block {k} has channels {block.channels}, block 0 has {channels}; every block "
                "of a subject must carry the same muscles"
            )
        peaks = block.data.max(axis=0)
        for name, peak in zip(block.channels, peaks, strict=True):
            maxima[name] = max(maxima[name], float(peak))
    flat = [name for name, value in maxima.items() if not value > 0]
    if flat:
        raise ArmweightError(f"channel(s) {flat} are zero in every block: nothing to normalise by")
    return maxima


def v_envelope(rectified, *, maxima, cutoff_hz=V_ENVELOPE_HZ, order=V_ENVELOPE_ORDER) -> Signals:
    """Normalised envelope: divide by the experiment maxima and low-pass (V section 2.3.2).

    Parameters
    ----------
    rectified : Signals
        Rectified EMG of one block (:func:`v_rectify`) [V].
    maxima : dict
        Channel → maximum over the subject's experiment [V] (:func:`experiment_maxima`).
    cutoff_hz : float, optional
        Envelope cutoff [Hz] (V: 10).
    order : int, optional
        Butterworth design order (V: "fifth-order"), applied zero-phase.

    Returns
    -------
    Signals
        The normalised envelope (dimensionless).

    Examples
    --------
    >>> import numpy as np
    >>> r = Signals(np.full((200, 1), 0.5), rate_hz=1000.0, channels=("biceps",))
    >>> env = v_envelope(r, maxima={"biceps": 2.0})
    >>> bool(np.allclose(env.data, 0.25))
    True
    """
    rectified = _signals(rectified, "v_envelope")
    missing = [c for c in rectified.channels if c not in maxima]
    if missing:
        raise ArmweightError(f"no experiment maximum for channel(s) {missing}")
    scale = np.array([float(maxima[c]) for c in rectified.channels])
    if not (np.isfinite(scale) & (scale > 0)).all():
        raise ArmweightError(f"experiment maxima must be finite and > 0, got {dict(maxima)}")
    sos = butter_sos(order, cutoff_hz, rate_hz=rectified.rate_hz, btype="lowpass")
    # The low-pass is linear: filter first, then divide in place (one new array, not two).
    y = zero_phase(rectified.data, sos, what=f"{cutoff_hz} Hz EMG envelope")
    y /= scale
    return rectified.with_data(y)


def v_envelopes(
    blocks, *, low_hz=20.0, high_hz=450.0, band_order=4, cutoff_hz=10.0, envelope_order=5
):  # fmt: skip
    """The V EMG pipeline over the whole experiment of one subject (V section 2.3.2).

    Band-pass, centre, rectify every block (:func:`v_rectify`), take each muscle's maximum over
    all blocks (:func:`experiment_maxima`), then normalise and low-pass (:func:`v_envelope`).

    Parameters
    ----------
    blocks : Signals or sequence of Signals
        Raw EMG [V] of every block of one subject.
    low_hz, high_hz, band_order : optional
        Band-pass corners [Hz] and design order (V: 20, 450, 4).
    cutoff_hz, envelope_order : optional
        Envelope low-pass cutoff [Hz] and design order (V: 10, 5).

    Returns
    -------
    envelopes : list of Signals
        Normalised envelope of each block, in the order given.
    maxima : dict
        Channel → the subject's maximum of the rectified signal [V].

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(1)
    >>> quiet = Signals(0.1 * rng.standard_normal((4000, 1)), rate_hz=2000.0, channels=("biceps",))
    >>> loud = Signals(rng.standard_normal((4000, 1)), rate_hz=2000.0, channels=("biceps",))
    >>> (env_quiet, env_loud), maxima = v_envelopes([quiet, loud])
    >>> bool(env_quiet.data.mean() < 0.2 * env_loud.data.mean())  # one normaliser for both
    True
    """
    blocks = [blocks] if isinstance(blocks, Signals) else list(blocks)
    rectified = [v_rectify(b, low_hz=low_hz, high_hz=high_hz, order=band_order) for b in blocks]
    maxima = experiment_maxima(rectified)
    envelopes = []
    while rectified:  # release each rectified block once its envelope exists
        block = rectified.pop(0)
        envelopes.append(
            v_envelope(block, maxima=maxima, cutoff_hz=cutoff_hz, order=envelope_order)
        )
    return envelopes, maxima


def _group_rows(per_muscle, groups):
    """Rows of the group averages (mean of the member muscles' rms and peak)."""
    rows = []
    for group, members in groups.items():
        part = per_muscle[per_muscle["muscle"].isin(members)]
        if part["muscle"].nunique() != len(members):
            continue
        mean = part.groupby("_window", sort=True)[["rms", "peak"]].mean()
        n = part.groupby("_window", sort=True)["n_samples"].first()
        rows.append(
            pd.DataFrame(
                {
                    "_window": mean.index,
                    "muscle": group,
                    "rms": mean["rms"].to_numpy(),
                    "peak": mean["peak"].to_numpy(),
                    "n_samples": n.to_numpy(),
                }
            )
        )
    return rows


def window_activity(envelopes, windows, *, groups=GROUPS) -> pd.DataFrame:
    """RMS and peak of each channel in each window, and the group averages (V section 2.3.2).

    Parameters
    ----------
    envelopes : Signals
        Normalised envelopes of one block (:func:`v_envelope`).
    windows : pandas.DataFrame or array_like, shape (m, 2)
        Movements or static holds: a table with ``start_s`` and ``end_s`` [s] (both inclusive,
        on the signals' time base ``t0_s + i / rate_hz``) and any label columns, which are
        carried over (e.g. :func:`~armweight.signals.windows_from_labels` of a block's
        ``movement`` or ``pose`` column), or an array of (start, end) times, labelled
        ``window`` 0..m−1.
    groups : mapping, optional
        Group name → its muscles; a group's ``rms`` and ``peak`` are the means of its muscles'
        values (V: "the activity of flexors is computed as the average activity of the
        brachio-radialis and biceps brachii"). Groups whose muscles are not all present are
        skipped.

    Returns
    -------
    pandas.DataFrame
        One row per window × channel, then per window × group: the windows' label columns,
        ``muscle`` (channel or group name), ``rms`` = ``sqrt(mean(e²))`` and ``peak`` =
        ``max(e)`` of the envelope ``e`` in the window (dimensionless), ``n_samples``.

    Notes
    -----
    On the static holds at the end of a block this is V Fig. 10 (RMS per target); on the
    movements it is V's per-movement RMS and peak.

    Examples
    --------
    >>> import numpy as np
    >>> data = np.column_stack([np.full(10, 0.2), np.full(10, 0.4), np.zeros(10), np.zeros(10)])
    >>> env = Signals(data, rate_hz=10.0, channels=FLEXORS + EXTENSORS)
    >>> table = window_activity(env, [(0.0, 0.9)])
    >>> table[table.muscle == "flexors"][["window", "muscle", "rms", "peak", "n_samples"]]
       window   muscle  rms  peak  n_samples
    4       0  flexors  0.3   0.3         10
    """
    envelopes = _signals(envelopes, "window_activity")
    t_end = envelopes.t0_s + (envelopes.n_samples - 1) / envelopes.rate_hz
    # Windows come from the robot's clock: allow them to overshoot the EMG by one of its samples.
    labels, starts, ends = resolve_windows(windows, t_start=envelopes.t0_s, t_end=t_end,
                                           tolerance_s=1.0 / envelopes.rate_hz)  # fmt: skip
    i0, i1 = window_indices(starts, ends, t0_s=envelopes.t0_s, rate_hz=envelopes.rate_hz)
    n_ch = len(envelopes.channels)
    rms = np.empty((len(i0), n_ch))
    peak = np.empty((len(i0), n_ch))
    for k, (a, b) in enumerate(zip(i0, i1, strict=True)):
        if b <= a:
            raise ArmweightError(
                f"window {k} [{starts[k]}, {ends[k]}] s holds no sample at "
                f"{envelopes.rate_hz} Hz; give longer windows"
            )
        segment = envelopes.data[a:b]
        rms[k] = np.sqrt(np.einsum("ij,ij->j", segment, segment) / (b - a))
        peak[k] = segment.max(axis=0)
    per_muscle = pd.DataFrame(
        {
            "_window": np.repeat(np.arange(len(i0)), n_ch),
            "muscle": np.tile(np.array(envelopes.channels, dtype=object), len(i0)),
            "rms": rms.ravel(),
            "peak": peak.ravel(),
            "n_samples": np.repeat(i1 - i0, n_ch),
        }
    )
    table = pd.concat([per_muscle, *_group_rows(per_muscle, groups)], ignore_index=True)
    table = table.join(labels, on="_window").drop(columns="_window")
    return table[[*labels.columns, *ACTIVITY_COLUMNS]]


def agonist_burst(envelopes, kinematics, *, groups=GROUPS) -> pd.DataFrame:
    """Activity in each movement's acceleration phase, agonist marked (V Fig. 11).

    Parameters
    ----------
    envelopes : Signals
        Normalised envelopes of one block (:func:`v_envelope`).
    kinematics : pandas.DataFrame
        Per-movement kinematics on the same clock
        (:func:`~armweight.signals.movement_kinematics`): ``direction`` (``"up"``/``"down"``),
        ``onset_s`` and ``peak_velocity_time_s`` [s], plus label columns. Movements without an
        onset (NaN) are skipped.
    groups : mapping, optional
        Must name ``"flexors"`` and ``"extensors"``.

    Returns
    -------
    pandas.DataFrame
        :func:`window_activity` over ``[onset_s, peak_velocity_time_s]`` (the acceleration phase:
        from the onset to the peak velocity), with the kinematics' label columns, ``direction``
        and ``role``: ``"agonist"`` for the flexors and their muscles in upward movements and for
        the extensors and theirs in downward ones, ``"antagonist"`` otherwise. V Fig. 11 is the
        ``peak`` of the agonist group rows.

    Examples
    --------
    >>> import numpy as np
    >>> import pandas as pd
    >>> t = np.arange(0.0, 1.0, 0.01)
    >>> flex = np.where((t > 0.2) & (t < 0.4), 0.8, 0.1)
    >>> data = np.column_stack([flex, flex, np.full(100, 0.1), np.full(100, 0.1)])
    >>> env = Signals(data, rate_hz=100.0, channels=FLEXORS + EXTENSORS)
    >>> kin = pd.DataFrame({"movement": [0], "direction": ["up"], "onset_s": [0.15],
    ...                     "peak_velocity_time_s": [0.5]})
    >>> burst = agonist_burst(env, kin)
    >>> burst[burst.role == "agonist"][["movement", "muscle", "peak"]].tail(1)
       movement   muscle  peak
    4         0  flexors   0.8
    """
    for column in ("direction", "onset_s", "peak_velocity_time_s"):
        if column not in kinematics:
            raise ArmweightError(
                f"agonist_burst needs a '{column}' column: pass the table of movement_kinematics"
            )
    if "flexors" not in groups or "extensors" not in groups:
        raise ArmweightError("agonist_burst needs groups named 'flexors' and 'extensors'")
    kin = kinematics[np.isfinite(kinematics["onset_s"].to_numpy(dtype=float))]
    kin = kin.reset_index(drop=True)
    label_columns = [c for c in kin.columns if c not in KINEMATICS_COLUMNS] + ["direction"]
    windows = kin[label_columns].assign(
        start_s=kin["onset_s"].to_numpy(float), end_s=kin["peak_velocity_time_s"].to_numpy(float)
    )
    table = window_activity(envelopes, windows, groups=groups)
    agonist_group = np.where(table["direction"].to_numpy() == "up", "flexors", "extensors")
    members = {g: {g, *m} for g, m in groups.items()}
    is_agonist = np.array(
        [muscle in members[g] for muscle, g in zip(table["muscle"], agonist_group, strict=True)]
    )
    table.insert(len(label_columns), "role", np.where(is_agonist, "agonist", "antagonist"))
    return table


def remove_outliers(table, *, column="peak", by=("muscle",), n_sd=3.0):
    """Drop the rows more than ``n_sd`` standard deviations from their group's mean (V 2.3.2).

    Parameters
    ----------
    table : pandas.DataFrame
        E.g. :func:`window_activity` or :func:`agonist_burst` of all the movements of a subject.
    column : str, optional
        The value tested (V: the peak activation).
    by : sequence of str, optional
        Columns whose combinations are tested separately (the mean and SD are per group), e.g.
        ``("muscle",)`` or ``("law", "direction", "muscle")``.
    n_sd : float, optional
        Threshold in standard deviations (V: 3).

    Returns
    -------
    kept : pandas.DataFrame
        The rows with ``|x − mean| ≤ n_sd · SD`` (or a group with fewer than 3 rows or zero SD,
        kept whole), in their order, index kept.
    n_removed : int
        How many rows were removed.

    Notes
    -----
    One pass, sample SD (``ddof=1``), mean and SD including the candidate outliers; V does not
    say more. NaN values are kept (they are not outliers, just missing).

    Examples
    --------
    >>> import pandas as pd
    >>> peaks = pd.DataFrame({"muscle": "biceps", "peak": [1.0] * 10 + [1.1] * 10 + [9.0]})
    >>> kept, n_removed = remove_outliers(peaks)
    >>> len(kept), n_removed
    (20, 1)
    """
    if column not in table:
        raise ArmweightError(f"no '{column}' column to test for outliers")
    by = [by] if isinstance(by, str) else list(by)
    missing = [c for c in by if c not in table]
    if missing:
        raise ArmweightError(f"no column(s) {missing} to group the outlier test by")
    if not n_sd > 0:
        raise ArmweightError(f"the outlier threshold is > 0 standard deviations, got {n_sd}")
    values = table[column].astype(float)
    if by:
        grouped = values.groupby([table[c] for c in by], sort=False)
        mean, sd, count = (
            grouped.transform("mean"),
            grouped.transform("std"),
            grouped.transform("count"),
        )
    else:
        mean, sd, count = values.mean(), values.std(), values.count()
    outlier = ((values - mean).abs() > n_sd * sd) & (sd > 0) & (count >= 3)
    return table[~outlier.to_numpy()], int(outlier.sum())


# --------------------------------------------------------------------------------------------
# J pipeline
# --------------------------------------------------------------------------------------------


def trim_ends(x, *, fraction=1 / 6) -> Signals:
    """Drop ``floor(n · fraction)`` samples at each end (J: 1/6 of a 15-s recording each end).

    Parameters
    ----------
    x : Signals
        A recording.
    fraction : float, optional
        Fraction of the samples removed at *each* end, in [0, 0.5).

    Returns
    -------
    Signals
        The middle samples (a view), with ``t0_s`` moved to the first kept sample.

    Examples
    --------
    >>> import numpy as np
    >>> s = trim_ends(Signals(np.arange(15.0), rate_hz=1.0, channels=("biceps",)))
    >>> s.n_samples, s.t0_s, float(s.data[0, 0])
    (11, 2.0, 2.0)
    >>> trim_ends(Signals(np.arange(22500.0), rate_hz=1500.0, channels=("b",))).duration_s
    10.0
    """
    x = _signals(x, "trim_ends")
    if not 0 <= fraction < 0.5:
        raise ArmweightError(f"the trimmed fraction per end is in [0, 0.5), got {fraction}")
    cut = int(np.floor(x.n_samples * fraction))
    return x.slice(cut, x.n_samples - cut)


def linear_envelope(
    x, *, low_hz=20.0, high_hz=450.0, band_order=4, cutoff_hz=6.0, order=2
) -> Signals:  # fmt: skip
    """Linear envelope (smooth rectified EMG, SRE): band-pass, rectify, low-pass (J).

    Parameters
    ----------
    x : Signals
        Raw EMG [V].
    low_hz, high_hz, band_order : optional
        Band-pass corners [Hz] and design order; ``None`` for ``low_hz`` skips the band-pass
        (for EMG already band-passed by the amplifier).
    cutoff_hz, order : optional
        Low-pass cutoff [Hz] and design order of the envelope.

    Returns
    -------
    Signals
        The SRE [V].

    Notes
    -----
    J computes "the smooth rectified EMG (SRE) using linear envelopes" without giving the
    filters. The defaults are a common surface-EMG choice, stated as ours: a 20–450 Hz
    4th-order band-pass (valid at J's 1500 Hz), full-wave rectification, a 6 Hz 2nd-order
    low-pass, all Butterworth and zero-phase (so the low-pass is −6.02 dB at 6 Hz).

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(2)
    >>> raw = Signals(rng.standard_normal((15000, 1)), rate_hz=1500.0, channels=("biceps",))
    >>> env = linear_envelope(raw)
    >>> # E|x| = σ √(2/π), σ² ≈ 430/750 of the unit variance left in the 20–450 Hz band
    >>> round(float(np.median(env.data)), 1)
    0.6
    """
    x = _signals(x, "linear_envelope")
    if low_hz is None:
        y = np.abs(x.data)
    else:
        sos = butter_sos(band_order, (low_hz, high_hz), rate_hz=x.rate_hz, btype="bandpass")
        y = zero_phase(x.data, sos, what=f"{low_hz}–{high_hz} Hz EMG band-pass")
        np.abs(y, out=y)
    sos = butter_sos(order, cutoff_hz, rate_hz=x.rate_hz, btype="lowpass")
    return x.with_data(zero_phase(y, sos, what=f"{cutoff_hz} Hz linear envelope"))


def j_sre(x, *, fraction=1 / 6, **envelope) -> pd.DataFrame:
    """Mean SRE per muscle of one static recording (J "Primary outcomes").

    Parameters
    ----------
    x : Signals
        Raw EMG [V] of one pose and condition (J: about 15 s).
    fraction : float, optional
        Fraction of the samples dropped at each end (J: 1/6, keeping the middle 10 s).
    **envelope
        Options of :func:`linear_envelope`.

    Returns
    -------
    pandas.DataFrame
        ``muscle``, ``sre`` (the mean of the SRE over the kept samples [V]), ``n_samples`` (kept):
        add ``subject``, ``pose`` and ``condition`` columns and concatenate to build the input of
        :func:`armweight.evaluate.effort.effort_index`.

    Notes
    -----
    The envelope is computed over the whole recording, then trimmed: the kept samples are J's,
    and the filters' end transients fall in the dropped sixths instead of the kept 10 s.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(3)
    >>> raw = Signals(rng.standard_normal((22500, 2)) * [1.0, 2.0], rate_hz=1500.0,
    ...               channels=("biceps", "triceps_lateral"))
    >>> j_sre(raw).round(1)
                muscle  sre  n_samples
    0           biceps  0.6      15000
    1  triceps_lateral  1.2      15000
    """
    sre = trim_ends(linear_envelope(x, **envelope), fraction=fraction)
    return pd.DataFrame(
        {
            "muscle": list(sre.channels),
            "sre": sre.data.mean(axis=0),
            "n_samples": sre.n_samples,
        }
    )
