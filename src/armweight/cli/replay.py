"""Run a control law open-loop over a recorded block: the torque it would have commanded.

The law, built from the files as `armweight simulate` builds it (make_law, default gains; a
robot that runs other gains gives each with --gain KEY=VALUE), steps once per recorded sample
on the logged q, dq and F, with dt the difference of consecutive t (the first step: the median
period). Its output computed from sample k is compared with the recorded motor torque tau_motor
of sample k + --delay (the loop delay of the device: the torque of one measurement is applied
--delay periods later, default 1 as in `armweight simulate`; 0 before the law's first torque).
The law starts from reset, as at the start of a block (armweight.control.replay_law).

--gain keys are the gain options of make_law (the fields of armweight.control.LawSettings but
alpha): kp, ki, torque_limit, rate_limit, force_range, max_speed, lever_m, period_s,
period_ratio, q_min_rad, q_max_rad, partial_speed_rad_s, partial_floor, partial_time_s
(numbers), partial (0 or 1), stuck_samples, hold_samples (whole numbers of samples) and
fallback (zero or transparent). A recording made at another rate than 1 kHz needs
period_s=<its period>: a dt off the nominal period by more than period_ratio is a fault.

Written to --out (.csv or .parquet): t, tau_recorded_Nm, tau_law_Nm, difference_Nm (law minus
recorded), law_mode (0 normal, 1 holding, 2 fallback) and saturated (1 where the law limited
its torque), the last two after the law's step on that sample, as a block recording logs them.
Printed: the MAE and the largest |difference|, the share within 1e-9 N·m, and the modes the
law reached. Use it to check a law on your own robot's data before switching it on.

example:
  armweight replay block_P03.parquet --law ffcm --params params_P03.json --robot robot.json \\
      --ff ff_ffcm.json --gain kp=0.2 --gain torque_limit=12 --out replay_P03.csv
"""

import argparse
import math
import sys

import numpy as np

from armweight.cli._common import add_subcommand, check_output_path
from armweight.errors import ArmweightError

__all__ = ["add_parser", "run"]

# Gains that count samples (whole numbers); every other gain but fallback is a number.
_COUNTS = ("stuck_samples", "hold_samples")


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
        ``--gain`` (repeatable), ``--delay`` and ``--out``.
    """
    parser = add_subcommand(subparsers, "replay", sys.modules[__name__])
    parser.add_argument("log", metavar="LOG", help="block recording (t, q, dq, F, tau_motor)")
    parser.add_argument("--law", required=True, metavar="NAME",
                        help="transparent, bc, fftf, ffcm or ffdyn")  # fmt: skip
    parser.add_argument("--params", metavar="PARAMS.json",
                        help="identified weight, for laws bc, fftf, ffcm, ffdyn")  # fmt: skip
    parser.add_argument("--robot", required=True, metavar="ROBOT.json",
                        help="robot compensation (armweight identify-robot)")  # fmt: skip
    parser.add_argument("--ff", metavar="FF.json", help="learned terms (laws fftf, ffcm, ffdyn)")
    parser.add_argument("--alpha", type=float, default=1.0, help="support level (default 1)")
    parser.add_argument("--gain", action="append", metavar="KEY=VALUE",
                        help="a gain the robot runs, e.g. kp=0.2 (repeat for each)")  # fmt: skip
    parser.add_argument("--delay", type=int, default=1, metavar="K",
                        help="loop delay of the recording in samples (default 1)")  # fmt: skip
    parser.add_argument("--out", required=True, metavar="OUT", help=".csv or .parquet to write")
    return parser


def _check_arguments(args) -> None:
    """Refuse an unknown law, one without the files it needs, or a negative delay, before
    reading anything."""
    from armweight.control import LAW_NAMES
    from armweight.errors import ArmweightError

    if args.law not in LAW_NAMES:
        raise ArmweightError(f"unknown law {args.law!r}; choose one of {', '.join(LAW_NAMES)}")
    if args.law != "transparent" and not args.params:
        raise ArmweightError(f"--law {args.law} needs --params PARAMS.json (armweight identify)")
    if args.law in ("fftf", "ffcm", "ffdyn") and not args.ff:
        raise ArmweightError(f"--law {args.law} needs --ff FF.json (armweight learn-ff)")
    if args.delay < 0:
        raise ArmweightError(f"--delay must be ≥ 0, got {args.delay}")


def _gains(items) -> dict:
    """The ``--gain KEY=VALUE`` options as make_law's keywords: a count for the sample counts,
    the name for ``fallback`` (which the law checks), a finite number for the others."""
    from armweight.control import GAIN_NAMES
    from armweight.errors import ArmweightError

    gains = {}
    for item in items or ():
        key, equals, text = (part.strip() for part in item.partition("="))
        if not equals or not text:
            raise ArmweightError(f"--gain takes KEY=VALUE, e.g. kp=0.2; got {item!r}")
        if key not in GAIN_NAMES:
            raise ArmweightError(f"unknown gain {key!r}; known: {', '.join(GAIN_NAMES)}")
        if key in gains:
            raise ArmweightError(f"--gain {key} given twice")
        if key == "fallback":
            gains[key] = text
            continue
        try:
            value = int(text) if key in _COUNTS else float(text)
        except ValueError:
            what = "a whole number of samples" if key in _COUNTS else "a number"
            raise ArmweightError(f"--gain {key} takes {what}, got {text!r}") from None
        if not math.isfinite(value):
            raise ArmweightError(f"--gain {key} must be finite, got {text!r}")
        gains[key] = value
    return gains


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


def _summary(args, gains, recording, result) -> str:
    """The lines printed for people: agreement, modes and what was replayed."""
    from armweight.control import AGREEMENT_NM

    n = len(result.frame)
    within = round(result.within_share * n)
    tolerance = np.format_float_scientific(AGREEMENT_NM, trim="-", exp_digits=1)
    options = [f"alpha {args.alpha:g}"]
    options += [f"{k} {v:g}" if isinstance(v, float) else f"{k} {v}" for k, v in gains.items()]
    files = [f"params {args.params}" if args.params else None, f"robot {args.robot}",
             f"ff {args.ff}" if args.ff else None]  # fmt: skip
    under = _recorded_law(recording)
    lines = [
        f"replayed law {args.law} ({', '.join(options)}; {', '.join(f for f in files if f)}) "
        f"over {recording.name}" + (f", recorded under {under}" if under else ""),
        f"  samples          {n}, delay {result.delay} sample(s), compared with tau_motor",
        f"  MAE              {result.mae_Nm:.3g} N·m",
        f"  max |difference| {result.max_abs_Nm:.3g} N·m at t = {result.t_of_max_s:.4f} s",
        f"  within {tolerance} N·m {100.0 * result.within_share:.2f} % ({within} of {n})",
        "  modes            " + ", ".join(f"{m} {c}" for m, c in result.mode_counts.items()),
    ]
    if result.first_fault is not None:
        t, reason = result.first_fault
        lines.append(f"  first fault      t = {t:.4f} s: {reason}")
    better = result.best_delay()
    if better is not None:
        mae = result.mae_at(better)
        lines.append(f"  note: --delay {better} fits this recording better (MAE {mae:.3g} N·m): "
                     "is that the device's loop delay?")  # fmt: skip
    return "\n".join(lines)


def _recorded_period(recording) -> float:
    """The median period of a recording's samples [s] (its sidecar's rate when it has one)."""
    rate = recording.meta.sample_rate_hz
    if rate:
        return 1.0 / rate
    steps = np.diff(recording.data["t"].to_numpy(dtype=float))
    steps = steps[np.isfinite(steps) & (steps > 0)]
    if steps.size == 0:
        raise ArmweightError(
            f"{recording.name}: its t column never increases; give the period with --gain "
            "period_s=SECONDS"
        )
    return float(np.median(steps))


def run(args) -> int:
    """Execute ``armweight replay``.

    Parameters
    ----------
    args : argparse.Namespace
        From the parser of :func:`add_parser`: ``log`` (path of the block recording), ``law``
        (its name), ``params``, ``robot`` and ``ff`` (paths or None), ``alpha`` (support level),
        ``gain`` (``KEY=VALUE`` texts or None), ``delay`` (loop delay in samples) and ``out``.

    Returns
    -------
    int
        Exit code 0; a user error raises :class:`~armweight.errors.ArmweightError`.
    """
    from armweight.control import make_law, replay_law
    from armweight.io import read_recording, sidecar_path

    inputs = [args.log, sidecar_path(args.log), *(f for f in (args.params, args.robot, args.ff)
                                                   if f)]  # fmt: skip
    out = check_output_path(args.out, suffixes={".csv", ".parquet", ".pq"}, protect=inputs)
    _check_arguments(args)
    gains = _gains(args.gain)
    files = {"params": args.params, "robot": args.robot, "ff": args.ff, "alpha": args.alpha}
    law = make_law(args.law, **files, **gains)  # the parameter files are checked first
    recording = read_recording(args.log)
    if "period_s" not in gains:
        # The law's nominal period is the recording's, whatever its rate (unless a --gain says
        # otherwise): a law for 1 kHz would count every period of a 125-Hz log as a fault.
        law = make_law(args.law, **files, **gains, period_s=_recorded_period(recording))
    result = replay_law(recording, law, delay=args.delay)
    print(_summary(args, gains, recording, result))
    _write(result.frame, out)
    print(f"wrote {out}")
    return 0
