"""J's two healthy-subject studies on simulated participants, as J ran them.

1. Sensitivity: the 27-pose calibration on a sensitivity cohort (drawn like J's 5 subjects),
   Equilibrium at every pose and Full at every pair (:func:`armweight.arm.sensitivity_analysis`),
   and the cohort's estimation pose and pair (:func:`armweight.arm.select_estimation_poses`),
   as J chose P1 and (P1, P2).
2. Efficacy on new participants (drawn like J's 31): a calibration at the chosen poses,
   Average (de Leva), Full and Equilibrium, then J's five poses under passive, active and each
   method: the residual human holding torque and the MEI of synthetic EMG, J(8)-J(10).

Usage: ``.venv/bin/python scripts/check_j_protocols.py [--sensitivity N] [--efficacy N]``
"""

import argparse
import sys
import time

import pandas as pd

from armweight.arm import (
    ArmRobot,
    identify_arm,
    load_arm_model,
    select_estimation_poses,
    sensitivity_analysis,
)
from armweight.errors import IdentificationError
from armweight.evaluate.effort import effort_index
from armweight.evaluate.holding import holding_torques
from armweight.signals import Signals, j_sre
from armweight.sim.arm_participant import J_SENSITIVITY, sample_arm_participant
from armweight.sim.arm_protocols import (
    J_SENSITIVITY_POSES_DEG,
    efficacy_emg,
    simulate_arm_calibration,
    simulate_efficacy,
)

METHODS = ("average", "full", "equilibrium")


def mei_of(emg, subject):
    protocol, rows = emg.meta.protocol, []
    channels = [c for c in emg.data if c.startswith("emg_")]
    for (pose, condition), group in emg.data.groupby(["pose", "condition"]):
        x = Signals(group[channels].to_numpy(), rate_hz=emg.meta.sample_rate_hz,
                    channels=tuple(c.removeprefix("emg_") for c in channels))  # fmt: skip
        sre = j_sre(x)
        sre["subject"], sre["pose"] = subject, protocol.poses[int(pose)]
        sre["condition"] = protocol.conditions[int(condition)]
        rows.append(sre)
    return effort_index(pd.concat(rows, ignore_index=True), negative_weights="zero")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sensitivity", type=int, default=6)
    parser.add_argument("--efficacy", type=int, default=10)
    args = parser.parse_args(argv)
    robot, start = ArmRobot(), time.time()
    estimates, summaries = [], []
    for seed in range(args.sensitivity):
        p = sample_arm_participant(1000 + seed, J_SENSITIVITY)
        result = sensitivity_analysis(simulate_arm_calibration(p, robot, seed=seed), robot)
        estimates.append(result.estimates)
        summaries.append(result.summary.assign(arm=seed))
        print(f"sensitivity arm {seed}: {time.time() - start:.0f} s", file=sys.stderr)
    summary = pd.concat(summaries).groupby("method")[
        ["temporal_sd_upper_arm_N", "temporal_sd_forearm_N", "spatial_sd_upper_arm_N",
         "spatial_sd_forearm_N", "n_singular"]
    ].mean()  # fmt: skip
    print("Sensitivity (mean over arms; J: temporal Full 0.34/0.13 N, Equilibrium 0.54/0.19 N;")
    print("spatial Full 3.89/2.35 N, Equilibrium 6.74/3.55 N):")
    print(summary.round(3).to_string())
    chosen = select_estimation_poses(estimates)
    print(f"chosen: {chosen} (J: Equilibrium pose 14, Full pair 14 and 20, 1-based)")
    poses = sorted(set(chosen["equilibrium"]) | set(chosen["full"]))
    index = {label: k for k, label in enumerate(poses)}
    torques, meis, failures = [], [], []
    for seed in range(args.efficacy):
        p = sample_arm_participant(seed)
        held = [J_SENSITIVITY_POSES_DEG[k] for k in poses]
        calib = simulate_arm_calibration(p, robot, poses=held, seed=seed)
        models = {}
        for method in METHODS:
            use = {"full": [index[k] for k in chosen["full"]],
                   "equilibrium": [index[chosen["equilibrium"][0]]]}.get(method)  # fmt: skip
            try:
                fit = identify_arm(calib, robot, method=method, height_m=p.height_m,
                                   mass_kg=p.body_mass_kg, sex=p.sex, poses=use)  # fmt: skip
            except IdentificationError as error:
                # A refused calibration is reported, as a clinician would see it.
                print(f"participant {seed}: {method} refused: {error}", file=sys.stderr)
                failures.append((seed, method))
                continue
            models[method] = load_arm_model(fit.to_params(), robot=robot).torque
        rec = simulate_efficacy(p, models, robot, seed=seed)
        torques.append(holding_torques(rec).assign(subject=seed))
        meis.append(mei_of(efficacy_emg(rec, p, seed=seed), seed))
        print(f"efficacy participant {seed}: {time.time() - start:.0f} s", file=sys.stderr)
    torques, meis = pd.concat(torques), pd.concat(meis)
    print("\nResidual human holding torque, norm over J's five poses [N·m]:")
    print(torques.groupby("condition")["tau_h_norm_Nm"].agg(["mean", "std"]).round(3).to_string())
    print(torques.pivot_table(index="pose", columns="condition", values="tau_h_norm_Nm")
          .round(2).to_string())  # fmt: skip
    print("\nMEI from synthetic EMG (J: Equilibrium lowest, Full highest):")
    print(meis.groupby("method")["mei"].agg(["mean", "std"]).round(3).to_string())
    print(meis.pivot_table(index="pose", columns="method", values="mei").round(3).to_string())
    print(f"\nrefused calibrations (participant, method): {failures}")
    print(f"\nwall {time.time() - start:.0f} s")


if __name__ == "__main__":
    main()
