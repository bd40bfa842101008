"""Write a synthetic calibration recording generated from the weight model V(7) with noise.

V's protocol: the robot holds n poses equally spread over [-85.94°, 39.53°] for 5 s each, moving
between them with minimum-jerk profiles, at 1 kHz; the force is V(7) plus Gaussian noise (white,
or AR(1) with --ar1) after a first-order settling. The truth is stored in the JSON sidecar under
"truth". For testing identification; controllers are judged on the MuJoCo simulator instead.

example:
  armweight synth-calibration calib.csv --m-eq 1.93 --phi 0.21 --seed 1
  armweight synth-calibration calib.parquet --ar1 0.99 --labels
"""

import argparse
import sys

from armweight.cli._common import add_subcommand, check_output_path, positive_float

__all__ = ["add_parser", "run"]


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``armweight synth-calibration``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The ``armweight`` parser's subcommands (its ``add_subparsers()``), which
        ``synth-calibration`` joins with this module's docstring as its help.

    Returns
    -------
    argparse.ArgumentParser
        The ``synth-calibration`` parser: OUT, ``--m-eq``, ``--phi``, the holds' number and
        durations, the noise, ``--labels``, ``--l`` and ``--seed``.
    """
    parser = add_subcommand(subparsers, "synth-calibration", sys.modules[__name__])
    parser.add_argument("out", metavar="OUT", help="recording to write (.csv or .parquet)")
    parser.add_argument("--m-eq", type=positive_float, default=1.93, help="m_eq [kg] (1.93)")
    parser.add_argument(
        "--phi",
        type=float,
        nargs="+",
        default=[0.21],
        metavar="C",
        help="φ_h [rad] (0.21), or polynomial coefficients c0 c1 [c2] of φ_h(q)",
    )
    parser.add_argument("--poses", type=int, default=20, help="number of holds (20)")
    parser.add_argument("--hold", type=positive_float, default=5.0, help="hold duration [s] (5)")
    parser.add_argument("--move", type=positive_float, default=1.5, help="move duration [s] (1.5)")
    parser.add_argument("--rate", type=positive_float, default=1000.0, help="sampling [Hz] (1000)")
    parser.add_argument("--noise", type=float, default=0.25, help="force noise std [N] (0.25)")
    parser.add_argument("--ar1", type=float, default=0.0, help="AR(1) coefficient of the noise")
    parser.add_argument(
        "--sensor-offset",
        type=float,
        default=0.0,
        metavar="N",
        help="constant offset of an untared force sensor [N] (0); identify --offset fits it",
    )
    parser.add_argument("--labels", action="store_true", help="add a `pose` column")
    parser.add_argument("--l", type=positive_float, default=0.3, help="lever arm l [m] (0.3)")
    parser.add_argument("--seed", type=int, default=0, help="random seed (0)")
    return parser


def run(args) -> int:
    """Execute ``armweight synth-calibration``.

    Parameters
    ----------
    args : argparse.Namespace
        From the parser of :func:`add_parser`: ``out`` (path), ``m_eq`` [kg], ``phi`` (φ_h [rad] or
        the coefficients of φ_h(q)), ``poses`` (number of holds), ``hold`` and ``move`` [s],
        ``rate`` [Hz], ``noise`` [N], ``ar1``, ``sensor_offset`` [N], ``labels``, ``l`` [m] and
        ``seed``.

    Returns
    -------
    int
        Exit code 0; a user error raises :class:`~armweight.errors.ArmweightError`.
    """
    from armweight.errors import ArmweightError
    from armweight.identify.sagittal import MIN_HOLDS
    from armweight.io import write_recording
    from armweight.sim import synthetic_calibration

    out = check_output_path(args.out, suffixes={".csv", ".parquet", ".pq"})
    if args.poses < MIN_HOLDS:
        raise ArmweightError(
            f"--poses {args.poses}: identify needs at least {MIN_HOLDS} holds; give "
            f"--poses {MIN_HOLDS} or more (V: 20)"
        )
    phi = args.phi[0] if len(args.phi) == 1 else tuple(args.phi)
    recording = synthetic_calibration(
        m_eq=args.m_eq,
        phi=phi,
        n_poses=args.poses,
        hold_s=args.hold,
        move_s=args.move,
        rate_hz=args.rate,
        force_noise_N=args.noise,
        force_noise_ar1=args.ar1,
        sensor_offset_N=args.sensor_offset,
        pose_labels=args.labels,
        l_m=args.l,
        seed=args.seed,
    )
    write_recording(recording, out)
    print(f"wrote {out} ({len(recording.data)} samples, {args.poses} poses)")
    return 0
