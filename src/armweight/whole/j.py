"""J's whole session (Just et al. 2020) on an arm device: one resumable command.

In J's order: the calibration at J's estimation poses P1 and P2 (sensitivity poses 14 and 20,
J "Sensitivity analysis" and Fig. 2; the ``j-estimation`` protocol) → the three methods'
identifications on it (``identify-arm``: Average from the anthropometric tables, J(1)–J(2);
Full at P1 and P2, J(3)–J(4); Equilibrium at P1, J(5)–J(7)) → the efficacy holds (J
"Efficacy comparison", the ``j-efficacy`` protocol): the active condition (the robot
transparent, the user holding) first, then each method in a seeded random order, each run
holding J's five poses with the passive condition before the support one → ``analyze`` →
``report``.

J ran the conditions in a random order per pose within one sitting; the session host runs
one law per protocol run, so each method is one run of the five poses (the order of the runs
seeded and recorded). ``quick`` takes the quick study's lengths
(:class:`armweight.study.config.StudyConfig`): 6-s conditions, 2-s moves, 1-s rests.
"""

import numpy as np
import pandas as pd

from armweight.errors import ArmweightError
from armweight.whole.steps import (
    Step,
    law_order,
    record_protocol,
    split_overrides,
    write_report_page,
)

__all__ = ["J_LENGTHS", "J_METHODS", "JSessionOptions", "j_steps", "support_torques"]

#: The methods, and the poses each identifies from (J's numbers of the sensitivity poses:
#: J's own protocol, :data:`armweight.study.j_tasks.J_PROTOCOL_POSES`).
J_METHODS = {"average": None, "full": [14, 20], "equilibrium": [14]}

#: ``j-efficacy``'s lengths [s]: the protocol's defaults, and the quick study's (hold_s 6,
#: move_s 2, rest_s = move_s / 2 as :func:`armweight.study.j_tasks.efficacy_task`).
J_LENGTHS = {"paper": {}, "quick": {"hold_s": "6", "move_s": "2", "rest_s": "1"}}

#: The session's protocols, in order.
PROTOCOLS = ("j-estimation", "j-efficacy")

#: J's trimming of each condition: 1/6 of its samples at each end (J, EMG processing).
TRIM_FRACTION = 1 / 6


class JSessionOptions:
    """What ``armweight session j`` is given.

    Parameters
    ----------
    participant_id : str
    device : str
        The arm device with the participant strapped in (``udp://HOST:PORT``).
    height_m, mass_kg : float
        Stature [m] and body mass [kg], for Average's tables.
    sex : {"male", "female"}
    quick : bool, optional
        The quick study's lengths (:data:`J_LENGTHS`).
    seed : int, optional
        Seed of the methods' order.
    reading : str, optional
        How J's axis 3 maps to the robot (default ``vertical-90``).
    sets : tuple of str, optional
        ``--set`` texts.
    connection : dict, optional
        :func:`~armweight.session.host.run_session`'s options.
    companions : callable, optional
        ``companions(step_name) -> list`` of Companion for each protocol step.
    rate_hz : float, optional
        The device's rate [Hz].
    """

    def __init__(self, participant_id, device, *, height_m, mass_kg, sex, quick=False, seed=0,
                 reading=None, sets=(), connection=None, companions=None,
                 rate_hz=1000.0):  # fmt: skip
        if sex not in ("male", "female"):
            raise ArmweightError(f"--sex {sex!r}: give male or female (Average's tables)")
        if not (0.5 < height_m < 2.5 and 20.0 < mass_kg < 250.0):
            raise ArmweightError(
                f"--height-m {height_m:g}, --mass-kg {mass_kg:g}: give the stature in metres "
                "(0.5-2.5) and the body mass in kilograms (20-250)"
            )
        self.participant_id, self.device = participant_id, device
        self.height_m, self.mass_kg, self.sex = float(height_m), float(mass_kg), sex
        self.quick, self.seed, self.reading = bool(quick), int(seed), reading
        self.sets, self.connection = tuple(sets), dict(connection or {})
        self.companions, self.rate_hz = companions, float(rate_hz)

    def fixed(self) -> dict:
        """The options the steps' results depend on (a rerun may not change them)."""
        return {"participant_id": self.participant_id, "height_m": self.height_m,
                "mass_kg": self.mass_kg, "sex": self.sex, "quick": self.quick,
                "seed": self.seed, "reading": self.reading, "set": list(self.sets)}  # fmt: skip


def j_steps(options: JSessionOptions) -> tuple:
    """J's whole session as steps, and the state entries the options fix.

    Parameters
    ----------
    options : JSessionOptions

    Returns
    -------
    steps : list of Step
    extra_state : dict
        ``efficacy_order`` (the active condition, then the methods in their order).
    """
    per, _ = split_overrides(options.sets, PROTOCOLS, {})
    for key, value in J_LENGTHS["quick" if options.quick else "paper"].items():
        per["j-efficacy"].setdefault(key, value)
    p = options.participant_id
    order = ["active", *law_order(options.seed, list(J_METHODS))]
    calib = f"recordings/arm_calib_{p}.parquet"
    steps = [Step("calibration", "J's calibration at P1 and P2, the arm relaxed",
                  _protocol(options, per, "j-estimation", calib), moves=True,
                  outputs=(calib,))]  # fmt: skip
    for method, poses in J_METHODS.items():
        where = "anthropometric tables" if poses is None else f"pose(s) {poses}"
        steps.append(Step(f"identify-{method}", f"identify-arm --method {method} ({where})",
                          _identify(options, method, poses),
                          outputs=(f"params/{p}_{method}.json",)))  # fmt: skip
    for condition in order:
        relative = f"recordings/efficacy_{p}_{condition}.parquet"
        law, params = ("transparent", None) if condition == "active" else ("arm", condition)
        what = "the robot transparent" if condition == "active" else f"{condition}'s support"
        steps.append(Step(f"efficacy-{condition}",
                          f"J's five poses, passive then {what} (J, efficacy comparison)",
                          _protocol(options, per, "j-efficacy", relative, law=law,
                                    params=params),
                          moves=True, outputs=(relative,)))  # fmt: skip
    steps.append(Step("analyze", "analyze: the calibration; the methods' parameters and the "
                      "support torques", _analyze(options, order),
                      outputs=("tables/analysis.json", "tables/support_torques.csv")))  # fmt: skip
    steps.append(Step("report", "report: DIR/index.html", _report(options, order),
                      outputs=("index.html",)))  # fmt: skip
    return steps, {"efficacy_order": order}


def _protocol(options, per, name, relative, *, law=None, params=None):
    def action(context):
        from armweight.session.plan import plan_session

        files = {}
        if params is not None:
            files["params"] = context.path(f"params/{options.participant_id}_{params}.json")
        plan = plan_session(name, law=law, overrides=per[name], subject=options.participant_id,
                            reading=options.reading, rate_hz=options.rate_hz,
                            **files)  # fmt: skip
        maker = options.companions
        return record_protocol(context, plan, relative, uri=options.device,
                               connection=options.connection,
                               companions=maker(context.step.name) if maker else ())  # fmt: skip

    return action


def _identify(options, method, poses):
    def action(context):
        from armweight.arm import ArmRobot, identify_arm
        from armweight.io import read_recording, write_params
        from armweight.io.params import SCHEMA_VERSION, recording_provenance

        p = options.participant_id
        robot = ArmRobot()
        recording = read_recording(context.path(f"recordings/arm_calib_{p}.parquet"),
                                   required=("t",))  # fmt: skip
        fit = identify_arm(recording, robot, method=method, height_m=options.height_m,
                           mass_kg=options.mass_kg, sex=options.sex, poses=poses)  # fmt: skip
        params = fit.to_params()
        params.update({
            "schema_version": SCHEMA_VERSION,
            "robot": {"urdf": str(robot.urdf.resolve()), "device": str(robot.device.resolve())},
            "provenance": recording_provenance(recording.source, recording.sha256),
        })  # fmt: skip
        write_params(context.path(f"params/{p}_{method}.json"), params)
        record = {"mass_kg": fit.mass_kg, "support_N": fit.support_N}
        for kind, values in record.items():
            for segment, value in (values or {}).items():
                context.log(f"  {method} {segment}: {kind} {value:.4f}")
        return record

    return action


def support_torques(recording, robot, model=None, *, fraction=TRIM_FRACTION):
    """What the robot gave beyond its own gravity in each pose's support condition.

    Per pose, the mean of ``tau_cmd - g(q)`` over the ``support`` phase without the first and
    last ``fraction`` of its samples (J's trimming of its EMG), ``g`` the robot's own gravity
    torque from its URDF (pinocchio's generalized gravity, with the robot's ``gravity``): the
    support the law added, J(2)/J(4)/J(5) for a method, zero for the transparent robot (J's
    active condition). ``model`` gives the torque the method should give at the pose's mean
    angles.

    Parameters
    ----------
    recording : Recording
        A ``j-efficacy`` session recording (``q_<joint>``, ``tau_cmd_<joint>``, ``phase``,
        ``pose``).
    robot : ArmRobot
    model : ArmWeightModel, optional
    fraction : float, optional
        Share of each condition left out at each end (J: 1/6).

    Returns
    -------
    pandas.DataFrame
        One row per pose and joint: ``pose``, ``joint``, ``tau_cmd_Nm`` (the mean command),
        ``tau_support_Nm`` (the mean command beyond the robot's gravity), ``tau_model_Nm``
        (NaN without a model) [N·m].
    """
    import pinocchio

    data = recording.data
    phases = recording.meta.extra["session"]["phases"]
    if "support" not in phases:
        raise ArmweightError(f"{recording.name}: no support phase (not a j-efficacy recording)")
    joints = list(robot.joint_names)
    dynamics = robot.model.copy()
    dynamics.gravity.linear = np.asarray(robot.gravity, dtype=float)
    scratch = dynamics.createData()
    held = data[data["phase"] == phases.index("support")]
    rows = []
    for pose, hold in held.groupby("pose", sort=True):
        cut = int(len(hold) * fraction)
        middle = hold.iloc[cut : len(hold) - cut]
        q = middle[[f"q_{j}" for j in joints]].to_numpy()
        tau = middle[[f"tau_cmd_{j}" for j in joints]].to_numpy()
        gravity = np.array([pinocchio.computeGeneralizedGravity(dynamics, scratch, x) for x in q])
        mean_q = q.mean(axis=0)
        expected = model.torque(mean_q) if model is not None else np.full(len(joints), np.nan)
        for k, joint in enumerate(joints):
            rows.append({"pose": int(pose), "joint": joint, "tau_cmd_Nm": float(tau[:, k].mean()),
                         "tau_support_Nm": float((tau[:, k] - gravity[:, k]).mean()),
                         "tau_model_Nm": float(expected[k])})  # fmt: skip
    return pd.DataFrame(rows)


def _analyze(options, order):
    def action(context):
        from armweight.analysis import analyze_recordings, write_analysis
        from armweight.arm import ArmRobot
        from armweight.arm.model import ArmWeightModel
        from armweight.io import read_params, read_recording
        from armweight.io.atomic import write_text_atomic

        p = options.participant_id
        analysis = analyze_recordings([context.path(f"recordings/arm_calib_{p}.parquet")],
                                      progress=context.log)  # fmt: skip
        write_analysis(analysis, context.path("tables"))
        robot = ArmRobot()

        def run(condition):
            return read_recording(context.path(f"recordings/efficacy_{p}_{condition}.parquet"),
                                  required=("t",))  # fmt: skip

        tables = [support_torques(run("active"), robot).assign(condition="active")]
        parameters = []
        for method in order[1:]:
            params = read_params(context.path(f"params/{p}_{method}.json"), kind="arm_weight")
            model = ArmWeightModel(params, robot)
            table = support_torques(run(method), robot, model)
            tables.append(table.assign(condition=method))
            fitted = context.record(f"identify-{method}")
            for kind in ("mass_kg", "support_N"):
                for segment, value in (fitted.get(kind) or {}).items():
                    parameters.append({"subject": p, "method": method, "segment": segment,
                                       "quantity": kind, "value": value})  # fmt: skip
        torques = pd.concat(tables, ignore_index=True).assign(subject=p)
        write_text_atomic(context.path("tables/support_torques.csv"),
                          torques.to_csv(index=False))  # fmt: skip
        write_text_atomic(context.path("tables/session_arm_parameters.csv"),
                          pd.DataFrame(parameters).to_csv(index=False))  # fmt: skip
        return {
            "tables": sorted(analysis.tables),
            "own": ["support_torques", "session_arm_parameters"],
        }

    return action


def _report(options, order):
    def action(context):
        path = write_report_page(context.out, title=f"armweight session j: "
                                 f"{options.participant_id} ({', '.join(order)})")  # fmt: skip
        return {"report": str(path.relative_to(context.out))}

    return action
