"""J's horizontal workspace of stroke-like participants: how far the hand reaches at a height.

J asked three chronic stroke patients to draw the largest possible circle with the hand on a
horizontal plane at shoulder, chest and abdomen height, under three conditions: resting on a
haptic table, in the transparent robot, and with Equilibrium support (J Table 4, Fig. 7). The
limit in stroke is not strength alone but the **flexion synergy** (Dewald, Ellis et al. 2009,
J ref. [26]): the more the shoulder must work against gravity, the less the elbow can extend.

This module computes the hand path as a **static reachability** boundary, not as a MuJoCo
dynamic simulation: in each of ``n_directions`` directions from the start point, the first
hand position on the plane, moving out from the start, that the weakened arm can no longer
hold. A position is held when

- it is within reach and range: elbow flexion at least the participant's minimum, hand closer
  to the shoulder than 98 % of the arm's length, the upper arm's horizontal direction between
  80° outwards and 40° across the body (once it is raised more than 30°), and the hand in
  front of the trunk (more than 5 cm ahead of the shoulder centre once it is medial to it);
- the human joint torque it needs — the arm's gravity torque minus the support (none in the
  transparent robot; all of it on the haptic table; Equilibrium's vertical forces at the cuff
  positions, J(5)) — is within the participant's capacities: shoulder elevation and rotation,
  elbow flexion and extension;
- the elbow is at least as flexed as the synergy allows: ``θ_elbow ≥ θ_min + k · u · 1.2 rad``
  with ``u`` the fraction of the shoulder's elevation capacity used for lifting and ``k``
  the synergy coupling (pushing an over-supported arm down does not trigger it).

The posture for a hand position is the two-segment arm with the elbow in the vertical plane
through shoulder and hand, swung outwards by 30° (a natural elbow-out reaching posture). The
start point is J's (40° shoulder flexion, 90° elbow flexion) moved to the plane's height (and
closer to the body on planes too low for it); if it cannot be held, the workspace is empty
(J: "the trial was ended"). The path is traced twice
(clockwise and anticlockwise, as J), each with 4 mm of tremor.
"""

from dataclasses import asdict, dataclass

import numpy as np
import pandas as pd

from armweight.errors import ArmweightError, check_seed
from armweight.models.sagittal import STANDARD_GRAVITY
from armweight.sim.arm_participant import ArmParticipant, ArmPopulation, sample_arm_participant

__all__ = [
    "HEIGHTS",
    "J_STROKE",
    "StrokeArm",
    "cuff_positions",
    "hand_path",
    "reach_feasible",
    "sample_stroke_participant",
    "workspace_paths",
]

# J Table 3: three chronic stroke patients (2 F, 1 M, 51-65 years); upper arm 26.4-30.0 cm,
# lower arm 29.6-29.9 cm. Stature and mass are not given: a general older population.
J_STROKE = ArmPopulation("J stroke study", (1.70, 0.09), (75.0, 12.0), 2 / 3)

#: Plane heights below the shoulder, as fractions of stature (J: shoulder, chest, abdomen).
HEIGHTS = {"shoulder": 0.0, "chest": 0.09, "abdomen": 0.19}

_CONDITIONS = ("haptic_table", "transparent", "equilibrium")


@dataclass(frozen=True)
class StrokeArm:
    """A participant's arm with stroke-like weakness and flexion synergy. SI units, radians.

    Attributes
    ----------
    arm : ArmParticipant
        Anthropometry (segments, lengths) of the arm.
    elevation_capacity_Nm, rotation_capacity_Nm : float
        Largest shoulder elevation and internal/external rotation torques.
    flexion_capacity_Nm, extension_capacity_Nm : float
        Largest elbow flexion and extension torques.
    synergy : float
        Flexion-synergy coupling ``k`` in [0, 1].
    min_flexion_rad : float
        Most extended elbow without shoulder effort (spasticity, contracture).
    hand_length_m : float
        Wrist to the hand's centre (the drawing point).
    """

    arm: ArmParticipant
    elevation_capacity_Nm: float
    rotation_capacity_Nm: float
    flexion_capacity_Nm: float
    extension_capacity_Nm: float
    synergy: float
    min_flexion_rad: float
    hand_length_m: float

    def to_dict(self) -> dict:
        """JSON-ready dict."""
        out = asdict(self)
        out["arm"] = self.arm.to_dict()
        return out


def sample_stroke_participant(seed: int) -> StrokeArm:
    """Draw a stroke-like participant reproducibly.

    Capacities are log-normal around values of moderately impaired chronic stroke (shoulder
    elevation median 10 N·m, about the arm's own gravity torque held horizontal, so that
    unsupported reaching at shoulder height is marginal, as for J's patients); the synergy
    coupling is uniform in [0.3, 0.9]; the elbow's minimum flexion (the active extension
    deficit of chronic stroke) N(40°, 10°). These are modelling choices, stated, not measurements.

    Parameters
    ----------
    seed : int
        Seed of the capacities and of the anthropometry (:func:`sample_arm_participant` from
        :data:`J_STROKE`); the same seed gives the same participant.

    Returns
    -------
    StrokeArm

    Examples
    --------
    >>> p = sample_stroke_participant(2)
    >>> 0.3 <= p.synergy <= 0.9 and p.arm.seed == 2
    True
    """
    check_seed(seed)
    rng = np.random.default_rng([seed, 4242])
    arm = sample_arm_participant(seed, J_STROKE)
    return StrokeArm(
        arm=arm,
        elevation_capacity_Nm=float(10.0 * rng.lognormal(0.0, 0.35)),
        rotation_capacity_Nm=float(8.0 * rng.lognormal(0.0, 0.35)),
        flexion_capacity_Nm=float(12.0 * rng.lognormal(0.0, 0.35)),
        extension_capacity_Nm=float(6.0 * rng.lognormal(0.0, 0.35)),
        synergy=float(rng.uniform(0.3, 0.9)),
        min_flexion_rad=float(np.deg2rad(np.clip(rng.normal(40.0, 10.0), 10.0, 70.0))),
        hand_length_m=float(0.08 * arm.height_m / 1.75),
    )


def _cross(a, b):
    # numpy.cross costs ~50× more for single 3-vectors; this runs in the reach search.
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])  # fmt: skip


def _unit(v):
    n = np.linalg.norm(v)
    return v / n if n > 0 else v


def _posture(p: StrokeArm, hand):
    """Elbow position and elbow flexion for a hand position (shoulder at the origin)."""
    L1 = p.arm.upper_arm_length_m
    L2 = p.arm.forearm_length_m + p.hand_length_m
    d = float(np.linalg.norm(hand))
    if not 0.05 < d < 0.98 * (L1 + L2):
        return None, None
    u = hand / d
    cos_alpha = np.clip((L1**2 + d**2 - L2**2) / (2 * L1 * d), -1.0, 1.0)
    down = _unit(np.array([0.0, 0.0, -1.0]) - u * (-u[2]))
    if np.linalg.norm(down) == 0:
        down = np.array([1.0, 0.0, 0.0])
    lateral = _cross(u, down)  # swing the elbow outwards (−y side for a right arm)
    swivel = np.deg2rad(30.0)
    w = np.cos(swivel) * down + np.sin(swivel) * (-lateral if lateral[1] > 0 else lateral)
    alpha = np.arccos(cos_alpha)
    elbow = L1 * (np.cos(alpha) * u + np.sin(alpha) * _unit(w))
    cos_inner = np.clip((L1**2 + L2**2 - d**2) / (2 * L1 * L2), -1.0, 1.0)
    return elbow, float(np.pi - np.arccos(cos_inner))


def _support_forces(condition, equilibrium):
    if condition == "equilibrium":
        if equilibrium is None:
            raise ArmweightError("the equilibrium condition needs the support forces")
        return equilibrium["upper_arm"], equilibrium["forearm"]
    return 0.0, 0.0


def reach_feasible(p: StrokeArm, hand, condition, *, equilibrium=None, cuff_m=(0.15, 0.14)):
    """Whether the participant can hold the hand at ``hand`` (shoulder at the origin) [m].

    Parameters
    ----------
    p : StrokeArm
    hand : array_like, shape (3,)
        Hand position relative to the human shoulder, base axes (x forward, z up) [m].
    condition : {"haptic_table", "transparent", "equilibrium"}
    equilibrium : dict, optional
        Equilibrium's support forces ``{"upper_arm": f_ua, "forearm": f_la}`` [N].
    cuff_m : tuple, optional
        Cuff positions along the upper arm and the forearm [m] (the shipped robot's).

    Returns
    -------
    bool
    """
    if condition not in _CONDITIONS:
        raise ArmweightError(f"condition must be one of {_CONDITIONS}, got {condition!r}")
    hand = np.asarray(hand, dtype=float)
    elbow, flexion = _posture(p, hand)
    if elbow is None or flexion < p.min_flexion_rad:
        return False
    azimuth = np.arctan2(elbow[1], elbow[0])  # positive across the body (+y) for a right arm
    raised = np.hypot(elbow[0], elbow[1]) > 0.5 * p.arm.upper_arm_length_m  # > 30° from vertical
    if raised and not np.deg2rad(-80.0) <= azimuth <= np.deg2rad(40.0):
        return False
    if hand[1] > -0.05 and hand[0] < 0.05:
        return False  # inside the trunk
    if condition == "haptic_table":
        return True  # the arm rests: no effort, no synergy (J: "leads to passivity")
    g = np.array([0.0, 0.0, -STANDARD_GRAVITY])
    a = _unit(elbow)
    f_axis = _unit(hand - elbow)
    com_ua = a * p.arm.upper_arm_com_m[0]
    com_fa = elbow + f_axis * p.arm.forearm_com_m[0]
    f_ua, f_la = _support_forces(condition, equilibrium)
    up = np.array([0.0, 0.0, 1.0])
    cuff_ua, cuff_fa = a * cuff_m[0], elbow + f_axis * cuff_m[1]
    # Torques the human must produce: minus those of gravity and of the support.
    shoulder = -(_cross(com_ua, p.arm.upper_arm_mass_kg * g)
                 + _cross(com_fa, p.arm.forearm_mass_kg * g)
                 + _cross(cuff_ua, f_ua * up) + _cross(cuff_fa, f_la * up))  # fmt: skip
    elbow_torque = -(_cross(com_fa - elbow, p.arm.forearm_mass_kg * g)
                     + _cross(cuff_fa - elbow, f_la * up))  # fmt: skip
    elevation_axis = _unit(_cross(a, up))
    elevation = float(shoulder @ elevation_axis)
    rotation = float(shoulder @ a)
    flex_axis = _unit(_cross(a, f_axis))
    flexion_torque = float(elbow_torque @ flex_axis)
    if abs(elevation) > p.elevation_capacity_Nm or abs(rotation) > p.rotation_capacity_Nm:
        return False
    if flexion_torque > p.flexion_capacity_Nm or -flexion_torque > p.extension_capacity_Nm:
        return False
    # The flexion synergy comes with lifting effort; pushing an over-supported arm down goes
    # with the extension synergy, which does not limit reaching.
    use = max(elevation, 0.0) / p.elevation_capacity_Nm
    return flexion >= p.min_flexion_rad + p.synergy * use * 1.2


def cuff_positions(robot) -> tuple:
    """Distance of each cuff along its segment from the segment's joint centre [m].

    Parameters
    ----------
    robot : armweight.arm.ArmRobot

    Returns
    -------
    tuple of float
        ``(upper_arm, forearm)``, for :func:`reach_feasible`'s ``cuff_m``.
    """
    q0 = np.zeros(robot.nq)
    out = []
    for segment in ("upper_arm", "forearm"):
        R_s, p_s = robot.placement(q0, robot.segments[segment])
        _, p_c = robot.placement(q0, robot.cuffs[segment])
        out.append(float((R_s.T @ (p_c - p_s))[0]))
    return tuple(out)


def _start(p: StrokeArm, depth):
    """J's start pose (40° shoulder flexion, 90° elbow flexion) moved down to the plane, and
    closer to the body when the plane is too low for it to be within reach."""
    L1 = p.arm.upper_arm_length_m
    L2 = p.arm.forearm_length_m + p.hand_length_m
    flex = np.deg2rad(40.0)
    elbow = L1 * np.array([np.sin(flex), 0.0, -np.cos(flex)])
    hand = elbow + L2 * np.array([np.cos(flex), 0.0, np.sin(flex)])
    within = 0.7 * np.sqrt(max((0.9 * (L1 + L2)) ** 2 - depth**2, 0.0))
    return np.array([min(hand[0], within), hand[1], -depth])


def hand_path(p: StrokeArm, height, condition, *, equilibrium=None, n_directions=72, seed=0,
              cuff_m=(0.15, 0.14)):  # fmt: skip
    """The hand's outline at one height in one condition, traced twice.

    Parameters
    ----------
    p : StrokeArm
    height : str
        One of :data:`HEIGHTS`.
    condition : {"haptic_table", "transparent", "equilibrium"}
    equilibrium : dict, optional
        Equilibrium's support forces [N].
    n_directions : int, optional
    seed : int, optional
        Seed of the tremor.
    cuff_m : tuple, optional
        Cuff positions along the segments [m] (:func:`cuff_positions` of the robot; default
        the shipped robot's).

    Returns
    -------
    pandas.DataFrame
        Hand positions on the plane relative to the shoulder [m], in J Fig. 7's axes: ``x``
        transverse (positive to the right, the arm's side) and ``y`` sagittal (positive
        forward); empty when the start point cannot be held.
    """
    if height not in HEIGHTS:
        raise ArmweightError(f"height must be one of {list(HEIGHTS)}, got {height!r}")
    depth = HEIGHTS[height] * p.arm.height_m
    start = _start(p, depth)
    if not reach_feasible(p, start, condition, equilibrium=equilibrium, cuff_m=cuff_m):
        return pd.DataFrame({"x": [], "y": []})
    reach = p.arm.upper_arm_length_m + p.arm.forearm_length_m + p.hand_length_m
    points = []
    for psi in np.linspace(0.0, 2 * np.pi, n_directions, endpoint=False):
        direction = np.array([np.cos(psi), np.sin(psi), 0.0])
        # March out from the start in 2-cm steps to the first position that cannot be held
        # (the hand moves continuously), then refine that step by bisection.
        lo, hi = 0.0, None
        for step in np.arange(0.02, 2 * reach, 0.02):
            if not reach_feasible(p, start + step * direction, condition,
                                  equilibrium=equilibrium, cuff_m=cuff_m):  # fmt: skip
                hi = step
                break
            lo = step
        hi = lo + 0.02 if hi is None else hi
        for _ in range(8):
            mid = 0.5 * (lo + hi)
            ok = reach_feasible(p, start + mid * direction, condition, equilibrium=equilibrium,
                                cuff_m=cuff_m)  # fmt: skip
            lo, hi = (mid, hi) if ok else (lo, mid)
        points.append(start[:2] + lo * direction[:2])
    outline = _densify(np.array(points), spacing_m=0.003)
    rng = np.random.default_rng([*np.atleast_1d(seed).tolist(), 99])
    laps = [outline, outline[::-1]]  # clockwise and anticlockwise (J: twice each)
    traced = np.vstack([lap + rng.normal(0.0, 0.004, lap.shape) for lap in laps])
    # Base axes are x forward, y left: J Fig. 7 plots transverse (right) against sagittal.
    return pd.DataFrame({"x": -traced[:, 1], "y": traced[:, 0]})


def _densify(outline, *, spacing_m):
    """Resample a closed outline at uniform arc length: the hand moves continuously, and J
    sampled it at 1800 Hz."""
    closed = np.vstack([outline, outline[:1]])
    arc = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(closed, axis=0), axis=1))]
    if arc[-1] == 0:
        return outline
    s = np.arange(0.0, arc[-1], spacing_m)
    return np.column_stack([np.interp(s, arc, closed[:, 0]), np.interp(s, arc, closed[:, 1])])


def workspace_paths(p: StrokeArm, *, equilibrium=None, subject=None, seed=0,
                    cuff_m=(0.15, 0.14)) -> pd.DataFrame:  # fmt: skip
    """Every height and condition of J's protocol for one participant.

    Parameters
    ----------
    p : StrokeArm
        The participant.
    equilibrium : dict, optional
        Equilibrium's support forces ``{"upper_arm": f_ua, "forearm": f_la}`` [N]; without
        them the Equilibrium condition is left out.
    subject : str, optional
        The ``subject`` column's value; default the participant's seed.
    seed : int, optional
        Seed of the tremor (each height and condition draws its own stream from it).
    cuff_m : tuple, optional
        Cuff positions along the upper arm and the forearm [m] (:func:`cuff_positions` of the
        robot; default the shipped robot's).

    Returns
    -------
    pandas.DataFrame
        ``subject, height, condition, x, y`` (``condition`` ``equilibrium`` only when its forces
        are given).
    """
    frames = []
    conditions = [c for c in _CONDITIONS if c != "equilibrium" or equilibrium is not None]
    for k, height in enumerate(HEIGHTS):
        for j, condition in enumerate(conditions):
            path = hand_path(p, height, condition, equilibrium=equilibrium,
                             seed=(seed, k, j), cuff_m=cuff_m)  # fmt: skip
            frames.append(path.assign(subject=subject if subject is not None else p.arm.seed,
                                      height=height, condition=condition))  # fmt: skip
    out = pd.concat(frames, ignore_index=True)
    return out[["subject", "height", "condition", "x", "y"]]
