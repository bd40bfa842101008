"""Drive a device through a protocol: the session's commands (list the protocols).

A protocol is a TOML file compiled into the host's schedule before the loop starts
(docs/session.md, "Protocols as data"); the shipped ones reproduce V's and J's protocols.

subcommands:
  list    the shipped protocols: device, recording they produce, duration, source

example:
  armweight session list
"""

import argparse
import sys

from armweight.cli._common import add_subcommand

__all__ = ["add_parser", "run"]


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``armweight session`` and its subcommands.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The ``armweight`` parser's subcommands (its ``add_subparsers()``), which ``session``
        joins with this module's docstring as its help.

    Returns
    -------
    argparse.ArgumentParser
        The ``session`` parser, whose subcommands (``list``) each set ``run``.
    """
    parser = add_subcommand(subparsers, "session", sys.modules[__name__])
    commands = parser.add_subparsers(dest="session_command", metavar="SUBCOMMAND", required=True,
                                     parser_class=type(parser))  # fmt: skip
    # One function per subcommand: it registers its parser and sets its ``run``.
    for register in (_add_list,):
        register(commands)
    return parser


def run(args) -> int:
    """Execute ``armweight session``: each subcommand sets its own ``run``, so this one only
    answers a namespace without one.

    Parameters
    ----------
    args : argparse.Namespace
        From the parser of :func:`add_parser`.

    Returns
    -------
    int
        Never returns: a session needs a subcommand.
    """
    from armweight.errors import ArmweightError

    raise ArmweightError("give a subcommand: list (see armweight session -h)")


def _add_list(commands) -> None:
    parser = commands.add_parser(
        "list",
        help="the shipped protocols",
        description="The shipped protocols (armweight/data/protocols/): name, device kind, "
        "the recording's protocol they produce, duration at the defaults (approach included, "
        "1 kHz) and description with the source.\n\nexample:\n  armweight session list",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.set_defaults(run=_run_list)


def _run_list(args) -> int:
    from armweight.session.protocols import list_protocols

    table = list_protocols()
    rows = [("name", "device", "produces", "duration", "description")]
    rows += [(r.name, r.device, r.produces, f"{r.duration_s:g} s", r.description)
             for r in table.itertuples(index=False)]  # fmt: skip
    widths = [max(len(row[k]) for row in rows) for k in range(4)]
    for row in rows:
        print("  ".join(cell.ljust(w) for cell, w in zip(row[:4], widths, strict=True)), row[4])
    return 0
