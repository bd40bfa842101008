"""The Average method of J: the arm's weight from anthropometric tables, J(1)–J(2).

The arm is two rigid segments, the upper arm and the forearm with the hand, each a point mass
on its segment's long axis (J: "the CoMs ... are assumed to lie on the rotational axes"), rigidly
carried by its cuff. The weight wrench of a segment at its cuff frame c is J(1),

    ᶜω = [R₀ᶜ f ; ᶜr × R₀ᶜ f],   f = (0, 0, −m g),

with ᶜr the centre of mass in the cuff frame, and the robot carries the arm with J(2),

    τ_comp = − Σ_c ᶜJ_cᵀ ᶜω_c,

scaled per segment by a support level in [0, 1].

Masses and centres of mass come from de Leva (1996) Table 4 or Winter (2009) Table 4.1
(:mod:`armweight.models.anthropometry`): segment mass fractions of body mass, centre of mass as a
fraction of the segment length from its proximal joint centre. Lengths are measured when given,
else scaled from stature with de Leva's mean lengths (male stature 1741 mm, female 1735 mm).
The forearm entry includes the hand, held in line with the forearm, its length to MET3.
"""

from dataclasses import dataclass, field

import numpy as np

from armweight.arm.robot import SEGMENTS, ArmRobot
from armweight.errors import ArmweightError
from armweight.models.anthropometry import DE_LEVA_STATURE_M, WINTER_2009, segment_table

__all__ = ["ArmSegment", "SegmentWeightModel", "average_segments"]


@dataclass(frozen=True)
class ArmSegment:
    """One segment of the arm model.

    Attributes
    ----------
    mass_kg : float
        Segment mass (the forearm entry includes the hand) [kg].
    com_m : float
        Centre of mass from the proximal joint centre along the segment [m].
    length_m : float
        Segment length (forearm: elbow to wrist joint centres) [m].
    """

    mass_kg: float
    com_m: float
    length_m: float


def average_segments(height_m, mass_kg, sex, *, table="de_leva", upper_arm_length_m=None,
                     forearm_length_m=None, hand_length_m=None) -> dict:  # fmt: skip
    """Upper arm and forearm+hand parameters from de Leva (1996) Table 4.

    Parameters
    ----------
    height_m : float
        Stature [m].
    mass_kg : float
        Body mass [kg].
    sex : {"male", "female"}
        Used by de Leva's table (Winter's does not depend on it).
    table : {"de_leva", "winter"}, optional
        de Leva (1996) Table 4, or Winter (2009) Table 4.1 with its combined forearm-and-hand
        entry and the segment lengths of its Fig. 4.1.
    upper_arm_length_m, forearm_length_m, hand_length_m : float, optional
        Measured lengths (shoulder to elbow, elbow to wrist joint centres, wrist to MET3) [m];
        default scaled from stature.

    Returns
    -------
    dict
        ``{"upper_arm": ArmSegment, "forearm": ArmSegment}``.

    Examples
    --------
    >>> seg = average_segments(1.741, 73.0, "male")
    >>> round(seg["upper_arm"].com_m / seg["upper_arm"].length_m, 4)
    0.5772
    """
    if sex not in DE_LEVA_STATURE_M:
        raise ArmweightError(f"sex must be 'male' or 'female', got {sex!r}")
    if not (0.5 < height_m < 2.5):
        raise ArmweightError(f"height {height_m} m is not a stature in metres")
    if not (20.0 < mass_kg < 300.0):
        raise ArmweightError(f"body mass {mass_kg} kg is not plausible; give it in kilograms")
    if table == "winter":
        return _winter_segments(height_m, mass_kg, upper_arm_length_m, forearm_length_m)
    if table != "de_leva":
        raise ArmweightError(f"table must be 'de_leva' or 'winter', got {table!r}")
    scale = height_m / DE_LEVA_STATURE_M[sex]
    ua, fa, hd = (segment_table(s, sex) for s in ("upper_arm", "forearm", "hand"))
    L_ua = upper_arm_length_m or ua.mean_length_m * scale
    L_fa = forearm_length_m or fa.mean_length_m * scale
    L_hd = hand_length_m or hd.mean_length_m * scale
    m_ua = ua.mass_fraction * mass_kg
    m_fa, m_hd = fa.mass_fraction * mass_kg, hd.mass_fraction * mass_kg
    com_fa = (m_fa * fa.com_fraction * L_fa + m_hd * (L_fa + hd.com_fraction * L_hd)) / (
        m_fa + m_hd
    )
    return {
        "upper_arm": ArmSegment(mass_kg=m_ua, com_m=ua.com_fraction * L_ua, length_m=L_ua),
        "forearm": ArmSegment(mass_kg=m_fa + m_hd, com_m=com_fa, length_m=L_fa),
    }


def _winter_segments(height_m, mass_kg, upper_arm_length_m, forearm_length_m):
    ua, fh = WINTER_2009["upper_arm"], WINTER_2009["forearm_hand"]
    L_ua = upper_arm_length_m or ua.mean_length_m * height_m
    L_fa = forearm_length_m or fh.mean_length_m * height_m
    return {
        "upper_arm": ArmSegment(ua.mass_fraction * mass_kg, ua.com_fraction * L_ua, L_ua),
        "forearm": ArmSegment(fh.mass_fraction * mass_kg, fh.com_fraction * L_fa, L_fa),
    }


@dataclass
class SegmentWeightModel:
    """Point masses carried by the cuffs: the model of Average and Full, J(1)–J(4).

    Parameters
    ----------
    robot : ArmRobot
    mass_kg : dict
        Segment → mass [kg].
    com_cuff_m : dict
        Segment → centre of mass in its cuff frame, 3-vector [m].
    support : dict, optional
        Segment → support level in [0, 1] (default 1 for both).
    """

    robot: ArmRobot
    mass_kg: dict
    com_cuff_m: dict
    support: dict = field(default_factory=lambda: dict.fromkeys(SEGMENTS, 1.0))

    @classmethod
    def from_segments(cls, robot: ArmRobot, segments: dict, **kwargs):
        """Place each segment's centre of mass, on its axis, in its cuff frame (Average)."""
        com = {}
        model = robot.model
        for name in SEGMENTS:
            seg_frame, cuff_frame = robot.segments[name], robot.cuffs[name]
            seg_id, cuff_id = model.getFrameId(seg_frame), model.getFrameId(cuff_frame)
            if model.frames[seg_id].parentJoint != model.frames[cuff_id].parentJoint:
                raise ArmweightError(
                    f"{robot.device.name}: the {name} segment frame {seg_frame!r} and cuff "
                    f"{cuff_frame!r} are not on the same body; the cuff must carry its segment"
                )
            q0 = np.zeros(robot.nq)
            R_s, p_s = robot.placement(q0, seg_frame)
            R_c, p_c = robot.placement(q0, cuff_frame)
            point = p_s + R_s @ np.array([segments[name].com_m, 0.0, 0.0])
            com[name] = R_c.T @ (point - p_c)
        mass = {name: segments[name].mass_kg for name in SEGMENTS}
        return cls(robot=robot, mass_kg=mass, com_cuff_m=com, **kwargs)

    def cuff_wrench(self, q, segment):
        """J(1): the segment's weight wrench at its cuff, in the cuff frame [N, N·m]."""
        R_c, _ = self.robot.placement(q, self.robot.cuffs[segment])
        return self._wrench(R_c, segment)

    def _wrench(self, R_c, segment):
        force = R_c.T @ (self.mass_kg[segment] * self.robot.gravity)
        r = self.com_cuff_m[segment]
        # r × force, written out: numpy.cross costs ~50× more for 3-vectors, and this runs in
        # the control loop.
        moment = (r[1] * force[2] - r[2] * force[1], r[2] * force[0] - r[0] * force[2],
                  r[0] * force[1] - r[1] * force[0])  # fmt: skip
        return np.concatenate([force, moment])

    def torque(self, q):
        """J(2): joint torques [N·m] that carry the arm, in the URDF's actuated-joint order.

        Computed by the native core (:meth:`ArmRobot.native_arm`), the code a device runs.

        Parameters
        ----------
        q : array_like, shape (nq,)
            Joint angles [rad].

        Returns
        -------
        numpy.ndarray, shape (nq,)
        """
        return np.asarray(self.native.torque(self.robot._q(q)))

    @property
    def native(self):
        """The native core's model (``armweight._core.ArmModel``, cached by the robot), which
        the simulator's native loop runs without returning to Python."""
        params = {
            "method": "full",
            "segments": {s: {"mass_kg": float(self.mass_kg[s]),
                             "com_cuff_m": [float(x) for x in self.com_cuff_m[s]]}
                         for s in SEGMENTS},
            "support": {s: float(self.support[s]) for s in SEGMENTS},
        }  # fmt: skip
        return self.robot.native_arm(params)

    def potential_energy(self, q) -> float:
        """Gravitational potential of the modelled point masses [J] (for checks)."""
        energy = 0.0
        for segment in SEGMENTS:
            R_c, p_c = self.robot.placement(q, self.robot.cuffs[segment])
            point = p_c + R_c @ self.com_cuff_m[segment]
            energy -= self.mass_kg[segment] * float(self.robot.gravity @ point)
        return energy
