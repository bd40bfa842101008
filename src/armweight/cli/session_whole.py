"""``armweight session v`` and ``armweight session j``: a paper's whole session, one command.

Thin over :mod:`armweight.whole.v`, :mod:`armweight.whole.j` and
:func:`armweight.whole.steps.run_steps` (docs/session.md, "Whole sessions").
"""

import argparse

__all__ = ["add_j", "add_v", "companions_from"]

_COMMON = """
Every step is kept in DIR/session_state.json (written atomically after each step): rerun the
same command to resume at the first step not done (a recording that ended early is redone;
changing an option that done steps used is refused). Before each step that moves the robot it
asks [y/N]: --yes answers for a scripted run (a closed stdin without --yes is refused). Ctrl-C
during a step ramps the torque out and stops (exit 130); rerun to resume there. DIR: the
study's layout (tables/, index.html) with recordings/, params/ and the state file.
"""

_V = (
    """V's whole session on a sagittal device, in V's order (V section 2):
  calibration -> identify (with and without JM) -> the robot's V(14) run and identify-robot
  (unless --robot; on --robot-device, or after you remove the arm) -> BC learning blocks ->
  learn-ff FFTF -> FFTF blocks -> learn-ff FFCM -> validation (transparent first, then BC,
  FFTF and FFCM in a seeded random order, 3-min pauses between blocks) -> analyze -> report.
V's counts: a transparent block and 6 BC blocks, 6 FFTF blocks, 30 movements a block;
--quick: the quick study's (1 BC block, 1 FFTF block, 6 movements). --set blocks=N,
familiarization=0|1, pause_s=S change the session's own counts.
"""
    + _COMMON
    + """
example:
  armweight device serve --participant 3 --port 47000 &
  armweight device serve --no-user --port 47002 &
  armweight session v --device udp://127.0.0.1:47000 --robot-device udp://127.0.0.1:47002 \\
      --participant-id P03 --l-m 0.1613 --quick --out session_P03
"""
)

_J = (
    """J's whole session on an arm device:
  calibration at J's P1 and P2 -> identify-arm with Average (the tables), Full (P1, P2) and
  Equilibrium (P1) -> the efficacy holds at J's five poses, passive then supported: the robot
  transparent (active) first, then each method in a seeded random order -> analyze -> report.
--quick: the quick study's lengths (6-s conditions, 2-s moves, 1-s rests).
"""
    + _COMMON
    + """
example:
  armweight device serve --plant armin --participant 3 --port 47001 &
  armweight session j --device udp://127.0.0.1:47001 --participant-id P03 \\
      --height-m 1.69 --mass-kg 75 --sex female --quick --out session_j_P03
"""
)


def _common(parser) -> None:
    from armweight.cli.session import add_connection

    add_connection(parser)
    parser.add_argument(
        "--participant-id",
        required=True,
        metavar="ID",
        help="the participant's id (e.g. P01): the recordings' subject",
    )
    parser.add_argument(
        "--out",
        required=True,
        metavar="DIR",
        help="the session's folder (created; rerun into it to resume)",
    )
    parser.add_argument("--quick", action="store_true", help="the quick study's shortened counts")
    parser.add_argument(
        "--seed", type=int, default=0, help="seed of the random order of the laws (default 0)"
    )
    parser.add_argument(
        "--yes", action="store_true", help="do not ask before the steps that move the robot"
    )
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="a protocol parameter for every protocol that takes it, or "
                        "PROTOCOL:KEY=VALUE for one; repeatable")  # fmt: skip
    # What runs beside each protocol step: EMG over LSL (with the relaxation check of the
    # calibration's holds) and the live view; an MCAP would be one file per step, so it is
    # session run's option only.
    from armweight.cli.session import add_companion_options

    add_companion_options(parser, mcap=False)


def add_v(commands) -> None:
    """Register ``armweight session v``.

    Parameters
    ----------
    commands : argparse._SubParsersAction
        ``armweight session``'s subcommands.
    """
    parser = commands.add_parser("v", help="V's whole session, one resumable command",
                                 description=_V,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    _common(parser)
    parser.add_argument(
        "--l-m",
        type=float,
        required=True,
        metavar="M",
        help="lever arm l of V(8), robot axis to the cuff's slider [m]",
    )
    robot = parser.add_mutually_exclusive_group()
    robot.add_argument(
        "--robot", metavar="ROBOT.json", help="the robot's robot_dynamics file: skips V(14)'s run"
    )
    robot.add_argument("--robot-device", metavar="URI",
                       help="the robot without the arm, for V(14)'s run (else it asks you to "
                       "remove the arm)")  # fmt: skip
    parser.set_defaults(run=_run_v)


def add_j(commands) -> None:
    """Register ``armweight session j``.

    Parameters
    ----------
    commands : argparse._SubParsersAction
        ``armweight session``'s subcommands.
    """
    parser = commands.add_parser("j", help="J's whole session, one resumable command",
                                 description=_J,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    _common(parser)
    parser.add_argument("--height-m", type=float, required=True, help="stature [m] (Average)")
    parser.add_argument("--mass-kg", type=float, required=True, help="body mass [kg] (Average)")
    parser.add_argument("--sex", choices=("male", "female"), required=True, help="(Average)")
    parser.add_argument("--reading", default=None, choices=("vertical-90", "neutral-0"),
                        help="how J's axis 3 maps to the robot's joints")  # fmt: skip
    parser.set_defaults(run=_run_j)


def companions_from(args):
    """What runs beside each protocol step of a whole session, from its options.

    Parameters
    ----------
    args : argparse.Namespace

    Returns
    -------
    callable or None
        ``companions(step_name) -> list`` of :class:`~armweight.session.companion.Companion`;
        None while no option asks for one (``--emg``, ``--live``).
    """
    if args.emg is None and args.emg_map:
        from armweight.errors import ArmweightError

        raise ArmweightError("--emg-map maps the channels of --emg: give --emg too")
    if args.emg is None and args.live is None:
        return None
    from armweight.cli.session import companions_for

    # Fresh companions per step: each protocol is its own session (its EMG file, its gate).
    return lambda step_name: companions_for(args)


def _finish(result) -> int:
    if result.complete:
        return 0
    if result.reason == "declined":
        return 1
    if result.reason in ("stop_requested", "interrupted"):
        return 130
    return 3


def _run_v(args) -> int:
    from armweight.cli.session import connection
    from armweight.whole.steps import run_steps
    from armweight.whole.v import VSessionOptions, v_steps

    options = VSessionOptions(
        participant_id=args.participant_id, l_m=args.l_m, device=args.device,
        robot=args.robot, robot_device=args.robot_device, quick=args.quick, seed=args.seed,
        sets=tuple(args.set), connection=connection(args), companions=companions_from(args),
        rate_hz=args.rate_hz,
    )  # fmt: skip
    steps, extra = v_steps(options, yes=args.yes)
    result = run_steps(steps, out=args.out, session="v", options=options.fixed(),
                       yes=args.yes, extra_state=extra, log=_log)  # fmt: skip
    return _finish(result)


def _run_j(args) -> int:
    from armweight.cli.session import connection
    from armweight.whole.j import JSessionOptions, j_steps
    from armweight.whole.steps import run_steps

    options = JSessionOptions(
        args.participant_id, args.device, height_m=args.height_m, mass_kg=args.mass_kg,
        sex=args.sex, quick=args.quick, seed=args.seed, reading=args.reading,
        sets=tuple(args.set), connection=connection(args), companions=companions_from(args),
        rate_hz=args.rate_hz,
    )  # fmt: skip
    steps, extra = j_steps(options)
    result = run_steps(steps, out=args.out, session="j", options=options.fixed(),
                       yes=args.yes, extra_state=extra, log=_log)  # fmt: skip
    return _finish(result)


def _log(line) -> None:
    print(line, flush=True)
