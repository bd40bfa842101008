"""From recordings to the tidy tables behind both papers' figures (``armweight analyze``).

Each kind of recording, recognised from its sidecar's ``protocol``, has one function:

=================  ====================================  =========================================
protocol           function                              tables
=================  ====================================  =========================================
``calibration``    :func:`analyze_calibration`           ``identification``, ``calibration_holds``,
                                                         ``calibration_fits`` (V Tables 3–4, Fig. 6)
``block``          :func:`analyze_blocks` (one subject)  ``tracking``, ``static``,
                                                         ``tracking_samples`` (V Figs 3, 7, 8),
                                                         ``movements``, ``traces`` (V Table 5,
                                                         Fig. 9), ``emg_static``, ``emg_dynamic``
                                                         (V Figs 10–11)
``arm-calibration``:func:`analyze_arm_calibration`       ``sensitivity`` (J's sensitivity analysis)
``efficacy``       :func:`analyze_efficacy`              ``holding_torques``, ``mei`` (J Figs 4–5)
``workspace``      :func:`analyze_workspace`             ``workspace``, ``workspace_outlines``
                                                         (J Table 4, Fig. 7)
=================  ====================================  =========================================

:func:`statistics_tables` adds ``stats_tracking`` (V: repeated-measures ANOVA across laws and
Bonferroni-corrected *paired* post-hoc tests) and ``stats_mei`` (J(11): mixed-model
likelihood-ratio tests and Dunnett contrasts against a reference method) when there are enough
subjects. :func:`analyze_recordings` runs all of it over a list of files and
:func:`write_analysis` writes the tables (CSV) and ``analysis.json`` (provenance, notes),
each file atomically. The column vocabulary of every table is :data:`TABLE_COLUMNS`, documented
in ``docs/formats.md`` ("Analysis tables"). Units are SI and angles radians.
"""

import dataclasses
import json
from datetime import UTC, datetime
from pathlib import Path
from types import MappingProxyType

import numpy as np
import pandas as pd

from armweight.errors import ArmweightError
from armweight.signals.kinematics import KINEMATICS_COLUMNS

__all__ = [
    "KINDS",
    "TABLE_COLUMNS",
    "Analysis",
    "analyze_arm_calibration",
    "analyze_blocks",
    "analyze_calibration",
    "analyze_efficacy",
    "analyze_recordings",
    "analyze_workspace",
    "companion_path",
    "load_recording",
    "output_paths",
    "recording_kind",
    "statistics_tables",
    "write_analysis",
]

#: The protocols ``armweight analyze`` knows (the sidecar's ``protocol``).
KINDS = ("calibration", "block", "arm-calibration", "efficacy", "workspace")

# The columns movement_kinematics returns, after the label columns.
_KINEMATICS = KINEMATICS_COLUMNS
_TAU_H = (
    "tau_h_adduction",
    "tau_h_elevation",
    "tau_h_internal_rotation",
    "tau_h_elbow_flexion",
    "tau_h_pronation",
)
_STATS_TRACKING = (
    "condition",
    "test",
    "dv",
    "Source",
    "Contrast",
    "A",
    "B",
    "n",
    "SS",
    "SS_error",
    "ddof1",
    "ddof2",
    "MS",
    "F",
    "p_val",
    "eps",
    "p_GG",
    "np2",
    "ng2",
    "mean_diff",
    "SE",
    "T",
    "dof",
    "p_adj",
    "p_adjust",
    "CI95_low",
    "CI95_high",
    "cohen_dz",
)
_STATS_MEI = (
    "test",
    "Source",
    "Contrast",
    "A",
    "B",
    "chi2",
    "estimate",
    "SE",
    "T",
    "dof",
    "p_val",
    "p_adj",
    "p_holm",
    "CI95_low",
    "CI95_high",
    "t_crit",
    "llf_full",
    "llf_reduced",
)

#: Table name → its columns, in order (``docs/formats.md``, "Analysis tables").
TABLE_COLUMNS = MappingProxyType(
    {
        "identification": (
            "subject",
            "model",
            "m_eq_kg",
            "m_eq_ci95_low_kg",
            "m_eq_ci95_high_kg",
            "phi_rad",
            "phi_ci95_low_rad",
            "phi_ci95_high_rad",
            "mae_N",
            "n_poses",
            "recording",
        ),
        "calibration_holds": ("subject", "hold", "q_rad", "F_N"),
        "calibration_fits": ("subject", "model", "q_rad", "F_N"),
        "tracking": ("subject", "law", "block", "mae_N", "n_samples"),
        "static": ("subject", "law", "block", "target", "mae_N", "mae_Nm", "n_samples"),
        "tracking_samples": ("subject", "law", "block", "q_rad", "F_theory_N", "error_N"),
        "movements": ("subject", "law", "block", "movement", *_KINEMATICS),
        "traces": ("subject", "law", "block", "movement", "direction", "time_norm", "q_rad"),
        "emg_static": ("subject", "law", "block", "target", "muscle", "rms", "peak"),
        "emg_dynamic": (
            "subject",
            "law",
            "block",
            "movement",
            "direction",
            "role",
            "muscle",
            "rms",
            "peak",
        ),
        "sensitivity": (
            "subject",
            "method",
            "poses",
            "singular",
            "f_upper_arm_N",
            "f_forearm_N",
            "temporal_sd_upper_arm_N",
            "temporal_sd_forearm_N",
            "within_delta",
            "distance_to_mean_N",
            "best",
        ),
        "holding_torques": ("subject", "pose", "condition", *_TAU_H, "tau_h_norm_Nm"),
        "mei": ("subject", "pose", "method", "mei", "n_muscles", "sum_weights"),
        "workspace": (
            "subject",
            "height",
            "condition",
            "n_points",
            "area_m2",
            "percent_of_reference",
        ),
        "workspace_outlines": ("subject", "height", "condition", "vertex", "x_m", "y_m"),
        "stats_tracking": _STATS_TRACKING,
        "stats_mei": _STATS_MEI,
    }
)

# Required columns per protocol, checked when the recording is read.
_REQUIRED = {
    "calibration": ("t", "q", "F"),
    "block": ("t", "q", "F", "F_target", "movement", "pose"),
    "arm-calibration": ("t", "pose"),
    "efficacy": ("t", "pose", "condition", "t_condition", *_TAU_H),
    "workspace": ("t", "x", "y"),
}


def _frame(rows, name) -> pd.DataFrame:
    """A table with the fixed columns of ``name`` (missing ones NaN), from records or a frame."""
    columns = list(TABLE_COLUMNS[name])
    if isinstance(rows, pd.DataFrame):
        rows = rows.to_dict("records")
    return pd.DataFrame(list(rows), columns=columns)


def _concat(frames, name) -> pd.DataFrame:
    records = [r for f in frames if f is not None for r in f.to_dict("records")]
    return _frame(records, name)


# --------------------------------------------------------------------------------------------
# reading
# --------------------------------------------------------------------------------------------


def recording_kind(recording) -> str:
    """The protocol of a recording, from its sidecar's ``protocol``.

    Parameters
    ----------
    recording : Recording

    Returns
    -------
    str
        One of :data:`KINDS`.

    Raises
    ------
    ArmweightError
        No ``protocol`` in the sidecar, or one that ``armweight analyze`` does not know.

    Examples
    --------
    >>> import pandas as pd
    >>> from armweight.io import Recording, RecordingMeta
    >>> rec = Recording(pd.DataFrame({"t": [0.0, 1.0]}),
    ...                 RecordingMeta(extra={"protocol": "workspace"}))
    >>> recording_kind(rec)
    'workspace'
    """
    protocol = recording.meta.extra.get("protocol")
    known = ", ".join(KINDS)
    if protocol is None:
        raise ArmweightError(
            f"{recording.name}: the sidecar names no 'protocol'; add one of {known}"
        )
    if protocol not in KINDS:
        raise ArmweightError(
            f"{recording.name}: unknown protocol {protocol!r}; armweight analyze reads {known}"
        )
    return str(protocol)


def companion_path(path, recording) -> Path:
    """The EMG companion of a block or efficacy recording.

    The sidecar's ``emg_file`` (relative to the recording's folder), else
    ``<stem>_emg<suffix>`` beside the recording, as ``armweight simulate block`` writes it.
    """
    path = Path(path)
    name = recording.meta.extra.get("emg_file")
    return path.with_name(str(name)) if name else path.with_name(f"{path.stem}_emg{path.suffix}")


def load_recording(path):
    """Read a recording for analysis: ``(recording, kind, emg)``.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    recording : Recording
    kind : str
        Its protocol (:func:`recording_kind`).
    emg : Recording or None
        The EMG companion of a block or an efficacy recording (:func:`companion_path`), or
        None when there is none (a block's EMG tables are then skipped; an efficacy recording
        needs one).

    Raises
    ------
    ArmweightError
        An unreadable file, an unknown protocol, a missing column, no ``subject`` in the
        sidecar, or an EMG companion that is named but absent.
    """
    from armweight.io import read_recording

    path = Path(path)
    recording = read_recording(path, required=("t",))
    kind = recording_kind(recording)
    missing = [c for c in _REQUIRED[kind] if c not in recording.data]
    if missing:
        raise ArmweightError(
            f"{recording.name}: a '{kind}' recording needs the column(s) {missing}; "
            "see docs/formats.md"
        )
    if not recording.meta.subject:
        raise ArmweightError(
            f'{recording.name}: the sidecar names no \'subject\'; add one, e.g. "subject": "P01"'
        )
    emg = None
    if kind in ("block", "efficacy"):
        companion = companion_path(path, recording)
        named = "emg_file" in recording.meta.extra
        if companion.exists():
            emg = read_recording(companion, required=("t",))
        elif named or kind == "efficacy":
            raise ArmweightError(
                f"{recording.name}: its EMG companion {companion.name} does not exist; "
                "give it beside the recording (sidecar 'emg_file')"
            )
    return recording, kind, emg


# --------------------------------------------------------------------------------------------
# one function per kind
# --------------------------------------------------------------------------------------------


def analyze_calibration(recording, *, grid_points=101) -> dict:
    """Identification with and without joint misalignment, V(10)–V(11), V Tables 3–4 and Fig. 6.

    Parameters
    ----------
    recording : Recording
        A sagittal calibration (``t, q, F``, optionally ``pose``).
    grid_points : int, optional
        Angles of the fitted curves, spread over the holds' range.

    Returns
    -------
    dict
        ``identification`` (one row per model, ``jm`` and ``no_jm``: m_eq [kg], φ_h [rad], their
        95 % CIs, MAE V(11) [N]), ``calibration_holds`` (hold means: q [rad], F [N]) and
        ``calibration_fits`` (both models' force V(7) [N] on the grid of q [rad]).
    """
    from armweight.identify import identify_sagittal

    subject = recording.meta.subject
    ident = identify_sagittal(recording)
    rows = []
    for label, fit in (("jm", ident.jm), ("no_jm", ident.nojm)):
        phi_ci = fit.ci95.get("phi_c0", (np.nan, np.nan)) if fit.model == "jm" else (0.0, 0.0)
        rows.append(
            {
                "subject": subject,
                "model": label,
                "m_eq_kg": fit.m_eq_kg,
                "m_eq_ci95_low_kg": fit.ci95["m_eq_kg"][0],
                "m_eq_ci95_high_kg": fit.ci95["m_eq_kg"][1],
                "phi_rad": fit.phi_rad,
                "phi_ci95_low_rad": phi_ci[0],
                "phi_ci95_high_rad": phi_ci[1],
                "mae_N": fit.mae_N,
                "n_poses": fit.n_poses,
                "recording": recording.name,
            }
        )
    poses = ident.jm.poses
    holds = pd.DataFrame(
        {
            "subject": subject,
            "hold": poses["hold"].to_numpy(),
            "q_rad": poses["q_mean_rad"].to_numpy(),
            "F_N": poses["F_mean_N"].to_numpy(),
        }
    )
    q = np.linspace(poses["q_mean_rad"].min(), poses["q_mean_rad"].max(), int(grid_points))
    fits = [
        pd.DataFrame({"subject": subject, "model": label, "q_rad": q, "F_N": fit.predict(q)})
        for label, fit in (("jm", ident.jm), ("no_jm", ident.nojm))
    ]
    return {
        "identification": _frame(rows, "identification"),
        "calibration_holds": _frame(holds, "calibration_holds"),
        "calibration_fits": _concat(fits, "calibration_fits"),
    }


def _block_law(recording) -> str:
    d = recording.data
    if "law" in d:
        return str(d["law"].iloc[0])
    return str(recording.meta.extra.get("law", "unknown"))


def _emg_signals(emg, block):
    from armweight.signals import Signals

    rate = block.meta.extra.get("emg_rate_hz") or emg.meta.sample_rate_hz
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
    tables = {name: _concat(frames, name) for name, frames in out.items() if frames}
    tables["n_emg_outliers"] = n_outliers
    return tables


def analyze_arm_calibration(recording, robot=None) -> dict:
    """J's sensitivity analysis of a multi-DoF calibration (Equilibrium per pose, Full per pair).

    Parameters
    ----------
    recording : Recording
        ``armweight simulate arm-calibration`` or a robot's log with labelled holds.
    robot : ArmRobot, optional
        Default the shipped ARMin-like robot.

    Returns
    -------
    dict
        ``sensitivity``: :func:`armweight.arm.sensitivity_analysis`'s estimates (support forces
        [N] per pose or pose pair, their temporal SD, within J's δ_f, the best one) with the
        subject.
    """
    from armweight.arm import ArmRobot, sensitivity_analysis

    result = sensitivity_analysis(recording, robot if robot is not None else ArmRobot())
    table = result.estimates.assign(subject=recording.meta.subject)
    return {"sensitivity": _frame(table, "sensitivity")}


def analyze_efficacy(recording, emg, *, subject=None) -> dict:
    """Residual holding torques and the MEI of J's efficacy comparison (J Figs 4–5).

    Parameters
    ----------
    recording : Recording
        An efficacy recording (:func:`armweight.sim.arm_protocols.simulate_efficacy`): ``pose``
        and ``condition`` codes, whose names the sidecar lists under ``poses`` and
        ``conditions`` (``passive``, ``active``, then the methods), and the human torques
        ``tau_h_*`` [N·m].
    emg : Recording
        Its EMG (:func:`armweight.sim.arm_protocols.efficacy_emg`): ``t``, ``pose``,
        ``condition``, ``emg_<muscle>`` [V], covering each condition.
    subject : str, optional
        Default the sidecar's.

    Returns
    -------
    dict
        ``holding_torques`` (mean human joint torques per pose and condition [N·m], the middle
        2/3 of each condition, and the norm of the shoulder and elbow components) and ``mei``
        (J(8)–J(10) from the mean SRE of the middle 2/3 of each condition's EMG, negative J(10)
        weights set to zero).
    """
    from armweight.evaluate.effort import effort_index
    from armweight.signals import Signals, j_sre
    from armweight.sim.arm_protocols import holding_torques

    subject = subject if subject is not None else recording.meta.subject
    meta = recording.meta.extra
    for key in ("poses", "conditions"):
        if key not in meta:
            raise ArmweightError(f"{recording.name}: the sidecar lacks '{key}' (code → name)")
    torques = holding_torques(recording).assign(subject=subject)
    for column in ("pose", "condition"):
        if column not in emg.data:
            raise ArmweightError(f"{emg.name}: efficacy EMG needs a '{column}' column")
    channels = emg.emg_channels
    if not channels:
        raise ArmweightError(f"{emg.name}: no emg_<muscle> columns")
    rate = emg.meta.sample_rate_hz or 1.0 / float(np.median(np.diff(emg.t)))
    rows = []
    held = emg.data[(emg.data["condition"] >= 0) & (emg.data["pose"] >= 0)]
    for (pose, condition), group in held.groupby(["pose", "condition"], sort=True):
        x = Signals(
            group[channels].to_numpy(),
            rate_hz=rate,
            channels=tuple(c.removeprefix("emg_") for c in channels),
        )
        sre = j_sre(x)
        sre["subject"], sre["pose"] = subject, meta["poses"][int(pose)]
        sre["condition"] = meta["conditions"][int(condition)]
        rows.append(sre)
    if not rows:
        raise ArmweightError(f"{emg.name}: no EMG inside a condition")
    mei = effort_index(pd.concat(rows, ignore_index=True), negative_weights="zero")
    return {"holding_torques": _frame(torques, "holding_torques"), "mei": _frame(mei, "mei")}


def analyze_workspace(recordings, *, reference=None, shrink=0.5) -> dict:
    """Areas and outlines of horizontal hand paths (J "Workspace analysis", Table 4, Fig. 7).

    Parameters
    ----------
    recordings : sequence of Recording
        Hand paths: ``t``, ``x``, ``y`` [m]; the sidecar gives ``subject``, ``height`` (the
        table level) and ``condition`` (e.g. ``haptic_table``, ``transparent``,
        ``equilibrium``). Several recordings of one subject, height and condition are one path.
    reference : str, optional
        Condition the areas are a percent of (default J's haptic table). A subject and height
        without it get NaN percentages and a note.
    shrink : float, optional
        MATLAB ``boundary`` shrink factor.

    Returns
    -------
    dict
        ``workspace`` (``n_points``, ``area_m2``, ``percent_of_reference``), ``workspace_outlines``
        (the boundary's vertices ``x_m``, ``y_m`` [m]) and ``notes`` (list of str).
    """
    from armweight.evaluate.workspace import (
        REFERENCE_CONDITION,
        workspace_area,
        workspace_boundary,
        workspace_table,
    )

    reference = reference or REFERENCE_CONDITION
    paths = []
    for rec in recordings:
        extra = rec.meta.extra
        missing = [k for k in ("height", "condition") if k not in extra]
        if missing:
            raise ArmweightError(f"{rec.name}: a workspace sidecar needs {missing}")
        paths.append(
            pd.DataFrame(
                {
                    "subject": rec.meta.subject,
                    "height": str(extra["height"]),
                    "condition": str(extra["condition"]),
                    "x": rec.data["x"].to_numpy(float),
                    "y": rec.data["y"].to_numpy(float),
                }
            )
        )
    paths = pd.concat(paths, ignore_index=True)
    notes = []
    try:
        table = workspace_table(paths, reference=reference, shrink=shrink)
    except ArmweightError as error:
        if "to normalise by" not in str(error):
            raise
        notes.append(f"workspace: {error}; percentages left empty")
        rows = [
            (*key, len(p), workspace_area(p["x"], p["y"], shrink=shrink))
            for key, p in paths.groupby(["subject", "height", "condition"], sort=True)
        ]
        table = pd.DataFrame(
            rows, columns=["subject", "height", "condition", "n_points", "area_m2"]
        ).assign(percent_of_reference=np.nan)
    outlines = []
    for (subject, height, condition), p in paths.groupby(["subject", "height", "condition"]):
        x, y = np.asarray(workspace_boundary(p["x"], p["y"], shrink=shrink).exterior.coords).T
        outlines.append(
            pd.DataFrame(
                {
                    "subject": subject,
                    "height": height,
                    "condition": condition,
                    "vertex": np.arange(x.size),
                    "x_m": x,
                    "y_m": y,
                }
            )
        )
    return {
        "workspace": _frame(table, "workspace"),
        "workspace_outlines": _concat(outlines, "workspace_outlines"),
        "notes": notes,
    }


# --------------------------------------------------------------------------------------------
# statistics
# --------------------------------------------------------------------------------------------


def _complete(table, factor):
    """Rows of the subjects observed at every level of ``factor``; and the subjects dropped."""
    levels = table[factor].nunique()
    counts = table.groupby("subject")[factor].nunique()
    keep = counts.index[counts == levels]
    dropped = sorted(str(s) for s in counts.index[counts < levels])
    return table[table["subject"].isin(keep)], dropped


def _tracking_stats(tracking, static, *, min_subjects, notes):
    from armweight.evaluate.statistics import pairwise_paired, rm_anova

    records = []
    designs = [("dynamic", tracking, "mae_N", "law")]
    if static is not None and len(static):
        dv = "mae_Nm" if static["mae_Nm"].notna().all() else "mae_N"
        designs.append(("static", static, dv, ["law", "target"]))
    for condition, table, dv, within in designs:
        # Transparent mode targets no force (F̂ = 0): its "error" is the interaction force
        # itself, not a tracking error of a weight-support law; V compares BC, FFTF, FFCM.
        table = table[table["law"] != "transparent"]
        if not len(table):
            continue
        data, dropped = _complete(table, "law")
        if dropped:
            notes.append(f"stats_tracking ({condition}): subjects {dropped} lack a law; left out")
        n, k = data["subject"].nunique(), data["law"].nunique()
        if n < min_subjects or k < 2:
            notes.append(
                f"stats_tracking ({condition}) skipped: {n} subject(s) with all of "
                f"{k} law(s); needs ≥ {min_subjects} subjects and ≥ 2 laws"
            )
            continue
        try:
            anova = rm_anova(data, dv=dv, within=within, subject="subject", aggregate="mean")
            post = pairwise_paired(
                data, dv=dv, within="law", subject="subject", padjust="bonf", aggregate="mean"
            )
        except ArmweightError as error:
            notes.append(f"stats_tracking ({condition}) skipped: {error}")
            continue
        records += [
            {"condition": condition, "test": "rm_anova", "dv": dv, **r}
            for r in anova.to_dict("records")
        ]
        records += [
            {"condition": condition, "test": "posthoc_paired", "dv": dv, **r}
            for r in post.to_dict("records")
        ]
    return _frame(records, "stats_tracking") if records else None


def _mei_stats(mei, *, min_subjects, reference, notes):
    from armweight.evaluate.statistics import dunnett_contrasts, mixed_model

    n = mei["subject"].nunique()
    if n < min_subjects or mei["method"].nunique() < 2:
        notes.append(
            f"stats_mei skipped: {n} subject(s), {mei['method'].nunique()} method(s); "
            f"needs ≥ {min_subjects} subjects and ≥ 2 methods"
        )
        return None
    methods = sorted(mei["method"].unique())
    ref = reference if reference in methods else methods[0]
    if reference is not None and reference not in methods:
        notes.append(f"stats_mei: no method {reference!r}; Dunnett reference {ref!r}")
    fixed = ("method", "pose") if mei["pose"].nunique() > 1 else ("method",)
    try:
        result = mixed_model(mei, dv="mei", fixed=fixed, group="subject", reference={"method": ref})
        dunnett = dunnett_contrasts(result, factor="method", reference=ref)
    except ArmweightError as error:
        notes.append(f"stats_mei skipped: {error}")
        return None
    if result.messages:
        notes.append(
            f"stats_mei: {len(result.messages)} statsmodels warning(s) while fitting, "
            f"the last: {result.messages[-1]}"
        )
    if not result.converged:
        notes.append("stats_mei: a mixed-model fit did not converge; read its p-values with care")
    lr = result.lr_tests.copy()
    undefined = ~np.isfinite(lr["chi2"].to_numpy(float))
    if undefined.any():
        # An ML fit whose log-likelihood is not finite (a degenerate random-effect variance
        # with few subjects) leaves no test: say so rather than print chi2 = -inf, p = 1.
        notes.append(
            f"stats_mei: LR test(s) of {lr.loc[undefined, 'Source'].tolist()} undefined "
            "(an ML fit has a non-finite log-likelihood); chi2 and p_val left empty"
        )
        lr.loc[undefined, ["chi2", "p_val"]] = np.nan
    records = [{"test": "lr_test", **r} for r in lr.to_dict("records")]
    records += [{"test": "dunnett", **r} for r in dunnett.to_dict("records")]
    return _frame(records, "stats_mei")


def statistics_tables(tables, *, min_subjects=3, mei_reference="equilibrium"):
    """The statistics of both papers over the analysis tables, when there are enough subjects.

    Parameters
    ----------
    tables : mapping
        Table name → DataFrame (``tracking``, ``static``, ``mei``).
    min_subjects : int, optional
        Fewest subjects (observed in every law, for the tracking tests) for a test to run.
    mei_reference : str, optional
        Method the others are compared with (J: Equilibrium); the first method in sorted order
        when absent.

    Returns
    -------
    stats : dict
        ``stats_tracking`` — one-way rm-ANOVA of the dynamic MAE across laws and two-way (law ×
        target) of the static MAE, Greenhouse–Geisser corrected, then Bonferroni-corrected
        paired t-tests between laws (V section 2.3.2; paired, unlike V's own analysis);
        ``stats_mei`` — likelihood-ratio tests of ``mei ~ method (+ pose) + (1|subject)``
        (J(11), ML fits) and Dunnett contrasts of every method against the reference
        (simultaneous, multivariate t). A table is absent when its test could not run.
    notes : list of str
        Why a test was skipped, subjects left out, fit warnings.
    """
    notes, stats = [], {}
    tracking = tables.get("tracking")
    if tracking is not None and len(tracking):
        table = _tracking_stats(
            tracking, tables.get("static"), min_subjects=min_subjects, notes=notes
        )
        if table is not None:
            stats["stats_tracking"] = table
    mei = tables.get("mei")
    if mei is not None and len(mei):
        table = _mei_stats(mei, min_subjects=min_subjects, reference=mei_reference, notes=notes)
        if table is not None:
            stats["stats_mei"] = table
    return stats, notes


# --------------------------------------------------------------------------------------------
# the whole analysis
# --------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Analysis:
    """Tables computed from a set of recordings.

    Attributes
    ----------
    tables : dict
        Name → DataFrame with the columns of :data:`TABLE_COLUMNS`.
    notes : list of str
        What was skipped and why.
    inputs : list of pathlib.Path
        Every file read: recordings, sidecars, EMG companions.
    recordings : list of dict
        Per recording given: ``path``, ``protocol``, ``subject``.
    """

    tables: dict
    notes: list
    inputs: list
    recordings: list


def _inputs_of(path, recording, emg):
    from armweight.io import sidecar_path

    files = [Path(path)]
    for other in (sidecar_path(path), emg.source if emg is not None else None):
        if other is not None and Path(other).exists():
            files.append(Path(other))
    if emg is not None and sidecar_path(emg.source).exists():
        files.append(sidecar_path(emg.source))
    return files


def _listed_companions(paths) -> dict:
    """Resolved path of each listed file that is the EMG companion of another listed one."""
    from armweight.io import sidecar_path

    listed = {p.resolve() for p in paths}
    found = {}
    for path in paths:
        side = sidecar_path(path)
        try:
            meta = json.loads(side.read_text(encoding="utf-8-sig")) if side.is_file() else {}
        except (OSError, UnicodeDecodeError, json.JSONDecodeError):
            continue  # read_recording reports it
        if not isinstance(meta, dict) or meta.get("protocol") not in ("block", "efficacy"):
            continue
        name = meta.get("emg_file") or f"{path.stem}_emg{path.suffix}"
        companion = path.with_name(str(name)).resolve()
        if companion in listed and companion != path.resolve():
            found[companion] = path
    return found


def analyze_recordings(
    paths, *, min_subjects=3, mei_reference="equilibrium", progress=None
) -> Analysis:
    """Read every recording, analyse it by kind, pool the subjects and run the statistics.

    Parameters
    ----------
    paths : sequence of str or os.PathLike
        Recordings (any mix of :data:`KINDS`); EMG companions are found from the sidecars and
        should not be listed.
    min_subjects : int, optional
        See :func:`statistics_tables`.
    mei_reference : str, optional
        See :func:`statistics_tables`.
    progress : callable, optional
        Called with a one-line message per recording read.

    Returns
    -------
    Analysis

    Raises
    ------
    ArmweightError
        A file given twice, an unreadable or unknown recording (every file is read and checked
        before any analysis). A listed EMG companion of a listed recording is skipped.
    """
    paths = [Path(p) for p in paths]
    if not paths:
        raise ArmweightError("no recording given")
    seen = {}
    for path in paths:
        key = path.resolve()
        if key in seen:
            raise ArmweightError(f"{path} is given twice")
        seen[key] = path
    companions = _listed_companions(paths)
    loaded, inputs, listing = [], [], []
    for path in paths:
        if path.resolve() in companions:
            if progress is not None:
                progress(f"skip {path.name}: the EMG of {companions[path.resolve()].name}")
            continue
        recording, kind, emg = load_recording(path)
        loaded.append((recording, kind, emg))
        inputs += _inputs_of(path, recording, emg)
        listing.append({"path": str(path), "protocol": kind, "subject": recording.meta.subject})
        if progress is not None:
            extra = f" + EMG {emg.name}" if emg is not None else ""
            progress(f"read {path.name}: {kind}, subject {recording.meta.subject}{extra}")
    frames, notes = {}, []

    def add(result):
        for name, table in result.items():
            if isinstance(table, pd.DataFrame):
                frames.setdefault(name, []).append(table)

    by_subject = {}
    workspace = []
    for recording, kind, emg in loaded:
        if kind == "calibration":
            add(analyze_calibration(recording))
        elif kind == "arm-calibration":
            add(analyze_arm_calibration(recording))
        elif kind == "efficacy":
            add(analyze_efficacy(recording, emg))
        elif kind == "workspace":
            workspace.append(recording)
        else:
            by_subject.setdefault(recording.meta.subject, []).append((recording, emg))
    for subject, items in by_subject.items():
        result = analyze_blocks([r for r, _ in items], emg=[e for _, e in items])
        missing = [r.name for r, e in items if e is None]
        if missing:
            notes.append(f"subject {subject}: no EMG for {missing}; left out of the EMG tables")
        if result["n_emg_outliers"]:
            notes.append(
                f"subject {subject}: {result['n_emg_outliers']} EMG burst row(s) beyond "
                "3 SD removed from emg_dynamic"
            )
        add(result)
    if workspace:
        result = analyze_workspace(workspace)
        notes += result["notes"]
        add(result)
    tables = {name: _concat(parts, name) for name, parts in frames.items()}
    stats, stat_notes = statistics_tables(
        tables, min_subjects=min_subjects, mei_reference=mei_reference
    )
    tables.update(stats)
    notes += stat_notes
    ordered = {name: tables[name] for name in TABLE_COLUMNS if name in tables}
    unique_inputs = list(dict.fromkeys(p.resolve() for p in inputs))
    return Analysis(tables=ordered, notes=notes, inputs=unique_inputs, recordings=listing)


def output_paths(directory) -> dict:
    """Table name → its CSV path in ``directory``, plus ``analysis`` → ``analysis.json``."""
    directory = Path(directory)
    paths = {name: directory / f"{name}.csv" for name in TABLE_COLUMNS}
    paths["analysis"] = directory / "analysis.json"
    return paths


def write_analysis(analysis, directory) -> list:
    """Write the tables (CSV) and ``analysis.json`` into ``directory``, each atomically.

    Tables of a previous analysis that this one did not produce are removed, so that the folder
    describes one analysis.

    Parameters
    ----------
    analysis : Analysis
    directory : str or os.PathLike
        An existing folder.

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    from armweight import __version__
    from armweight.io import atomic_path, write_json_atomic
    from armweight.io.params import provenance

    directory = Path(directory)
    paths = output_paths(directory)
    written = []
    for name, table in analysis.tables.items():
        with atomic_path(paths[name]) as tmp:
            table.to_csv(tmp, index=False)
        written.append(paths[name])
    for name in TABLE_COLUMNS:
        if name not in analysis.tables and paths[name].is_file():
            paths[name].unlink()
    summary = {
        "kind": "analysis",
        "schema_version": 1,
        "armweight_version": __version__,
        "created_utc": datetime.now(UTC).isoformat(timespec="seconds"),
        "recordings": analysis.recordings,
        "tables": {
            name: {"file": paths[name].name, "rows": len(table), "columns": list(table.columns)}
            for name, table in analysis.tables.items()
        },
        "notes": list(analysis.notes),
        "provenance": provenance(analysis.inputs),
    }
    write_json_atomic(paths["analysis"], json.loads(json.dumps(summary, default=str)))
    written.append(paths["analysis"])
    return written
