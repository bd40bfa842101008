"""Sagittal calibrations: identification with and without joint misalignment (V Tables 3–4)."""

import numpy as np
import pandas as pd

from armweight.analysis._common import as_table, concat_tables

__all__ = ["analyze_calibration"]


def analyze_calibration(recording, *, identification=None, grid_points=101) -> dict:
    """Identification with and without joint misalignment, V(10)–V(11), V Tables 3–4 and Fig. 6.

    Parameters
    ----------
    recording : Recording
        A sagittal calibration (``t, q, F``, optionally ``pose``).
    identification : SagittalIdentification, optional
        :func:`armweight.identify.identify_sagittal` of ``recording`` when the caller has it
        already (its parameter file, say), so that the calibration is not fitted twice; by
        default it is computed here with the default options.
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
    ident = identification if identification is not None else identify_sagittal(recording)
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
        "identification": as_table(rows, "identification"),
        "calibration_holds": as_table(holds, "calibration_holds"),
        "calibration_fits": concat_tables(fits, "calibration_fits"),
    }
