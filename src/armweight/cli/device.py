"""A virtual device in real time: the simulator's robot and virtual participant behind the UDP
device protocol (docs/device-protocol.md), for `armweight session run` to drive.

`armweight device serve` runs the ABLE-like elbow of V (or the ARMin-like arm of J) with one
virtual participant (the seed) in wall-clock real time, and prints the one line that gives
its address. Like a real drive it zeroes its torque when commands stop for 20 ms, and holds
its joints with a brake while disabled. The participant follows the host's cues: relaxed in
the robot during a calibration, pointing at the lit LED during a block, holding the arm
during J's support conditions. The ABLE-like participant's surface EMG is published as a Lab
Streaming Layer outlet (type EMG, 2 kHz, microvolts, channels labelled with the muscles), as a
Delsys Trigno's LSL app would: `session run --emg` records it. With --tense-at S --tense-for D
the participant does not relax from S seconds after the session's first enabled command, for D
seconds: they hold their own arm where it is, which shows in the EMG and in the force at the
cuff (the relaxation check's test). Faults can be injected (seeded): lost
datagrams, delays and delay spikes, malformed datagrams, a device that goes silent, an
emergency stop. Stop it with Ctrl-C.

example:
  armweight device serve --plant able --participant 3 --port 47000
  armweight device serve --participant 3 --port 47000 --loss 0.01 --delay-ms 2
  armweight device serve --plant armin --participant 3 --port 47001
  armweight device serve --no-user --port 47002    # the robot alone, for identify-robot
  armweight device serve --participant 3 --port 47000 --tense-at 20 --tense-for 3
"""

import argparse
import math
import sys

from armweight.cli._common import add_subcommand

__all__ = ["add_parser", "run"]


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``armweight device serve``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The ``armweight`` parser's subcommands.

    Returns
    -------
    argparse.ArgumentParser
        The ``device`` parser, with its ``serve`` subcommand.
    """
    parser = add_subcommand(subparsers, "device", sys.modules[__name__])
    actions = parser.add_subparsers(
        dest="action", metavar="ACTION", required=True, parser_class=type(parser)
    )
    serve = actions.add_parser(
        "serve",
        help="serve a virtual device over UDP until Ctrl-C",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    serve.add_argument(
        "--plant",
        choices=("able", "armin"),
        default="able",
        help="the ABLE-like elbow of V (default) or the ARMin-like arm of J",
    )
    serve.add_argument(
        "--participant",
        type=int,
        default=0,
        metavar="SEED",
        help="the virtual participant's seed (default 0)",
    )
    serve.add_argument(
        "--port",
        type=int,
        default=0,
        help="UDP port to listen on (default 0: any free one, printed)",
    )
    serve.add_argument(
        "--bind", default="127.0.0.1", help="IPv4 address to listen on (default 127.0.0.1)"
    )
    serve.add_argument(
        "--rate-hz", type=float, default=1000.0, help="the device's rate [Hz] (default 1000, V's)"
    )
    serve.add_argument(
        "--loss",
        type=float,
        default=0.0,
        metavar="FRACTION",
        help="fraction of datagrams lost, each direction (default 0)",
    )
    serve.add_argument(
        "--delay-ms",
        type=float,
        default=0.0,
        metavar="MS",
        help="delay added to every state sent [ms] (default 0)",
    )
    serve.add_argument(
        "--spike-ms",
        type=float,
        default=0.0,
        metavar="MS",
        help="a delay spike: the states are held this long [ms]",
    )
    serve.add_argument(
        "--spike-every",
        type=float,
        default=1.0,
        metavar="S",
        help="one delay spike every S seconds (default 1)",
    )
    serve.add_argument(
        "--bad-packets",
        type=float,
        default=0.0,
        metavar="FRACTION",
        help="fraction of periods that also send a malformed datagram",
    )
    serve.add_argument(
        "--silent-after",
        type=float,
        default=math.inf,
        metavar="S",
        help="stop sending states after S seconds (a device that stops)",
    )
    serve.add_argument(
        "--estop-at",
        type=float,
        default=math.inf,
        metavar="S",
        help="press the emergency stop after S seconds",
    )
    serve.add_argument(
        "--duration",
        type=float,
        default=math.inf,
        metavar="S",
        help="stop serving after S seconds (default: until Ctrl-C)",
    )
    serve.add_argument(
        "--seed",
        type=int,
        default=0,
        help="seed of the sensor noise, the user's variability and the faults",
    )
    serve.add_argument(
        "--no-user",
        action="store_true",
        help="able: the robot alone, no arm in it (V(14)'s excitation for identify-robot)",
    )
    serve.add_argument(
        "--emg",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="able: publish the participant's EMG as an LSL outlet (default: on with a user)",
    )
    serve.add_argument(
        "--tense-at",
        type=float,
        default=None,
        metavar="S",
        help="able: the participant stops relaxing S seconds after the session's first "
        "enabled command (holds their own arm), for --tense-for seconds",
    )
    serve.add_argument(
        "--tense-for",
        type=float,
        default=2.0,
        metavar="D",
        help="how long the participant of --tense-at stays tense [s] (default 2)",
    )
    serve.add_argument(
        "--strap-pose",
        type=int,
        default=14,
        metavar="POSE",
        help="armin: J's pose (1-27) where the user's arm is strapped in (default 14, P1)",
    )
    return parser


def run(args) -> int:
    """Execute ``armweight device serve``.

    Parameters
    ----------
    args : argparse.Namespace
        From the parser of :func:`add_parser`.

    Returns
    -------
    int
        Exit code 0 when stopped by Ctrl-C, SIGTERM or ``--duration``; a user error raises
        :class:`~armweight.errors.ArmweightError`.
    """
    import signal

    from armweight.errors import ArmweightError
    from armweight.session.device import DeviceFaults, serve

    if not 0 <= args.port <= 65535:
        raise ArmweightError(f"--port {args.port}: give a port within 0-65535 (0: any free one)")
    if not 0.0 <= args.loss < 1.0:
        raise ArmweightError(f"--loss {args.loss}: give a fraction in [0, 1)")
    if not (0.0 <= args.delay_ms <= 250.0 and 0.0 <= args.spike_ms <= 250.0):
        raise ArmweightError("--delay-ms and --spike-ms: give a delay within 0-250 ms")
    if not args.spike_every > 0.0:
        raise ArmweightError("--spike-every: give a positive time [s]")
    if not 0.0 <= args.bad_packets <= 1.0:
        raise ArmweightError(f"--bad-packets {args.bad_packets}: give a fraction in [0, 1]")
    tense = None if args.tense_at is None else (args.tense_at, args.tense_for)
    faults = DeviceFaults(
        loss=args.loss,
        delay_ms=args.delay_ms,
        spike_ms=args.spike_ms,
        spike_every_s=args.spike_every,
        bad_packets=args.bad_packets,
        silent_after_s=args.silent_after,
        estop_at_s=args.estop_at,
    )

    def terminate(signum, frame):
        raise KeyboardInterrupt

    # Ctrl-C and SIGTERM stop it cleanly, even when started in the background (where a shell
    # leaves SIGINT ignored).
    signal.signal(signal.SIGTERM, terminate)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    counters = serve(
        args.plant,
        args.participant,
        port=args.port,
        bind=args.bind,
        rate_hz=args.rate_hz,
        faults=faults,
        duration_s=args.duration,
        seed=args.seed,
        strap_pose=args.strap_pose,
        user=not args.no_user,
        emg=args.emg,
        tense=tense,
        announce=lambda line: print(line, flush=True),
    )
    print("stopped: " + " ".join(f"{k}={v}" for k, v in counters.items()), flush=True)
    return 0
