"""Simulation standing in for the hardware: both devices, virtual participants, the protocols.

The protocols return :class:`~armweight.io.Recording` objects in the format of
``docs/formats.md``, the plants' with their ground truth in the sidecar (the workspace: a table of
hand paths); a plant does not know which law drives it.

Sagittal device, V: an ABLE-like 1-DoF elbow
--------------------------------------------
able                  -- MuJoCo plant of the robot elbow, slider and cuff sensor (AblePlant)
participant           -- virtual users from V Table 1: sample_participant, V_SESSION_1–3
human                 -- the user's elbow: RelaxedUser, PointingUser and its MotorParameters
loop                  -- ClosedLoop: a law, the plant, the sensor chain and the user, per period
protocols             -- V's calibration, pointing blocks and robot excitation, as recordings
emg                   -- surface EMG of the elbow muscles from the neural drives (synthesize_emg,
                         EmgSynthesizer: the same, chunk by chunk, as the virtual device streams)
synthetic_calibration -- a calibration that obeys V(7) exactly plus noise, without MuJoCo
minimum_jerk          -- the normalised minimum-jerk profile of every simulated move
V_CALIBRATION_RANGE_RAD -- the angle range of V's calibration

Multi-DoF device, J: an ARMin-like URDF robot with a human arm
--------------------------------------------------------------
armin                 -- MuJoCo plant of the robot carrying the arm in compliant cuffs (ArmPlant)
arm_participant       -- virtual users from J's samples: sample_arm_participant
arm_protocols         -- J's 27-pose calibration and 5-pose efficacy protocol, and their EMG
emg                   -- and of J's six muscles, after static optimisation (synthesize_arm_emg)
workspace             -- J's horizontal workspace of stroke-like arms, static reachability
"""

from armweight.sim.synthetic import V_CALIBRATION_RANGE_RAD, minimum_jerk, synthetic_calibration

__all__ = ["V_CALIBRATION_RANGE_RAD", "minimum_jerk", "synthetic_calibration"]
