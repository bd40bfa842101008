"""Control laws stepped at the device's control rate, and the learning of their feedforward.

Every law has ``step(q=, dq=, F=, dt=) -> tau`` and ``reset()`` and carries its own safety:
anti-windup, limits on the torque and its rate, and a hold then a fallback mode on a bad
reading (:mod:`armweight.control.laws`).

Building a law from parameter files (:mod:`armweight.control.factory`)
----------------------------------------------------------------------
make_law           -- the stable entry point: a law by name from the files the commands write
LAW_NAMES          -- ``transparent``, ``bc``, ``fftf``, ``ffcm``, ``ffdyn``
GAIN_NAMES         -- the gain options ``make_law`` takes (those of ``ForceLaw``)
read_support       -- the weight model of a ``sagittal_weight`` file (``armweight identify``)
read_robot         -- the V(14) compensation of a ``robot_dynamics`` file
read_feedforward   -- the learned terms of a ``feedforward`` file (``armweight learn-ff``)

V's laws on a multi-DoF robot (:mod:`armweight.control.arm`)
-------------------------------------------------------------
make_arm_law       -- ``feedforward`` (J's compensation) or ``bc`` (V's feedback per joint toward
                      it) from an ``arm_weight`` file on a URDF robot
ArmLaw             -- the native multi-DoF law, ``step(q=, dq=, wrenches=, dt=) -> tau``
ARM_LAW_NAMES      -- ``feedforward``, ``bc``

Settings, one schema with the native core's structs (:mod:`armweight.control.settings`)
-------------------------------------------------------------------------------------
LawSettings        -- gains, limits and safety of ForceLaw (``armweight::LawSettings``)
ArmLawSettings     -- those of ArmLaw (``armweight::ArmLawSettings``)

Laws (:mod:`armweight.control.laws`, :mod:`armweight.control.transparent`)
--------------------------------------------------------------------------
ForceLaw           -- V(17): transparent, BC V(13), FFTF V(15), FFCM V(16), FFDYN; support α, V(12)
SupportModel       -- the identified weight model a law tracks, V(7) and V(12)
Feedforward        -- the learned feedforward terms, in force units
TransparentLaw     -- transparent mode alone: a PI on the interaction force towards zero
RobotCompensation  -- the robot-dynamics compensation V(14) every law runs over

Learning the feedforward, V section 2.2 (:mod:`armweight.control.learning`)
---------------------------------------------------------------------------
learn_feedforward  -- the FFTF or FFCM line fitted to logged blocks (FeedforwardFit)
learn_ffdyn        -- FFDYN's residual, inertia and delay terms from FFCM blocks (beyond V)

Checking a law on recorded data (:mod:`armweight.control.replay`)
-----------------------------------------------------------------
replay_law         -- a law run open-loop over a recorded block, beside its ``tau_motor``
ReplayResult       -- its tidy frame, MAE, largest difference, modes, first fault, best delay
AGREEMENT_NM       -- 1e-9 N·m: a difference that counts as the recorded torque reproduced
"""

from armweight.control.arm import ARM_LAW_NAMES, ArmLaw, make_arm_law
from armweight.control.factory import (
    GAIN_NAMES,
    LAW_NAMES,
    make_law,
    read_feedforward,
    read_robot,
    read_support,
)
from armweight.control.laws import Feedforward, ForceLaw, SupportModel
from armweight.control.replay import AGREEMENT_NM, ReplayResult, replay_law
from armweight.control.settings import ArmLawSettings, LawSettings
from armweight.control.transparent import TransparentLaw
from armweight.models.robot import RobotCompensation

__all__ = [
    "AGREEMENT_NM",
    "ARM_LAW_NAMES",
    "GAIN_NAMES",
    "LAW_NAMES",
    "ArmLaw",
    "ArmLawSettings",
    "Feedforward",
    "ForceLaw",
    "LawSettings",
    "ReplayResult",
    "RobotCompensation",
    "SupportModel",
    "TransparentLaw",
    "make_arm_law",
    "make_law",
    "read_feedforward",
    "read_robot",
    "read_support",
    "replay_law",
]
