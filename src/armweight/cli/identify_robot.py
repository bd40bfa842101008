"""Identify the robot's own dynamics for its compensation, V(14), from a run without a user.

Fits tau_motor = M·q'' + a·cos q + b·sin q + τ_C·tanh(q'/ω_C) + ν·q' by linear least squares,
with the velocity low-passed at 5 Hz and the acceleration differentiated from it (V section
2.3.2), and prints each parameter with a 95 % interval (Newey–West, the residuals being
correlated). --out writes the robot_dynamics file that `make_law(robot=...)` reads.

example:
  armweight simulate robot-excitation --out robot_run.csv
  armweight identify-robot robot_run.csv --out robot.json
"""

import argparse
import sys

from armweight.cli._common import add_subcommand, params_output, positive_float

__all__ = ["add_parser", "run"]


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``armweight identify-robot``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The ``armweight`` parser's subcommands (its ``add_subparsers()``), which ``identify-robot``
        joins with this module's docstring as its help.

    Returns
    -------
    argparse.ArgumentParser
        The ``identify-robot`` parser: RUN, ``--out ROBOT.json``, ``--cutoff HZ``.
    """
    parser = add_subcommand(subparsers, "identify-robot", sys.modules[__name__])
    parser.add_argument("recording", metavar="RUN", help="recording with t, q, tau_motor")
    parser.add_argument("--out", metavar="ROBOT.json", help="write the parameters here")
    parser.add_argument("--cutoff", type=positive_float, default=5.0, metavar="HZ",
                        help="low-pass of the velocity (default 5 Hz, as V)")  # fmt: skip
    return parser


def run(args) -> int:
    """Execute ``armweight identify-robot``.

    Parameters
    ----------
    args : argparse.Namespace
        From the parser of :func:`add_parser`: ``recording`` (path of the run without a user),
        ``out`` (path or None) and ``cutoff`` (the velocity's low-pass cutoff [Hz]).

    Returns
    -------
    int
        Exit code 0; a user error raises :class:`~armweight.errors.ArmweightError`.
    """
    from armweight.errors import ArmweightError
    from armweight.identify.robot import identify_robot
    from armweight.io import read_recording, write_params

    out = params_output(args.out, args.recording, "robot_dynamics")
    recording = read_recording(args.recording, required=("t", "q", "tau_motor"))
    protocol = recording.meta.protocol.name if recording.meta.protocol else None
    if "F" in recording.data or protocol not in (None, "robot-excitation"):
        raise ArmweightError(
            f"{recording.name}: this run has a user attached (an F column or a "
            f"{protocol or 'user'} protocol); V(14) is identified from the robot alone"
        )
    fit = identify_robot(
        recording.t, recording.q, recording.data["tau_motor"].to_numpy(), cutoff_hz=args.cutoff
    )
    print(
        f"{recording.name}: {fit.n_samples} samples, V(14) fit, RMS residual "
        f"{fit.rmse_Nm:.4f} N·m, R² {fit.r2:.4f}, condition number {fit.condition_number:.3g}"
    )
    print()
    print(f"{'parameter':<18}{'value':>12}  {'95% CI':<26}unit")
    for row in fit.table.itertuples(index=False):
        ci = f"[{row.ci_low:.5f}, {row.ci_high:.5f}]"
        print(f"{row.parameter:<18}{row.value:>12.5f}  {ci:<26}{row.unit}")
    if out is not None:
        write_params(out, fit.to_params(source=recording.source, sha256=recording.sha256))
        print(f"wrote {out}")
    return 0
