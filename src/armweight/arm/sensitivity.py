"""Sensitivity analysis of the Full and Equilibrium estimates, J "Sensitivity analysis".

J measured the relaxed arm in 27 poses and estimated Equilibrium at every pose and Full at every
pose pair (351 for 27 poses), then looked at

- **temporal sensitivity**: the standard deviation of an estimate over time, here over
  consecutive windows (``window_s``, 1 s) of the holds;
- **spatial sensitivity**: the standard deviation of the estimates over poses (Equilibrium) or
  pose pairs (Full);
- **the best pose / pose pair**: among the estimates whose support forces are within
  ``δ_f = 4 N`` of the force measured directly in the direction of gravity at the cuffs (at both
  poses of a pair), the one closest to the mean of all estimates, "so that singular estimation
  poses are excluded that would bias the mean".

The force parameters compared are the support forces: ``f̂`` of Equilibrium and ``m̂ g`` of
Full; the directly measured one at a cuff is the upward component of the force the robot must
return, ``−(R_c f_c)_z``, with ``f_c`` the user's force on the cuff. Singular pose pairs are
kept in the table, marked, and left out of every statistic.
"""

from dataclasses import dataclass
from itertools import combinations

import numpy as np
import pandas as pd

from armweight.arm.calibrated import fit_equilibrium, fit_full
from armweight.arm.model import trimmed_holds, wrench_columns
from armweight.arm.robot import SEGMENTS, ArmRobot
from armweight.errors import ArmweightError, IdentificationError

__all__ = [
    "SensitivityResult",
    "gravity_loadings",
    "select_estimation_poses",
    "sensitivity_analysis",
]


@dataclass(frozen=True)
class SensitivityResult:
    """Tables of :func:`sensitivity_analysis`.

    Attributes
    ----------
    estimates : pandas.DataFrame
        One row per Equilibrium pose and per Full pose pair: ``method``, ``poses``,
        ``f_upper_arm_N``, ``f_forearm_N``, ``temporal_sd_upper_arm_N``,
        ``temporal_sd_forearm_N``, ``singular``, ``within_delta``, ``distance_to_mean_N``,
        ``best``.
    summary : pandas.DataFrame
        Per method: mean temporal and spatial standard deviations per segment, number of
        estimates and of singular ones, the best pose or pair, and how many poses were held
        and how many distinct gravity loadings they give (:func:`gravity_loadings`).
    """

    estimates: pd.DataFrame
    summary: pd.DataFrame


def _windows(recording, robot, *, window_s, trim_start_s, trim_end_s):
    """Per hold: mean q, mean wrenches, and per-window mean wrenches."""
    d = recording.data
    q_cols = [f"q_{j}" for j in robot.joint_names]
    w_cols = {s: wrench_columns(robot.cuffs[s]) for s in SEGMENTS}
    t = d["t"].to_numpy()
    holds = []
    for label, index in trimmed_holds(recording, robot, trim_start_s=trim_start_s,
                                      trim_end_s=trim_end_s):  # fmt: skip
        edges = t[index[0]] + window_s * np.arange(
            1, 1 + int((t[index[-1]] - t[index[0]]) // window_s)
        )
        parts = np.split(index, np.searchsorted(t[index], edges)) if edges.size else [index]
        parts = [p for p in parts if p.size >= 5]
        holds.append({
            "label": label,
            "q": d[q_cols].to_numpy()[index].mean(0),
            "wrench": {s: d[w_cols[s]].to_numpy()[index].mean(0) for s in SEGMENTS},
            "windows": [{s: d[w_cols[s]].to_numpy()[p].mean(0) for s in SEGMENTS}
                        for p in parts],
        })  # fmt: skip
    return holds


def gravity_loadings(robot: ArmRobot, poses, *, tolerance=0.02) -> np.ndarray:
    """Which poses load the arm alike: the same direction of gravity in every cuff frame.

    Two poses that differ only by a rotation about the vertical (the ARMin-like robot's first
    axis) put the same weight on the cuffs in the same cuff-frame directions: for J's methods
    they are the same calibration pose, however different they look.

    Parameters
    ----------
    robot : ArmRobot
    poses : array_like, shape (n, nq)
        Joint angles [rad].
    tolerance : float, optional
        Largest difference of the unit gravity direction in a cuff frame (any component) for
        two poses to count as one loading (0.02: about 1°).

    Returns
    -------
    numpy.ndarray of int, shape (n,)
        Each pose's loading, numbered from 0 in the order of first appearance.

    Examples
    --------
    >>> robot = ArmRobot()
    >>> q = np.zeros((3, robot.nq))
    >>> q[1, 0] = 0.5  # the first axis is vertical: the same loading
    >>> q[2, 1] = 0.5
    >>> gravity_loadings(robot, q).tolist()
    [0, 0, 1]
    """
    poses = np.atleast_2d(np.asarray(poses, dtype=float))
    up = np.array([0.0, 0.0, 1.0])
    directions = np.array([
        np.concatenate([robot.placement(q, robot.cuffs[s])[0].T @ up for s in SEGMENTS])
        for q in poses
    ])  # fmt: skip
    labels = np.full(len(poses), -1)
    for k, direction in enumerate(directions):
        for j in range(k):
            if np.max(np.abs(directions[j] - direction)) <= tolerance:
                labels[k] = labels[j]
                break
        else:
            labels[k] = labels.max() + 1
    return labels


def _measured_support(robot, q, wrenches):
    out = {}
    for s in SEGMENTS:
        R, _ = robot.placement(q, robot.cuffs[s])
        out[s] = float(-(R @ np.asarray(wrenches[s])[:3])[2])
    return out


def sensitivity_analysis(recording, robot: ArmRobot, *, window_s=1.0, delta_f_N=4.0,
                         trim_start_s=0.5, trim_end_s=0.2) -> SensitivityResult:  # fmt: skip
    """Temporal and spatial sensitivity of Equilibrium (per pose) and Full (per pose pair).

    Parameters
    ----------
    recording : Recording
        A multi-DoF calibration with labelled holds (J: 27 poses of 6 s).
    robot : ArmRobot
    window_s : float, optional
        Window of the temporal analysis [s].
    delta_f_N : float, optional
        J's threshold between estimated and directly measured support forces [N].
    trim_start_s, trim_end_s : float, optional
        Cut from each hold's ends [s].

    Returns
    -------
    SensitivityResult
    """
    holds = _windows(recording, robot, window_s=window_s, trim_start_s=trim_start_s,
                     trim_end_s=trim_end_s)  # fmt: skip
    if len(holds) < 2:
        raise ArmweightError(f"{recording.name}: a sensitivity analysis needs several holds")
    measured = [_measured_support(robot, h["q"], h["wrench"]) for h in holds]
    rows = _equilibrium_rows(robot, holds, measured, delta_f_N=delta_f_N)
    rows += _full_rows(robot, holds, measured, delta_f_N=delta_f_N)
    table = pd.DataFrame(rows)
    table["singular"] = table["singular"].astype(object).fillna(False).astype(bool)
    table["best"] = False
    expected = ["within_delta", "distance_to_mean_N"] + [
        f"{kind}{s}_N" for s in SEGMENTS for kind in ("f_", "temporal_sd_")
    ]
    for column in expected:
        if column not in table:
            table[column] = np.nan
    loadings = gravity_loadings(robot, [h["q"] for h in holds])
    held = {"n_poses": len(holds), "n_gravity_loadings": int(loadings.max()) + 1}
    summaries = [{**_choose_best(table, method, group), **held}
                 for method, group in table.groupby("method", sort=False)]  # fmt: skip
    table["best"] = table["best"].astype(bool)
    table["within_delta"] = table["within_delta"].astype(object).fillna(False).astype(bool)
    return SensitivityResult(estimates=table, summary=pd.DataFrame(summaries))


def _equilibrium_rows(robot, holds, measured, *, delta_f_N) -> list:
    """One estimate row per hold: Equilibrium on its mean wrenches, and on each window."""
    rows = []
    for k, h in enumerate(holds):
        try:
            fit = fit_equilibrium(robot, h["q"], h["wrench"])
        except IdentificationError:
            rows.append({"method": "equilibrium", "poses": str(h["label"]), "singular": True})
            continue
        over_time = []
        for w in h["windows"]:
            try:
                over_time.append(fit_equilibrium(robot, h["q"], w).support_N)
            except IdentificationError:
                continue
        rows.append(_row("equilibrium", (h["label"],), fit.support_N, over_time,
                         [measured[k]], delta_f_N))  # fmt: skip
    return rows


def _full_rows(robot, holds, measured, *, delta_f_N) -> list:
    """One estimate row per pair of holds: Full's support forces ``m̂ g`` [N], and per window."""
    g = -float(robot.gravity[2])
    rows = []
    for i, j in combinations(range(len(holds)), 2):
        hi, hj = holds[i], holds[j]
        try:
            fit = fit_full(robot, [hi["q"], hj["q"]], [hi["wrench"], hj["wrench"]])
        except IdentificationError:
            rows.append({"method": "full", "poses": f"{hi['label']},{hj['label']}",
                         "singular": True})  # fmt: skip
            continue
        forces = {s: fit.mass_kg[s] * g for s in SEGMENTS}
        over_time = []
        for wi, wj in zip(hi["windows"], hj["windows"], strict=False):
            try:
                f = fit_full(robot, [hi["q"], hj["q"]], [wi, wj])
                over_time.append({s: f.mass_kg[s] * g for s in SEGMENTS})
            except IdentificationError:
                continue
        rows.append(_row("full", (hi["label"], hj["label"]), forces, over_time,
                         [measured[i], measured[j]], delta_f_N))  # fmt: skip
    return rows


def _choose_best(table, method, group) -> dict:
    """Mark the method's best estimate in ``table`` (and its distances); its summary row."""
    ok = group[~group["singular"]]
    # J: the threshold removes the estimates that would bias the mean; the best is the
    # remaining one closest to the mean of the remaining ones.
    candidates = ok[ok["within_delta"].astype(object).fillna(False).astype(bool)]
    best = None
    if len(candidates):
        mean = candidates[[f"f_{s}_N" for s in SEGMENTS]].mean()
        distance = np.sqrt(sum((candidates[f"f_{s}_N"] - mean[f"f_{s}_N"]) ** 2 for s in SEGMENTS))
        table.loc[candidates.index, "distance_to_mean_N"] = distance
        best = distance.idxmin()
        table.loc[best, "best"] = True
    return {
        "method": method,
        "n_estimates": len(group),
        "n_singular": int(group["singular"].sum()),
        **{f"temporal_sd_{s}_N": ok[f"temporal_sd_{s}_N"].mean() for s in SEGMENTS},
        **{f"spatial_sd_{s}_N": ok[f"f_{s}_N"].std(ddof=1) for s in SEGMENTS},
        "n_within_delta": len(candidates),
        "best_poses": table.loc[best, "poses"] if best is not None else None,
    }


def _row(method, labels, forces, over_time, measured, delta_f_N):
    row = {"method": method, "poses": ",".join(str(x) for x in labels), "singular": False}
    for s in SEGMENTS:
        row[f"f_{s}_N"] = forces[s]
        series = [f[s] for f in over_time]
        row[f"temporal_sd_{s}_N"] = float(np.std(series, ddof=1)) if len(series) > 1 else np.nan
    row["within_delta"] = all(
        abs(forces[s] - m[s]) <= delta_f_N for s in SEGMENTS for m in measured
    )
    return row


def select_estimation_poses(estimates, *, fallback="raise") -> dict:
    """The Equilibrium pose and the Full pose pair for a whole cohort (J's choice of P1, P2).

    J ran the sensitivity analysis on ten arms and then used one estimation pose and one pose
    pair for every subject of the efficacy study. This generalises the per-arm rule of
    :func:`sensitivity_analysis` to a cohort: the candidate (pose or pair) that is non-singular
    and within δ_f for the most arms wins; ties go to the smallest mean distance to each arm's
    mean estimate.

    Parameters
    ----------
    estimates : sequence of pandas.DataFrame
        :attr:`SensitivityResult.estimates` of each arm, over the same poses.
    fallback : {"raise", "non_singular"}, optional
        When no candidate of a method qualifies on any arm: raise, or take the candidate that
        is non-singular on the most arms, ties to the one whose estimates are closest to the
        mean of all non-singular estimates (J's second criterion alone).

    Returns
    -------
    dict
        ``{"equilibrium": (pose,), "full": (pose_a, pose_b)}`` (hold labels); per method the
        number of arms for which the choice qualified, ``n_qualified_<method>``, and the five
        best candidates in order, ``<method>_ranked`` (where to repeat a refused calibration).

    Raises
    ------
    ArmweightError
        No candidate qualifies for a method on any arm (with ``fallback="raise"``), or none is
        even non-singular.
    """
    if fallback not in ("raise", "non_singular"):
        raise ArmweightError(f"fallback must be 'raise' or 'non_singular', got {fallback!r}")
    if not estimates:
        raise ArmweightError("select_estimation_poses needs the estimates of at least one arm")
    table = pd.concat(
        [e.assign(arm=k) for k, e in enumerate(estimates)], ignore_index=True
    )  # fmt: skip
    ok = table[~table["singular"].astype(bool) & table["within_delta"].astype(bool)]
    out = {}
    for method in ("equilibrium", "full"):
        rows = ok[ok["method"] == method]
        if rows.empty and fallback == "non_singular":
            rows = _closest_non_singular(table, method)
        if rows.empty:
            raise ArmweightError(f"no {method} pose qualifies (δ_f) on any arm of the cohort")
        score = rows.groupby("poses").agg(
            n=("arm", "nunique"), distance=("distance_to_mean_N", "mean")
        )
        score = score.sort_values(["n", "distance"], ascending=[False, True])
        chosen = score.index[0]
        out[method] = tuple(int(x) for x in str(chosen).split(","))
        qualified = ok[(ok["method"] == method) & (ok["poses"] == chosen)]
        out[f"n_qualified_{method}"] = int(qualified["arm"].nunique())
        out[f"{method}_ranked"] = tuple(
            tuple(int(x) for x in str(c).split(",")) for c in score.index[:5]
        )
    return out


def _closest_non_singular(table, method):
    """Non-singular estimates with their distance to the mean of all of them [N]."""
    rows = table[(table["method"] == method) & ~table["singular"].astype(bool)].copy()
    if rows.empty:
        return rows
    forces = [f"f_{s}_N" for s in SEGMENTS]
    mean = rows[forces].mean()
    rows["distance_to_mean_N"] = np.sqrt(sum((rows[f] - mean[f]) ** 2 for f in forces))
    return rows
