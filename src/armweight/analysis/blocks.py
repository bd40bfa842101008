"""Pointing blocks of one subject: tracking, kinematics and EMG (V section 2.3, Figs 3, 7–11)."""

import numpy as np
import pandas as pd

from armweight.analysis._common import concat_tables
from armweight.errors import ArmweightError

__all__ = ["analyze_blocks"]


def _block_law(recording) -> str:
    d = recording.data
    if "law" in d:
        return str(d["law"].iloc[0])
    protocol = recording.meta.protocol
    return str(protocol.law if protocol and protocol.law else "unknown")


def _emg_signals(emg, block):
    from armweight.signals import Signals

    rate = (block.meta.protocol and block.meta.protocol.emg_rate_hz) or emg.meta.sample_rate_hz
    if rate is None:
        t = emg.t
        rate = 1.0 / float(np.median(np.diff(t)))
    return Signals.from_frame(emg.data, rate_hz=float(rate))


def _traces(kinematics, t, q, *, subject, law, block, per_direction, points):
    """Time-normalised angle of the first movements of each direction: τ = (t − onset) / T."""
    rows = []
    tau = np.linspace(-0.25, 1.5, points)
    for direction in ("up", "down"):
        chosen = kinematics[
            (kinematics["direction"] == direction) & kinematics["duration_s"].notna()
        ].head(per_direction)
        for row in chosen.itertuples(index=False):
            times = row.onset_s + tau * row.duration_s
            inside = (times >= t[0]) & (times <= t[-1])
            rows.append(
                pd.DataFrame(
                    {
                        "subject": subject,
                        "law": law,
                        "block": block,
                        "movement": row.movement,
                        "direction": direction,
                        "time_norm": tau[inside],
                        "q_rad": np.interp(times[inside], t, q),
                    }
                )
            )
    return rows


def analyze_blocks(
    blocks, *, emg=None, samples_every_s=0.02, traces_per_direction=2, trace_points=71
) -> dict:
    """Tracking, kinematics and EMG of the pointing blocks of *one* subject (V section 2.3).

    Parameters
    ----------
    blocks : sequence of Recording
        Every block of one subject (V: one per law), as ``armweight simulate block`` writes
        them: ``t, q, F, F_target, movement, pose`` (and ``law``, ``law_mode``).
    emg : sequence of (Recording or None), optional
        Each block's EMG companion (``t``, ``emg_<muscle>`` [V]); V normalises each muscle by
        its maximum over the subject's *whole* experiment, so the blocks are processed together
        (:func:`armweight.signals.v_envelopes`). Blocks without EMG are left out of the EMG
        tables.
    samples_every_s : float, optional
        Spacing of the samples kept in ``tracking_samples`` [s].
    traces_per_direction : int, optional
        Upward and downward movements per block kept in ``traces``.
    trace_points : int, optional
        Points per trace, normalised time τ = (t − onset) / duration from −0.25 to 1.5.

    Returns
    -------
    dict
        ``tracking`` (dynamic MAE per block [N], V Fig. 8), ``static`` (MAE per target hold [N]
        and [N·m], V Fig. 7), ``tracking_samples`` (q [rad], theoretical force F̂ [N] and the
        signed error F − F̂ [N] of movement samples, V Fig. 3), ``movements`` (V Table 5,
        :func:`armweight.signals.movement_kinematics`), ``traces`` (V Fig. 9) and, with EMG,
        ``emg_static`` (RMS of the normalised envelope per target hold, V Fig. 10) and
        ``emg_dynamic`` (activity of the acceleration phase, agonist marked, V Fig. 11; 3-SD
        outliers of the peak removed per law, direction and muscle). The number of outliers
        removed is in ``n_emg_outliers``.
    """
    from armweight.evaluate.tracking import TARGET_NAMES, tracking_errors
    from armweight.signals import (
        agonist_burst,
        movement_kinematics,
        remove_outliers,
        v_envelopes,
        window_activity,
        windows_from_labels,
    )

    blocks = list(blocks)
    emg = list(emg) if emg is not None else [None] * len(blocks)
    subjects = {b.meta.subject for b in blocks}
    if len(subjects) != 1:
        raise ArmweightError(f"analyze_blocks takes the blocks of one subject, got {subjects}")
    subject = subjects.pop()
    out = {
        k: []
        for k in (
            "tracking",
            "static",
            "tracking_samples",
            "movements",
            "traces",
            "emg_static",
            "emg_dynamic",
        )
    }
    kinematics = []
    for block in blocks:
        law, name, d = _block_law(block), block.name, block.data
        errors = tracking_errors(block, participant=subject, law=law)
        errors = errors.rename(columns={"participant": "subject"}).assign(block=name)
        out["tracking"].append(errors[errors["condition"] == "dynamic"])
        out["static"].append(errors[errors["condition"] == "static"])
        normal = d["law_mode"].to_numpy() == 0 if "law_mode" in d else np.ones(len(d), bool)
        moving = np.flatnonzero((d["movement"].to_numpy() >= 0) & normal)
        rate = block.meta.sample_rate_hz or 1.0 / float(np.median(np.diff(block.t)))
        moving = moving[:: max(1, round(samples_every_s * rate))]
        F_hat = d["F_target"].to_numpy(float)[moving]
        out["tracking_samples"].append(
            pd.DataFrame(
                {
                    "subject": subject,
                    "law": law,
                    "block": name,
                    "q_rad": block.q[moving],
                    "F_theory_N": F_hat,
                    "error_N": block.F[moving] - F_hat,
                }
            )
        )
        windows = windows_from_labels(block.t, d["movement"].to_numpy(), name="movement")
        kin = movement_kinematics(block.t, block.q, windows=windows)
        kinematics.append(kin)
        out["movements"].append(kin.assign(subject=subject, law=law, block=name))
        out["traces"] += _traces(
            kin,
            block.t,
            block.q,
            subject=subject,
            law=law,
            block=name,
            per_direction=traces_per_direction,
            points=trace_points,
        )
    with_emg = [k for k, e in enumerate(emg) if e is not None]
    n_outliers = 0
    if with_emg:
        signals = [_emg_signals(emg[k], blocks[k]) for k in with_emg]
        envelopes, _ = v_envelopes(signals)
        dynamic = []
        for k, envelope in zip(with_emg, envelopes, strict=True):
            block = blocks[k]
            law, name = _block_law(block), block.name
            holds = windows_from_labels(block.t, block.data["pose"].to_numpy(), name="pose")
            if len(holds):
                static = window_activity(envelope, holds)
                static["target"] = static["pose"].map(TARGET_NAMES)
                out["emg_static"].append(static.assign(subject=subject, law=law, block=name))
            burst = agonist_burst(envelope, kinematics[k])
            dynamic.append(burst.assign(subject=subject, law=law, block=name))
        if dynamic:
            burst = pd.concat(dynamic, ignore_index=True)
            kept, n_outliers = remove_outliers(burst, by=("law", "direction", "muscle"))
            out["emg_dynamic"].append(kept)
    tables = {name: concat_tables(frames, name) for name, frames in out.items() if frames}
    tables["n_emg_outliers"] = n_outliers
    return tables
