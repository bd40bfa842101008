"""From a calibration recording to a user's weight parameters: checks, order choice, warnings.

:func:`identify_sagittal` finds the holds, checks that they can identify the model (enough
poses over 30° or more, a force of the V(7) sign), fits the JM model of each φ_h(q) order asked
for and the no-JM model beside it, picks the order (by BIC only when ``phi_order="auto"``) and
collects what the user should look at: estimates on a bound, lack of fit, an implausible mass
and outlying poses.
"""

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from armweight.errors import IdentificationError
from armweight.identify.plateaus import Holds, find_holds
from armweight.identify.sagittal._fit import (
    OFFSET_MAX_INFLATION,
    SagittalFit,
    fit_sagittal,
    offset_inflation,
)
from armweight.identify.verdicts import HoldSelection, select_relaxed
from armweight.io.sagittal_params import sagittal_weight_params

__all__ = ["MIN_HOLDS", "SagittalIdentification", "identify_sagittal"]

#: The fewest holds identify_sagittal fits: two parameters (m_eq, φ_h) and their residual spread.
MIN_HOLDS = 4
_MIN_SPAN_RAD = np.deg2rad(30.0)
# Share of the hold-mean variance the JM model must explain before a lack-of-fit warning.
_MIN_EXPLAINED = 0.9
# m_eq outside this range [kg] is not a forearm and hand (V Table 2: 2.13 ± 0.56 at most).
_PLAUSIBLE_M_EQ = (0.3, 6.0)


@dataclass(frozen=True)
class SagittalIdentification:
    """A calibration identified with and without joint misalignment.

    Attributes
    ----------
    fit : SagittalFit
        The selected model (``model`` and ``phi_order`` as requested).
    jm : SagittalFit
        The JM fit of the selected order.
    nojm : SagittalFit
        The no-JM fit (φ ≡ 0), reported beside it.
    constant : SagittalFit
        The constant-φ JM fit (the same object as ``jm`` when ``phi_order`` is 0).
    order_selection : pandas.DataFrame
        Orders fitted, with ``n_params``, ``aic``, ``bic`` and ``selected``.
    holds : Holds
        The holds the fits used.
    warnings : list of str
        Things the user should look at (outlying poses, estimates on a bound, checked holds
        left out...).
    relaxation : HoldSelection or None
        A relaxation-checked calibration's verdicts (:func:`~armweight.identify.verdicts.
        select_relaxed`): the holds whose accepted windows were used and those left out; None
        when the recording has none. ``holds.n_holds`` is the number of holds used.
    """

    fit: SagittalFit
    jm: SagittalFit
    nojm: SagittalFit
    constant: SagittalFit
    order_selection: pd.DataFrame
    holds: Holds
    warnings: list = field(default_factory=list)
    relaxation: HoldSelection | None = None

    @property
    def mae_ratio(self) -> float:
        """No-JM MAE over JM MAE (V Table 3: 1.9 N / 0.62 N ≈ 3.1)."""
        return self.nojm.mae_N / self.jm.mae_N if self.jm.mae_N > 0 else float("nan")

    def summary(self) -> pd.DataFrame:
        """One row per model: estimates, 95 % CIs, MAE and pose count, as a tidy table.

        Columns: ``model``, ``phi_order``, ``m_eq_kg``, ``m_eq_lo``, ``m_eq_hi``, ``phi_rad``,
        ``phi_lo``, ``phi_hi``, ``mae_N``, ``n_poses``, ``n_outliers``, ``selected``.
        """
        rows = []
        for fit in (self.jm, self.nojm):
            has_phi = fit.model == "jm"
            phi_ci = fit.ci95["phi_c0"] if has_phi else (np.nan, np.nan)
            rows.append(
                {
                    "model": fit.model,
                    "phi_order": fit.phi_order if has_phi else pd.NA,
                    "m_eq_kg": fit.m_eq_kg,
                    "m_eq_lo": fit.ci95["m_eq_kg"][0],
                    "m_eq_hi": fit.ci95["m_eq_kg"][1],
                    "phi_rad": fit.phi_rad if has_phi else np.nan,
                    "phi_lo": phi_ci[0],
                    "phi_hi": phi_ci[1],
                    "mae_N": fit.mae_N,
                    "n_poses": fit.n_poses,
                    "n_outliers": fit.n_outliers,
                    "selected": fit is self.fit,
                }
            )
        return pd.DataFrame(rows)

    def to_params(self, *, source=None, sha256=None, l_m=None) -> dict:
        """The parameter file of ``docs/formats.md`` (``kind: "sagittal_weight"``) of this result.

        Parameters
        ----------
        source, sha256, l_m : optional
            The calibration file and its SHA-256 (provenance) and the lever arm l of V(8) [m],
            as in :func:`armweight.io.sagittal_weight_params`, which builds the file.

        Returns
        -------
        dict
            JSON-ready, ready for :func:`armweight.io.write_params`.
        """
        params = sagittal_weight_params(
            fit=self.fit,
            jm=self.jm,
            nojm=self.nojm,
            constant=self.constant,
            order_selection=self.order_selection,
            holds_method=self.holds.method,
            holds_settings=self.holds.settings,
            warnings=self.warnings,
            mae_ratio=self.mae_ratio,
            source=source,
            sha256=sha256,
            l_m=l_m,
        )
        if self.relaxation is not None:
            r = self.relaxation
            params["holds"]["relaxation"] = {
                "checked": r.checked,
                "used": list(r.used),
                "dropped": [{"pose": p, "verdict": v} for p, v in r.dropped],
            }
        return params


def _few_holds_hint(recording, holds) -> str:
    """What to do when too few holds were found."""
    if holds.method == "labels" and not np.any(recording.pose >= 0):
        hint = "the pose column has no held pose (all −1): pass --no-labels to detect holds"
    elif holds.method == "labels":
        hint = "record static poses (V: 20 poses of 5 s)"
    else:
        min_hold = holds.settings["min_hold_s"]
        hint = (
            f"holds are still periods of at least {min_hold:g} s; record static poses "
            "(V: 20 poses of 5 s) or relax --velocity-threshold"
        )
    if holds.n_trimmed_away:
        hint += f"; {holds.n_trimmed_away} more were shorter than the trims"
    return hint


def _check_holds(recording, holds) -> None:
    """Raise when the holds cannot identify (m_eq, φ_h): too few, too narrow, wrong force sign."""
    name = recording.name
    if holds.n_holds < MIN_HOLDS:
        raise IdentificationError(
            f"{name}: found {holds.n_holds} hold(s), need at least {MIN_HOLDS}; "
            f"{_few_holds_hint(recording, holds)}"
        )
    if holds.span_rad < _MIN_SPAN_RAD:
        raise IdentificationError(
            f"{name}: the holds span {np.rad2deg(holds.span_rad):.1f}°, need at least 30° to "
            "separate m_eq from φ_h; spread the poses over the elbow range (V: 125°)"
        )
    if holds.table["F_mean_N"].mean() <= 0:
        raise IdentificationError(
            f"{name}: the mean force in the holds is not positive; F must be positive when the "
            "robot carries the arm (V(7) sign): negate the F column if it is reversed"
        )


def _orders_to_fit(phi_order, n_holds, offset=False) -> tuple:
    """The φ_h(q) orders fitted: 0 and the one asked for, or every feasible one for ``"auto"``."""
    if phi_order == "auto":
        # An order needs at least two holds beyond its parameters (m_eq, c0..ck, b) for its
        # interval.
        return tuple(k for k in (0, 1, 2) if n_holds >= k + 4 + int(offset))
    return tuple(sorted({0, phi_order}))


def _fit_models(recording, holds, orders, *, robust, ci, offset):
    """The JM fit of each order (order → fit) and the no-JM fit; errors name the recording."""
    q, F, hold = recording.q, recording.F, holds.sample_hold
    common = {"robust": robust, "ci": ci, "offset": offset}
    try:
        fits = {k: fit_sagittal(q, F, hold, model="jm", phi_order=k, **common) for k in orders}
        nojm = fit_sagittal(q, F, hold, model="nojm", **common)
    except IdentificationError as error:
        raise IdentificationError(f"{recording.name}: {error}") from None
    return fits, nojm


def _order_selection(fits, chosen) -> pd.DataFrame:
    orders = list(fits)
    return pd.DataFrame(
        {
            "phi_order": orders,
            "n_params": [fits[k].params.size for k in orders],
            "mae_N": [fits[k].mae_N for k in orders],
            "aic": [fits[k].aic for k in orders],
            "bic": [fits[k].bic for k in orders],
            "selected": [k == chosen for k in orders],
        }
    )


def _fit_warnings(jm, nojm) -> list:
    """Estimates on a bound or not converged, lack of fit and an implausible m_eq."""
    warnings = []
    for label, f in (("JM", jm), ("no-JM", nojm)):
        if f.at_bound:
            warnings.append(f"{label} fit: an estimate is on its bound ({f.message}); CIs invalid")
        elif not f.success:
            warnings.append(f"{label} fit did not converge: {f.message}")
    # Lack of fit: the hold means should follow V(7) closely over a 30°+ range.
    spread = float(np.sum((jm.poses["F_mean_N"] - jm.poses["F_mean_N"].mean()) ** 2))
    explained = 1.0 - float(np.sum(jm.poses["residual_N"] ** 2)) / spread if spread > 0 else 0.0
    if explained < _MIN_EXPLAINED:
        warnings.append(
            f"the weight model explains only {100 * explained:.0f} % of the variation of the "
            "hold forces: is this a relaxed calibration with the arm in the cuff?"
        )
    if not _PLAUSIBLE_M_EQ[0] <= jm.m_eq_kg <= _PLAUSIBLE_M_EQ[1]:
        warnings.append(
            f"m_eq = {jm.m_eq_kg:.2f} kg is implausible for a forearm and hand "
            f"(V Table 4: 1.93 ± 0.26 kg); check the force's units and the sensor bias"
        )
    return warnings


def _outlier_warnings(jm, *, robust) -> list:
    """The poses the outlier test flagged, with a hint to (or that it did) down-weight them."""
    flagged = jm.poses.loc[jm.poses["outlier"]]
    if not len(flagged):
        return []
    where = ", ".join(
        f"hold {int(h)} at {np.rad2deg(qm):.1f}° ({res:+.2f} N)"
        for h, qm, res in flagged[["hold", "q_mean_rad", "residual_N"]].itertuples(index=False)
    )
    hint = "down-weighted by --robust" if robust else "rerun with --robust to down-weight"
    return [f"outlying pose(s): {where}; was the user relaxed? ({hint})"]


def identify_sagittal(
    recording,
    *,
    model="jm",
    phi_order=0,
    robust=False,
    ci="pose",
    use_labels=True,
    criterion="bic",
    hold_settings=None,
    offset=False,
    use_verdicts=True,
) -> SagittalIdentification:
    """Identify (m_eq, φ_h) from a calibration recording, V(10)–V(11).

    Parameters
    ----------
    recording : Recording
        A sagittal calibration (robot holding poses, user relaxed).
    model : {"jm", "nojm"}, optional
        The model reported as ``fit``; both are always fitted.
    phi_order : {0, 1, 2, "auto"}, optional
        Order of φ_h(q); ``"auto"`` picks among 0, 1, 2 by ``criterion``.
    robust : bool, optional
        Soft-L1 loss (see :func:`fit_sagittal`).
    ci : {"pose", "cluster"}, optional
        Uncertainty method (see the module notes).
    use_labels : bool, optional
        Use ``pose`` labels when the recording has them.
    criterion : {"bic", "aic"}, optional
        Criterion for ``phi_order="auto"``.
    hold_settings : dict, optional
        Passed to :func:`~armweight.identify.detect_holds`.
    offset : bool, optional
        Fit a constant sensor offset b with every model, ``F = V(7) + b`` (an untared or
        drifting force sensor; :func:`fit_sagittal`).
    use_verdicts : bool, optional
        A relaxation-checked calibration (its sidecar has hold verdicts): fit only the
        accepted window of each relaxed hold and leave out the holds never relaxed
        (:func:`~armweight.identify.verdicts.select_relaxed`, a warning names them). Needs
        ``use_labels``; False uses every labelled sample as before.

    Returns
    -------
    SagittalIdentification

    Raises
    ------
    IdentificationError
        Fewer than 4 holds, holds spanning less than 30°, or a force of the wrong sign; with
        ``offset``, holds that cannot separate b from the weight (the span needed is named).
    """
    if phi_order not in (0, 1, 2, "auto"):
        raise IdentificationError(f"phi_order must be 0, 1, 2 or 'auto', got {phi_order!r}")
    if criterion not in ("bic", "aic"):
        raise IdentificationError(f"criterion must be 'bic' or 'aic', got {criterion!r}")
    selection, notes = None, []
    if use_verdicts and use_labels:
        recording, selection = select_relaxed(recording)
        if selection is not None and selection.message():
            notes.append(selection.message())
    elif use_verdicts and (recording.meta.extra or {}).get("relaxation", {}).get("checked"):
        notes.append("the hold verdicts of the relaxation check need the pose labels: detected "
                     "from q, every hold is used, relaxed or not")  # fmt: skip
    holds = find_holds(recording, use_labels=use_labels, **(hold_settings or {}))
    _check_holds(recording, holds)
    orders = _orders_to_fit(phi_order, holds.n_holds, offset)
    if offset and phi_order == "auto":
        # An order whose φ_h(q) the holds cannot tell from an offset is not a candidate; order
        # 0 always is (fit_sagittal refuses it, with the span it needs, if even it cannot).
        q_holds = [float(np.mean(recording.q[holds.sample_hold == k]))
                   for k in np.unique(holds.sample_hold[holds.sample_hold >= 0])]  # fmt: skip
        orders = tuple(k for k in orders if k == 0 or offset_inflation(
            q_holds, phi_order=k) <= OFFSET_MAX_INFLATION)  # fmt: skip
    fits, nojm = _fit_models(recording, holds, orders, robust=robust, ci=ci, offset=offset)
    if phi_order == "auto":
        chosen = min(orders, key=lambda k: getattr(fits[k], criterion))
    else:
        chosen = phi_order
    jm = fits[chosen]
    return SagittalIdentification(
        fit=jm if model == "jm" else nojm,
        jm=jm,
        nojm=nojm,
        constant=fits[0],
        order_selection=_order_selection(fits, chosen),
        holds=holds,
        warnings=notes + _fit_warnings(jm, nojm) + _outlier_warnings(jm, robust=robust),
        relaxation=selection,
    )
