"""Convert lab recordings (C3D, Vicon or Delsys CSV, XDF, EDF/BDF, ROS 2 bags) to a recording.

--list prints every channel of the inputs with its rate, unit and clock: start there. Each
--map SRC=DST takes a channel (its full name, or its label when unique) into the recording
as DST: emg_<muscle> channels go to the EMG companion <stem>_emg<suffix> at their own rate,
the others to the recording, on the times of the first one mapped. Units are converted to SI
(mV, uV to V; degrees to radians, with a note). Several inputs share a clock when they carry
absolute times (ROS 2 bags, EDF); otherwise give --sync with the channel of each input that
recorded the same sync pulse: the clocks are aligned on its rising edges (offset, and drift
with two pulses or more). The sidecar records the sources and their SHA-256, the mapping, the
units and the alignment (docs/formats.md).

example:
  armweight convert --list trial.c3d
  armweight convert trial.c3d --map Delt_ant.EMG1=emg_deltoid --out trial_emg.parquet
  armweight convert robot_bag/ emg.edf --map /joint_states.position[0]=q \\
      --map /wrench.force.z=F --map edf.EMG3=emg_biceps \\
      --sync /sync.data --sync edf.Trigger --out block_P01.parquet
"""

import argparse
import sys

from armweight.cli._common import add_subcommand, check_output_path, positive_float

__all__ = ["add_parser", "run"]


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``armweight convert``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The ``armweight`` parser's subcommands, which ``convert`` joins with this module's
        docstring as its help.

    Returns
    -------
    argparse.ArgumentParser
        The ``convert`` parser: IN..., ``--list``, ``--map``, ``--sync``, ``--out`` and the
        sidecar's ``--subject``, ``--device``, ``--l-m``, ``--protocol``.
    """
    from armweight.io.protocol import PROTOCOL_NAMES

    parser = add_subcommand(subparsers, "convert", sys.modules[__name__])
    parser.add_argument("inputs", nargs="+", metavar="IN", help="lab files or ROS 2 bag folders")
    parser.add_argument("--list", action="store_true", help="print the inputs' channels and exit")
    parser.add_argument(
        "--map",
        action="append",
        default=[],
        metavar="SRC=DST",
        help="take channel SRC as DST (repeat for each channel)",
    )
    parser.add_argument(
        "--sync",
        action="append",
        default=[],
        metavar="CHANNEL",
        help="the sync pulse's channel in one input (repeat, one per input)",
    )
    parser.add_argument("--out", metavar="OUT.parquet", help="the recording (.parquet or .csv)")
    parser.add_argument("--subject", help="the sidecar's subject")
    parser.add_argument("--device", help="the sidecar's device")
    parser.add_argument(
        "--l-m",
        dest="l_m",
        type=positive_float,
        metavar="M",
        help="lever arm l of V(8) [m], for the sidecar",
    )
    parser.add_argument("--protocol", choices=PROTOCOL_NAMES, help="the sidecar's protocol")
    return parser


def run(args) -> int:
    """Execute ``armweight convert``.

    Parameters
    ----------
    args : argparse.Namespace
        From :func:`add_parser`: ``inputs``, ``list``, ``map`` and ``sync`` (lists of str),
        ``out``, ``subject``, ``device``, ``l_m``, ``protocol``.

    Returns
    -------
    int
        Exit code 0; a user error raises :class:`~armweight.errors.ArmweightError`.
    """
    from pathlib import Path

    from armweight.errors import ArmweightError
    from armweight.io.lab import (
        convert_lab,
        emg_companion_path,
        list_channels,
        parse_map,
        write_conversion,
    )
    from armweight.io.recording import sidecar_path

    if args.list:
        table = list_channels(args.inputs)
        with __import__("pandas").option_context(
            "display.width", 200, "display.max_rows", None, "display.max_colwidth", 60
        ):
            print(table.to_string(index=False))
        return 0
    if not args.out:
        raise ArmweightError("give --out OUT.parquet (or --list to see the channels)")
    protect = [p for i in args.inputs for p in (Path(i), sidecar_path(i))]
    out = check_output_path(args.out, suffixes={".parquet", ".pq", ".csv"}, protect=protect)
    check_output_path(emg_companion_path(out), suffixes={out.suffix.lower()}, protect=protect)
    mapping = [parse_map(m) for m in args.map]
    conversion = convert_lab(
        args.inputs,
        mapping=mapping,
        sync=args.sync,
        subject=args.subject,
        device=args.device,
        l_m=args.l_m,
        protocol=args.protocol,
    )
    for note in conversion.notes:
        print(f"note: {note}")
    written = write_conversion(conversion, out)
    for table, path in (
        (conversion.recording, written[0]),
        (conversion.emg, written[2] if len(written) > 2 else None),
    ):
        if table is not None and path is not None:
            channels = ", ".join(c for c in table.columns if c != "t")
            duration = float(table["t"].iloc[-1])
            print(f"wrote {path} ({len(table)} rows, {duration:.6g} s: {channels})")
    return 0
