"""How far a coarser MuJoCo time step of the ABLE-like plant moves the study's tables.

The evidence behind ``StudyConfig.able_timestep_s`` (docs/simulator.md, "Time step"): the study
is run at 0.25, 0.5 and 1 ms with everything else equal, and for each per-participant quantity
and condition the change of its mean over participants is given in units of its standard error
over participants -- the noise a reader of the study's tables sees.

Usage: ``uv run python benchmarks/timestep_evidence.py OUT [--participants 19] [--workers 2]``
(the three studies go to ``OUT/dt-<step>``; a study already there is resumed, not rerun).
"""

import argparse
import time
from pathlib import Path

import numpy as np
import pandas as pd

STEPS_S = (2.5e-4, 5e-4, 1e-3)
#: (table, grouping besides the subject, column, label).
QUANTITIES = (
    ("tracking", ("law",), "mae_N", "dynamic tracking MAE [N]"),
    ("static", ("law",), "mae_N", "static MAE [N]"),
    ("movements", ("law",), "peak_velocity_rad_s", "peak velocity [rad/s]"),
    ("movements", ("law",), "peak_acceleration_rad_s2", "peak acceleration [rad/s2]"),
    ("movements", ("law",), "duration_s", "duration [s]"),
    ("movements", ("law",), "first_submovement_rad", "first sub-movement [rad]"),
    ("emg_static", ("law", "muscle"), "rms", "static EMG RMS"),
    ("identification", ("model",), "m_eq_kg", "m_eq [kg]"),
    ("identification", ("model",), "phi_rad", "phi_h [rad]"),
)


def run(out: Path, participants: int, workers: int) -> dict:
    """Run (or resume) the study at each step; step -> its folder."""
    from armweight.executor import make_executor
    from armweight.study import StudyConfig, run_study

    folders = {}
    executor = make_executor(workers, progress=False)
    try:
        for step in STEPS_S:
            folder = out / f"dt-{step:g}"
            start = time.perf_counter()
            config = StudyConfig(participants=participants, able_timestep_s=step)
            run_study(folder, config, executor, log=lambda *_: None)
            print(f"{step:g} s: {time.perf_counter() - start:.0f} s wall -> {folder}")
            folders[step] = folder
    finally:
        executor.close()
    return folders


def changes(base: Path, other: Path) -> pd.DataFrame:
    """Per quantity and condition: the base mean, its change, the change over the base's SE."""
    rows = []
    for table, by, column, label in QUANTITIES:

        def means(folder, table=table, by=by, column=column):
            frame = pd.read_csv(folder / "tables" / f"{table}.csv")
            return frame.groupby(["subject", *by])[column].mean()

        a = means(base)
        b = means(other).reindex(a.index)
        for key, group in a.groupby(level=list(range(1, 1 + len(by)))):
            se = group.std(ddof=1) / np.sqrt(len(group))
            delta = b.loc[group.index].mean() - group.mean()
            ratio = abs(delta) / se if se > 0 else 0.0
            rows.append((label, "/".join(np.atleast_1d(key)), group.mean(), delta, ratio))
    return pd.DataFrame(rows, columns=["quantity", "condition", "mean", "change", "change_over_se"])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path)
    parser.add_argument("--participants", type=int, default=19)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    folders = run(args.out, args.participants, args.workers)
    base = folders[STEPS_S[0]]
    largest = {}
    for step in STEPS_S[1:]:
        table = changes(base, folders[step])
        largest[f"{step:g} s"] = table.groupby("quantity", sort=False)["change_over_se"].max()
    print("largest |change of a condition's mean| / its standard error over participants")
    print(pd.DataFrame(largest).round(3).to_string())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
