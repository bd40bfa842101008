"""The virtual study: both papers' experiments on virtual participants, end to end.

:func:`run_study` runs, through one executor (:mod:`armweight.executor`):

1. **V** (Verdel et al. 2021): per participant, the calibration and its identification with
   and without joint misalignment (V Tables 3–4), then BC blocks; FFTF learned from them; FFTF
   blocks; FFCM learned from them; then the validation session — transparent, BC, FFTF and FFCM
   in a random order per participant, each block ending with the static holds.
2. **J** (Just et al. 2020): the 27-pose sensitivity protocol on a sensitivity cohort and the
   cohort's estimation pose and pair; then, per participant, a calibration at those poses,
   Average, Full and Equilibrium, and the 5-pose efficacy protocol (passive, active, each
   method): residual human holding torques and the MEI of synthetic EMG.

Every stage writes its outputs under ``DIR/stages/<stage>/`` atomically, with the hash of its
inputs; a stage whose outputs exist for the same inputs is skipped (resumable). Every
participant's task carries its own seed, so the tables do not depend on the number or kind of
workers. The tables go to ``DIR/tables/`` and the headline table (each paper figure beside the
study's value) to ``DIR/headline.csv``.

3. **J's workspace**: stroke-like participants (:mod:`armweight.sim.workspace`), Equilibrium
   identified on the plant, the horizontal workspace at three heights on the haptic table, in
   the transparent robot and with Equilibrium (J Table 4).

Not yet part of the study (issue 7 continues): V's EMG and kinematics in the headline.
"""

import hashlib
import json
import pickle
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from armweight.errors import ArmweightError
from armweight.io.atomic import atomic_path, write_text_atomic

__all__ = ["StudyConfig", "headline_table", "run_study"]


@dataclass(frozen=True)
class StudyConfig:
    """What a study runs.

    Attributes
    ----------
    participants : int
        Virtual participants per session (V's validation: 19).
    seed : int
        Master seed; participant ``k`` of a session gets seed ``seed · 10⁴ + offset + k``.
    quick : bool
        Short protocols (fewer movements and poses, shorter holds) for a demonstration.
    """

    participants: int = 19
    seed: int = 0
    quick: bool = False

    @property
    def movements(self) -> int:
        """Pointing movements per V block (V: 30)."""
        return 6 if self.quick else 30

    @property
    def sensitivity_arms(self) -> int:
        """Arms in J's sensitivity cohort (J: 10, five subjects' two arms)."""
        return 2 if self.quick else 10

    @property
    def move_s(self) -> float:
        """Minimum-jerk moves between J's poses [s] (J: 10 s)."""
        return 2.0 if self.quick else 4.0

    @property
    def stroke_participants(self) -> int:
        """Stroke-like participants of J's workspace study (J: 3)."""
        return 3

    @property
    def hold_s(self) -> float:
        """J efficacy condition length [s] (J: about 15 s)."""
        return 6.0 if self.quick else 15.0

    def seeds(self, session: int) -> list:
        """Participant seeds of a session (1–3 for V, 4 J sensitivity, 5 J efficacy, 6 J
        workspace)."""
        n = {4: self.sensitivity_arms, 6: self.stroke_participants}.get(session, self.participants)
        return [self.seed * 10_000 + session * 1000 + k for k in range(n)]


# ----------------------------------------------------------------------------- stage cache


def _digest(obj) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()[:16]


#: Bumped whenever a stage's code changes what it computes, so that old results are not reused.
STAGE_VERSION = 2


class _Stages:
    """Resumable stages: ``DIR/stages/<name>/result.pkl`` holding the hash of its inputs.

    The hash covers the stage's inputs, the armweight version and :data:`STAGE_VERSION`; it is
    stored inside the result file (one atomic write), and ``inputs.json`` beside it says, for
    people, what the inputs were.
    """

    def __init__(self, root: Path, log):
        self.root, self.log = root / "stages", log
        self.skipped = []

    def run(self, name, inputs, compute):
        from armweight import __version__

        folder = self.root / name
        result = folder / "result.pkl"
        stamped = {"inputs": inputs, "armweight": __version__, "stage_version": STAGE_VERSION}
        key = _digest(stamped)
        if result.is_file():
            try:
                with result.open("rb") as f:
                    stored = pickle.load(f)
                if isinstance(stored, dict) and stored.get("key") == key:
                    self.log(f"stage {name}: up to date, skipped")
                    self.skipped.append(name)
                    return stored["value"]
            except (OSError, EOFError, ValueError, KeyError, pickle.UnpicklingError):
                self.log(f"stage {name}: its stored result is unreadable, recomputing")
        value = compute()
        folder.mkdir(parents=True, exist_ok=True)
        with atomic_path(result) as tmp, Path(tmp).open("wb") as f:
            pickle.dump({"key": key, "value": value}, f, protocol=pickle.HIGHEST_PROTOCOL)
        write_text_atomic(
            folder / "inputs.json",
            json.dumps({"key": key, **stamped}, default=str, indent=1) + "\n",
        )
        return value


# ------------------------------------------------------------------------------ V tasks


def _span(recording) -> float:
    """Simulated duration of a recording [s]."""
    t = recording.data["t"].to_numpy()
    return float(t[-1] - t[0]) if t.size > 1 else 0.0


def _v_population(session):
    from armweight.sim.participant import V_SESSION_1, V_SESSION_2, V_SESSION_3

    return {1: V_SESSION_1, 2: V_SESSION_2, 3: V_SESSION_3}[session]


def v_identification_task(item):
    """Calibration and identification with and without JM of one participant."""
    from armweight.analysis import analyze_calibration
    from armweight.identify import identify_sagittal
    from armweight.sim.participant import sample_participant
    from armweight.sim.protocols import simulate_calibration

    seed, session = item
    participant = sample_participant(seed, _v_population(session))
    rec = simulate_calibration(participant, seed=seed)
    params = identify_sagittal(rec).to_params(l_m=rec.meta.l_m)
    tables = analyze_calibration(rec)
    truth = rec.meta.extra["truth"]
    tables["identification"] = tables["identification"].assign(
        session=session, m_eq_truth_kg=truth["m_eq_kg"], phi_truth_rad=truth["phi_rad"]
    )
    return {"seed": seed, "params": params, "tables": tables, "simulated_s": _span(rec)}


def v_block_task(item):
    """One V block under a law: slim recording (for learning) and its tracking errors."""
    from armweight.control import make_law
    from armweight.evaluate import tracking_errors
    from armweight.sim.participant import sample_participant
    from armweight.sim.protocols import simulate_block

    seed, session, law_name, params, robot, ff, movements, order = item
    participant = sample_participant(seed, _v_population(session))
    law = make_law(law_name, params=params, robot=robot, ff=ff, torque_limit=20.0)
    rec, _ = simulate_block(
        participant,
        law,
        law_name=law_name,
        n_movements=movements,
        seed=seed * 7 + order,
    )
    keep = ["t", "q", "F", "F_target", "movement", "law_mode", "saturated", "pose"]
    slim = type(rec)(data=rec.data[[c for c in keep if c in rec.data]], meta=rec.meta)
    table = tracking_errors(rec, participant=seed, law=law_name).assign(session=session)
    return {"recording": slim, "tracking": table, "simulated_s": _span(rec)}


def v_validation_task(item):
    """V's validation session of one participant: four blocks in its order, with EMG."""
    from armweight.analysis import analyze_blocks
    from armweight.control import make_law
    from armweight.evaluate import tracking_errors
    from armweight.sim.participant import sample_participant
    from armweight.sim.protocols import simulate_block

    seed, laws, params, robot, feedforward, movements = item
    participant = sample_participant(seed, _v_population(3))
    blocks, emgs, errors = [], [], []
    for order, law_name in enumerate(laws):
        law = make_law(
            law_name,
            params=params,
            robot=robot,
            ff=feedforward.get(law_name),
            torque_limit=20.0,
        )
        rec, emg = simulate_block(
            participant, law, law_name=law_name, n_movements=movements, seed=seed * 7 + order
        )
        blocks.append(rec)
        emgs.append(emg)
        errors.append(tracking_errors(rec, participant=seed, law=law_name))
    tables = analyze_blocks(blocks, emg=emgs)
    tables.pop("n_emg_outliers", None)
    return {
        "tables": tables,
        "errors": pd.concat(errors, ignore_index=True),
        "simulated_s": sum(_span(b) for b in blocks),
    }


# ------------------------------------------------------------------------------ J tasks


def j_sensitivity_task(item):
    """J's 27-pose calibration of one arm and its sensitivity analysis."""
    from armweight.arm import ArmRobot, sensitivity_analysis
    from armweight.sim.arm_participant import J_SENSITIVITY, sample_arm_participant
    from armweight.sim.arm_protocols import simulate_arm_calibration

    seed, hold_s, move_s = item
    robot = ArmRobot()
    participant = sample_arm_participant(seed, J_SENSITIVITY)
    rec = simulate_arm_calibration(participant, robot, hold_s=hold_s, move_s=move_s, seed=seed)
    result = sensitivity_analysis(rec, robot)
    table = result.estimates.assign(subject=f"arm-{seed}")
    return {
        "estimates": result.estimates,
        "summary": result.summary.assign(arm=seed),
        "table": table,
        "simulated_s": _span(rec),
    }


def j_efficacy_task(item):
    """Calibration at the cohort's poses, the three methods, J's efficacy protocol, MEI."""
    from armweight.analysis import analyze_efficacy
    from armweight.arm import ArmRobot, identify_arm, load_arm_model
    from armweight.errors import IdentificationError
    from armweight.sim.arm_participant import sample_arm_participant
    from armweight.sim.arm_protocols import (
        J_SENSITIVITY_POSES_DEG,
        efficacy_emg,
        simulate_arm_calibration,
        simulate_efficacy,
    )

    seed, chosen, hold_s, move_s = item
    robot = ArmRobot()
    participant = sample_arm_participant(seed)
    # The calibration holds the cohort's pair for Full and its three best Equilibrium poses: a
    # refused Equilibrium calibration is repeated at the next one, as a therapist would.
    backups = [c[0] for c in chosen.get("equilibrium_ranked", (chosen["equilibrium"],))[:3]]
    labels = sorted(set(backups) | set(chosen["full"]))
    index = {label: k for k, label in enumerate(labels)}
    calib = simulate_arm_calibration(
        participant, robot, seed=seed, poses=[J_SENSITIVITY_POSES_DEG[k] for k in labels]
    )
    models, refused = {}, []
    attempts = {
        "average": [None],
        "full": [[index[k] for k in chosen["full"]]],
        "equilibrium": [[index[k]] for k in backups],
    }
    for method in ("average", "full", "equilibrium"):
        for k, poses in enumerate(attempts[method]):
            try:
                params = identify_arm(
                    calib,
                    robot,
                    method=method,
                    height_m=participant.height_m,
                    mass_kg=participant.body_mass_kg,
                    sex=participant.sex,
                    poses=poses,
                )
            except IdentificationError as error:
                refused.append(
                    {"subject": seed, "method": method, "attempt": k + 1, "reason": str(error)}
                )
                continue
            models[method] = load_arm_model(params, robot=robot).torque
            break
    rec = simulate_efficacy(
        participant, models, robot, hold_s=hold_s, move_s=move_s, rest_s=move_s / 2, seed=seed
    )
    tables = analyze_efficacy(rec, efficacy_emg(rec, participant, seed=seed), subject=seed)
    return {
        "torques": tables["holding_torques"],
        "mei": tables["mei"],
        "refused": refused,
        "simulated_s": _span(calib) + _span(rec),
    }


def j_workspace_task(item):
    """A stroke-like participant: Equilibrium identified on the plant, then the workspace."""
    from armweight.arm import ArmRobot, identify_arm
    from armweight.errors import IdentificationError
    from armweight.sim.arm_protocols import (
        J_EFFICACY_POSES_DEG,
        J_SENSITIVITY_POSES_DEG,
        simulate_arm_calibration,
    )
    from armweight.sim.workspace import (
        cuff_positions,
        sample_stroke_participant,
        workspace_paths,
    )

    seed, chosen = item
    robot = ArmRobot()
    participant = sample_stroke_participant(seed)
    # The cohort's Equilibrium pose first; J's P1 when the calibration there is refused, as a
    # therapist would repeat it.
    poses = [J_SENSITIVITY_POSES_DEG[chosen["equilibrium"][0]], J_EFFICACY_POSES_DEG["P1"]]
    calib = simulate_arm_calibration(participant.arm, robot, poses=poses, seed=seed)
    forces, used = None, None
    for k in range(len(poses)):
        try:
            forces = identify_arm(calib, robot, method="equilibrium", poses=[k])["support_N"]
            used = k
            break
        except IdentificationError:
            continue
    paths = workspace_paths(
        participant, equilibrium=forces, subject=seed, seed=seed, cuff_m=cuff_positions(robot)
    )
    return {
        "paths": paths,
        "forces": {"subject": seed, "pose_used": used, **(forces or {})},
        "simulated_s": _span(calib),
    }


# ------------------------------------------------------------------------------ the study


def run_study(out, config: StudyConfig, executor, *, log=print) -> dict:
    """Run the study into ``out``; returns the tables (name → DataFrame).

    Parameters
    ----------
    out : path
        Output directory (created).
    config : StudyConfig
    executor
        From :func:`armweight.executor.make_executor`.
    log : callable, optional
        Receives one line per stage.
    """
    from armweight.analysis import statistics_tables
    from armweight.arm import select_estimation_poses
    from armweight.control.learning import learn_feedforward
    from armweight.identify.robot import identify_robot
    from armweight.report.html import render_report
    from armweight.sim.protocols import simulate_robot_excitation

    out = Path(out)
    if not 3 <= config.participants < 1000:
        raise ArmweightError(
            "--participants must be between 3 (the statistics need them) and 999 (the seeds of "
            "the sessions must not overlap)"
        )
    stages = _Stages(out, log)
    base = asdict(config)

    def robot_stage():
        run = simulate_robot_excitation(seed=config.seed)
        return identify_robot(run.t, run.q, run.data["tau_motor"].to_numpy()).to_params()

    robot = stages.run("v_robot", {"study": base}, robot_stage)
    idents = {}
    for session in (1, 2, 3):
        seeds = config.seeds(session)
        results = stages.run(
            f"v_identify_s{session}",
            {"study": base, "seeds": seeds},
            lambda s=seeds, n=session: executor.map(
                v_identification_task,
                [(k, n) for k in s],
                desc=f"V session {n}: calibrate and identify",
            ),
        )
        idents[session] = {r["seed"]: r for r in results}

    def blocks(session, law, ff, desc):
        items = [
            (k, session, law, idents[session][k]["params"], robot, ff, config.movements, 0)
            for k in config.seeds(session)
        ]
        return executor.map(v_block_task, items, desc=desc)

    bc = stages.run("v_bc_blocks", {"study": base}, lambda: blocks(1, "bc", None, "V BC blocks"))
    fftf = learn_feedforward([b["recording"] for b in bc], stage="fftf")
    ff_fftf = {"kind": "feedforward", "fftf": fftf.to_terms(), "ffcm": None}
    fftf_blocks = stages.run(
        "v_fftf_blocks", {"study": base}, lambda: blocks(2, "fftf", ff_fftf, "V FFTF blocks")
    )
    ffcm = learn_feedforward([b["recording"] for b in fftf_blocks], stage="ffcm")
    ff_ffcm = {"kind": "feedforward", "fftf": fftf.to_terms(), "ffcm": ffcm.to_terms()}

    def validation():
        rng = np.random.default_rng([config.seed, 3])
        feedforward = {"fftf": ff_fftf, "ffcm": ff_ffcm}
        items = []
        for seed in config.seeds(3):
            laws = [str(x) for x in rng.permutation(["transparent", "bc", "fftf", "ffcm"])]
            items.append(
                (seed, laws, idents[3][seed]["params"], robot, feedforward, config.movements)
            )
        return executor.map(v_validation_task, items, desc="V validation session")

    validation_blocks = stages.run("v_validation", {"study": base}, validation)

    def sensitivity():
        hold = 2.0 if config.quick else 6.0
        items = [(k, hold, config.move_s) for k in config.seeds(4)]
        return executor.map(j_sensitivity_task, items, desc="J sensitivity (27 poses)")

    sens = stages.run("j_sensitivity", {"study": base}, sensitivity)
    # No pose may meet J's δ_f on a small cohort: then the most often non-singular one.
    chosen = select_estimation_poses([s["estimates"] for s in sens], fallback="non_singular")

    def efficacy():
        items = [(k, chosen, config.hold_s, config.move_s) for k in config.seeds(5)]
        return executor.map(j_efficacy_task, items, desc="J efficacy (5 poses)")

    eff = stages.run("j_efficacy", {"study": base, "chosen": chosen}, efficacy)

    def workspace():
        items = [(k, chosen) for k in config.seeds(6)]
        return executor.map(j_workspace_task, items, desc="J workspace (stroke-like)")

    work = stages.run("j_workspace", {"study": base, "chosen": chosen}, workspace)
    paths = pd.concat([w["paths"] for w in work], ignore_index=True)

    def gather(results, name):
        frames = [r["tables"][name] for r in results if name in r["tables"]]
        return pd.concat(frames, ignore_index=True) if frames else None

    identification = [v for s in idents.values() for v in s.values()]
    tables = {}
    for name in ("identification", "calibration_holds", "calibration_fits"):
        tables[name] = gather(identification, name)
    for name in (
        "tracking",
        "static",
        "tracking_samples",
        "movements",
        "traces",
        "emg_static",
        "emg_dynamic",
    ):
        tables[name] = gather(validation_blocks, name)
    tables["sensitivity"] = pd.concat([s["table"] for s in sens], ignore_index=True)
    tables["holding_torques"] = pd.concat([e["torques"] for e in eff], ignore_index=True)
    tables["mei"] = pd.concat([e["mei"] for e in eff], ignore_index=True)
    tables["workspace"], tables["workspace_outlines"] = _workspace_tables(paths)
    tables = {k: v for k, v in tables.items() if v is not None}
    stats, notes = statistics_tables(tables)
    tables.update(stats)
    extra = {
        "tracking_errors": pd.concat([b["errors"] for b in validation_blocks], ignore_index=True),
        "sensitivity_summary": pd.concat([s["summary"] for s in sens], ignore_index=True),
        "refused_calibrations": pd.DataFrame(
            [r for e in eff for r in e["refused"]],
            columns=["subject", "method", "attempt", "reason"],
        ),
        "feedforward": pd.DataFrame(
            [
                {"stage": "fftf", "slope": fftf.slope, "intercept_N": fftf.intercept_N},
                {"stage": "ffcm", "slope": ffcm.slope, "intercept_N": ffcm.intercept_N},
            ]
        ),
        "workspace_paths": paths,
        "workspace_forces": pd.DataFrame([w["forces"] for w in work]),
        "estimation_poses": pd.DataFrame(
            [
                {
                    "method": m,
                    "poses_1based": ",".join(str(p + 1) for p in chosen[m]),
                    "n_qualified": chosen[f"n_qualified_{m}"],
                }
                for m in ("equilibrium", "full")
            ]
        ),
    }
    headline = headline_table({**tables, **extra})
    folder = out / "tables"
    folder.mkdir(parents=True, exist_ok=True)
    for name, table in {**tables, **extra}.items():
        write_text_atomic(folder / f"{name}.csv", table.to_csv(index=False))
    write_text_atomic(out / "headline.csv", headline.to_csv(index=False))
    groups = [
        *[list(v.values()) for v in idents.values()],
        bc,
        fftf_blocks,
        validation_blocks,
        sens,
        eff,
        work,
    ]
    simulated = sum(r.get("simulated_s", 0.0) for group in groups for r in group)
    from datetime import UTC, datetime

    from armweight import __version__

    summary = {
        "armweight_version": __version__,
        "created_utc": datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "tables": sorted(tables),
        "notes": notes,
        "study": base,
        "simulated_s": simulated,
        "estimation_poses": {m: list(chosen[m]) for m in ("equilibrium", "full")},
    }
    write_text_atomic(folder / "analysis.json", json.dumps(summary, indent=2, default=str) + "\n")
    page = render_report(
        tables,
        headline=headline,
        summary=summary,
        title=f"armweight study: {config.participants} virtual participants",
    )
    write_text_atomic(out / "index.html", page)
    return {
        **tables,
        **extra,
        "headline": headline,
        "simulated_s": simulated,
        "stages_skipped": list(stages.skipped),
    }


def _workspace_tables(paths):
    """J Table 4 areas (an empty path — the start could not be held — has area 0) and the
    outlines (J Fig. 7), in the vocabulary of :mod:`armweight.analysis`."""
    from armweight.evaluate.workspace import workspace_boundary

    table = _workspace_table(paths)
    counts = paths.groupby(["subject", "height", "condition"]).size().rename("n_points")
    table = table.join(counts, on=["subject", "height", "condition"])
    table["n_points"] = table["n_points"].fillna(0).astype(int)
    table = table.rename(columns={"percent_of_haptic_table": "percent_of_reference"})
    table = table[["subject", "height", "condition", "n_points", "area_m2", "percent_of_reference"]]
    rows = []
    for (subject, height, condition), g in paths.groupby(["subject", "height", "condition"]):
        if len(g) < 3:
            continue
        x, y = workspace_boundary(g["x"], g["y"]).exterior.xy
        for k, (xv, yv) in enumerate(zip(x, y, strict=True)):
            rows.append(
                {
                    "subject": subject,
                    "height": height,
                    "condition": condition,
                    "vertex": k,
                    "x_m": xv,
                    "y_m": yv,
                }
            )
    outlines = pd.DataFrame(
        rows, columns=["subject", "height", "condition", "vertex", "x_m", "y_m"]
    )
    return table, outlines


def _workspace_table(paths):
    """Areas and percent of the haptic table; an empty path (start not held) has area 0."""
    from armweight.evaluate.workspace import workspace_area

    rows = []
    for (subject, height, condition), g in paths.groupby(["subject", "height", "condition"]):
        area = workspace_area(g["x"], g["y"]) if len(g) >= 3 else 0.0
        rows.append({"subject": subject, "height": height, "condition": condition, "area_m2": area})
    table = pd.DataFrame(rows, columns=["subject", "height", "condition", "area_m2"])
    reference = table[table["condition"] == "haptic_table"].set_index(["subject", "height"])
    full = pd.MultiIndex.from_product(
        [
            sorted(paths["subject"].unique()),
            sorted(paths["height"].unique()),
            ["haptic_table", "transparent", "equilibrium"],
        ],
        names=["subject", "height", "condition"],
    )
    table = table.set_index(["subject", "height", "condition"]).reindex(full).reset_index()
    present = paths.groupby(["subject", "condition"]).size().reset_index()[["subject", "condition"]]
    table = table.merge(present, on=["subject", "condition"])
    table["area_m2"] = table["area_m2"].fillna(0.0)
    ref = reference["area_m2"].reindex(pd.MultiIndex.from_frame(table[["subject", "height"]]))
    table["percent_of_haptic_table"] = 100.0 * table["area_m2"].to_numpy() / ref.to_numpy()
    return table


def headline_table(tables) -> pd.DataFrame:
    """Each headline figure of the papers beside the study's value.

    Returns
    -------
    pandas.DataFrame
        ``quantity``, ``paper``, ``paper_value``, ``study_value``, ``note``.
    """
    from armweight.evaluate import relative_reductions
    from armweight.evaluate.statistics import (
        dunnett_contrasts,
        mixed_model,
        pairwise_paired,
        rm_anova,
    )

    rows = []

    def add(quantity, paper, paper_value, study_value, note=""):
        rows.append(
            {
                "quantity": quantity,
                "paper": paper,
                "paper_value": paper_value,
                "study_value": study_value,
                "note": note,
            }
        )

    ident = tables["identification"]
    mae = ident.groupby("model")["mae_N"].mean()
    add("calibration MAE without JM [N]", "V Table 3", "1.9", f"{mae['no_jm']:.2f}")
    add("calibration MAE with JM [N]", "V Table 3", "0.62", f"{mae['jm']:.2f}")
    jm = ident[ident["model"] == "jm"]
    add(
        "m_eq [kg], mean ± sd",
        "V Table 4",
        "1.93 ± 0.27",
        f"{jm['m_eq_kg'].mean():.2f} ± {jm['m_eq_kg'].std():.2f}",
    )
    add(
        "φ_h [rad], mean ± sd",
        "V Table 4",
        "0.21 ± 0.07",
        f"{jm['phi_rad'].mean():.2f} ± {jm['phi_rad'].std():.2f}",
    )
    track = tables["tracking_errors"]
    dynamic = track[(track["condition"] == "dynamic") & track["law"].isin(["bc", "fftf", "ffcm"])]
    reductions = relative_reductions(track)
    paper = {("bc", "fftf"): "−27 %", ("fftf", "ffcm"): "−24 %", ("bc", "ffcm"): "−44 %"}
    for _, r in reductions[reductions["condition"] == "dynamic"].iterrows():
        key = (r["from"], r["to"])
        add(
            f"dynamic MAE change {key[0].upper()} → {key[1].upper()}",
            "V section 3.2",
            paper.get(key, ""),
            f"{r['change_percent']:.1f} %",
        )
    anova = rm_anova(dynamic, dv="mae_N", within="law", subject="participant")
    add(
        "rm-ANOVA dynamic MAE ~ law",
        "V section 3.2",
        "F = 54.5, p = 2.5e-11",
        f"F({anova['ddof1'].iloc[0]:.0f}, {anova['ddof2'].iloc[0]:.0f}) = "
        f"{anova['F'].iloc[0]:.1f}, p_GG = {anova['p_GG'].iloc[0]:.2g}",
    )
    post = pairwise_paired(dynamic, dv="mae_N", within="law", subject="participant")
    for _, r in post.iterrows():
        add(
            f"paired t-test {r['A']}–{r['B']} (Bonferroni)",
            "V section 3.2",
            "p < 3e-4",
            f"p = {r['p_adj']:.2g}",
        )
    sens = tables["sensitivity_summary"].groupby("method").mean(numeric_only=True)
    for method, paper_t, paper_s in (
        ("full", "0.34 / 0.13", "3.89 / 2.35"),
        ("equilibrium", "0.54 / 0.19", "6.74 / 3.55"),
    ):
        if method in sens.index:
            s = sens.loc[method]
            add(
                f"{method} temporal sd, upper arm / forearm [N]",
                "J Sensitivity",
                paper_t,
                f"{s['temporal_sd_upper_arm_N']:.2f} / {s['temporal_sd_forearm_N']:.2f}",
            )
            add(
                f"{method} spatial sd, upper arm / forearm [N]",
                "J Sensitivity",
                paper_s,
                f"{s['spatial_sd_upper_arm_N']:.2f} / {s['spatial_sd_forearm_N']:.2f}",
            )
    mei = tables["mei"]
    means = mei.groupby("method")["mei"].mean().sort_values()
    counts = mei.groupby("method")["subject"].nunique()
    add(
        "MEI ranking (lowest first)",
        "J Fig. 5",
        "equilibrium < average < full",
        " < ".join(f"{m} {v:.3f} (n={counts[m]})" for m, v in means.items()),
        "n: participants whose calibration for the method was accepted",
    )
    torque = tables["holding_torques"]
    held = torque[torque["condition"].isin(means.index)]
    order = held.groupby("condition")["tau_h_norm_Nm"].mean().sort_values()
    add(
        "residual holding torque ranking (lowest first)",
        "—",
        "—",
        " < ".join(f"{k} {v:.2f} N·m" for k, v in order.items()),
        "the human joint torque left to hold J's five poses (norm of shoulder and elbow)",
    )
    if mei["subject"].nunique() >= 3 and "equilibrium" in means.index:
        data = mei.rename(columns={"mei": "MEI"})
        result = mixed_model(
            data, dv="MEI", fixed=("method", "pose"), group="subject", reference="equilibrium"
        )
        for _, r in dunnett_contrasts(result, factor="method", reference="equilibrium").iterrows():
            paper_value = {"average": "0.082 [0.027, 0.137]", "full": "0.138 [0.083, 0.192]"}
            other = r["A"] if r["A"] != "equilibrium" else r["B"]
            sign = 1.0 if r["B"] == "equilibrium" else -1.0
            low, high = sorted((sign * r["CI95_low"], sign * r["CI95_high"]))
            add(
                f"MEI {other} − equilibrium [95 % CI]",
                "J Dunnett",
                paper_value.get(other, ""),
                f"{sign * r['estimate']:.3f} [{low:.3f}, {high:.3f}], p = {r['p_adj']:.2g}",
            )
    work = tables.get("workspace")
    if work is not None and len(work):
        # J Table 4, the mean of its three patients per height.
        paper = {
            ("shoulder", "transparent"): 29.9,
            ("shoulder", "equilibrium"): 69.3,
            ("chest", "transparent"): 29.8,
            ("chest", "equilibrium"): 68.4,
            ("abdomen", "transparent"): 40.9,
            ("abdomen", "equilibrium"): 75.1,
        }
        means = work.groupby(["height", "condition"])["percent_of_reference"].mean()
        for (height, condition), value in paper.items():
            if (height, condition) in means.index:
                add(
                    f"workspace {condition}, {height} height [% of haptic table]",
                    "J Table 4 (mean of 3)",
                    f"{value:.1f}",
                    f"{means[(height, condition)]:.1f}",
                )
    _kinematics_rows(tables, add)
    _emg_rows(tables, add)
    return pd.DataFrame(rows)


# V Table 5 (the paper prints "rad/s" and "rad/s²"; the values match rpm and rpm/s, °/s ÷ 6:
# a 60° movement in 0.64 s cannot peak at 29 rad/s).
_V_TABLE_5 = {
    "transparent": ("29.1 ± 6.8", "157.4 ± 56.2", "0.64 ± 0.14"),
    "bc": ("28.8 ± 6.5", "155.8 ± 52.3", "0.64 ± 0.17"),
    "fftf": ("30.9 ± 6.9", "169.7 ± 60.8", "0.61 ± 0.15"),
    "ffcm": ("29.8 ± 6.4", "165.3 ± 56.5", "0.61 ± 0.12"),
}


def _rm_anova_text(per, dv):
    """``F(d1, d2) = F, p_GG = p`` of a one-way rm-ANOVA across laws, per-subject means."""
    from armweight.evaluate.statistics import rm_anova

    r = rm_anova(per, dv=dv, within="law", subject="subject")
    return (
        f"F({r['ddof1'].iloc[0]:.0f}, {r['ddof2'].iloc[0]:.0f}) = {r['F'].iloc[0]:.2f}, "
        f"p_GG = {r['p_GG'].iloc[0]:.2g}"
    )


def _kinematics_rows(tables, add):
    from armweight.signals import rad_s_to_rpm

    moves = tables.get("movements")
    if moves is None or moves.empty:
        return
    for law, (pv, pa, d) in _V_TABLE_5.items():
        m = moves[moves["law"] == law]
        if m.empty:
            continue
        v = rad_s_to_rpm(m["peak_velocity_rad_s"].abs())
        a = rad_s_to_rpm(m["peak_acceleration_rad_s2"].abs())
        add(
            f"{law}: PV [rpm], PA [rpm/s], D [s]",
            "V Table 5",
            f"{pv}; {pa}; {d}",
            f"{v.mean():.1f} ± {v.std():.1f}; {a.mean():.1f} ± {a.std():.1f}; "
            f"{m['duration_s'].mean():.2f} ± {m['duration_s'].std():.2f}",
            "V's units read as rpm (see docs/signals.md)",
        )
    per = moves.groupby(["subject", "law"])["first_submovement_rad"].mean().reset_index()
    if per["subject"].nunique() >= 3 and per["law"].nunique() >= 2:
        add(
            "rm-ANOVA first sub-movement amplitude ~ law",
            "V section 3.3",
            "F(3, 54) = 0.446, p = 0.721",
            _rm_anova_text(per, "first_submovement_rad"),
        )


def _emg_rows(tables, add):
    from armweight.signals import FLEXORS

    static = tables.get("emg_static")
    if static is not None and not static.empty:
        flex = static[static["muscle"].isin(["flexors", *FLEXORS])]
        per = flex.groupby(["subject", "law"])["rms"].mean().reset_index()
        if per["subject"].nunique() >= 3 and per["law"].nunique() >= 2:
            means = per.groupby("law")["rms"].mean()
            add(
                "static flexor EMG ~ law (rm-ANOVA)",
                "V Fig. 10",
                "F(3, 54) = 553, p = 2.8e-28; TR highest",
                f"{_rm_anova_text(per, 'rms')}; highest {means.idxmax()}",
            )
    dynamic = tables.get("emg_dynamic")
    if dynamic is not None and not dynamic.empty:
        up = dynamic[
            (dynamic["direction"] == "up")
            & (dynamic["role"] == "agonist")
            & dynamic["muscle"].isin(["flexors", *FLEXORS])
        ]
        per = up.groupby(["subject", "law"])["peak"].mean().reset_index()
        if per["subject"].nunique() >= 3 and per["law"].nunique() >= 2:
            means = per.groupby("law")["peak"].mean()
            add(
                "agonist flexor burst, upward movements ~ law (rm-ANOVA)",
                "V Fig. 11",
                "F(3) = 39.8, p = 3.5e-8; TR highest",
                f"{_rm_anova_text(per, 'peak')}; highest {means.idxmax()}",
            )
