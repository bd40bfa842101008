"""Learn the feedforward term of FFTF (V(15)), FFCM (V(16)) or FFDYN from logged blocks.

--stage fftf fits the force deficit F̂ − F against the theoretical force F̂ in blocks run under
BC (V Fig. 3a); --stage ffcm fits it against q in blocks run under FFTF (V Fig. 3b) and needs
the FFTF file those blocks used (--fftf), since FFCM is V(17) with both terms. --stage ffdyn
(beyond V) fits FFCM's remaining deficit against q, the smoothed acceleration and the smoothed
rate of F̂ in blocks run under FFCM (the inertia and delay V's lines cannot capture) and needs
the FFCM file those blocks used (--ffcm) and the loop's k_p (--kp, default 0.3). Samples of the
pointing trials are used; those where the law faulted, fell back or saturated are excluded and
counted. Pooled over all logs by default (a population law), or --subject ID for one person.

example:
  armweight learn-ff bc_P*.parquet --stage fftf --out ff_fftf.json
  armweight learn-ff fftf_P*.parquet --stage ffcm --fftf ff_fftf.json --out ff_ffcm.json
  armweight learn-ff ffcm_P*.parquet --stage ffdyn --ffcm ff_ffcm.json --out ff_ffdyn.json
"""

import argparse
import sys
from pathlib import Path

from armweight.cli._common import add_subcommand, check_output_path

__all__ = ["add_parser", "run"]


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``armweight learn-ff``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The ``armweight`` parser's subcommands (its ``add_subparsers()``), which ``learn-ff``
        joins with this module's docstring as its help.

    Returns
    -------
    argparse.ArgumentParser
        The ``learn-ff`` parser: LOG..., ``--stage``, ``--fftf FF.json``, ``--subject``, ``--out
        FF.json``.
    """
    parser = add_subcommand(subparsers, "learn-ff", sys.modules[__name__])
    parser.add_argument("logs", nargs="+", metavar="LOG", help="block recordings")
    parser.add_argument("--stage", choices=("fftf", "ffcm", "ffdyn"), required=True,
                        help="what to learn: fftf (from BC blocks), ffcm (from FFTF blocks, "
                             "with --fftf) or ffdyn (from FFCM blocks, with --ffcm)")  # fmt: skip
    parser.add_argument("--fftf", metavar="FF.json", help="the FFTF terms (for --stage ffcm)")
    parser.add_argument(
        "--ffcm",
        metavar="FF.json",
        help="the FFTF and FFCM terms the blocks ran with (for --stage ffdyn)",
    )
    parser.add_argument(
        "--kp",
        type=float,
        default=0.3,
        help="k_p of the blocks' law [N m/N] (for --stage ffdyn; default 0.3)",
    )
    parser.add_argument(
        "--cutoff-hz",
        type=float,
        default=None,
        help="corner of FFDYN's smoothed derivatives [Hz] (default 8)",
    )
    parser.add_argument("--subject", help="learn an individual law for this subject only")
    parser.add_argument("--out", required=True, metavar="FF.json", help="where to write")
    return parser


def run(args) -> int:
    """Execute ``armweight learn-ff``.

    Parameters
    ----------
    args : argparse.Namespace
        From the parser of :func:`add_parser`: ``logs`` (paths of the block recordings), ``stage``
        (``fftf``, ``ffcm`` or ``ffdyn``), ``fftf`` and ``ffcm`` (paths of the terms the blocks
        ran with, or None), ``kp`` and ``cutoff_hz`` (FFDYN's), ``subject`` (or None for the
        population) and ``out``.

    Returns
    -------
    int
        Exit code 0; a user error raises :class:`~armweight.errors.ArmweightError`.
    """
    from armweight.control.learning import FFDYN_CUTOFF_HZ, learn_feedforward, learn_ffdyn
    from armweight.errors import ArmweightError
    from armweight.io import file_sha256, read_params, read_recording, write_params
    from armweight.io.params import SCHEMA_VERSION, provenance

    given = {"fftf": args.fftf, "ffcm": getattr(args, "ffcm", None)}
    needed = {"fftf": None, "ffcm": "fftf", "ffdyn": "ffcm"}[args.stage]
    for name, path in given.items():
        if path and name != needed:
            raise ArmweightError(
                f"--{name} is for --stage {'ffcm' if name == 'fftf' else 'ffdyn'}; "
                f"--stage {args.stage} takes {'--' + needed if needed else 'no earlier terms'}"
            )
    if needed and not given[needed]:
        why = {"fftf": "FFCM is V(17), with both terms",
               "ffcm": "FFDYN adds to the FFCM law those blocks ran"}[needed]  # fmt: skip
        raise ArmweightError(f"--stage {args.stage} needs --{needed} FF.json: {why}")
    earlier = given[needed] if needed else None
    out = check_output_path(
        args.out,
        suffixes={".json"},
        protect=[*args.logs, *([earlier] if earlier else [])],
        kind="feedforward",
    )
    previous = read_params(earlier, kind="feedforward") if earlier else None
    if args.stage == "ffdyn" and not (previous.get("fftf") and previous.get("ffcm")):
        raise ArmweightError(f"{earlier}: --ffcm needs a file with both the FFTF and FFCM terms")
    # `bc_P*.parquet` also matches the EMG companions of the blocks: leave them out, say so.
    logs = [path for path in args.logs if not Path(path).stem.endswith("_emg")]
    if len(logs) < len(args.logs):
        print(f"skipped {len(args.logs) - len(logs)} EMG companion file(s) (*_emg)")
    recordings = [read_recording(path, required=("t", "q", "F")) for path in logs]
    if args.stage == "ffdyn":
        cutoff = FFDYN_CUTOFF_HZ if args.cutoff_hz is None else args.cutoff_hz
        fit = learn_ffdyn(recordings, kp=args.kp, cutoff_hz=cutoff, subject=args.subject)
    else:
        if args.cutoff_hz is not None:
            raise ArmweightError("--cutoff-hz is for --stage ffdyn")
        fit = learn_feedforward(recordings, stage=args.stage, subject=args.subject)
    terms = {"fftf": None, "ffcm": None}
    if previous is not None:
        terms.update({k: previous.get(k) for k in ("fftf", "ffcm")})
    terms[args.stage] = fit.to_terms()
    params = {
        "schema_version": SCHEMA_VERSION,
        "kind": "feedforward",
        "stage": args.stage,
        **terms,
        "units": {
            "fftf": "torque = l_m * (slope * F_hat + intercept_N), F_hat in N",
            "ffcm": "torque = l_m * (slope_N_rad * q + intercept_N), q in rad",
            "ffdyn": "torque = l_m * (1 + kp / l_m) * (intercept_N + slope_N_rad * q + "
            "accel_Ns2_rad * a + rate_s * dF_hat/dt), a and dF_hat/dt smoothed at cutoff_hz",
        },
        "provenance": provenance(
            [*logs, *([earlier] if earlier else [])],
            sha256=[r.sha256 for r in recordings] + ([file_sha256(earlier)] if earlier else []),
        ),
    }
    if args.stage == "ffdyn":
        print(
            f"FFDYN terms ({fit.population}, {fit.n_recordings} clusters, {fit.n_samples} "
            f"samples, {fit.n_excluded} excluded; {fit.cutoff_hz:g} Hz, k_p {fit.kp:g}; "
            f"intervals: {fit.ci_method}):"
        )
        units = {"intercept_N": "N", "slope_N_rad": "N/rad", "accel_Ns2_rad": "N s^2/rad",
                 "rate_s": "s"}  # fmt: skip
        for key, value in fit.coefficients.items():
            lo, hi = fit.ci95[key]
            print(f"  {key:<14}{value:+.4f} {units[key]:<10} 95% CI [{lo:+.4f}, {hi:+.4f}]")
        write_params(out, params)
        print(f"wrote {out}")
        return 0
    lo, hi = fit.ci95["slope"]
    ilo, ihi = fit.ci95["intercept_N"]
    unit = "N/N" if args.stage == "fftf" else "N/rad"
    print(
        f"{args.stage.upper()} line ({fit.population}, {fit.n_recordings} recordings, "
        f"{fit.n_samples} samples, {fit.n_excluded} excluded):\n"
        f"  slope     {fit.slope:+.4f} {unit}  95% CI [{lo:+.4f}, {hi:+.4f}] ({fit.ci_method})\n"
        f"  intercept {fit.intercept_N:+.4f} N    95% CI [{ilo:+.4f}, {ihi:+.4f}]"
    )
    write_params(out, params)
    print(f"wrote {out}")
    return 0
