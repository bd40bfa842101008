"""Run a control law open-loop over a recorded block: the torque it would have commanded.

The law, built from the files as `armweight simulate` builds it (make_law, default gains),
steps once per recorded sample on the logged q, dq and F, with dt the difference of consecutive
t (the first step: the median period). Its output computed from sample k is compared with the
recorded motor torque tau_motor of sample k + --delay (the loop delay of the device: the torque
of one measurement is applied --delay periods later, default 1 as in `armweight simulate`; 0
before the law's first torque). The law starts from reset, as at the start of a block.

Written to --out (.csv or .parquet): t, tau_recorded_Nm, tau_law_Nm, difference_Nm (law minus
recorded), law_mode (0 normal, 1 holding, 2 fallback) and saturated (1 where the law limited
its torque), the last two after the law's step on that sample, as a block recording logs them.
Printed: the MAE and the largest |difference|, the share within 1e-9 N·m, and the modes the
law reached. Use it to check a law on your own robot's data before switching it on.

example:
  armweight replay block_P03.parquet --law ffcm --params params_P03.json --robot robot.json \\
      --ff ff_ffcm.json --out replay_P03.csv
"""

import argparse
import sys

import numpy as np

from armweight.cli._common import add_subcommand, check_output_path

__all__ = ["add_parser", "run"]

# Differences at most this large [N·m] count as reproduced (printed as written here).
_AGREEMENT_NM, _AGREEMENT_TEXT = 1e-9, "1e-9"
# Delays tried for the hint that another --delay fits the recording better.
_DELAYS_TRIED = 10
_MODES = ("normal", "holding", "fallback")


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``armweight replay``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The ``armweight`` parser's subcommands (its ``add_subparsers()``), which ``replay``
        joins with this module's docstring as its help.

    Returns
    -------
    argparse.ArgumentParser
        The ``replay`` parser: LOG, ``--law``, ``--params``, ``--robot``, ``--ff``, ``--alpha``,
        ``--delay`` and ``--out``.
    """
    parser = add_subcommand(subparsers, "replay", sys.modules[__name__])
    parser.add_argument("log", metavar="LOG", help="block recording (t, q, dq, F, tau_motor)")
    parser.add_argument("--law", required=True, metavar="NAME",
                        help="transparent, bc, fftf or ffcm")  # fmt: skip
    parser.add_argument("--params", metavar="PARAMS.json",
                        help="identified weight, for laws bc, fftf, ffcm")  # fmt: skip
    parser.add_argument("--robot", required=True, metavar="ROBOT.json",
                        help="robot compensation (armweight identify-robot)")  # fmt: skip
    parser.add_argument("--ff", metavar="FF.json", help="learned terms (laws fftf, ffcm)")
    parser.add_argument("--alpha", type=float, default=1.0, help="support level (default 1)")
    parser.add_argument("--delay", type=int, default=1, metavar="K",
                        help="loop delay of the recording in samples (default 1)")  # fmt: skip
    parser.add_argument("--out", required=True, metavar="OUT", help=".csv or .parquet to write")
    return parser


def _check_law(args) -> None:
    """Refuse an unknown law, or one without the files it needs, before reading anything."""
    from armweight.control import LAW_NAMES
    from armweight.errors import ArmweightError

    if args.law not in LAW_NAMES:
        raise ArmweightError(f"unknown law {args.law!r}; choose one of {', '.join(LAW_NAMES)}")
    if args.law != "transparent" and not args.params:
        raise ArmweightError(f"--law {args.law} needs --params PARAMS.json (armweight identify)")
    if args.law in ("fftf", "ffcm") and not args.ff:
        raise ArmweightError(f"--law {args.law} needs --ff FF.json (armweight learn-ff)")


def _check_recording(args, recording) -> None:
    """Refuse a recording of another protocol, or a delay as long as the recording."""
    from armweight.errors import ArmweightError

    protocol = recording.meta.protocol
    if protocol is not None and protocol.name != "block":
        raise ArmweightError(
            f"{recording.name} is a '{protocol.name}' recording; replay needs a block, "
            "recorded under a force law"
        )
    if not 0 <= args.delay < len(recording.data):
        raise ArmweightError(
            f"--delay must be ≥ 0 and shorter than the recording ({len(recording.data)} "
            f"samples), got {args.delay}"
        )


def _periods(t: np.ndarray) -> np.ndarray:
    """dt [s] of each step: the difference of consecutive t, the median period first."""
    steps = np.diff(t)
    return np.concatenate([[np.median(steps)], steps])


def _step_through(law, data) -> dict:
    """The law stepped once per sample from reset: its torque [N·m], mode code and saturation
    after each step, and the first sample where it left the normal mode with its reason."""
    law.reset()
    n = len(data)
    torque = np.empty(n)
    mode = np.empty(n, dtype=np.int64)
    saturated = np.empty(n, dtype=np.int64)
    first_fault = None
    inputs = zip(data["q"].tolist(), data["dq"].tolist(), data["F"].tolist(),
                 _periods(data["t"].to_numpy()).tolist(), strict=True)  # fmt: skip
    for k, (q, dq, F, dt) in enumerate(inputs):
        torque[k] = law.step(q=q, dq=dq, F=F, dt=dt)
        mode[k] = law.mode_code
        saturated[k] = law.saturated
        if first_fault is None and mode[k] != 0:
            first_fault = (k, law.reason)
    return {"torque": torque, "mode": mode, "saturated": saturated, "first_fault": first_fault}


def _delayed(torque: np.ndarray, delay: int) -> np.ndarray:
    """The torque applied at each sample: the one computed ``delay`` samples before, 0 first."""
    if delay == 0:
        return torque.copy()
    return np.concatenate([np.zeros(delay), torque[:-delay]])


def _better_delay(torque, recorded, delay):
    """(delay, MAE) of a delay that fits the recording at least twice as well, or None."""
    mae = {d: float(np.mean(np.abs(_delayed(torque, d) - recorded)))
           for d in range(min(_DELAYS_TRIED, recorded.size - 1) + 1)}  # fmt: skip
    best = min(mae, key=mae.get)
    current = float(np.mean(np.abs(_delayed(torque, delay) - recorded)))
    if best != delay and mae[best] < 0.5 * current:
        return best, mae[best]
    return None


def _write(frame, out) -> None:
    """``frame`` to ``out``, CSV or Parquet by suffix, atomically."""
    from armweight.io import atomic_path

    with atomic_path(out) as tmp:
        if out.suffix.lower() == ".csv":
            # pandas writes the shortest repr that round-trips float64 exactly.
            frame.to_csv(tmp, index=False)
        else:
            frame.to_parquet(tmp, index=False)


def _recorded_law(recording):
    """The law a block ran under: its ``law`` column, else its protocol's, else None."""
    if "law" in recording.data:
        names = sorted({str(v) for v in recording.data["law"]})
        return ", ".join(names)
    protocol = recording.meta.protocol
    return protocol.law if protocol is not None else None


def _summary(args, recording, replay, frame) -> str:
    """The lines printed for people: agreement, modes and what was replayed."""
    difference = np.abs(frame["difference_Nm"].to_numpy())
    n = difference.size
    worst = int(np.argmax(difference))
    within = int(np.count_nonzero(difference <= _AGREEMENT_NM))
    counts = np.bincount(replay["mode"], minlength=3)
    files = [f"params {args.params}" if args.params else None, f"robot {args.robot}",
             f"ff {args.ff}" if args.ff else None]  # fmt: skip
    under = _recorded_law(recording)
    lines = [
        f"replayed law {args.law} (alpha {args.alpha:g}; {', '.join(f for f in files if f)}) "
        f"over {recording.name}" + (f", recorded under {under}" if under else ""),
        f"  samples          {n}, delay {args.delay} sample(s), compared with tau_motor",
        f"  MAE              {float(np.mean(difference)):.3g} N·m",
        f"  max |difference| {float(difference[worst]):.3g} N·m at t = "
        f"{float(frame['t'].iloc[worst]):.4f} s",
        f"  within {_AGREEMENT_TEXT} N·m {100.0 * within / n:.2f} % ({within} of {n})",
        "  modes            " + ", ".join(f"{m} {c}" for m, c in zip(_MODES, counts, strict=True)),
    ]
    if replay["first_fault"] is not None:
        k, reason = replay["first_fault"]
        lines.append(f"  first fault      t = {float(frame['t'].iloc[k]):.4f} s: {reason}")
    hint = _better_delay(replay["torque"], frame["tau_recorded_Nm"].to_numpy(), args.delay)
    if hint is not None:
        lines.append(f"  note: --delay {hint[0]} fits this recording better (MAE {hint[1]:.3g} "
                     "N·m): is that the device's loop delay?")  # fmt: skip
    return "\n".join(lines)


def run(args) -> int:
    """Execute ``armweight replay``.

    Parameters
    ----------
    args : argparse.Namespace
        From the parser of :func:`add_parser`: ``log`` (path of the block recording), ``law``
        (its name), ``params``, ``robot`` and ``ff`` (paths or None), ``alpha`` (support level),
        ``delay`` (loop delay in samples) and ``out``.

    Returns
    -------
    int
        Exit code 0; a user error raises :class:`~armweight.errors.ArmweightError`.
    """
    import pandas as pd

    from armweight.control import make_law
    from armweight.io import read_recording, sidecar_path

    inputs = [args.log, sidecar_path(args.log), *(f for f in (args.params, args.robot, args.ff)
                                                   if f)]  # fmt: skip
    out = check_output_path(args.out, suffixes={".csv", ".parquet", ".pq"}, protect=inputs)
    _check_law(args)
    recording = read_recording(args.log, required=("t", "q", "dq", "F", "tau_motor"))
    _check_recording(args, recording)
    law = make_law(args.law, params=args.params, robot=args.robot, ff=args.ff, alpha=args.alpha)
    replay = _step_through(law, recording.data)
    recorded = recording.data["tau_motor"].to_numpy()
    applied = _delayed(replay["torque"], args.delay)
    frame = pd.DataFrame({
        "t": recording.t,
        "tau_recorded_Nm": recorded,
        "tau_law_Nm": applied,
        "difference_Nm": applied - recorded,
        "law_mode": replay["mode"],
        "saturated": replay["saturated"],
    })  # fmt: skip
    print(_summary(args, recording, replay, frame))
    _write(frame, out)
    print(f"wrote {out}")
    return 0
