"""Issue 4 validation: V's three sessions on the simulator, BC → FFTF → FFCM.

1. The robot alone is identified (V(14)) from a simulated excitation run.
2. Set 1 (V session 1, 29 participants): calibration, identification, BC blocks; FFTF is learned
   from them, pooled (a population law).
3. Set 2 (V session 2, 17 participants): calibration, identification, FFTF blocks; FFCM is
   learned from them.
4. Set 3 (V session 3, 19 participants): calibration, identification, then BC, FFTF and FFCM
   blocks in a random order per participant, each ending with the static holds.

Prints the dynamic and static tracking errors per law with V's figures beside them, the
repeated-measures ANOVAs (pingouin, Greenhouse–Geisser) and the Bonferroni-corrected paired
t-tests, and writes the tables to --out.

Usage: .venv/bin/python scripts/validate_laws.py [--out DIR] [--workers 2] [--scale 1.0]
(--scale shrinks every set, e.g. 0.3 for a quick look).
"""

import argparse
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd


def _params(seed, population):
    from armweight.identify import identify_sagittal
    from armweight.sim.participant import sample_participant
    from armweight.sim.protocols import simulate_calibration

    participant = sample_participant(seed, population)
    rec = simulate_calibration(participant, seed=seed)
    return identify_sagittal(rec).to_params(l_m=rec.meta.l_m)


def _block(job):
    from armweight.control import make_law
    from armweight.evaluate import tracking_errors
    from armweight.sim.participant import sample_participant
    from armweight.sim.protocols import simulate_block

    seed, population, law_name, params, robot, ff, movements, ki, delay = job
    participant = sample_participant(seed, population)
    law = make_law(law_name, params=params, robot=robot, ff=ff, torque_limit=20.0, ki=ki)
    rec, _ = simulate_block(participant, law, law_name=law_name, n_movements=movements,
                            delay_samples=delay, seed=seed * 7 + len(law_name))  # fmt: skip
    keep = ["t", "q", "F", "F_target", "movement", "law_mode", "saturated", "pose"]
    slim = type(rec)(data=rec.data[keep], meta=rec.meta)
    return slim, tracking_errors(rec, participant=f"P{seed}", law=law_name)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out/validate_laws")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--scale", type=float, default=1.0)
    parser.add_argument("--movements", type=int, default=30)
    parser.add_argument(
        "--ki",
        type=float,
        default=0.005,
        help="integral gain of every law [N·m/(N·s)] (ABLE: 0.001-0.01)",
    )
    parser.add_argument("--delay", type=int, default=1, help="loop delay [periods]")
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    from armweight.control.learning import learn_feedforward
    from armweight.evaluate import relative_reductions
    from armweight.identify.robot import identify_robot
    from armweight.sim.participant import V_SESSION_1, V_SESSION_2, V_SESSION_3
    from armweight.sim.protocols import simulate_robot_excitation

    start = time.perf_counter()
    run = simulate_robot_excitation(seed=0)
    robot = identify_robot(run.t, run.q, run.data["tau_motor"].to_numpy()).to_params()
    n1, n2, n3 = (max(3, round(n * args.scale)) for n in (29, 17, 19))
    sets = {
        1: (range(1000, 1000 + n1), V_SESSION_1),
        2: (range(2000, 2000 + n2), V_SESSION_2),
        3: (range(3000, 3000 + n3), V_SESSION_3),
    }
    with ProcessPoolExecutor(args.workers) as pool:
        params = {}
        for seeds, population in sets.values():
            for seed, p in zip(seeds, pool.map(_params, seeds, [population] * len(seeds)),
                               strict=True):  # fmt: skip
                params[seed] = p

        def blocks(seeds, population, law, ff):
            jobs = [(s, population, law, params[s], robot, ff, args.movements, args.ki,
                     args.delay) for s in seeds]  # fmt: skip
            return list(pool.map(_block, jobs))

        def ff_file(fftf, ffcm=None):
            return {"kind": "feedforward", "fftf": fftf, "ffcm": ffcm}

        bc1 = blocks(*sets[1], "bc", None)
        fftf = learn_feedforward([r for r, _ in bc1], stage="fftf")
        ff_fftf = ff_file(fftf.to_terms())
        fftf2 = blocks(*sets[2], "fftf", ff_fftf)
        ffcm = learn_feedforward([r for r, _ in fftf2], stage="ffcm")
        ff_ffcm = ff_file(fftf.to_terms(), ffcm.to_terms())
        rng = np.random.default_rng(3)
        jobs = []
        for seed in sets[3][0]:
            for law in rng.permutation(["bc", "fftf", "ffcm"]):
                ff = {"bc": None, "fftf": ff_fftf, "ffcm": ff_ffcm}[law]
                jobs.append((seed, sets[3][1], str(law), params[seed], robot, ff, args.movements,
                             args.ki, args.delay))  # fmt: skip
        results = list(pool.map(_block, jobs))
    table = pd.concat([t for _, t in results], ignore_index=True)
    table.to_csv(out / "tracking.csv", index=False)
    (out / "feedforward.json").write_text(json.dumps(ff_ffcm, indent=2) + "\n")
    elapsed = time.perf_counter() - start

    import pingouin as pg

    pd.set_option("display.width", 200)
    fitted = {k: round(robot[k], 4) for k in robot if k.endswith(("Nm", "kgm2", "rad"))}
    print(f"robot: {json.dumps(fitted)}")
    print(f"FFTF line from {fftf.n_recordings} BC blocks: slope {fftf.slope:+.3f} "
          f"[{fftf.ci95['slope'][0]:+.3f}, {fftf.ci95['slope'][1]:+.3f}], intercept "
          f"{fftf.intercept_N:+.3f} N (ABLE program: 0.205 F + 0.398)")  # fmt: skip
    print(f"FFCM line from {ffcm.n_recordings} FFTF blocks: slope {ffcm.slope:+.3f} N/rad "
          f"[{ffcm.ci95['slope'][0]:+.3f}, {ffcm.ci95['slope'][1]:+.3f}], intercept "
          f"{ffcm.intercept_N:+.3f} N (ABLE program: -1.71 q + 0.81)")  # fmt: skip
    dynamic = table[table.condition == "dynamic"]
    static = table[table.condition == "static"]
    print("\ndynamic MAE per block [N], mean ± sd over participants:")
    print(dynamic.groupby("law")["mae_N"].agg(["mean", "std"]).round(3).to_string())
    print("\nstatic MAE per target [N·m] (V Fig. 7 is at torque level):")
    print(static.pivot_table(index="target", columns="law", values="mae_Nm").round(3).to_string())
    print(
        "\nrelative changes of the mean error (V: BC→FFTF −27 %, FFTF→FFCM −24 %, BC→FFCM −44 %):"
    )
    print(relative_reductions(table).round(1).to_string(index=False))
    print("\nrepeated-measures ANOVA, dynamic MAE ~ law (V: F = 54.5, p = 2.5e-11):")
    print(pg.rm_anova(dynamic, dv="mae_N", within="law", subject="participant",
                      correction=True, effsize="np2").round(5).to_string(index=False))  # fmt: skip
    print("\npaired t-tests, Bonferroni (V: BC–FFTF p = 9.3e-5, BC–FFCM 5.5e-8, FFTF–FFCM 2.9e-4):")
    tests = pg.pairwise_tests(dynamic, dv="mae_N", within="law", subject="participant",
                              padjust="bonf")  # fmt: skip
    print(tests[["A", "B", "T", "dof", "p_unc", "p_corr"]].to_string(index=False))
    print("\ntwo-way repeated-measures ANOVA, static MAE ~ law × target (V: F(2,36) = 36.7):")
    print(pg.rm_anova(static, dv="mae_Nm", within=["law", "target"], subject="participant",
                      effsize="np2").round(5).to_string(index=False))  # fmt: skip
    tests.to_csv(out / "paired_tests.csv", index=False)
    print(f"\n{len(results)} validation blocks, {n1} + {n2} + {n3} participants, "
          f"{elapsed:.0f} s wall; tables in {out}")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
