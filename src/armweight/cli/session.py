"""Drive a device through a protocol in real time, and record it (docs/session.md).

A protocol is a TOML file compiled into the host's schedule before the loop starts
(docs/session.md, "Protocols as data"); the shipped ones reproduce V's and J's protocols. The
host's real-time thread reads the device, runs the position mode or the law, supervises the
torque (ramps, limits, range, watchdog, emergency stop) and records every period; the
recording is read by identify, identify-robot, learn-ff and analyze unchanged.

subcommands:
  list     the shipped protocols: device, recording they produce, duration, source
  run      a protocol on a device (udp://HOST:PORT, or a driver library), recorded
  recover  the recording of a session whose host died, from its journal
  layout   the Foxglove layout of a session's live view and MCAP channels
  v        V's whole session in one resumable command (calibration to validation, report)
  j        J's whole session in one resumable command (calibration, methods, efficacy)

example:
  armweight device serve --participant 3 --port 47000 &
  armweight session list
  armweight session run v-calibration --device udp://127.0.0.1:47000 --l-m 0.1613 \
      --out calib_P03.parquet
  armweight session run v-block --device udp://127.0.0.1:47000 --law bc \
      --params p03.json --robot robot.json --out block_P03_bc.parquet
  armweight session run v-calibration --device udp://127.0.0.1:47000 --l-m 0.1613 \
      --subject P03 --emg --out calib_P03.parquet   # with the only LSL stream of type EMG
  armweight session run v-calibration --device udp://127.0.0.1:47000 --l-m 0.1613 \
      --subject P03 --out calib_P03.parquet --live 8765 --mcap calib_P03.mcap
"""

import argparse
import sys

from armweight.cli._common import add_subcommand

__all__ = [
    "add_companion_options",
    "add_connection",
    "add_parser",
    "companions_for",
    "connection",
    "run",
]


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
    commands = parser.add_subparsers(
        dest="session_command", metavar="SUBCOMMAND", required=True, parser_class=type(parser)
    )
    # One function per subcommand: it registers its parser and sets its ``run``.
    from armweight.cli.session_live import add_layout
    from armweight.cli.session_whole import add_j, add_v

    for register in (_add_list, _add_run, _add_recover, add_layout, add_v, add_j):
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

    raise ArmweightError(
        "give a subcommand: list, run, recover, layout, v or j (see armweight session -h)"
    )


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


def _add_run(commands) -> None:
    parser = commands.add_parser(
        "run",
        help="a protocol on a device in real time, recorded",
        description="Run PROTOCOL (a shipped name or a TOML file) on the device, recording "
        "every period into OUT (.parquet or .csv) with its sidecar (protocol, law, device, the "
        "loop's timing and counts, why it ended). Ctrl-C or SIGTERM ramps the torque out and "
        "keeps a complete recording up to the stop; if the host dies, `armweight session "
        "recover OUT` writes it from its journal.\n\nexample:\n  armweight session run "
        "v-calibration --device udp://127.0.0.1:47000 --subject P01 --l-m 0.16 --out calib.parquet",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("protocol", metavar="PROTOCOL", help="shipped name or a .toml file")
    add_connection(parser)
    parser.add_argument("--out", required=True, metavar="OUT", help="the recording to write")
    parser.add_argument(
        "--law",
        default=None,
        choices=("transparent", "bc", "fftf", "ffcm", "ffdyn", "arm"),
        help="the law of the protocol's law steps (arm: an identify-arm model on an arm "
        "device, with --params)",
    )
    parser.add_argument("--params", default=None, help="the user's sagittal_weight file")
    parser.add_argument(
        "--robot",
        default=None,
        help="the robot's robot_dynamics file (identify-robot): the law's and "
        "the position mode's V(14); default the ABLE-like design values",
    )
    parser.add_argument("--ff", default=None, help="feedforward terms (learn-ff)")
    parser.add_argument("--alpha", type=float, default=1.0, help="support level of V(12)")
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a protocol parameter (e.g. hold_s=2); repeatable",
    )
    parser.add_argument(
        "--l-m",
        type=float,
        default=None,
        metavar="M",
        help="lever arm l of V(8), robot axis to the cuff's slider [m]",
    )
    parser.add_argument(
        "--subject",
        default=None,
        metavar="ID",
        help="the participant's id (e.g. P01), for the sidecar: needed by every "
        "protocol with a user",
    )
    parser.add_argument(
        "--reading",
        default=None,
        choices=("vertical-90", "neutral-0"),
        help="arm protocols: how J's axis 3 maps to the robot's joints",
    )
    add_companion_options(parser)
    parser.set_defaults(run=_run_run)


def add_connection(parser) -> None:
    """Add the options that reach the device, shared by ``run``, ``v`` and ``j``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        Gains ``--device``, ``--driver``, ``--rate-hz``, ``--watchdog-periods``,
        ``--ramp-in``, ``--ramp-out`` and ``--priority``.
    """
    parser.add_argument(
        "--device",
        required=True,
        metavar="URI",
        help="udp://HOST:PORT (the UDP device protocol), or what --driver opens",
    )
    parser.add_argument(
        "--driver",
        metavar="LIB.so",
        default=None,
        help="a driver library exporting aw_driver_entry (armweight/device.h)",
    )
    parser.add_argument(
        "--rate-hz", type=float, default=1000.0, help="the device's rate [Hz] (default 1000)"
    )
    parser.add_argument(
        "--watchdog-periods",
        type=int,
        default=20,
        metavar="K",
        help="no fresh state for K periods ramps the torque out (default 20)",
    )
    parser.add_argument(
        "--ramp-in",
        type=float,
        default=1.0,
        metavar="S",
        help="torque ramp-in at the start [s] (default 1)",
    )
    parser.add_argument(
        "--ramp-out",
        type=float,
        default=0.5,
        metavar="S",
        help="torque ramp-out at the end or on a fault [s] (default 0.5)",
    )
    parser.add_argument(
        "--priority",
        type=int,
        default=80,
        help="SCHED_FIFO priority of the loop (0: do not ask; default 80)",
    )


def connection(args) -> dict:
    """:func:`armweight.session.host.run_session`'s options from :func:`add_connection`'s.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed with :func:`add_connection`'s options.

    Returns
    -------
    dict
        ``driver``, ``watchdog_periods``, ``ramp_in_s``, ``ramp_out_s``, ``priority``.
    """
    return {"driver": args.driver, "watchdog_periods": args.watchdog_periods,
            "ramp_in_s": args.ramp_in, "ramp_out_s": args.ramp_out,
            "priority": args.priority}  # fmt: skip


def add_companion_options(parser, *, mcap=True) -> None:
    """Add what runs beside a session: ``--emg`` (and the relaxation check it feeds),
    ``--emg-map``, ``--emg-timeout``, ``--live`` and, with ``mcap``, ``--mcap``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        ``session run``'s, ``v``'s or ``j``'s.
    mcap : bool, optional
        Also ``--mcap FILE`` and ``--mcap-rate`` (one session, one file).
    """
    parser.add_argument(
        "--emg",
        nargs="?",
        const="",
        default=None,
        metavar="NAME",
        help="record an EMG stream over Lab Streaming Layer beside the recording, as "
        "OUT's <stem>_emg file, and judge the user relaxed or not (docs/session.md, \"EMG over "
        'Lab Streaming Layer"): the stream of that name or source_id, or the only one of type EMG',
    )
    parser.add_argument(
        "--emg-map",
        action="append",
        default=[],
        metavar="CH=MUSCLE",
        help="channel (index from 0, or label) to muscle, e.g. 0=biceps; repeatable; default "
        "the channels whose labels are muscles",
    )
    parser.add_argument(
        "--emg-timeout",
        type=float,
        default=5.0,
        metavar="S",
        help="how long to look for the EMG stream [s] (default 5)",
    )
    from armweight.cli.session_live import add_live_options

    add_live_options(parser, mcap=mcap)


def companions_for(args, out=None) -> list:
    """The companions :func:`add_companion_options`'s options ask for, started before the
    session: the EMG companion and the relaxation gate it feeds, the live view, the MCAP log.

    Parameters
    ----------
    args : argparse.Namespace
    out : pathlib.Path, optional
        The recording (the MCAP must not replace it).

    Returns
    -------
    list of Companion
    """
    from armweight.cli.session_live import live_companions

    companions = _emg_companion(args)
    emg = companions[0] if companions else None
    return companions + live_companions(args, out, emg=emg)


def _run_run(args) -> int:
    from armweight.cli._common import check_output_path
    from armweight.session.host import print_progress
    from armweight.session.plan import plan_session, result_lines
    from armweight.session.protocols import parse_overrides

    out = check_output_path(args.out, suffixes={".parquet", ".pq", ".csv"})
    plan = plan_session(
        args.protocol,
        law=args.law,
        params=args.params,
        robot=args.robot,
        ff=args.ff,
        alpha=args.alpha,
        overrides=parse_overrides(args.set),
        rate_hz=args.rate_hz,
        l_m=args.l_m,
        subject=args.subject,
        reading=args.reading,
    )
    companions = companions_for(args, out)
    print(
        f"session {plan.name}: {len(plan.segments)} segments, {plan.duration_s:.1f} s, "
        f"on {args.device}"
    )
    result = plan.run(
        uri=args.device,
        out=out,
        progress=_every(5.0, print_progress),
        companions=companions,
        **connection(args),
    )
    for line in result_lines(result):
        print(line)
    if result.complete:
        return 0
    if result.reason == "stop_requested":
        return 130
    print(
        f"armweight session run: the session ended early ({result.reason}); the recording "
        "holds it up to the end",
        file=sys.stderr,
    )
    return 3


def _emg_companion(args) -> list:
    """The EMG companion of ``--emg`` (found and mapped before the session starts) and the
    relaxation gate it feeds (the protocol's checked holds, docs/session.md), or none."""
    if args.emg is None:
        if args.emg_map:
            from armweight.errors import ArmweightError

            raise ArmweightError("--emg-map maps the channels of --emg: give --emg too")
        return []
    from armweight.session.emg import EmgCompanion, parse_emg_map

    emg = EmgCompanion(args.emg or None, channel_map=parse_emg_map(args.emg_map),
                       timeout_s=args.emg_timeout)  # fmt: skip
    mapped = ", ".join(f"{c}={m}" for c, m in zip(emg.channels, emg.muscles, strict=True))
    print(f"EMG: LSL stream {emg.info.name()} ({emg.rate_hz:g} Hz), channels {mapped}")
    from armweight.session.relaxation import RelaxationGate

    return [emg, RelaxationGate(emg)]


def _every(seconds, report):
    """``report`` at most once per ``seconds`` of the session."""
    last = [-seconds]

    def call(done_s, total_s, segment, phase):
        if done_s - last[0] >= seconds:
            last[0] = done_s
            report(done_s, total_s, segment, phase)

    return call


def _add_recover(commands) -> None:
    parser = commands.add_parser(
        "recover",
        help="the recording of a session whose host died, from its journal",
        description="Write OUT from OUT.journal, the journal a session keeps while it runs: "
        "every block flushed before the host died, with a sidecar that says so.\n\n"
        "example:\n  armweight session recover calib_P03.parquet",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("out", metavar="OUT", help="the recording the session was writing")
    parser.set_defaults(run=_run_recover)


def _run_recover(args) -> int:
    from armweight.session.recorder import recover_recording

    path = recover_recording(args.out)
    print(f"wrote {path}")
    return 0
