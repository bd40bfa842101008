"""A robot described by a URDF and a device file, through Pinocchio.

The URDF gives kinematics; gravity is −z of its base frame. The device file (TOML) names the
frames armweight uses::

    [cuffs]                 # URDF links whose origins are the force/torque sensor frames
    upper_arm = "ua_cuff"
    forearm = "fa_cuff"
    [segments]              # origin at the human joint centre, x along the segment
    upper_arm = "ua_segment"
    forearm = "fa_segment"  # forearm and hand together, as J's lower arm

The shipped ARMin-like 5-DoF robot (``armweight/data/armin5.urdf`` and ``armin5.toml``) is the
default device.
"""

import contextlib
import json
import os
import sys
import tempfile
import tomllib
from importlib.resources import files
from pathlib import Path

import numpy as np

from armweight import _core
from armweight.errors import ArmweightError

__all__ = ["SEGMENTS", "ArmRobot", "default_device", "file_at_fault"]

#: The two arm segments of J: the upper arm, and the forearm with the hand.
SEGMENTS = ("upper_arm", "forearm")


def default_device() -> tuple[Path, Path]:
    """Paths of the shipped ARMin-like URDF and its device file."""
    data = files("armweight") / "data"
    return Path(str(data / "armin5.urdf")), Path(str(data / "armin5.toml"))


def _check_xml(urdf: Path) -> None:
    """An ArmweightError when ``urdf`` is not XML, before the C++ parser prints its own line."""
    import xml.etree.ElementTree as ET

    try:
        ET.parse(urdf)
    except (ET.ParseError, UnicodeDecodeError) as error:
        text = str(error).strip()[:60]
        raise ArmweightError(f"{urdf.name}: not a readable URDF (not XML: {text})") from None


class _Captured:
    text = ""


@contextlib.contextmanager
def _captured_stderr():
    """Capture what C++ code writes on file descriptor 2 (urdfdom's console_bridge) while the
    block runs; the text is in the yielded object's ``text`` afterwards."""
    captured = _Captured()
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as sink:
        os.dup2(sink.fileno(), 2)
        try:
            yield captured
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            captured.text = sink.read(4096).decode("utf-8", "replace")


def _first_error(text: str) -> str:
    """The first line of urdfdom's message without its ``Error:`` tag, or ""."""
    for line in text.splitlines():
        line = line.strip()
        if line.startswith("Error:"):
            return line.removeprefix("Error:").strip()[:120]
    return ""


class ArmRobot:
    """Kinematics and Jacobians of a URDF robot, with the frames of its device file.

    Parameters
    ----------
    urdf : str or os.PathLike, optional
        The robot; default the shipped ARMin-like robot.
    device : str or os.PathLike, optional
        The device file; default the shipped one.

    Attributes
    ----------
    joint_names : list of str
        Actuated joints, in the order of ``q`` and of the torques.
    cuffs, segments : dict
        Segment name → URDF frame name.
    """

    def __init__(self, urdf=None, device=None):
        import pinocchio

        self._pin = pinocchio
        default_urdf, default_toml = default_device()
        urdf = Path(urdf) if urdf is not None else default_urdf
        self._shipped_device = device is None
        device = Path(device) if device is not None else default_toml
        if not urdf.is_file():
            raise ArmweightError(f"{urdf}: no such URDF file; check the path")
        _check_xml(urdf)
        try:
            with _captured_stderr() as said:
                self.model = pinocchio.buildModelFromUrdf(str(urdf))
        except (RuntimeError, ValueError) as error:
            # urdfdom's own message (its console_bridge writes it on the process's stderr) says
            # more than Pinocchio's: it becomes the one line, and nothing else is printed.
            first = _first_error(said.text) or (str(error).strip() or "invalid").splitlines()[0]
            raise ArmweightError(f"{urdf.name}: not a readable URDF ({first})") from None
        if said.text:  # a parse that succeeded with warnings: they are the user's to see
            sys.stderr.write(said.text)
        self.data = self.model.createData()
        self.urdf = urdf
        try:
            spec = tomllib.loads(device.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise ArmweightError(f"{device}: no such device file; check the path") from None
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as error:
            raise ArmweightError(f"{device.name}: not a valid TOML device file ({error})") from None
        self.device = device
        self.cuffs = self._frames(spec, "cuffs", device)
        self.segments = self._frames(spec, "segments", device)
        self.joint_names = [self.model.names[i] for i in range(1, self.model.njoints)]
        if self.model.nq != self.model.nv:
            raise ArmweightError(f"{urdf.name}: only revolute and prismatic joints are supported")
        self.gravity = np.array([0.0, 0.0, -9.80665])
        self._native = {}

    def _frames(self, spec, table, device):
        entries = spec.get(table)
        if not isinstance(entries, dict) or set(entries) != set(SEGMENTS):
            raise ArmweightError(
                f"{device.name}: [{table}] must name a frame for each of {list(SEGMENTS)}"
            )
        for segment, frame in entries.items():
            if not isinstance(frame, str) or not self.model.existFrame(frame):
                if self._shipped_device:
                    raise ArmweightError(
                        f"{self.urdf.name} has no frame {frame!r} of the shipped device file "
                        "(the ARMin-like robot's); pass --device DEVICE.toml naming this "
                        "URDF's cuff and segment frames"
                    )
                raise ArmweightError(
                    f"{device.name}: [{table}] {segment} = {frame!r} is not a frame of "
                    f"{self.urdf.name}; frames are the URDF's links and joints"
                )
        return {segment: entries[segment] for segment in SEGMENTS}

    def native_arm(self, params: dict):
        """The native core's model of an ``arm_weight`` parameter dict on this robot.

        The compensation torque of J(2), J(4) and J(5) runs in the native core
        (``cpp/src/arm.cpp``, Pinocchio's C++ kinematics), the code a device's loop calls through
        ``aw_arm_torque``; models are built once per parameter set and kept.

        Parameters
        ----------
        params : dict
            An ``arm_weight`` dict: ``method``, ``segments`` (``mass_kg`` [kg], ``com_cuff_m``
            [m]) or ``support_N`` [N], optional ``support`` levels in [0, 1].

        Returns
        -------
        armweight._core.ArmModel
            ``torque(q)`` [N·m] at the joint angles q [rad].
        """
        text = json.dumps({"kind": "arm_weight", **params}, sort_keys=True, default=list)
        if text not in self._native:
            cuffs = (self.cuffs["upper_arm"], self.cuffs["forearm"])
            try:
                self._native[text] = _core.ArmModel(str(self.urdf), cuffs, text)
            except ValueError as error:
                raise ArmweightError(str(error)) from None
        return self._native[text]

    @property
    def nq(self) -> int:
        """Number of actuated joints."""
        return int(self.model.nq)

    def _q(self, q):
        q = np.asarray(q, dtype=float)
        if q.shape != (self.nq,):
            raise ArmweightError(f"q must hold {self.nq} joint angles {self.joint_names}")
        return q

    def placement(self, q, frame: str):
        """Pose of ``frame`` in the base frame: rotation (3, 3) and translation (3,) [m]."""
        pin = self._pin
        frame_id = self.model.getFrameId(frame)
        pin.framesForwardKinematics(self.model, self.data, self._q(q))
        oMf = self.data.oMf[frame_id]
        return np.array(oMf.rotation), np.array(oMf.translation)

    def jacobian(self, q, frame: str, *, local=True):
        """Frame Jacobian (6, nq): linear then angular velocity, in the frame itself (J's
        ``ᶜJ_c``) or, with ``local=False``, in axes parallel to the base (J's ``⁰J_c``)."""
        pin = self._pin
        frame_id = self.model.getFrameId(frame)
        q = self._q(q)
        pin.computeJointJacobians(self.model, self.data, q)
        pin.framesForwardKinematics(self.model, self.data, q)
        ref = pin.ReferenceFrame.LOCAL if local else pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        return np.array(pin.getFrameJacobian(self.model, self.data, frame_id, ref))

    def cuff_kinematics(self, q) -> dict:
        """Rotation (3, 3) and local Jacobian (6, nq) of every cuff frame, in one kinematics pass.

        The control-loop form of :meth:`placement` and :meth:`jacobian` for the cuffs: segment
        → ``(R, J_local)``; the base-aligned Jacobian is ``blockdiag(R, R) @ J_local``.
        """
        pin = self._pin
        q = self._q(q)
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        out = {}
        for segment, frame in self.cuffs.items():
            frame_id = self.model.getFrameId(frame)
            J = pin.getFrameJacobian(self.model, self.data, frame_id, pin.ReferenceFrame.LOCAL)
            out[segment] = (np.array(self.data.oMf[frame_id].rotation), np.array(J))
        return out


def file_at_fault(message: str, *, robot: "ArmRobot", arm=None) -> str:
    """An arm model's or arm law's one-line error, prefixed with the file it is about.

    The native core says which file its messages concern: the URDF's start with its path, a
    cuff frame's with ``[cuffs]`` (the device file's table), a setting's with ``settings`` or
    ``arm settings``; the others are the ``arm_weight`` file's.

    Parameters
    ----------
    message : str
        The core's message.
    robot : ArmRobot
        The robot whose URDF and device file the model was built on.
    arm : str or os.PathLike, optional
        The ``arm_weight`` file's path; None when the parameters came as a dict.

    Returns
    -------
    str
    """
    if message.startswith(str(robot.urdf)):
        return message
    if message.startswith("[cuffs]"):
        return f"{robot.device}: {message}"
    if arm is not None and not message.startswith(("settings", "arm settings", "set_alpha")):
        return f"{arm}: {message}"
    return message
