"""Identify a user's arm weight parameters (m_eq, φ_h) from a static calibration, V(10)–V(11).

Finds the holds of the recording (from its `pose` labels, or from the angle alone), fits the
weight model with joint misalignment V(7) and the model without (φ ≡ 0) on their samples, and
prints both with 95 % confidence intervals computed at pose level, the MAE V(11) of each and
their ratio. `--out` writes the parameters as JSON (see docs/formats.md).

`--offset` also fits a constant force offset b of an untared or drifting sensor
(F = V(7) + b); the parameter file then carries `offset_N`, which the laws subtract from every
force reading.

example:
  armweight identify calib.csv --out params.json
  armweight identify calib.parquet --phi-order auto --robust
  armweight identify calib.csv --offset --out params.json
"""

import argparse
import sys

import numpy as np

from armweight.cli._common import (
    add_subcommand,
    non_negative_float,
    params_output,
    positive_float,
)

__all__ = ["add_parser", "format_poses", "format_report", "run"]


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``armweight identify``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The ``armweight`` parser's subcommands (its ``add_subparsers()``), which ``identify``
        joins with this module's docstring as its help.

    Returns
    -------
    argparse.ArgumentParser
        The ``identify`` parser: CALIB, ``--model``, ``--phi-order``, ``--robust``, ``--ci``,
        ``--out``, ``--show-poses`` and the hold-detection options.
    """
    parser = add_subcommand(subparsers, "identify", sys.modules[__name__])
    parser.add_argument("calib", metavar="CALIB", help="calibration recording (.csv or .parquet)")
    parser.add_argument(
        "--model",
        choices=("jm", "no_jm"),
        type=lambda name: "no_jm" if name == "nojm" else name,
        default="jm",
        help="model written to --out: jm, with joint misalignment (default), or no_jm, without "
        "(φ ≡ 0; the tables' name; nojm is read as no_jm)",
    )
    parser.add_argument(
        "--phi-order",
        choices=("0", "1", "2", "auto"),
        default="0",
        help="order of the φ_h(q) polynomial; 'auto' picks 0-2 by BIC on the pose means "
        "(default 0: constant φ_h, as V(10))",
    )
    parser.add_argument(
        "--robust", action="store_true", help="down-weight outlying poses (soft-L1 loss)"
    )
    parser.add_argument(
        "--ci",
        choices=("pose", "cluster"),
        default="pose",
        help="confidence intervals from the pose means (default) or cluster-robust by pose",
    )
    parser.add_argument(
        "--offset",
        action="store_true",
        help="also fit a constant force offset b [N] of an untared sensor (F = V(7) + b); the "
        "laws subtract it (needs holds over a wide range: V's 20 poses over 2 rad)",
    )
    parser.add_argument("--out", metavar="PARAMS.json", help="write the parameters here")
    parser.add_argument(
        "--show-poses",
        action="store_true",
        help="also print the table of holds: angle, force, residual, outlier flag",
    )
    holds = parser.add_argument_group("hold detection")
    holds.add_argument(
        "--no-labels", action="store_true", help="ignore a `pose` column; detect holds from q"
    )
    holds.add_argument(
        "--velocity-threshold",
        type=positive_float,
        default=0.01,
        metavar="RAD_S",
        help="largest |dq/dt| of a held pose [rad/s] (default 0.01)",
    )
    holds.add_argument(
        "--min-hold",
        type=positive_float,
        default=1.0,
        metavar="S",
        help="shortest hold [s] (default 1)",
    )
    holds.add_argument(
        "--trim-start",
        type=non_negative_float,
        default=0.5,
        metavar="S",
        help="time cut at the start of each hold [s] (default 0.5)",
    )
    holds.add_argument(
        "--trim-end",
        type=non_negative_float,
        default=0.2,
        metavar="S",
        help="time cut at the end of each hold [s] (default 0.2)",
    )
    return parser


_CI_LABEL = {
    "pose": "from the pose means",
    "cluster": "cluster-robust by pose",
    "huber": "Huber sandwich of the soft-L1 fit",
}


def _interval(lo, hi, digits=4):
    return f"[{lo:.{digits}f}, {hi:.{digits}f}]"


def format_poses(ident) -> str:
    """Per-hold table of the selected fit: angle, duration, force, residual, outlier flag.

    Parameters
    ----------
    ident : armweight.identify.SagittalIdentification
        The result of :func:`armweight.identify.identify_sagittal`: its selected fit's poses
        and its holds.

    Returns
    -------
    str
        One line a hold: joint angle [°], duration [s], mean and standard deviation of the
        force, the model's force and the residual [N], the studentized residual and the
        outlier flag.
    """
    fit = ident.fit
    table = ident.holds.table.set_index("hold")
    lines = [
        f"{'hold':>4}{'q [°]':>9}{'dur [s]':>9}{'F mean [N]':>12}{'F std [N]':>11}"
        f"{'F model [N]':>13}{'resid [N]':>11}{'t_i':>8}  outlier"
    ]
    for row in fit.poses.itertuples(index=False):
        hold = table.loc[row.hold]
        lines.append(
            f"{row.hold:>4}{np.rad2deg(row.q_mean_rad):>9.2f}{hold.duration_s:>9.2f}"
            f"{row.F_mean_N:>12.3f}{hold.F_std_N:>11.3f}{row.F_pred_N:>13.3f}"
            f"{row.residual_N:>+11.3f}{row.studentized:>8.2f}  {'yes' if row.outlier else ''}"
        )
    return "\n".join(lines)


def format_report(ident, name) -> str:
    """The table printed by ``armweight identify``.

    Parameters
    ----------
    ident : armweight.identify.SagittalIdentification
        The result of :func:`armweight.identify.identify_sagittal`.
    name : str
        The recording's name, the first word of the report.

    Returns
    -------
    str
        The holds found, then per fitted model (with and without joint misalignment) m_eq
        [kg] and φ_h [rad, °] with their 95 % CIs and the MAE [N], the selected one marked
        ``*``; the MAE ratio, the φ order selection and the warnings.
    """
    holds = ident.holds
    jm, nojm = ident.jm, ident.nojm
    checked = ""
    if ident.relaxation is not None:
        r = ident.relaxation
        checked = (f"; relaxation-checked: {len(r.used)} of {r.checked} holds relaxed, their "
                   "accepted windows used")  # fmt: skip
    lines = [
        f"{name}: {holds.n_holds} holds ({holds.method}), {jm.n_samples} samples, "
        f"span {np.rad2deg(holds.span_rad):.1f}°{checked}",
        "",
        f"{'model':<22}{'m_eq [kg]':>10}  {'95% CI':<18}{'φ_h [rad]':>10}{'φ_h [°]':>9}  "
        f"{'95% CI [rad]':<18}{'MAE [N]':>8}",
    ]
    order = "" if jm.phi_order == 0 else f", φ order {jm.phi_order}"
    rows = [("with JM" + order, jm)]
    if ident.constant is not jm:
        rows.append(("with JM, constant φ", ident.constant))
    rows.append(("without JM (φ ≡ 0)", nojm))
    for label, fit in rows:
        lo_m, hi_m = fit.ci95["m_eq_kg"]
        if fit.model == "jm":
            lo_p, hi_p = fit.ci95["phi_c0"]
            phi = (
                f"{fit.phi_rad:>10.4f}{np.rad2deg(fit.phi_rad):>9.2f}  {_interval(lo_p, hi_p):<18}"
            )
        else:
            phi = f"{'—':>10}{'—':>9}  {'':<18}"
        marker = "*" if fit is ident.fit else " "
        lines.append(
            f"{marker} {label:<20}{fit.m_eq_kg:>10.4f}  {_interval(lo_m, hi_m):<18}{phi}"
            f"{fit.mae_N:>8.3f}"
        )
    lines += [
        "",
        f"MAE ratio without/with JM: {ident.mae_ratio:.2f} (V Table 3: 1.9 N / 0.62 N = 3.1); "
        f"{jm.n_poses} poses, CIs {_CI_LABEL[jm.ci_method]}, t with {jm.dof} dof",
    ]
    if ident.fit.has_offset:
        offsets = [
            f"{label} {fit.offset_N:+.3f} N {_interval(*fit.ci95['offset_N'], digits=3)}"
            for label, fit in rows
        ]
        lines.append(
            "sensor offset b (the sensor reads V(7) + b; the laws subtract it): "
            + "; ".join(offsets)
        )
    if jm.phi_order:
        coeffs = ", ".join(f"{c:+.4f}" for c in jm.phi_coeffs_rad)
        lines.append(f"φ_h(q) polynomial (rad, lowest order first): {coeffs}")
    if len(ident.order_selection) > 1:
        lines.append("")
        lines.append("φ order   params   MAE [N]        AIC        BIC")
        for row in ident.order_selection.itertuples(index=False):
            flag = "  ← selected" if row.selected else ""
            lines.append(
                f"{row.phi_order:>7}{row.n_params:>9}{row.mae_N:>10.3f}{row.aic:>11.1f}"
                f"{row.bic:>11.1f}{flag}"
            )
    for warning in ident.warnings:
        lines.append(f"warning: {warning}")
    return "\n".join(lines)


def run(args) -> int:
    """Execute ``armweight identify``.

    Parameters
    ----------
    args : argparse.Namespace
        From the parser of :func:`add_parser`: ``calib`` (path), ``model``, ``phi_order``,
        ``robust``, ``ci``, ``offset``, ``out``, ``show_poses``, ``no_labels``,
        ``velocity_threshold`` [rad/s],
        ``min_hold``, ``trim_start`` and ``trim_end`` [s].

    Returns
    -------
    int
        Exit code 0; a user error raises :class:`~armweight.errors.ArmweightError`.
    """
    # Imported here so that `armweight --help` does not pay for scipy.
    from armweight.identify import identify_sagittal
    from armweight.io import read_recording, write_params

    out = params_output(args.out, args.calib, "sagittal_weight")
    recording = read_recording(args.calib)
    phi_order = args.phi_order if args.phi_order == "auto" else int(args.phi_order)
    ident = identify_sagittal(
        recording,
        model="nojm" if args.model == "no_jm" else args.model,
        phi_order=phi_order,
        robust=args.robust,
        ci=args.ci,
        use_labels=not args.no_labels,
        offset=args.offset,
        hold_settings={
            "velocity_threshold": args.velocity_threshold,
            "min_hold_s": args.min_hold,
            "trim_start_s": args.trim_start,
            "trim_end_s": args.trim_end,
        },
    )
    print(format_report(ident, recording.name))
    if args.show_poses:
        print()
        print(format_poses(ident))
    if out is not None:
        params = ident.to_params(
            source=recording.source, sha256=recording.sha256, l_m=recording.meta.l_m
        )
        write_params(out, params)
        print(f"wrote {out}")
    return 0
