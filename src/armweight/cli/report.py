"""Write one self-contained HTML report from the tables of `armweight analyze`.

Reads the CSV tables in DIR and writes DIR/index.html with every figure embedded (PNG in the
page itself: no other file, no network), mirroring the papers' figures: the fits with and
without joint misalignment (V Fig. 6), the tracking error against the theoretical force and
against q (V Fig. 3), the MAE per law (V Figs 7-8), movement traces (V Fig. 9), EMG of the
static holds and of the agonist bursts (V Figs 10-11), J's sensitivity estimates, the MEI per
pose and method beside the residual holding torques (J Figs 4-5), the workspace outlines
(J Fig. 7) and the statistics tables. A section appears only when its tables exist; the page
lists what is missing.

example:
  armweight analyze calib_P*.csv block_P*_*.parquet --out results
  armweight report results
  armweight report results --title "Pilot, 3 participants"
"""

import argparse
import sys

from armweight.cli._common import add_subcommand

__all__ = ["add_parser", "run"]


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``armweight report``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The ``armweight`` parser's subcommands (its ``add_subparsers()``), which ``report``
        joins with this module's docstring as its help.

    Returns
    -------
    argparse.ArgumentParser
        The ``report`` parser: DIR, ``--title``.
    """
    parser = add_subcommand(subparsers, "report", sys.modules[__name__])
    parser.add_argument("directory", metavar="DIR", help="folder written by armweight analyze")
    parser.add_argument("--title", default=None, help="page title (default: armweight report)")
    return parser


def run(args) -> int:
    """Execute ``armweight report``.

    Parameters
    ----------
    args : argparse.Namespace
        From the parser of :func:`add_parser`: ``directory`` (the folder ``armweight analyze``
        wrote) and ``title`` (or None).

    Returns
    -------
    int
        Exit code 0; a user error raises :class:`~armweight.errors.ArmweightError`.
    """
    from armweight.report.html import write_report

    options = {} if args.title is None else {"title": args.title}
    path = write_report(args.directory, **options)
    print(f"wrote {path}")
    return 0
