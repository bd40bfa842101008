"""The ``armweight`` command: one subcommand per module, each a thin layer over the library.

Every subcommand module exposes ``add_parser(subparsers)`` and ``run(args) -> int``; its help
text is its docstring. User errors (:class:`armweight.ArmweightError`) end with one line on
stderr and exit code 2; no output file is left half-written. :func:`main` runs it in-process.

Identification
--------------
identify           -- a user's sagittal weight (m_eq, φ_h) from a calibration, V(10)–V(11)
identify-robot     -- the robot's own dynamics, V(14), from a run without a user
identify-arm       -- a user's arm weight on a multi-DoF robot with one of J's methods
sensitivity        -- J's sensitivity analysis of Full and Equilibrium over a calibration

Control
-------
learn-ff           -- the FFTF (V(15)) or FFCM (V(16)) feedforward line from logged blocks
replay             -- a law run open-loop over a recorded block, beside the recorded torque

Recordings in
-------------
convert            -- lab files (C3D, Vicon, Delsys, XDF, EDF/BDF, ROS 2 bags) to a recording
emg                -- V's normalised EMG envelope and J's SRE of a recording's EMG

Simulation
----------
simulate           -- a protocol on a MuJoCo device with a virtual participant
synth-calibration  -- a calibration generated from V(7) with noise

Tables and report
-----------------
analyze            -- the tidy tables of both papers' figures and statistics
report             -- one self-contained HTML page from those tables

The study
---------
study              -- both papers' experiments on virtual participants, and one report

Sessions on a device
--------------------
session list       -- the shipped protocols, compiled for the session host
session run        -- a protocol on a device in real time, recorded
session recover    -- the recording of a session whose host died, from its journal
device serve       -- a virtual device in real time behind the UDP device protocol

Examples
--------
>>> main(["--version"])  # doctest: +ELLIPSIS
armweight ...
0
"""

import argparse
import os
import sys
import warnings

from armweight.cli import (
    analyze,
    convert,
    device,
    emg,
    identify,
    identify_arm,
    identify_robot,
    learn_ff,
    replay,
    report,
    sensitivity,
    session,
    simulate,
    study,
    synth_calibration,
)
from armweight.errors import ArmweightError, path_problem, shown_path

__all__ = ["main"]

_COMMANDS = (
    analyze,
    convert,
    device,
    emg,
    identify,
    identify_arm,
    identify_robot,
    learn_ff,
    replay,
    report,
    sensitivity,
    session,
    simulate,
    study,
    synth_calibration,
)


class _OneLineParser(argparse.ArgumentParser):
    """A subcommand's parser whose errors are one line, as every other error of armweight."""

    def error(self, message):
        """Print ``message`` on one line with where the usage is, and exit with code 2.

        Parameters
        ----------
        message : str
            argparse's description of the mistake.
        """
        self.exit(2, f"{self.prog}: error: {_one_line(message)}; see usage: {self.prog} -h\n")


def _parser() -> argparse.ArgumentParser:
    from armweight import __version__

    parser = argparse.ArgumentParser(
        prog="armweight",
        description="Arm weight support for upper-limb exoskeletons: identify, compensate, "
        "evaluate. Units are SI and radians everywhere; formats are in docs/formats.md.",
    )
    parser.add_argument("--version", action="store_true", help="print the version and exit")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_OneLineParser)
    for module in _COMMANDS:
        module.add_parser(sub)
    parser.set_defaults(_version=__version__)
    return parser


def main(argv=None) -> int:
    """Run the ``armweight`` command line with ``argv`` (default ``sys.argv[1:]``).

    Parameters
    ----------
    argv : list of str, optional
        The arguments after the program name, e.g. ``["identify", "calib.csv"]``; default
        ``sys.argv[1:]``.

    Returns
    -------
    int
        Exit code: 0 on success, 2 on a user error, 1 when the system refused a file (a full
        disk), 130 when interrupted.
    """
    parser = _parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exit_:
        return int(exit_.code or 0)
    if args.version:
        print(f"armweight {args._version}")
        return 0
    if args.command is None:
        parser.print_help()
        return 2
    try:
        with warnings.catch_warnings():
            from armweight.io.recording import RecordingNote

            warnings.simplefilter("always", RecordingNote)
            warnings.showwarning = _show_note(warnings.showwarning)
            return int(args.run(args) or 0)
    except ArmweightError as error:
        print(f"armweight {args.command}: error: {_one_line(error)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"armweight {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader went away (`armweight identify ... | head`): not an error of ours.
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - silences the flush at exit
        return 0
    except OSError as error:
        # The system refused a file (a full disk, a name too long, a link loop) where no check
        # of ours foresaw it: one line, not a traceback.
        where = f"{shown_path(error.filename)}: " if error.filename else ""
        print(f"armweight {args.command}: error: {where}{path_problem(error)}", file=sys.stderr)
        return 1


# The longest error message printed; the sources keep theirs shorter, this is a safety net.
_MAX_MESSAGE = 400


def _one_line(error) -> str:
    """An error's message on one line (whitespace collapsed), cut to ``_MAX_MESSAGE``."""
    text = " ".join(str(error).split())
    return text if len(text) <= _MAX_MESSAGE else text[: _MAX_MESSAGE - 3] + "..."


def _show_note(show):
    """A ``warnings.showwarning`` that prints a :class:`~armweight.io.RecordingNote` as one
    ``note:`` line on stdout and passes any other warning to ``show``."""
    from armweight.io.recording import RecordingNote

    def showwarning(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, RecordingNote):
            print(f"note: {message}")
        else:
            show(message, category, filename, lineno, file, line)

    return showwarning
