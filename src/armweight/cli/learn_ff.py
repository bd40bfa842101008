"""Learn the feedforward term of FFTF (V(15)) or FFCM (V(16)) from logged blocks.

--stage fftf fits the force deficit F̂ − F against the theoretical force F̂ in blocks run under
BC (V Fig. 3a); --stage ffcm fits it against q in blocks run under FFTF (V Fig. 3b) and needs
the FFTF file those blocks used (--fftf), since FFCM is V(17) with both terms. Samples of the
pointing trials are used; those where the law faulted, fell back or saturated are excluded and
counted. Pooled over all logs by default (a population law), or --subject ID for one person.

example:
  armweight learn-ff bc_P*.parquet --stage fftf --out ff_fftf.json
  armweight learn-ff fftf_P*.parquet --stage ffcm --fftf ff_fftf.json --out ff_ffcm.json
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
    parser.add_argument("--stage", choices=("fftf", "ffcm"), required=True)
    parser.add_argument("--fftf", metavar="FF.json", help="the FFTF terms (for --stage ffcm)")
    parser.add_argument("--subject", help="learn an individual law for this subject only")
    parser.add_argument("--out", required=True, metavar="FF.json", help="where to write")
    return parser


def run(args) -> int:
    """Execute ``armweight learn-ff``.

    Parameters
    ----------
    args : argparse.Namespace
        From the parser of :func:`add_parser`: ``logs`` (paths of the block recordings), ``stage``
        (``fftf`` or ``ffcm``), ``fftf`` (path of the FFTF terms or None), ``subject`` (or None for
        the population) and ``out``.

    Returns
    -------
    int
        Exit code 0; a user error raises :class:`~armweight.errors.ArmweightError`.
    """
    from armweight.control.learning import learn_feedforward
    from armweight.errors import ArmweightError
    from armweight.io import file_sha256, read_params, read_recording, write_params
    from armweight.io.params import SCHEMA_VERSION, provenance

    out = check_output_path(
        args.out,
        suffixes={".json"},
        protect=[*args.logs, *([args.fftf] if args.fftf else [])],
        kind="feedforward",
    )
    if args.stage == "ffcm" and not args.fftf:
        raise ArmweightError("--stage ffcm needs --fftf FF.json: FFCM is V(17), with both terms")
    previous = read_params(args.fftf, kind="feedforward") if args.fftf else None
    # `bc_P*.parquet` also matches the EMG companions of the blocks: leave them out, say so.
    logs = [path for path in args.logs if not Path(path).stem.endswith("_emg")]
    if len(logs) < len(args.logs):
        print(f"skipped {len(args.logs) - len(logs)} EMG companion file(s) (*_emg)")
    recordings = [read_recording(path, required=("t", "q", "F")) for path in logs]
    fit = learn_feedforward(recordings, stage=args.stage, subject=args.subject)
    terms = {"fftf": None, "ffcm": None}
    if previous is not None:
        terms["fftf"] = previous.get("fftf")
    terms[args.stage] = fit.to_terms()
    params = {
        "schema_version": SCHEMA_VERSION,
        "kind": "feedforward",
        "stage": args.stage,
        **terms,
        "units": {
            "fftf": "torque = l_m * (slope * F_hat + intercept_N), F_hat in N",
            "ffcm": "torque = l_m * (slope_N_rad * q + intercept_N), q in rad",
        },
        "provenance": provenance(
            [*logs, *([args.fftf] if args.fftf else [])],
            sha256=[r.sha256 for r in recordings] + ([file_sha256(args.fftf)] if args.fftf else []),
        ),
    }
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
