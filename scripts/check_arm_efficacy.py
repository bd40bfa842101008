"""J's efficacy comparison on simulated participants: residual holding torque and MEI per method.

For each virtual participant (drawn like J's 31 healthy subjects): a calibration at J's
estimation poses P1 and P2 (6 s holds), Average (de Leva), Full (P1, P2) and Equilibrium (P1)
identified from it, then J's efficacy protocol (passive, active, each method, at P1–P5), the
residual human holding torque per pose and method, and the MEI from synthetic EMG of J's six
muscles, J(8)–J(10).

Usage: ``.venv/bin/python scripts/check_arm_efficacy.py [N] [--hold-s S] [--out DIR]``
"""

import argparse
import sys
import time
from pathlib import Path

import pandas as pd

from armweight.analysis import analyze_efficacy
from armweight.arm import ArmRobot, identify_arm, load_arm_model
from armweight.sim.arm_participant import sample_arm_participant
from armweight.sim.arm_protocols import (
    J_EFFICACY_POSES_DEG,
    efficacy_emg,
    simulate_arm_calibration,
    simulate_efficacy,
)

METHODS = ("average", "full", "equilibrium")


def run_participant(seed, robot, hold_s):
    p = sample_arm_participant(seed)
    calib = simulate_arm_calibration(
        p, robot, poses=[J_EFFICACY_POSES_DEG["P1"], J_EFFICACY_POSES_DEG["P2"]], seed=seed
    )
    models = {}
    for method in METHODS:
        fit = identify_arm(calib, robot, method=method, height_m=p.height_m,
                           mass_kg=p.body_mass_kg, sex=p.sex)  # fmt: skip
        models[method] = load_arm_model(fit.to_params(), robot=robot).torque
    rec = simulate_efficacy(p, models, robot, hold_s=hold_s, seed=seed)
    # The tables of `armweight analyze` for an efficacy recording and its EMG.
    tables = analyze_efficacy(rec, efficacy_emg(rec, p, seed=seed), subject=seed)
    return tables["holding_torques"], tables["mei"]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("n", nargs="?", type=int, default=10)
    parser.add_argument("--hold-s", type=float, default=15.0)
    parser.add_argument("--out", type=Path)
    args = parser.parse_args(argv)
    robot = ArmRobot()
    start = time.time()
    torques, meis = [], []
    for seed in range(args.n):
        tq, mei = run_participant(seed, robot, args.hold_s)
        torques.append(tq)
        meis.append(mei)
        print(f"participant {seed}: {time.time() - start:.0f} s", file=sys.stderr)
    torques = pd.concat(torques, ignore_index=True)
    meis = pd.concat(meis, ignore_index=True)
    table = torques.pivot_table(index="condition", values="tau_h_norm_Nm",
                                aggfunc=["mean", "std"])  # fmt: skip
    mei_table = meis.groupby("method")["mei"].agg(["mean", "std"])
    print("Residual human holding torque over J's 5 poses (norm, N·m):")
    print(table.round(3).to_string())
    print("\nPer pose (mean over participants, N·m):")
    print(torques.pivot_table(index="pose", columns="condition",
                              values="tau_h_norm_Nm").round(2).to_string())  # fmt: skip
    print("\nMEI from synthetic EMG, J(9) (J: Equilibrium best, Full worst):")
    print(mei_table.round(3).to_string())
    print("\nMEI per pose:")
    print(meis.pivot_table(index="pose", columns="method", values="mei").round(3).to_string())
    print(f"\nwall {time.time() - start:.0f} s for {args.n} participants")
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        torques.to_csv(args.out / "holding_torques.csv", index=False)
        meis.to_csv(args.out / "mei.csv", index=False)


if __name__ == "__main__":
    main()
