"""V's tasks (Verdel et al. 2021) on the ABLE-like elbow: one participant per task.

Each task takes one typed item (a frozen dataclass holding everything it needs, its seed
included, so that results do not depend on which worker runs it) and returns a typed result:

- :func:`identification_task` (:class:`IdentificationItem`): V's calibration and its
  identification with and without joint misalignment (V section 2.1, V(10)–V(11));
- :func:`block_task` (:class:`BlockItem`): one learning-session block under a law (BC in
  session 1, FFTF in session 2), kept slim for learning the next feedforward term;
- :func:`validation_task` (:class:`ValidationItem`): V's validation session, four blocks in the
  participant's order, each with its static holds and EMG, analysed by
  :func:`armweight.analysis.analyze_blocks`.

Every law, transparent included, is built by :func:`armweight.control.make_law` on the
*identified* robot model with the study's :class:`~armweight.study.config.LawSettings`.
"""

from dataclasses import dataclass, field

import pandas as pd

from armweight.sim.able import AbleRobot
from armweight.study._common import simulated_seconds

__all__ = [
    "BlockItem",
    "BlockResult",
    "IdentificationItem",
    "IdentificationResult",
    "ValidationItem",
    "ValidationResult",
    "block_task",
    "identification_task",
    "validation_task",
]

# The columns a learning block keeps: what learn_feedforward reads, and the labels.
_SLIM_COLUMNS = ("t", "q", "F", "F_target", "movement", "law_mode", "saturated", "pose")


def _population(session):
    from armweight.sim.participant import V_SESSION_1, V_SESSION_2, V_SESSION_3

    return {1: V_SESSION_1, 2: V_SESSION_2, 3: V_SESSION_3}[session]


@dataclass(frozen=True)
class IdentificationItem:
    """One participant's calibration.

    Attributes
    ----------
    seed : int
        The participant's seed (and the sensor noise's).
    session : int
        V session 1, 2 or 3 (its population, V Table 1).
    hold_s : float
        Hold of each calibration pose [s] (V: 5 s).
    able : AbleRobot
        The device.
    timestep : float
        The device's MuJoCo time step [s] (:attr:`StudyConfig.able_timestep_s`).
    """

    seed: int
    session: int
    hold_s: float = 5.0
    able: AbleRobot = field(default_factory=AbleRobot)
    timestep: float = 2.5e-4


@dataclass(frozen=True)
class IdentificationResult:
    """A calibration's outcome.

    Attributes
    ----------
    seed : int
    params : dict
        The ``sagittal_weight`` parameter file of the JM model.
    tables : dict
        :func:`armweight.analysis.analyze_calibration`'s tables; ``identification`` carries the
        session and the simulator's truth (``m_eq_truth_kg``, ``phi_truth_rad``).
    simulated_s : float
    """

    seed: int
    params: dict
    tables: dict
    simulated_s: float


def identification_task(item: IdentificationItem) -> IdentificationResult:
    """Calibrate one participant and identify with and without JM (V section 2.1).

    Parameters
    ----------
    item : IdentificationItem
        Everything the task needs, its seed included.

    Returns
    -------
    IdentificationResult
    """
    from armweight.analysis import analyze_calibration
    from armweight.identify import identify_sagittal
    from armweight.sim.participant import sample_participant
    from armweight.sim.protocols import simulate_calibration

    participant = sample_participant(item.seed, _population(item.session))
    rec = simulate_calibration(participant, item.able, hold_s=item.hold_s,
                               timestep=item.timestep, seed=item.seed)  # fmt: skip
    identification = identify_sagittal(rec)
    tables = analyze_calibration(rec, identification=identification)
    truth = rec.meta.extra["truth"]
    tables["identification"] = tables["identification"].assign(
        session=item.session, m_eq_truth_kg=truth["m_eq_kg"], phi_truth_rad=truth["phi_rad"]
    )
    return IdentificationResult(
        seed=item.seed,
        params=identification.to_params(l_m=rec.meta.l_m),
        tables=tables,
        simulated_s=simulated_seconds(rec),
    )


@dataclass(frozen=True)
class BlockItem:
    """One learning-session block.

    Attributes
    ----------
    seed : int
    session : int
    law : str
        ``bc`` or ``fftf`` (any name of :func:`armweight.control.make_law`).
    params : dict
        The participant's ``sagittal_weight`` file.
    robot : dict
        The identified ``robot_dynamics`` file.
    ff : dict or None
        The ``feedforward`` file the law needs.
    movements : int
        Pointing movements in the block (V: 30).
    static_hold_s : float
        Hold at each target at the end of the block [s] (V: 5 s).
    gains : dict
        :meth:`LawSettings.gains`.
    able : AbleRobot
    timestep : float
        The device's MuJoCo time step [s].
    """

    seed: int
    session: int
    law: str
    params: dict
    robot: dict
    ff: dict | None
    movements: int
    static_hold_s: float
    gains: dict
    able: AbleRobot = field(default_factory=AbleRobot)
    timestep: float = 2.5e-4


@dataclass(frozen=True)
class BlockResult:
    """A learning block.

    Attributes
    ----------
    recording : Recording
        The block kept slim for learning: ``t, q, F, F_target, movement, law_mode, saturated,
        pose``.
    simulated_s : float
        Simulated time of the block [s].
    """

    recording: object
    simulated_s: float


def _law(name, item, ff):
    from armweight.control import make_law

    # A law is given only the files it reads (make_law refuses the others): no weight
    # parameters for transparent.
    params = None if name == "transparent" else item.params
    return make_law(name, params=params, robot=item.robot, ff=ff, **item.gains)


# V section 2.3.2: "3 minutes pauses were taken between blocks".
PAUSE_BETWEEN_BLOCKS_S = 180.0


def _block(participant, law, name, item, order, motor=None):
    from armweight.sim.protocols import simulate_block

    return simulate_block(
        participant,
        law,
        item.able,
        law_name=name,
        n_movements=item.movements,
        static_hold_s=item.static_hold_s,
        motor=motor,
        timestep=item.timestep,
        seed=item.seed * 7 + order,
    )


def block_task(item: BlockItem) -> BlockResult:
    """One block of a learning session (V section 2.3.2: BC, then FFTF).

    Parameters
    ----------
    item : BlockItem
        Everything the task needs, its seed included.

    Returns
    -------
    BlockResult
    """
    from armweight.sim.participant import sample_participant

    participant = sample_participant(item.seed, _population(item.session))
    rec, _ = _block(participant, _law(item.law, item, item.ff), item.law, item, 0)
    slim = type(rec)(data=rec.data[[c for c in _SLIM_COLUMNS if c in rec.data]], meta=rec.meta)
    return BlockResult(recording=slim, simulated_s=simulated_seconds(rec))


@dataclass(frozen=True)
class ValidationItem:
    """One participant's validation session (V session 3).

    Attributes
    ----------
    seed : int
    laws : tuple of str
        The participant's order of the four conditions.
    params, robot : dict
        The participant's ``sagittal_weight`` file and the identified ``robot_dynamics`` file.
    feedforward : dict
        Law name → its ``feedforward`` file (``fftf``, ``ffcm``).
    movements : int
    static_hold_s : float
    gains : dict
    able : AbleRobot
    timestep : float
        The device's MuJoCo time step [s].
    """

    seed: int
    laws: tuple
    params: dict
    robot: dict
    feedforward: dict
    movements: int
    static_hold_s: float
    gains: dict
    able: AbleRobot = field(default_factory=AbleRobot)
    timestep: float = 2.5e-4


@dataclass(frozen=True)
class ValidationResult:
    """One participant's validation session.

    Attributes
    ----------
    tables : dict
        :func:`armweight.analysis.analyze_blocks`'s tables of the four blocks, and ``motor``:
        per block, the user's own corrective sub-movements of its pointing movements (how
        many movements had one, how many in all), its load belief at the block's start and at
        its first and last pointing movements, the adaptation's states at the start and the
        end, and the participant's motor parameters (``docs/study.md``).
    simulated_s : float
        Simulated time of the four blocks [s].
    """

    tables: dict
    simulated_s: float


def _motor_row(recording, law, order, motor, movements) -> dict:
    """One block's motor behaviour, from the simulator's truth: the ``motor`` table's row."""
    truth = recording.meta.extra["truth"]
    beliefs = truth["load_belief_per_movement"]
    # The block's pointing movements: after the first LED's, before the static holds'.
    counts = truth["corrections_per_movement"][1 : 1 + movements]
    return {
        "subject": recording.meta.subject,
        "law": law,
        "block": order,
        "movements": len(counts),
        "corrected_movements": sum(1 for c in counts if c > 0),
        "corrections": sum(counts),
        "load_belief_start": motor.initial_load_belief,
        "slow_state_start": motor.initial_slow_state,
        # The block's first and last pointing movements (after the first LED's).
        "load_belief_first": beliefs[1],
        "load_belief_last": beliefs[movements],
        "fast_state_end": truth["adaptation_end"][0],
        "slow_state_end": truth["adaptation_end"][1],
        "duration_mean_s": motor.duration_s[0],
        "noise_cv": motor.noise_cv,
        "endpoint_sd_per_speed_s": motor.endpoint_sd_per_speed_s,
        "fast_retention": motor.fast_retention,
        "fast_rate": motor.fast_rate,
        "slow_retention": motor.slow_retention,
        "slow_rate": motor.slow_rate,
    }


def validation_task(item: ValidationItem) -> ValidationResult:
    """V's validation session of one participant: four blocks in its order, with EMG.

    Parameters
    ----------
    item : ValidationItem
        Everything the task needs, its seed included.

    Returns
    -------
    ValidationResult
    """
    from armweight.analysis import analyze_blocks
    from armweight.sim.human import after_pause, sample_motor
    from armweight.sim.participant import sample_participant
    from armweight.sim.protocols import TRIAL_S

    participant = sample_participant(item.seed, _population(3))
    # One user through the four blocks: what its internal model learned in a block carries
    # over the pause to the next (the fast state mostly forgotten, the slow one kept).
    motor = sample_motor(participant.seed)
    blocks, emgs, behaviour = [], [], []
    for order, name in enumerate(item.laws):
        law = _law(name, item, item.feedforward.get(name))
        rec, emg = _block(participant, law, name, item, order, motor=motor)
        blocks.append(rec)
        emgs.append(emg)
        behaviour.append(_motor_row(rec, name, order, motor, item.movements))
        motor = after_pause(motor, rec.meta.extra["truth"]["adaptation_end"],
                            pause_s=PAUSE_BETWEEN_BLOCKS_S, trial_s=TRIAL_S)  # fmt: skip
    tables = analyze_blocks(blocks, emg=emgs)
    tables.pop("n_emg_outliers", None)
    tables["motor"] = pd.DataFrame(behaviour)
    return ValidationResult(tables=tables, simulated_s=sum(simulated_seconds(b) for b in blocks))
