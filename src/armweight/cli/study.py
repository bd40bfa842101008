"""Run both papers' experiments on virtual participants and write one report.

V (sessions 1 to 3: calibration, identification with and without JM, BC blocks, learned FFTF,
FFTF blocks, learned FFCM, the validation session) and J (the 27-pose sensitivity cohort, the
cohort's estimation poses, the 5-pose efficacy protocol with Average, Full and Equilibrium) on
the MuJoCo devices. Participants run in parallel on all cores (--workers), or on a Dask cluster
(--scheduler). Stages whose outputs exist for the same inputs are skipped: run it again to
resume. The report is DIR/index.html (open it in a browser), the tables are in DIR/tables,
the headline table in DIR/headline.csv.

example:
  armweight study --quick --out out/study
  armweight study --participants 19 --seed 1 --workers 2 --out out/study19
  armweight study --quick --extra offset --out out/study-offset
"""

import argparse
import sys
from pathlib import Path

from armweight.cli._common import add_subcommand, check_output_folder

__all__ = ["add_parser", "run"]


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``armweight study``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The ``armweight`` parser's subcommands (its ``add_subparsers()``), which ``study``
        joins with this module's docstring as its help.

    Returns
    -------
    argparse.ArgumentParser
        The ``study`` parser: ``--out DIR``, ``--participants N``, ``--seed``, ``--quick``,
        ``--workers W``, ``--scheduler ADDRESS``.
    """
    parser = add_subcommand(subparsers, "study", sys.modules[__name__])
    parser.add_argument("--out", required=True, metavar="DIR", help="output directory")
    parser.add_argument(
        "--participants",
        type=int,
        default=None,
        metavar="N",
        help="participants per session (default 19, V's validation; --quick: 3)",
    )
    parser.add_argument("--seed", type=int, default=0, help="master seed (default 0)")
    parser.add_argument(
        "--quick",
        action="store_true",
        help="short protocols (6 movements a block, 2 sensitivity arms)",
    )
    parser.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="W",
        help="local worker processes (default: all cores)",
    )
    parser.add_argument(
        "--extra",
        default="",
        metavar="NAME[,NAME]",
        help="conditions beyond the papers to add, comma-separated: offset (an untared "
        "sensor, identified without and with --offset), partial (partial support against "
        "full), ffdyn (FFDYN against FFCM), arm-feedback (J's methods with V's force feedback "
        "per joint); their headline rows say so",
    )
    parser.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="Dask scheduler (tcp://host:8786) instead of local processes",
    )
    return parser


def run(args) -> int:
    """Execute ``armweight study``.

    Parameters
    ----------
    args : argparse.Namespace
        From the parser of :func:`add_parser`: ``out`` (folder), ``participants`` (per session, or
        None for the default), ``seed`` (master seed), ``quick``, ``extra`` (comma-separated
        conditions beyond the papers), ``workers`` (or None: all cores) and ``scheduler`` (a
        Dask scheduler's address or None).

    Returns
    -------
    int
        Exit code 0; a user error raises :class:`~armweight.errors.ArmweightError`.
    """
    import shutil
    import time

    from armweight.errors import ArmweightError, check_seed
    from armweight.executor import make_executor
    from armweight.study import StudyConfig, run_study
    from armweight.study.headline import format_headline

    check_seed(args.seed)
    if args.workers is not None and args.workers < 1:
        raise ArmweightError(f"--workers must be at least 1, got {args.workers}")
    if args.participants is None:
        participants = 3 if args.quick else 19
    else:
        participants = args.participants
    config = StudyConfig(participants=participants, seed=args.seed, quick=args.quick,
                         extras=tuple(args.extra.split(",")))  # fmt: skip
    out = _check_out(args.out)
    start = time.perf_counter()
    executor = make_executor(args.workers, scheduler=args.scheduler)
    try:
        created = _make_out(out)
        try:
            tables = run_study(out, config, executor, log=lambda line: print(line, file=sys.stderr))
        except BaseException:
            _remove_if_empty(created)
            raise
    finally:
        executor.close()
    columns = shutil.get_terminal_size((100, 24)).columns
    print(format_headline(tables["headline"], width=max(60, columns - 1)))
    wall = time.perf_counter() - start
    simulated, skipped = tables["simulated_s"], tables["stages_skipped"]
    speed = (
        f"{simulated:.0f} s simulated, {simulated / wall:.1f}× real time"
        if not skipped
        else f"resumed: {len(skipped)} stages were up to date"
    )
    print(
        f"\n{config.participants} participants per session, {wall:.0f} s wall ({speed})"
        f"\nreport: {out / 'index.html'}\ntables: {out / 'tables'}"
    )
    return 0


def _check_out(text) -> Path:
    """``--out`` as a path, refused (one line) when it is empty or sits under a file."""
    from armweight.errors import ArmweightError

    if not str(text).strip():
        raise ArmweightError("--out is empty; give the study's folder (e.g. --out out/study)")
    return check_output_folder(text)


def _make_out(out: Path) -> list:
    """Create ``out`` (and its missing parents) and check that a file can be written in it.

    Returns the folders this call created, deepest first; a folder that cannot be created or
    written is an :class:`~armweight.errors.ArmweightError` (read-only disk, no permission).
    """
    import tempfile

    from armweight.errors import ArmweightError

    missing = [p for p in (out, *out.parents) if not p.exists()]
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=out):
            pass  # creating the file is the check: a read-only disk refuses it here
    except OSError as error:
        _remove_if_empty(missing)
        reason = error.strerror or type(error).__name__
        raise ArmweightError(f"cannot write the study into {out}: {reason}") from None
    return missing


def _remove_if_empty(folders) -> None:
    """Remove those of ``folders`` (deepest first) that are still empty."""
    for folder in folders:
        if not folder.is_dir():
            continue
        try:
            folder.rmdir()
        except OSError:
            return
