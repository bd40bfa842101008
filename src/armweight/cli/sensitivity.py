"""Sensitivity analysis of the Full and Equilibrium estimates over a multi-DoF calibration (J).

Estimates Equilibrium at every hold and Full at every pair of holds (351 pairs for J's 27
poses), their standard deviation over time (--window seconds) and over poses, marks singular
pose pairs, and picks the best pose and pose pair: support forces within --delta-f of the force
measured in the direction of gravity, and closest to the mean of all estimates. Writes the
table (CSV) and a figure (PNG) of the estimates.

example:
  armweight sensitivity calib27.csv --out sensitivity.csv --figure sensitivity.png
"""

import argparse
import sys

from armweight.cli._common import add_subcommand, check_output_path, positive_float

__all__ = ["add_parser", "run"]


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``armweight sensitivity``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The ``armweight`` parser's subcommands (its ``add_subparsers()``), which ``sensitivity``
        joins with this module's docstring as its help.

    Returns
    -------
    argparse.ArgumentParser
        The ``sensitivity`` parser: CALIB, ``--robot``, ``--device``, ``--window S``, ``--delta-f
        N``, ``--out TABLE.csv``, ``--figure FIGURE.png``.
    """
    parser = add_subcommand(subparsers, "sensitivity", sys.modules[__name__])
    parser.add_argument("calib", metavar="CALIB", help="multi-DoF calibration with pose labels")
    parser.add_argument("--robot", metavar="ROBOT.urdf", help="default: the shipped ARMin-like")
    parser.add_argument("--device", metavar="DEVICE.toml",
                        help="the robot's device file (cuff frames, segments); default the "
                             "ARMin-like robot's")  # fmt: skip
    parser.add_argument("--window", type=positive_float, default=1.0, metavar="S",
                        help="window of the temporal analysis (default 1 s)")  # fmt: skip
    parser.add_argument("--delta-f", type=positive_float, default=4.0, metavar="N",
                        help="J's force threshold (default 4 N)")  # fmt: skip
    parser.add_argument(
        "--out",
        required=True,
        metavar="TABLE.csv",
        help="the sensitivity table to write, one row per pose and axis",
    )
    parser.add_argument(
        "--figure", metavar="FIGURE.png", help="also draw the table as a figure (PNG)"
    )
    return parser


def run(args) -> int:
    """Execute ``armweight sensitivity``.

    Parameters
    ----------
    args : argparse.Namespace
        From the parser of :func:`add_parser`: ``calib`` (path), ``robot`` and ``device`` (paths or
        None), ``window`` [s], ``delta_f`` (J's force threshold [N]), ``out`` and ``figure`` (paths;
        figure or None).

    Returns
    -------
    int
        Exit code 0; a user error raises :class:`~armweight.errors.ArmweightError`.
    """
    from armweight.arm import ArmRobot, sensitivity_analysis
    from armweight.io import atomic_path, read_recording
    from armweight.report.sensitivity import plot_sensitivity

    out = check_output_path(args.out, suffixes={".csv"}, protect=(args.calib,))
    figure = check_output_path(args.figure, suffixes={".png"}) if args.figure else None
    robot = ArmRobot(args.robot, args.device)
    recording = read_recording(args.calib, required=("t",))
    result = sensitivity_analysis(recording, robot, window_s=args.window,
                                  delta_f_N=args.delta_f)  # fmt: skip
    with atomic_path(out) as tmp:
        result.estimates.to_csv(tmp, index=False)
    print(result.summary.round(3).to_string(index=False))
    print(f"wrote {out}")
    if figure is not None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(1, 2, figsize=(10, 4.2), constrained_layout=True)
        for ax, method in zip(axes, ("equilibrium", "full"), strict=True):
            plot_sensitivity(result, method=method, ax=ax)
        with atomic_path(figure) as tmp:
            fig.savefig(tmp, dpi=120)
        plt.close(fig)
        print(f"wrote {figure}")
    return 0
