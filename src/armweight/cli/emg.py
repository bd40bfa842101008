"""Run V's and J's EMG pipelines on a recording's EMG channels (emg_<muscle>, in V).

V (section 2.3.2): band-pass 20–450 Hz (4th-order Butterworth, zero-phase), centre, rectify,
normalise by each muscle's maximum over the recording, low-pass at 10 Hz (5th order): the
normalised envelope v_env_<muscle>. J: the linear envelope (the same band-pass, rectify, 6 Hz
2nd-order low-pass) sre_<muscle> [V], and its mean over the middle 2/3 of the recording.
--out writes the envelopes (t, v_env_*, sre_*) with a sidecar holding the summary, the
settings and the provenance; the summary table (one row per muscle) is printed.

example:
  armweight convert trial.c3d --map Delt_ant.EMG1=emg_deltoid --out trial_emg.parquet
  armweight emg trial_emg.parquet --out trial_envelopes.parquet
"""

import argparse
import sys

from armweight.cli._common import add_subcommand, check_output_path, positive_float

__all__ = ["add_parser", "run"]


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``armweight emg``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The ``armweight`` parser's subcommands, which ``emg`` joins with this module's
        docstring as its help.

    Returns
    -------
    argparse.ArgumentParser
        The ``emg`` parser: IN, ``--out``, ``--envelope-hz``, ``--sre-hz``.
    """
    parser = add_subcommand(subparsers, "emg", sys.modules[__name__])
    parser.add_argument("recording", metavar="IN", help="a recording with emg_<muscle> columns")
    parser.add_argument("--out", metavar="OUT.parquet", help="write the envelopes here")
    parser.add_argument(
        "--envelope-hz",
        type=positive_float,
        default=10.0,
        metavar="HZ",
        help="V's envelope low-pass (default 10 Hz)",
    )
    parser.add_argument(
        "--sre-hz",
        type=positive_float,
        default=6.0,
        metavar="HZ",
        help="J's linear-envelope low-pass (default 6 Hz)",
    )
    return parser


def _rate(recording) -> float:
    import numpy as np

    if recording.meta.sample_rate_hz is not None:
        return recording.meta.sample_rate_hz
    return float(1.0 / np.median(np.diff(recording.t)))


def run(args) -> int:
    """Execute ``armweight emg``.

    Parameters
    ----------
    args : argparse.Namespace
        From :func:`add_parser`: ``recording``, ``out``, ``envelope_hz``, ``sre_hz``.

    Returns
    -------
    int
        Exit code 0; a user error raises :class:`~armweight.errors.ArmweightError`.
    """
    import pandas as pd

    from armweight.errors import ArmweightError
    from armweight.io import provenance, read_recording, sidecar_path, write_recording
    from armweight.io.recording import Recording, RecordingMeta
    from armweight.signals import Signals, emg_pipelines

    source = args.recording
    out = None
    if args.out:
        out = check_output_path(
            args.out, suffixes={".parquet", ".pq", ".csv"}, protect=(source, sidecar_path(source))
        )
    recording = read_recording(source, required=("t",))
    if not recording.emg_channels:
        raise ArmweightError(
            f"{recording.name}: no emg_<muscle> column; convert the EMG "
            "with armweight convert --map SRC=emg_<muscle>"
        )
    emg = Signals.from_frame(recording.data, rate_hz=_rate(recording))
    result = emg_pipelines(emg, envelope_hz=args.envelope_hz, sre_hz=args.sre_hz)
    with pd.option_context("display.width", 200):
        print(result.summary.to_string(index=False))
    if out is not None:
        inputs = [recording.source]
        if sidecar_path(source).exists():
            inputs.append(sidecar_path(source))
        meta = RecordingMeta(
            sample_rate_hz=emg.rate_hz,
            subject=recording.meta.subject,
            extra={
                "kind": "emg_envelopes",
                "settings": {
                    "band_pass_hz": [20.0, 450.0],
                    "band_order": 4,
                    "v_envelope_hz": args.envelope_hz,
                    "v_envelope_order": 5,
                    "sre_hz": args.sre_hz,
                    "sre_order": 2,
                    "sre_trim_per_end": 1 / 6,
                },
                "summary": result.summary.to_dict(orient="records"),
                "provenance": provenance(inputs),
            },
        )
        frame = result.to_frame()
        frame["t"] = recording.t  # the recording's own times, not t0 + i / rate
        write_recording(Recording(frame, meta), out)
        print(f"wrote {out} ({emg.n_samples} rows: v_env_* and sre_* of {', '.join(emg.channels)})")
    return 0
