"""Virtual participants of the sagittal (ABLE-like) experiments, drawn from published figures.

A :class:`Participant` is one user: anthropometry (sex, body mass, forearm and hand lengths),
segment inertia from de Leva (1996) Table 4, the cuff, the misalignment geometry, and passive
elbow properties. :func:`sample_participant` draws one reproducibly from a seed and the
population figures of V Table 1 (session 2: 7 F / 10 M, body mass 70.7 ± 9.7 kg, forearm
25.5 ± 1.4 cm, hand 18.6 ± 1.3 cm); the misalignment and cuff distributions are set so that the
identified parameters follow V Tables 2 and 4 (φ_h ≈ 0.21 ± 0.07 rad, m_eq ≈ 1.93 ± 0.26 kg),
which ``tests/test_sim_participant.py`` checks over 400 draws.

Geometry (the sagittal plane, x forward, z up, angles from the horizontal, positive up)
-------------------------------------------------------------------------------------------
The robot elbow axis O_r is the origin. The slider runs on a rail parallel to the robot link at
a distance ``e`` from the link's axis, along the link normal ``n_r = (−sin q, cos q)``. The ball
joint's centre P is on the rail: ``P = s x_r + e n_r``. The human elbow centre O_h is
translated from O_r by ``(dx, dz)``. On the forearm, P sits ``l_i`` along the forearm axis and
``c`` below it (the forearm's half-thickness and the cuff's padding): ``P = O_h + l_i x_h − c n_h``.
Given q these two equations fix the slider position s and the forearm angle θ_h, hence the
misalignment ``φ_h(q) = θ_h − q`` of V(4): it emerges from the geometry and varies with q when
O_h ≠ O_r. :meth:`Participant.geometry` solves them in closed form.

References
----------
de Leva P. (1996). J. Biomech. 29(9):1223–1230, Table 4 (segment parameters).
"""

from dataclasses import asdict, dataclass

import numpy as np

from armweight.errors import ArmweightError, check_seed
from armweight.models.anthropometry import segment_table
from armweight.models.sagittal import STANDARD_GRAVITY

__all__ = [
    "V_SESSION_1",
    "V_SESSION_2",
    "V_SESSION_3",
    "ClosedChainGeometry",
    "Participant",
    "Population",
    "sample_participant",
]


@dataclass(frozen=True)
class Population:
    """Population figures a participant is drawn from (means and standard deviations, SI).

    The defaults are V Table 1, session 2 (the identification session, N = 17). The cuff and
    misalignment entries are this simulator's choices, set so that the identified parameters
    reproduce V Table 4 (see the module notes). Each ``(mean, sd)`` pair is a normal draw (cut
    off below a plausible minimum); the passive entries are ``(median, spread)`` of a log-normal.

    Attributes
    ----------
    female_fraction : float
        Probability that a participant is female (de Leva's table for her segments).
    body_mass_kg : tuple
        Mean and standard deviation of body mass [kg].
    forearm_length_m, hand_length_m : tuple
        Mean and standard deviation of the forearm (elbow to wrist) and hand lengths [m].
    cuff_position_fraction : tuple
        Mean and standard deviation of where the cuff's ball joint sits along the forearm, as a
        fraction of its length.
    cuff_offset_m : tuple
        Mean and standard deviation of the ball centre's distance below the forearm axis (half
        the forearm's thickness plus the cuff's padding) [m].
    cuff_mass_kg : tuple
        Mean and standard deviation of the cuff's mass carried by the forearm [kg].
    elbow_offset_m : tuple
        Mean and standard deviation of the human elbow centre's offset from the robot axis,
        drawn for each of x and z [m].
    passive_stiffness_Nm_rad : tuple
        Median [N·m/rad] and log-normal spread of the relaxed elbow's linear stiffness.
    passive_rest_rad : tuple
        Mean and standard deviation of the angle about which it acts [rad].
    passive_damping_Nms_rad : tuple
        Median [N·m·s/rad] and log-normal spread of the relaxed elbow's damping.
    """

    female_fraction: float = 7 / 17
    body_mass_kg: tuple = (70.7, 9.7)
    forearm_length_m: tuple = (0.255, 0.014)
    hand_length_m: tuple = (0.186, 0.013)
    # Where the cuff's ball joint sits along the forearm, as a fraction of its length.
    cuff_position_fraction: tuple = (0.60, 0.03)
    # Ball centre below the forearm axis: half-thickness of the forearm plus cuff padding [m].
    cuff_offset_m: tuple = (0.028, 0.011)
    cuff_mass_kg: tuple = (0.20, 0.03)
    # Human elbow centre relative to the robot axis [m]: how well the user was placed.
    elbow_offset_m: tuple = (0.0, 0.0025)
    # Relaxed elbow: small linear stiffness about a mid-range rest angle, and damping.
    passive_stiffness_Nm_rad: tuple = (0.10, 0.4)  # median, log-normal spread
    passive_rest_rad: tuple = (-0.35, 0.15)
    passive_damping_Nms_rad: tuple = (0.15, 0.3)  # median, log-normal spread


#: V Table 1, session 2 (the population of V Table 4).
V_SESSION_2 = Population()
#: V Table 1, session 1 (N = 29: 10 F / 19 M, 67.1 ± 11.8 kg, forearm 25.5 ± 1.6 cm, hand
#: 18.8 ± 1.0 cm), the BC session from which FFTF was learned.
V_SESSION_1 = Population(
    female_fraction=10 / 29,
    body_mass_kg=(67.1, 11.8),
    forearm_length_m=(0.255, 0.016),
    hand_length_m=(0.188, 0.010),
)
#: V Table 1, session 3 (N = 19: 6 F / 13 M, 70.7 ± 9.8 kg, forearm 26.4 ± 2.0 cm, hand
#: 19.5 ± 1.2 cm), the validation session.
V_SESSION_3 = Population(
    female_fraction=6 / 19,
    body_mass_kg=(70.7, 9.8),
    forearm_length_m=(0.264, 0.020),
    hand_length_m=(0.195, 0.012),
)

# Wrist joint centre to MET3 as a fraction of hand length measured wrist crease to fingertip
# (how V measured it): de Leva's mean wrist–MET3 lengths, 86.2 mm (male) and 78.0 mm (female),
# over typical adult hand lengths of about 190 mm and 175 mm. An assumption of this simulator.
_MET3_FRACTION_OF_HAND = 0.45


@dataclass(frozen=True)
class ClosedChainGeometry:
    """The closed chain at given robot angles (all arrays of the shape of ``q``).

    Attributes
    ----------
    q : numpy.ndarray
        Robot elbow angle [rad].
    s : numpy.ndarray
        Slider position along the rail from the foot of the robot axis [m].
    theta_h : numpy.ndarray
        Forearm angle from the horizontal [rad].
    phi_h : numpy.ndarray
        Misalignment ``θ_h − q`` [rad].
    ball : numpy.ndarray, shape (..., 2)
        Ball-joint centre P in the sagittal plane (x, z) [m].
    lever_m : numpy.ndarray
        Moment arm about the human elbow of a unit force along the rail normal [m].
    """

    q: np.ndarray
    s: np.ndarray
    theta_h: np.ndarray
    phi_h: np.ndarray
    ball: np.ndarray
    lever_m: np.ndarray


@dataclass(frozen=True)
class Participant:
    """One virtual user of the sagittal protocol. SI units, angles in rad.

    Attributes
    ----------
    seed : int
        Seed it was drawn from (or -1 when built by hand).
    sex : str
    body_mass_kg, forearm_length_m, hand_length_m : float
    forearm_mass_kg, hand_mass_kg, cuff_mass_kg : float
        Segment masses (de Leva fractions of body mass) and the cuff carried by the forearm.
    com_m : float
        Elbow centre to the centre of mass of forearm + hand + cuff, along the forearm [m].
    inertia_com_kgm2 : float
        Moment of inertia of forearm + hand + cuff about their common centre of mass, about the
        flexion axis [kg·m²].
    cuff_position_m : float
        ``l_i``: ball centre's position along the forearm axis from the elbow [m].
    cuff_offset_m : float
        ``c``: ball centre below the forearm axis [m].
    elbow_dx_m, elbow_dz_m : float
        Human elbow centre relative to the robot axis [m].
    passive_stiffness_Nm_rad, passive_rest_rad, passive_damping_Nms_rad : float
        Relaxed elbow: ``τ_p = −k (θ_h − θ_rest) − b θ̇_h``.
    """

    seed: int
    sex: str
    body_mass_kg: float
    forearm_length_m: float
    hand_length_m: float
    forearm_mass_kg: float
    hand_mass_kg: float
    cuff_mass_kg: float
    com_m: float
    inertia_com_kgm2: float
    cuff_position_m: float
    cuff_offset_m: float
    elbow_dx_m: float
    elbow_dz_m: float
    passive_stiffness_Nm_rad: float
    passive_rest_rad: float
    passive_damping_Nms_rad: float

    @property
    def mass_kg(self) -> float:
        """Forearm + hand + cuff: ``m_f,h`` of V(6) [kg]."""
        return self.forearm_mass_kg + self.hand_mass_kg + self.cuff_mass_kg

    def to_dict(self) -> dict:
        """All attributes as a JSON-ready dict."""
        return {k: (float(v) if isinstance(v, float | np.floating) else v) for k, v in
                asdict(self).items()}  # fmt: skip

    def geometry(self, q, *, rail_offset_m):
        """Solve the closed chain at robot angles ``q``.

        Parameters
        ----------
        q : array_like
            Robot elbow angle [rad].
        rail_offset_m : float
            ``e``: the rail's distance from the robot link axis along its normal [m].

        Returns
        -------
        ClosedChainGeometry

        Notes
        -----
        With ``w = e n_r − O_h``, P on the rail is ``w + s x_r`` from O_h and must be at the
        distance ``ρ = √(l_i² + c²)`` of the ball on the forearm, so
        ``s = −w·x_r + √((w·x_r)² − |w|² + ρ²)`` (the root ahead of the elbow). The direction of
        ``P − O_h`` is ``θ_h − atan(c / l_i)``.
        """
        q = np.asarray(q, dtype=float)
        x_r = np.stack([np.cos(q), np.sin(q)], -1)
        n_r = np.stack([-np.sin(q), np.cos(q)], -1)
        elbow = np.array([self.elbow_dx_m, self.elbow_dz_m])
        w = rail_offset_m * n_r - elbow
        rho2 = self.cuff_position_m**2 + self.cuff_offset_m**2
        wx = np.sum(w * x_r, -1)
        disc = wx**2 - np.sum(w * w, -1) + rho2
        if np.any(disc < 0):
            raise ArmweightError("the cuff cannot reach the rail at some angle: check geometry")
        s = -wx + np.sqrt(disc)
        rel = w + s[..., None] * x_r  # P − O_h
        theta_h = np.arctan2(rel[..., 1], rel[..., 0]) + np.arctan2(
            self.cuff_offset_m, self.cuff_position_m
        )
        lever = rel[..., 0] * n_r[..., 1] - rel[..., 1] * n_r[..., 0]
        return ClosedChainGeometry(
            q=q,
            s=s,
            theta_h=theta_h,
            phi_h=theta_h - q,
            ball=rel + elbow,
            lever_m=lever,
        )

    def static_force(
        self, q, *, rail_offset_m, tool_mass_kg=0.0, slider_mass_kg=0.0, g=STANDARD_GRAVITY
    ):
        """Exact static normal force at the sensor with the user relaxed, at robot angles q [N].

        The forearm is in equilibrium about its elbow under gravity, the passive elbow torque
        and the ball joint's force at P. The slider is free along its rail, so along the rail
        the ball only carries the weight component of the slider and the sensor's tool side,
        ``−(m_s + m_t) g sin q``; normal to it, the force F. Hence
        ``F · (r × n_r) = m g x_g cos θ_h + k (θ_h − θ_rest) + (m_s + m_t) g sin q · (r × x_r)``
        with ``r = P − O_h``. The sensor sits between the slider and the tool, so its normal
        reading adds the tool's weight component ``m_t g cos q``. The sign is that of V(7):
        positive when the robot carries.

        Parameters
        ----------
        q : array_like
            Robot elbow angle [rad].
        rail_offset_m : float
            Rail offset ``e`` of the robot [m].
        tool_mass_kg : float, optional
            Mass between the sensing element and the ball centre [kg].
        slider_mass_kg : float, optional
            Mass of the slider on the rail [kg].
        g : float, optional
            Gravity [m/s²].

        Returns
        -------
        numpy.ndarray
        """
        geo = self.geometry(q, rail_offset_m=rail_offset_m)
        gravity = self.mass_kg * g * self.com_m * np.cos(geo.theta_h)
        passive = self.passive_stiffness_Nm_rad * (geo.theta_h - self.passive_rest_rad)
        rel = geo.ball - np.array([self.elbow_dx_m, self.elbow_dz_m])
        lever_along = rel[..., 0] * np.sin(geo.q) - rel[..., 1] * np.cos(geo.q)
        along = (slider_mass_kg + tool_mass_kg) * g * np.sin(geo.q) * lever_along
        F_user = (gravity + passive + along) / geo.lever_m
        return F_user + tool_mass_kg * g * np.cos(geo.q)


def _lognormal(rng, median, spread):
    return float(median * np.exp(spread * rng.standard_normal()))


def _segment_inertia(mass, length, radius, com_from_elbow, total_com):
    """Inertia about the common CoM of a segment with radius of gyration ``radius · length``."""
    return mass * (radius * length) ** 2 + mass * (com_from_elbow - total_com) ** 2


def sample_participant(seed: int, population: Population = V_SESSION_2) -> Participant:
    """Draw a virtual participant reproducibly.

    Parameters
    ----------
    seed : int
        Seed of ``numpy.random.default_rng``; the same seed gives the same participant.
    population : Population, optional
        Population figures (default: V Table 1, session 2).

    Returns
    -------
    Participant

    Examples
    --------
    >>> p = sample_participant(3)
    >>> p == sample_participant(3)
    True
    """
    seed = check_seed(seed, "participant seed")
    rng = np.random.default_rng([seed, 0x5A617])  # a stream of its own for participants
    pop = population
    sex = "female" if rng.random() < pop.female_fraction else "male"

    def normal(pair, low):
        return float(max(low, rng.normal(*pair)))

    body_mass = normal(pop.body_mass_kg, 40.0)
    forearm_length = normal(pop.forearm_length_m, 0.18)
    hand_length = normal(pop.hand_length_m, 0.14)
    fa, hd = segment_table("forearm", sex), segment_table("hand", sex)
    m_fa, m_hd = fa.mass_fraction * body_mass, hd.mass_fraction * body_mass
    m_cuff = normal(pop.cuff_mass_kg, 0.05)
    l_i = forearm_length * normal(pop.cuff_position_fraction, 0.35)
    # The wrist is immobilised in the cuff, the hand in line with the forearm (V 2.3.1).
    met3 = _MET3_FRACTION_OF_HAND * hand_length
    com_fa = fa.com_fraction * forearm_length
    com_hd = forearm_length + hd.com_fraction * met3
    mass = m_fa + m_hd + m_cuff
    com = (m_fa * com_fa + m_hd * com_hd + m_cuff * l_i) / mass
    inertia = (
        _segment_inertia(m_fa, forearm_length, max(fa.radius_sagittal, fa.radius_transverse),
                         com_fa, com)
        + _segment_inertia(m_hd, met3, max(hd.radius_sagittal, hd.radius_transverse), com_hd, com)
        + m_cuff * (l_i - com) ** 2
        + m_cuff * 0.04**2  # the cuff as a shell of about 4 cm radius around the forearm
    )  # fmt: skip
    return Participant(
        seed=int(seed),
        sex=sex,
        body_mass_kg=body_mass,
        forearm_length_m=forearm_length,
        hand_length_m=hand_length,
        forearm_mass_kg=m_fa,
        hand_mass_kg=m_hd,
        cuff_mass_kg=m_cuff,
        com_m=com,
        inertia_com_kgm2=inertia,
        cuff_position_m=l_i,
        cuff_offset_m=normal(pop.cuff_offset_m, 0.0),
        elbow_dx_m=float(rng.normal(*pop.elbow_offset_m)),
        elbow_dz_m=float(rng.normal(*pop.elbow_offset_m)),
        passive_stiffness_Nm_rad=_lognormal(rng, *pop.passive_stiffness_Nm_rad),
        passive_rest_rad=float(rng.normal(*pop.passive_rest_rad)),
        passive_damping_Nms_rad=_lognormal(rng, *pop.passive_damping_Nms_rad),
    )
