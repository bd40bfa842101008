"""Analyse recordings into the tidy tables of both papers' figures and statistics.

Reads each recording and its sidecar, recognises its kind from the sidecar's `protocol`
(calibration, block, arm-calibration, efficacy, workspace), and writes CSV tables into DIR:
identification, calibration_holds, calibration_fits (V Tables 3-4, Fig. 6); tracking, static,
tracking_samples (V Figs 3, 7, 8); movements, traces (V Table 5, Fig. 9); emg_static,
emg_dynamic (V Figs 10-11); sensitivity (J); holding_torques, mei (J Figs 4-5); workspace,
workspace_outlines (J Table 4, Fig. 7); stats_tracking and stats_mei with 3 subjects or more;
and analysis.json (inputs and their SHA-256, version, date, notes). A block's or an efficacy
recording's EMG companion is found from its sidecar (`emg_file`); list only the recordings.
A session's MCAP file (`session run --mcap`) is read as the recording it was logged from.
Columns are in docs/formats.md ("Analysis tables"); `armweight report DIR` draws them.

example:
  armweight analyze calib_P*.csv block_P*_*.parquet --out results
  armweight report results
"""

import argparse
import sys

from armweight.cli._common import add_subcommand, check_output_folder

__all__ = ["add_parser", "run"]


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``armweight analyze``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The ``armweight`` parser's subcommands (its ``add_subparsers()``), which ``analyze``
        joins with this module's docstring as its help.

    Returns
    -------
    argparse.ArgumentParser
        The ``analyze`` parser: RECORDING..., ``--out DIR``, ``--min-subjects N``, ``--mei-reference
        METHOD``.
    """
    parser = add_subcommand(subparsers, "analyze", sys.modules[__name__])
    parser.add_argument(
        "recordings",
        nargs="+",
        metavar="RECORDING",
        help="recordings (.csv or .parquet) with their JSON sidecars, or a session's .mcap "
        "(session run --mcap)",
    )
    parser.add_argument(
        "--out",
        required=True,
        metavar="DIR",
        help="folder of the tables (created if its parent exists)",
    )
    parser.add_argument(
        "--min-subjects",
        type=int,
        default=3,
        metavar="N",
        help="fewest subjects for the statistics (default 3)",
    )
    parser.add_argument(
        "--mei-reference",
        default="equilibrium",
        metavar="METHOD",
        help="method the others are compared with (default equilibrium, as J)",
    )
    return parser


def _output_dir(out, recordings):
    """The output folder, checked (and created) before any work."""
    import os
    from pathlib import Path

    from armweight.analysis import output_paths
    from armweight.errors import ArmweightError
    from armweight.io import sidecar_path

    out = check_output_folder(out)
    parent = out.parent if str(out.parent) else Path(".")
    if not out.exists():
        if not parent.is_dir():
            raise ArmweightError(f"--out {out}: folder {parent} does not exist; create it first")
        try:
            out.mkdir()
        except OSError as error:
            raise ArmweightError(f"cannot create {out}: {error.strerror}") from None
    if not os.access(out, os.W_OK):
        raise ArmweightError(f"output folder {out} is not writable")
    protected = {Path(r).resolve() for r in recordings}
    protected |= {sidecar_path(r).resolve() for r in recordings}
    for path in output_paths(out).values():
        if path.resolve() in protected:
            raise ArmweightError(
                f"output {path} would overwrite the input {path.name}; choose another --out"
            )
    return out


def run(args) -> int:
    """Execute ``armweight analyze``.

    Parameters
    ----------
    args : argparse.Namespace
        From the parser of :func:`add_parser`: ``recordings`` (paths of the recordings), ``out``
        (the tables' folder), ``min_subjects`` (fewest subjects for the statistics) and
        ``mei_reference`` (a method's name).

    Returns
    -------
    int
        Exit code 0; a user error raises :class:`~armweight.errors.ArmweightError`.
    """
    from pathlib import Path

    from armweight.analysis import analyze_recordings, write_analysis
    from armweight.errors import ArmweightError

    if args.min_subjects < 2:
        raise ArmweightError(f"--min-subjects must be at least 2, got {args.min_subjects}")
    created = not Path(args.out).exists()
    out = _output_dir(args.out, args.recordings)
    try:
        analysis = analyze_recordings(
            args.recordings,
            min_subjects=args.min_subjects,
            mei_reference=args.mei_reference,
            progress=print,
        )
        written = write_analysis(analysis, out)
    except BaseException:
        # A failed run leaves no empty folder behind (a folder that existed is kept).
        if created and out.is_dir() and not any(out.iterdir()):
            out.rmdir()
        raise
    for name, table in analysis.tables.items():
        print(f"wrote {out / (name + '.csv')} ({len(table)} rows)")
    for note in analysis.notes:
        print(f"note: {note}")
    print(f"wrote {written[-1]}")
    return 0
