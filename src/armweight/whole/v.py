"""V's whole session (Verdel et al. 2021, section 2) on a device: one resumable command.

In V's order: the calibration (V section 2.1) → its identification with and without joint
misalignment (V(10)–V(11)) → the robot's V(14) excitation and identification when no robot
file is given (the robot without the arm: a second device, or the arm removed) → BC learning
blocks → FFTF learned from them (V(15)) → FFTF blocks → FFCM learned from those (V(16)–V(17))
→ the validation session: transparent first, then BC, FFTF and FFCM in a seeded random order
(V section 2.3.2), with V's 3-minute pauses between blocks → ``analyze`` → ``report``.

V's counts (section 2.3.2): a first transparent block "to help the participant to learn the
task", then 6 BC blocks; 6 FFTF blocks; a validation of 4 blocks; 30 movements a block; 3-min
pauses between blocks. V learned each feedforward term on its session's population; one
participant's session learns them on that participant's own blocks (``learn-ff --subject``).
``quick`` takes the quick study's counts (:class:`armweight.study.config.StudyConfig`): 6
movements a block, one BC and one FFTF block, no familiarization block; it keeps V's
calibration, static holds and pauses, which the quick study keeps too.
"""

import shutil
from dataclasses import dataclass, field

from armweight.errors import ArmweightError
from armweight.whole.steps import (
    Step,
    law_order,
    pause_step,
    record_protocol,
    split_overrides,
    write_report_page,
)

__all__ = ["V_COUNTS", "VSessionOptions", "v_steps"]

#: V section 2.3.2's counts, and the quick study's (:data:`armweight.study.config._QUICK`):
#: learning blocks per law, a transparent familiarization block first, movements per block.
V_COUNTS = {
    "paper": {"blocks": 6, "familiarization": 1, "movements": 30},
    "quick": {"blocks": 1, "familiarization": 0, "movements": 6},
}

#: V section 2.3.2: "3 minutes pauses were taken between blocks".
V_PAUSE_S = 180.0

#: The session's protocols, in order.
PROTOCOLS = ("v-calibration", "v-excitation", "v-block")

#: ``--set`` keys of the session itself (beside the protocols' parameters).
SESSION_KEYS = {"blocks": int, "familiarization": int, "pause_s": float}

#: V section 2.3.3's four conditions: transparent first, then the three laws.
V_LAWS = ("transparent", "bc", "fftf", "ffcm")


@dataclass(frozen=True)
class VSessionOptions:
    """What ``armweight session v`` is given.

    Attributes
    ----------
    participant_id : str
        The participant's id (``P01``): the recordings' subject.
    l_m : float
        Lever arm l of V(8), robot axis to the cuff's slider [m].
    device : str
        The device with the participant (``udp://HOST:PORT``).
    robot : str, optional
        A ``robot_dynamics`` file (``identify-robot``): no V(14) run then.
    robot_device : str, optional
        The robot without the arm, for V(14)'s run (the virtual device's ``--no-user``); else
        the user is asked to remove the arm from ``device``.
    quick : bool
        The quick study's counts (:data:`V_COUNTS`).
    seed : int
        Seed of the validation order (:func:`~armweight.whole.steps.law_order`).
    sets : tuple of str
        ``--set`` texts (:func:`~armweight.whole.steps.split_overrides`).
    connection : dict
        :func:`~armweight.session.host.run_session`'s options (``driver``, ``priority``...).
    companions : callable, optional
        ``companions(step_name) -> list`` of Companion for each protocol step (EMG, live view).
    rate_hz : float
        The device's rate [Hz].
    """

    participant_id: str
    l_m: float
    device: str
    robot: str | None = None
    robot_device: str | None = None
    quick: bool = False
    seed: int = 0
    sets: tuple = ()
    connection: dict = field(default_factory=dict)
    companions: object = None
    rate_hz: float = 1000.0

    def fixed(self) -> dict:
        """The options the steps' results depend on (a rerun may not change them)."""
        from armweight.io import file_sha256

        return {"participant_id": self.participant_id, "l_m": self.l_m, "quick": self.quick,
                "seed": self.seed, "set": list(self.sets),
                "robot_sha256": file_sha256(self.robot) if self.robot else None}  # fmt: skip


def v_steps(options: VSessionOptions, *, yes=False) -> tuple:
    """V's whole session as steps, and the state entries the options fix.

    Parameters
    ----------
    options : VSessionOptions
    yes : bool, optional
        No questions: then the V(14) run needs ``robot`` or ``robot_device`` (nobody is there
        to remove the arm).

    Returns
    -------
    steps : list of Step
    extra_state : dict
        ``validation_order`` (the four conditions in order) and ``counts``.

    Raises
    ------
    ArmweightError
        A bad ``--set``, a robot file that is not one, a V(14) run that nobody can prepare.
    """
    per, session = split_overrides(options.sets, PROTOCOLS, SESSION_KEYS)
    counts = dict(V_COUNTS["quick" if options.quick else "paper"])
    counts.update({k: v for k, v in session.items() if k in counts})
    if counts["blocks"] < 1 or counts["familiarization"] not in (0, 1):
        raise ArmweightError("--set blocks takes a whole number >= 1, familiarization 0 or 1")
    pause_s = session.get("pause_s", V_PAUSE_S)
    if not pause_s >= 0.0:
        raise ArmweightError(f"--set pause_s={pause_s}: give a pause >= 0 s")
    per["v-block"].setdefault("movements", str(counts["movements"]))
    counts["movements"] = per["v-block"]["movements"]
    if options.robot is None and options.robot_device is None and yes:
        raise ArmweightError(
            "V(14)'s run needs the robot without the arm, and --yes leaves nobody to remove "
            "it: give --robot ROBOT.json (identify-robot) or --robot-device URI (the robot "
            "alone)"
        )
    if options.robot is not None:
        from armweight.io import read_params

        read_params(options.robot, kind="robot_dynamics")
    p = options.participant_id
    order = [V_LAWS[0], *law_order(options.seed, V_LAWS[1:])]
    run = _Runner(options, per)
    steps = [
        Step("calibration", "V's calibration: the relaxed arm held at each pose (V section "
             "2.1)", run.protocol("v-calibration", f"recordings/calib_{p}.parquet"),
             moves=True, outputs=(f"recordings/calib_{p}.parquet",)),
        Step("identify", "identification with and without JM (V(10), V(11))", run.identify,
             outputs=(f"params/{p}.json",)),
    ]  # fmt: skip
    back_in = None
    if options.robot is None:
        alone = options.robot_device is None
        steps.append(Step(
            "robot-excitation", "the robot alone, V(14)'s excitation (V section 2.2)",
            run.protocol("v-excitation", "recordings/robot_excitation.parquet",
                         uri=options.robot_device or options.device),
            moves=True, outputs=("recordings/robot_excitation.parquet",),
            ask="the participant's arm out of the robot" if alone else None,
        ))  # fmt: skip
        steps.append(Step("identify-robot", "the robot's V(14) dynamics", run.identify_robot,
                          outputs=("params/robot.json",)))  # fmt: skip
        back_in = "the participant's arm back in the robot" if alone else None
    else:
        steps.append(Step("robot-file", f"the robot's V(14) file {options.robot}",
                          run.copy_robot, outputs=("params/robot.json",)))  # fmt: skip
    learning = [("transparent", "tr", 1)] * counts["familiarization"]
    learning += [("bc", "bc", k + 1) for k in range(counts["blocks"])]
    steps += run.blocks(learning, "learning", pause_s, first_ask=back_in)
    steps.append(Step("learn-fftf", "FFTF learned from the BC blocks (V(15))",
                      run.learn("fftf", [b for b in learning if b[0] == "bc"]),
                      outputs=("params/ff_fftf.json",)))  # fmt: skip
    fftf = [("fftf", "fftf", k + 1) for k in range(counts["blocks"])]
    steps += run.blocks(fftf, "learning", pause_s, pause_first=True)
    steps.append(Step("learn-ffcm", "FFCM learned from the FFTF blocks (V(16), V(17))",
                      run.learn("ffcm", fftf), outputs=("params/ff_ffcm.json",)))  # fmt: skip
    validation = [(law, law, k + 1) for k, law in enumerate(order)]
    steps += run.blocks(validation, "validation", pause_s)
    steps.append(Step("analyze", "analyze: the calibration and the validation blocks",
                      run.analyze(validation), outputs=("tables/analysis.json",)))  # fmt: skip
    steps.append(Step("report", "report: DIR/index.html", run.report,
                      outputs=("index.html",)))  # fmt: skip
    return steps, {"validation_order": order, "counts": {**counts, "pause_s": pause_s}}


#: A block counts only if its law ran as itself: at most this share of its pointing-trial
#: samples in the law's fallback mode (``law_mode`` 2: a fault, e.g. a state period outside
#: the law's ``period_ratio``). A choice: learn-ff leaves those samples out, but the tracking
#: of a block that fell back is not that law's.
FALLBACK_LIMIT = 0.01


def _check_law_ran(path) -> float:
    """The share of a block's pointing-trial samples in fallback; refused above the limit."""
    from armweight.io import read_recording
    from armweight.whole.steps import StepIncompleteError

    data = read_recording(path).data
    trial = data[data["movement"] >= 0]
    share = float((trial["law_mode"] == 2).mean()) if len(trial) else 0.0
    if share > FALLBACK_LIMIT:
        raise StepIncompleteError(f"law_fallback ({share:.0%} of the block's trials)")
    return share


def _block_file(kind, p, law, k):
    return f"recordings/{kind}_{p}_{k}_{law}.parquet"


class _Runner:
    """The steps' actions, closed over the session's options."""

    def __init__(self, options, per):
        self.options, self.per = options, per

    def _connection(self, context, name):
        maker = self.options.companions
        return {"connection": self.options.connection,
                "companions": maker(name) if maker else ()}  # fmt: skip

    def protocol(self, name, relative, *, uri=None, law=None, ff=None):
        from armweight.session.plan import plan_session

        def action(context):
            files = {}
            if law is not None:
                files = {"robot": context.path("params/robot.json"),
                         "params": None if law == "transparent"
                         else context.path(f"params/{self.options.participant_id}.json"),
                         "ff": context.path(ff) if ff else None}  # fmt: skip
            user = name != "v-excitation"
            plan = plan_session(name, law=law, overrides=self.per[name],
                                l_m=self.options.l_m if user else None,
                                subject=self.options.participant_id if user else None,
                                rate_hz=self.options.rate_hz, **files)  # fmt: skip
            record = record_protocol(context, plan, relative, uri=uri or self.options.device,
                                     **self._connection(context, context.step.name))  # fmt: skip
            if law is not None:
                record["fallback_fraction"] = _check_law_ran(context.path(relative))
            return record

        return action

    def blocks(self, blocks, kind, pause_s, *, first_ask=None, pause_first=False):
        """One protocol step per block, a pause between consecutive ones."""
        p, steps = self.options.participant_id, []
        ff = {"fftf": "params/ff_fftf.json", "ffcm": "params/ff_ffcm.json"}
        for k, (law, tag, number) in enumerate(blocks):
            if (k or pause_first) and pause_s > 0:
                steps.append(pause_step(f"pause-{kind}-{tag}-{number}", pause_s))
            relative = _block_file(kind, p, tag, number)
            title = f"{kind} block {number} under {law.upper() if law != 'transparent' else law}"
            steps.append(Step(
                f"{kind}-{tag}-{number}", f"{title} (V section 2.3)",
                self.protocol("v-block", relative, law=law, ff=ff.get(law)), moves=True,
                outputs=(relative,), ask=first_ask if k == 0 else None,
            ))  # fmt: skip
        return steps

    def identify(self, context):
        from armweight.identify import identify_sagittal
        from armweight.io import read_recording, write_params

        p = self.options.participant_id
        recording = read_recording(context.path(f"recordings/calib_{p}.parquet"))
        ident = identify_sagittal(recording)
        write_params(context.path(f"params/{p}.json"),
                     ident.to_params(source=recording.source, sha256=recording.sha256,
                                     l_m=recording.meta.l_m))  # fmt: skip
        fits = {"jm": ident.jm, "nojm": ident.nojm}
        record = {name: {"m_eq_kg": fit.m_eq_kg, "ci95_m_eq_kg": list(fit.ci95["m_eq_kg"]),
                         "phi_rad": fit.phi_rad if fit.model == "jm" else 0.0,
                         "mae_N": fit.mae_N} for name, fit in fits.items()}  # fmt: skip
        for name, fit in record.items():
            context.log(f"  {name}: m_eq {fit['m_eq_kg']:.4f} kg, phi {fit['phi_rad']:.4f} rad, "
                        f"MAE {fit['mae_N']:.3f} N")  # fmt: skip
        return record

    def identify_robot(self, context):
        from armweight.identify.robot import identify_robot
        from armweight.io import read_recording, write_params

        recording = read_recording(context.path("recordings/robot_excitation.parquet"),
                                   required=("t", "q", "tau_motor"))  # fmt: skip
        fit = identify_robot(recording.t, recording.q, recording.data["tau_motor"].to_numpy())
        write_params(context.path("params/robot.json"),
                     fit.to_params(source=recording.source, sha256=recording.sha256))  # fmt: skip
        context.log(f"  V(14) fit: RMS residual {fit.rmse_Nm:.4f} N·m, R² {fit.r2:.4f}")
        return {"rmse_Nm": fit.rmse_Nm, "r2": fit.r2}

    def copy_robot(self, context):
        from armweight.io.atomic import atomic_path

        with atomic_path(context.path("params/robot.json")) as tmp:
            shutil.copyfile(self.options.robot, tmp)
        return {"source": str(self.options.robot)}

    def learn(self, stage, blocks):
        def action(context):
            from armweight.control.learning import learn_feedforward
            from armweight.io import read_params, read_recording, write_params
            from armweight.io.params import SCHEMA_VERSION, provenance

            p = self.options.participant_id
            paths = [context.path(_block_file("learning", p, tag, n)) for _, tag, n in blocks]
            recordings = [read_recording(path, required=("t", "q", "F")) for path in paths]
            fit = learn_feedforward(recordings, stage=stage, subject=p)
            terms = {"fftf": None, "ffcm": None}
            if stage == "ffcm":
                terms["fftf"] = read_params(context.path("params/ff_fftf.json"),
                                            kind="feedforward")["fftf"]  # fmt: skip
            terms[stage] = fit.to_terms()
            sha = [r.sha256 for r in recordings]
            write_params(context.path(f"params/ff_{stage}.json"),
                         {"schema_version": SCHEMA_VERSION, "kind": "feedforward",
                          "stage": stage, **terms,
                          "provenance": provenance(paths, sha256=sha)})  # fmt: skip
            context.log(f"  {stage.upper()} line ({fit.n_recordings} blocks, {fit.n_samples} "
                        f"samples): slope {fit.slope:+.4f}, intercept "
                        f"{fit.intercept_N:+.4f} N")  # fmt: skip
            return {"slope": fit.slope, "intercept_N": fit.intercept_N}

        return action

    def analyze(self, validation):
        def action(context):
            from armweight.analysis import analyze_recordings, write_analysis

            p = self.options.participant_id
            paths = [context.path(f"recordings/calib_{p}.parquet")]
            paths += [context.path(_block_file("validation", p, tag, n))
                      for _, tag, n in validation]  # fmt: skip
            analysis = analyze_recordings(paths, progress=context.log)
            write_analysis(analysis, context.path("tables"))
            for note in analysis.notes:
                context.log(f"  note: {note}")
            return {"tables": sorted(analysis.tables)}

        return action

    def report(self, context):
        order = ", ".join(context.state["validation_order"])
        path = write_report_page(context.out, title=f"armweight session v: "
                                 f"{self.options.participant_id} (validation {order})")  # fmt: skip
        return {"report": str(path.relative_to(context.out))}
