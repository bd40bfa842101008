"""``armweight session run --live/--mcap`` and ``armweight session layout``: the live view.

The options and the companions they start (:mod:`armweight.session.live`), kept apart from
``session.py`` so that the session command stays one file per concern (docs/session.md,
"Watching a session live: Foxglove, MCAP").
"""

import argparse

__all__ = ["add_layout", "add_live_options", "live_companions"]

#: Foxglove's own default port for its WebSocket connection.
_FOXGLOVE_PORT = 8765


def add_live_options(parser, *, mcap=True) -> None:
    """Add ``--live [PORT]``, ``--live-host`` and, with ``mcap``, ``--mcap FILE`` and
    ``--mcap-rate``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The ``session run`` parser (or ``v``'s, ``j``'s: without MCAP, one file per session).
    mcap : bool, optional
    """
    from armweight.session.live import LIVE_RATE_HZ

    parser.add_argument(
        "--live",
        nargs="?",
        type=int,
        const=_FOXGLOVE_PORT,
        default=None,
        metavar="PORT",
        help=f"serve the session to Foxglove over WebSocket on PORT (default {_FOXGLOVE_PORT}, "
        f"0: a free one), decimated to {LIVE_RATE_HZ:g} Hz (window means)",
    )
    parser.add_argument(
        "--live-host",
        default="127.0.0.1",
        metavar="ADDR",
        help="the address the live view binds (default 127.0.0.1; 0.0.0.0: the network)",
    )
    if not mcap:
        return
    parser.add_argument(
        "--mcap",
        default=None,
        metavar="FILE",
        help="also write the session's channels to FILE.mcap (every row by default), which "
        "`armweight analyze` reads as the recording",
    )
    parser.add_argument(
        "--mcap-rate",
        type=float,
        default=None,
        metavar="HZ",
        help="decimate the MCAP to at least HZ (≥ 50; default: every row, the loop's rate)",
    )


def live_companions(args, out, *, emg=None) -> list:
    """The companions ``--live`` and ``--mcap`` ask for, checked before the session starts.

    Parameters
    ----------
    args : argparse.Namespace
        ``session run``'s arguments.
    out : pathlib.Path
        The recording: the MCAP must not replace it.
    emg : object, optional
        The session's EMG source (``drain_envelopes()``, the EMG companion): its envelopes go
        to ``/emg/envelope`` of both, through one :class:`~armweight.session.live.EnvelopeTee`.

    Returns
    -------
    list of Companion
    """
    from armweight.cli._common import check_output_path
    from armweight.session.live import EnvelopeTee, LiveView, McapLog

    tee = EnvelopeTee(emg) if emg is not None else None
    branch = tee.branch if tee is not None else lambda: None
    companions = []
    if args.live is not None:
        _check_port(args.live_host, args.live)
        companions.append(
            LiveView(port=args.live, host=args.live_host, emg=branch(), announce=print)
        )
    if getattr(args, "mcap", None) is not None:
        path = check_output_path(args.mcap, suffixes={".mcap"}, protect=[out])
        companions.append(McapLog(path, rate_hz=args.mcap_rate, emg=branch()))
    elif getattr(args, "mcap_rate", None) is not None:
        from armweight.errors import ArmweightError

        raise ArmweightError("--mcap-rate needs --mcap FILE")
    return companions


def _check_port(host, port) -> None:
    """Refuse a live port that is taken before the session moves the robot (a companion
    that fails to start is only warned about, and the session would go on without it)."""
    import socket

    from armweight.errors import ArmweightError

    if not 0 <= port <= 65535:
        raise ArmweightError(f"--live {port}: give a TCP port, 0-65535 (0: a free one)")
    with socket.socket() as probe:
        try:
            probe.bind((host, port))
        except OSError as error:
            raise ArmweightError(
                f"--live {port}: cannot listen on {host}:{port} ({error.strerror}); give another "
                "port, or 0 for a free one"
            ) from None


def add_layout(commands) -> None:
    """Register ``armweight session layout``.

    Parameters
    ----------
    commands : argparse._SubParsersAction
        The ``session`` parser's subcommands.
    """
    parser = commands.add_parser(
        "layout",
        help="the Foxglove layout of the live view and MCAP channels",
        description="Write the shipped Foxglove layout (plots of q and dq, force and target, "
        "torques, EMG envelopes; phase, pose and mode as state transitions; the phase as a "
        "raw message) to FILE, for Foxglove's Layouts > Import from file. Without --out, "
        "print where it is.\n\nexample:\n  armweight session layout --out armweight-layout.json",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--out", default=None, metavar="FILE", help="where to write it (.json)")
    parser.set_defaults(run=_run_layout)


def _run_layout(args) -> int:
    from armweight.cli._common import check_output_path
    from armweight.session.live import layout_path, write_layout

    if args.out is None:
        print(layout_path())
        return 0
    out = write_layout(check_output_path(args.out, suffixes={".json"}))
    print(f"wrote {out}")
    return 0
