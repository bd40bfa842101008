"""Simulate a protocol on a MuJoCo device (V's ABLE-like elbow, J's ARMin-like arm), with a user.

Protocols (V sections 2.1 and 2.3.1):
  calibration        20 poses over [-85.94°, 39.53°], 5 s each, robot position-controlled,
                     user relaxed; columns t, q, dq, F, tau_motor, pose
  block              30 pointing movements between -30° and +30° (LED 1 s, ~2 s holds) and 5 s
                     static holds at the three targets under a control law; columns t, q, dq,
                     F, F_target, tau_motor, law, target, movement, pose, law_mode, saturated;
                     EMG at 2 kHz is written beside it as <stem>_emg.<suffix>
  robot-excitation   the robot alone on a multi-sine trajectory, for V(14); t, q, dq, tau_motor
  arm-calibration    J's calibration on the ARMin-like robot with a human arm (MuJoCo): the relaxed
                     arm held in J's 27 sensitivity poses (--poses sensitivity) or J's estimation
                     poses P1 and P2 (--poses estimation), 6 s each; columns t, q_<joint>,
                     <cuff>_fx..tz, tau_motor_<joint>, pose (J's pose numbers 1-27; P1 and P2
                     are 14 and 20) — the input of identify-arm and sensitivity. The
                     participant is drawn like J's healthy subjects.

The participant is drawn from V Table 1 with --participant SEED; the sidecar's "truth" entry
holds the ground truth, which no identification command reads.

example:
  armweight simulate calibration --participant 3 --out calib_P03.csv
  armweight simulate block --participant 3 --law transparent --out block_P03.parquet
  armweight simulate arm-calibration --participant 3 --out calib27_P03.parquet
"""

import argparse
import sys
from dataclasses import replace

from armweight.cli._common import add_subcommand, check_output_path, positive_float

__all__ = ["add_parser", "run"]

_LAWS = ("transparent", "bc", "fftf", "ffcm", "ffdyn")


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``armweight simulate``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The ``armweight`` parser's subcommands (its ``add_subparsers()``), which ``simulate``
        joins with this module's docstring as its help.

    Returns
    -------
    argparse.ArgumentParser
        The ``simulate`` parser: PROTOCOL, ``--participant SEED``, ``--out FILE``, the law's files
        and options, and the protocols' durations.
    """
    parser = add_subcommand(subparsers, "simulate", sys.modules[__name__])
    parser.add_argument(
        "protocol",
        choices=("calibration", "block", "robot-excitation", "arm-calibration"),
        help="what to run",
    )
    parser.add_argument("--participant", type=int, default=0, metavar="SEED",
                        help="seed of the virtual participant (default 0)")  # fmt: skip
    parser.add_argument("--out", required=True, metavar="FILE", help=".csv or .parquet to write")
    parser.add_argument("--law", choices=_LAWS, default="transparent",
                        help="control law of a block (default transparent)")  # fmt: skip
    parser.add_argument("--params", metavar="PARAMS.json",
                        help="identified weight, for laws bc, fftf, ffcm, ffdyn")  # fmt: skip
    parser.add_argument("--robot", metavar="ROBOT.json",
                        help="robot compensation (default: the robot's design values)")  # fmt: skip
    parser.add_argument("--ff", metavar="FF.json", help="learned terms (laws fftf, ffcm, ffdyn)")
    parser.add_argument("--alpha", type=float, default=1.0, help="support level (default 1)")
    parser.add_argument("--seed", type=int, default=None,
                        help="seed of noise and variability (default: participant's)")  # fmt: skip
    parser.add_argument("--delay", type=int, default=1, metavar="K",
                        help="loop delay in control periods (default 1)")  # fmt: skip
    parser.add_argument("--rate", type=positive_float, default=1000.0, metavar="HZ",
                        help="control rate (default 1000)")  # fmt: skip
    parser.add_argument("--movements", type=int, default=30,
                        help="pointing movements in a block (default 30)")  # fmt: skip
    parser.add_argument("--duration", type=positive_float, default=60.0, metavar="S",
                        help="length of a robot excitation (default 60 s)")  # fmt: skip
    parser.add_argument("--poses", choices=("sensitivity", "estimation"), default="sensitivity",
                        help="arm-calibration poses: J's 27 (default) or P1 and P2")  # fmt: skip
    parser.add_argument("--hold", type=positive_float, default=6.0, metavar="S",
                        help="arm-calibration hold per pose (default 6 s, as J)")  # fmt: skip
    return parser


def _arm_calibration(args, out, seed):
    from armweight.io import write_recording
    from armweight.sim.arm_participant import sample_arm_participant
    from armweight.sim.arm_protocols import (
        J_P1_SENSITIVITY_POSE,
        J_P2_SENSITIVITY_POSE,
        J_SENSITIVITY_POSES_DEG,
        simulate_arm_calibration,
    )

    participant = sample_arm_participant(args.participant)
    labels = range(1, len(J_SENSITIVITY_POSES_DEG) + 1)
    if args.poses == "estimation":  # labelled with J's numbers of P1 and P2
        labels = [J_P1_SENSITIVITY_POSE, J_P2_SENSITIVITY_POSE]
    poses = [J_SENSITIVITY_POSES_DEG[k - 1] for k in labels]
    recording = simulate_arm_calibration(participant, poses=poses, hold_s=args.hold,
                                         rate_hz=args.rate, labels=labels,
                                         seed=seed)  # fmt: skip
    write_recording(recording, out)
    p = participant
    print(
        f"wrote {out} ({len(recording.data)} samples, {len(poses)} poses); participant "
        f"{args.participant}: {p.sex}, {p.height_m:.2f} m, {p.body_mass_kg:.1f} kg, arm "
        f"{p.upper_arm_mass_kg:.2f} + {p.forearm_mass_kg:.2f} kg"
    )
    return 0


def _law(args):
    """The block's law from the files, through the public ``make_law``."""
    from armweight.control import make_law
    from armweight.sim.able import AbleRobot
    from armweight.sim.protocols import nominal_compensation

    robot = args.robot
    if robot is None:  # the device's design compensation, before any identification
        robot = {"kind": "robot_dynamics", **nominal_compensation(AbleRobot()).to_dict()}
    return make_law(args.law, params=args.params, robot=robot, ff=args.ff, alpha=args.alpha,
                    torque_limit=AbleRobot().torque_limit_Nm)  # fmt: skip


def _emg_path(out):
    return out.with_name(f"{out.stem}_emg{out.suffix}")


def run(args) -> int:
    """Execute ``armweight simulate``.

    Parameters
    ----------
    args : argparse.Namespace
        From the parser of :func:`add_parser`: ``protocol``, ``participant`` (seed), ``out``,
        ``law``, ``params``, ``robot`` and ``ff`` (paths or None), ``alpha`` (support level),
        ``seed`` (or None), ``delay`` (control periods), ``rate`` [Hz], ``movements``, ``duration``
        [s], ``poses`` and ``hold`` [s].

    Returns
    -------
    int
        Exit code 0; a user error raises :class:`~armweight.errors.ArmweightError`.
    """
    from armweight.errors import ArmweightError
    from armweight.io import write_recording
    from armweight.sim.participant import sample_participant
    from armweight.sim.protocols import (
        simulate_block,
        simulate_calibration,
        simulate_robot_excitation,
    )

    suffixes = {".csv", ".parquet", ".pq"}
    out = check_output_path(args.out, suffixes=suffixes)
    inputs = [f for f in (args.params, args.robot, args.ff) if f]
    for item in [out.with_suffix(".json"), _emg_path(out), _emg_path(out).with_suffix(".json")]:
        check_output_path(item, suffixes={item.suffix}, protect=inputs)
    if args.delay < 0:
        raise ArmweightError(f"--delay must be ≥ 0 control periods, got {args.delay}")
    seed = args.participant if args.seed is None else args.seed
    common = {"rate_hz": args.rate, "delay_samples": args.delay, "seed": seed}
    if args.protocol == "arm-calibration":
        return _arm_calibration(args, out, seed)
    if args.protocol == "robot-excitation":
        recording = simulate_robot_excitation(duration_s=args.duration, **common)
        write_recording(recording, out)
        print(f"wrote {out} ({len(recording.data)} samples, robot alone)")
        return 0
    participant = sample_participant(args.participant)
    if args.protocol == "calibration":
        recording = simulate_calibration(participant, **common)
        write_recording(recording, out)
    else:
        if args.movements < 1:
            raise ArmweightError(f"--movements must be at least 1, got {args.movements}")
        law = _law(args)
        recording, emg = simulate_block(
            participant, law, law_name=args.law, n_movements=args.movements, **common
        )
        emg_out = _emg_path(out)
        meta = recording.meta
        protocol = replace(meta.protocol, emg_file=emg_out.name, emg_rate_hz=2000.0)
        recording = replace(recording, meta=replace(meta, protocol=protocol))
        write_recording(emg, emg_out)
        write_recording(recording, out)
        print(f"wrote {emg_out} ({len(emg.data)} EMG samples at 2 kHz)")
    truth = recording.meta.extra["truth"]
    print(
        f"wrote {out} ({len(recording.data)} samples); participant {args.participant}: "
        f"{participant.sex}, {participant.body_mass_kg:.1f} kg, truth m_eq "
        f"{truth['m_eq_kg']:.3f} kg, φ_h {truth['phi_rad']:.3f} rad"
    )
    return 0
