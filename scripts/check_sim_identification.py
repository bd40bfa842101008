"""Issue 3 acceptance: `identify` on simulated calibrations of N virtual participants.

For each participant: simulate V's calibration on the MuJoCo device, identify it with and
without joint misalignment (the library behind `armweight identify`), and compare the JM
model's force with the exact ground-truth force over the calibration range.

Usage: .venv/bin/python scripts/check_sim_identification.py [N] [--workers W]
"""

import argparse
import sys
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pandas as pd


def one(seed, phi_order=0):
    from armweight.identify import identify_sagittal
    from armweight.sim.participant import sample_participant
    from armweight.sim.protocols import simulate_calibration

    rec = simulate_calibration(sample_participant(seed), seed=seed)
    ident = identify_sagittal(rec, phi_order=phi_order)
    truth = rec.meta.extra["truth"]
    q = np.asarray(truth["force_curve"]["q_rad"])
    exact = np.asarray(truth["force_curve"]["F_N"])
    return {
        "participant": seed,
        "m_eq_true_kg": truth["m_eq_kg"],
        "m_eq_kg": ident.jm.m_eq_kg,
        "phi_true_rad": truth["phi_rad"],
        "phi_rad": ident.jm.phi_rad,
        "mae_jm_N": ident.jm.mae_N,
        "mae_nojm_N": ident.nojm.mae_N,
        "ratio": ident.mae_ratio,
        "jm_vs_truth_mae_N": float(np.mean(np.abs(ident.jm.predict(q) - exact))),
        "phi_order": ident.jm.phi_order,
        "model_misfit_N": truth["model_mae_N"],
        "warnings": len(ident.warnings),
    }


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("n", nargs="?", type=int, default=20)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--phi-order", default="0", choices=("0", "1", "2", "auto"))
    args = parser.parse_args(argv)
    order = args.phi_order if args.phi_order == "auto" else int(args.phi_order)
    with ProcessPoolExecutor(args.workers) as pool:
        rows = list(pool.map(one, range(args.n), [order] * args.n))
    table = pd.DataFrame(rows)
    pd.set_option("display.width", 200)
    print(table.round(4).to_string(index=False))
    print()
    mean_ratio = table.mae_nojm_N.mean() / table.mae_jm_N.mean()
    print(
        f"no-JM / JM MAE: ratio of the means {mean_ratio:.2f} (V Table 3: 1.9 / 0.62 = 3.06); "
        f"per participant min {table.ratio.min():.2f}, median {table.ratio.median():.2f}"
    )
    print(f"JM MAE (measured): {table.mae_jm_N.mean():.3f} ± {table.mae_jm_N.std():.3f} N; "
          f"no-JM: {table.mae_nojm_N.mean():.3f} ± {table.mae_nojm_N.std():.3f} N")  # fmt: skip
    print(
        f"JM model vs ground truth, MAE over the range: max {table.jm_vs_truth_mae_N.max():.3f} N,"
        f" mean {table.jm_vs_truth_mae_N.mean():.3f} N"
    )
    ok = bool(mean_ratio >= 2.5 and (table.jm_vs_truth_mae_N <= 0.2).all())
    print("acceptance (ratio of means ≥ 2.5, JM within 0.2 N of the truth for all):", ok)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
