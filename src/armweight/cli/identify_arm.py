"""Identify a user's arm weight on a multi-DoF robot with one of J's methods.

average      masses and centres of mass from anthropometric tables (de Leva 1996 or Winter 2009)
             given --height-m, --mass-kg and --sex, centres of mass on the segment axes (J(1)-(2))
full         mass and 3-D centre of mass per segment from the cuff wrenches of two holds (J(3)-(4))
equilibrium  one vertical support force per cuff from one hold, weighted least squares (J(5)-(7))

CALIB has t, q_<joint> for each actuated URDF joint, the wrench by the user on the robot at each
cuff (<cuff>_fx, _fy, _fz [N], _tx, _ty, _tz [N·m], in the cuff frame) and pose labels. --robot
and --device default to the shipped ARMin-like robot. --out writes the arm_weight file that
`armweight.arm.load_arm_model` reads.

example:
  armweight identify-arm calib.csv --method full --out arm.json
  armweight identify-arm calib.csv --method average --height-m 1.76 --mass-kg 70 --sex male
"""

import argparse
import sys

from armweight.cli._common import add_subcommand, params_output, positive_float

__all__ = ["add_parser", "run"]


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``armweight identify-arm``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The ``armweight`` parser's subcommands (its ``add_subparsers()``), which ``identify-arm``
        joins with this module's docstring as its help.

    Returns
    -------
    argparse.ArgumentParser
        The ``identify-arm`` parser: CALIB, ``--method``, ``--robot``, ``--device``, the subject's
        measures, ``--table``, ``--poses``, the support levels and ``--out``.
    """
    parser = add_subcommand(subparsers, "identify-arm", sys.modules[__name__])
    parser.add_argument("calib", metavar="CALIB", help="multi-DoF calibration recording")
    parser.add_argument("--method", choices=("average", "full", "equilibrium"), required=True,
                        help="J's method: average (anthropometric tables, J(1)-J(3)), full (two "
                             "poses, J(4)-J(6)) or equilibrium (one pose, J(7))")  # fmt: skip
    parser.add_argument("--robot", metavar="ROBOT.urdf", help="default: the shipped ARMin-like")
    parser.add_argument("--device", metavar="DEVICE.toml", help="frames of the cuffs, segments")
    parser.add_argument("--height-m", type=positive_float, help="stature [m] (average)")
    parser.add_argument("--mass-kg", type=positive_float, help="body mass [kg] (average)")
    parser.add_argument("--sex", choices=("male", "female"), help="(average)")
    parser.add_argument("--table", choices=("de_leva", "winter"), default="de_leva",
                        help="the anthropometric table of the average method: de_leva (default) "
                             "or winter")  # fmt: skip
    parser.add_argument("--poses", type=int, nargs="+", metavar="K",
                        help="the holds to use, by their pose label (full: two, equilibrium: "
                             "one)")  # fmt: skip
    parser.add_argument("--support-upper-arm", type=float, default=1.0, metavar="ALPHA",
                        help="support level of the upper arm in [0, 1] (default 1)")  # fmt: skip
    parser.add_argument("--support-forearm", type=float, default=1.0, metavar="ALPHA",
                        help="support level of forearm and hand (default 1)")  # fmt: skip
    parser.add_argument("--out", metavar="ARM.json", help="write the parameters here")
    return parser


def run(args) -> int:
    """Execute ``armweight identify-arm``.

    Parameters
    ----------
    args : argparse.Namespace
        From the parser of :func:`add_parser`: ``calib`` (path), ``method``, ``robot`` and
        ``device`` (paths or None), ``height_m`` [m], ``mass_kg`` [kg], ``sex``, ``table``,
        ``poses`` (hold indices), ``support_upper_arm`` and ``support_forearm`` (levels in [0, 1]),
        ``out``.

    Returns
    -------
    int
        Exit code 0; a user error raises :class:`~armweight.errors.ArmweightError`.
    """
    from armweight.arm import ArmRobot, identify_arm
    from armweight.errors import ArmweightError
    from armweight.io import read_recording, write_params
    from armweight.io.params import SCHEMA_VERSION, recording_provenance

    out = params_output(args.out, args.calib, "arm_weight")
    support = {"upper_arm": args.support_upper_arm, "forearm": args.support_forearm}
    for name, level in support.items():
        if not 0.0 <= level <= 1.0:
            raise ArmweightError(f"the {name} support level must be in [0, 1], got {level}")
    robot = ArmRobot(args.robot, args.device)
    recording = read_recording(args.calib, required=("t",))
    fit = identify_arm(recording, robot, method=args.method, height_m=args.height_m,
                       mass_kg=args.mass_kg, sex=args.sex, table=args.table,
                       poses=args.poses)  # fmt: skip
    print(
        f"{recording.name}: {args.method} on {robot.urdf.name} ({robot.nq} joints), "
        f"{len(fit.holds_used)} holds ({', '.join(map(str, fit.holds_used))})"
    )
    if fit.relaxation is not None:
        r = fit.relaxation
        print(
            f"  relaxation-checked: {len(r.used)} of {r.checked} holds relaxed, their accepted "
            "windows used"
        )
        if r.message():
            print(f"warning: {r.message()}")
    if fit.mass_kg is not None:
        for name, mass in fit.mass_kg.items():
            com = ", ".join(f"{c * 1000:+.1f}" for c in fit.com_cuff_m[name])
            print(f"  {name:<10} mass {mass:.3f} kg, CoM in cuff frame [{com}] mm")
    if fit.support_N is not None:
        for name, force in fit.support_N.items():
            print(f"  {name:<10} support force {force:.2f} N")
    rms = ", ".join(f"{r:.3f}" for r in fit.residual_rms_Nm)
    print(f"  joint-torque residual per hold [N·m]: {rms}")
    if out is not None:
        params = fit.to_params()
        params["support"] = support
        params["schema_version"] = SCHEMA_VERSION
        params["robot"] = {"urdf": str(robot.urdf.resolve()), "device": str(robot.device.resolve())}
        params["provenance"] = recording_provenance(recording.source, recording.sha256)
        write_params(out, params)
        print(f"wrote {out}")
    return 0
