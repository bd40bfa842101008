"""The protocol a recording follows, typed: :class:`Protocol` on ``RecordingMeta.protocol``.

A sidecar stores it as ``"protocol": {"name": "block", "law": "ffcm", ...}`` (``docs/formats.md``).
Sidecars written before that kept the same facts as top-level keys with a string ``protocol``;
:func:`split_legacy` reads those into a :class:`Protocol` so that older files still analyse.
"""

import math
from dataclasses import dataclass, fields

from armweight.errors import ArmweightError

__all__ = ["HUMAN_TORQUE_COLUMNS", "PROTOCOL_NAMES", "SHOULDER_TORQUE_COLUMNS", "Protocol"]

#: The protocols a recording can follow (a sidecar's ``protocol.name``).
PROTOCOL_NAMES = (
    "calibration",
    "block",
    "robot-excitation",
    "arm-calibration",
    "efficacy",
    "workspace",
)

#: Human active joint torques of an efficacy recording [N·m], in anatomical components:
#: shoulder horizontal adduction, elevation, internal rotation; elbow flexion; pronation. The
#: format's names, shared by the simulator that writes them and the evaluation that reads them.
HUMAN_TORQUE_COLUMNS = (
    "tau_h_adduction",
    "tau_h_elevation",
    "tau_h_internal_rotation",
    "tau_h_elbow_flexion",
    "tau_h_pronation",
)

#: The human shoulder torque of an efficacy recording in the base frame [N·m] (its magnitude
#: does not depend on the frame).
SHOULDER_TORQUE_COLUMNS = ("tau_h_shoulder_x", "tau_h_shoulder_y", "tau_h_shoulder_z")

_TEXT = ("law", "height", "condition", "emg_file")
_NAMES = ("poses", "conditions")


@dataclass(frozen=True)
class Protocol:
    """What a recording is: its protocol and the facts an analysis of that protocol needs.

    Attributes
    ----------
    name : str
        One of :data:`PROTOCOL_NAMES`.
    law : str or None
        A block's control law (e.g. ``"transparent"``, ``"ffcm"``).
    poses, conditions : tuple of str or None
        An efficacy recording's names of its ``pose`` and ``condition`` codes (code k → k-th
        name); conditions are ``passive``, ``active``, then the methods.
    height : str or None
        A workspace path's table level (e.g. ``"chest"``).
    condition : str or None
        A workspace path's condition (e.g. ``"haptic_table"``, ``"transparent"``).
    emg_file : str or None
        File name of the EMG companion, relative to the recording's folder.
    emg_rate_hz : float or None
        Sampling rate of that EMG companion [Hz].

    Examples
    --------
    >>> p = Protocol("block", law="ffcm", emg_file="block_emg.parquet", emg_rate_hz=2000)
    >>> p.to_dict()
    {'name': 'block', 'law': 'ffcm', 'emg_file': 'block_emg.parquet', 'emg_rate_hz': 2000.0}
    >>> Protocol.from_dict(p.to_dict()) == p
    True
    """

    name: str
    law: str | None = None
    poses: tuple[str, ...] | None = None
    conditions: tuple[str, ...] | None = None
    height: str | None = None
    condition: str | None = None
    emg_file: str | None = None
    emg_rate_hz: float | None = None

    def __post_init__(self):
        if self.name not in PROTOCOL_NAMES:
            raise ArmweightError(
                f"unknown protocol {self.name!r}; the known protocols are "
                f"{', '.join(PROTOCOL_NAMES)}"
            )
        for key in _TEXT:
            value = getattr(self, key)
            if value is not None and not isinstance(value, str):
                raise ArmweightError(f"protocol '{key}' must be text, got {value!r}")
        for key in _NAMES:
            value = getattr(self, key)
            if value is None:
                continue
            if isinstance(value, str) or not all(isinstance(v, str) for v in value):
                raise ArmweightError(f"protocol '{key}' must be a list of names, got {value!r}")
            object.__setattr__(self, key, tuple(value))
        rate = self.emg_rate_hz
        if rate is not None:
            if isinstance(rate, bool) or not isinstance(rate, int | float) or not rate > 0:
                raise ArmweightError(f"protocol 'emg_rate_hz' must be a number > 0, got {rate!r}")
            if not math.isfinite(rate):
                raise ArmweightError(f"protocol 'emg_rate_hz' must be finite, got {rate!r}")
            object.__setattr__(self, "emg_rate_hz", float(rate))

    def to_dict(self) -> dict:
        """The sidecar's ``protocol`` object: JSON-ready, unset fields omitted."""
        out = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if value is not None:
                out[f.name] = list(value) if f.name in _NAMES else value
        return out

    @classmethod
    def from_dict(cls, raw) -> "Protocol":
        """A :class:`Protocol` from a sidecar's ``protocol`` object (see :meth:`to_dict`).

        Raises :class:`~armweight.errors.ArmweightError` for an unknown name or key, or a value
        of the wrong type.
        """
        if not isinstance(raw, dict) or "name" not in raw:
            raise ArmweightError(
                f'the protocol must be an object with a name, e.g. {{"name": "block"}}, got {raw!r}'
            )
        allowed = [f.name for f in fields(cls)]
        unknown = sorted(set(raw) - set(allowed))
        if unknown:
            raise ArmweightError(
                f"unknown protocol key(s) {unknown}; a protocol has {', '.join(allowed)}"
            )
        return cls(**raw)


def split_legacy(raw: dict) -> tuple["Protocol | None", dict]:
    """A sidecar's protocol and its remaining keys: ``(protocol or None, rest)``.

    ``raw["protocol"]`` is the object :meth:`Protocol.to_dict` writes, or, in a sidecar written
    before it, a protocol name whose facts (``law``, ``poses``, ``conditions``, ``height``,
    ``condition``, ``emg_file``, ``emg_rate_hz``) are top-level keys: those move into the
    :class:`Protocol` and out of ``rest``. Without ``protocol`` every key stays in ``rest``.
    """
    rest = {k: v for k, v in raw.items() if k != "protocol"}
    value = raw.get("protocol")
    if value is None:
        return None, rest
    if isinstance(value, dict):
        return Protocol.from_dict(value), rest
    if not isinstance(value, str):
        raise ArmweightError(
            f'\'protocol\' must be an object such as {{"name": "block"}}, got {value!r}'
        )
    legacy = [f.name for f in fields(Protocol) if f.name != "name"]
    facts = {k: rest.pop(k) for k in legacy if k in rest}
    # Earlier readers took these as str(value): a number there was accepted.
    facts.update({k: str(v) for k, v in facts.items() if k in _TEXT and v is not None})
    return Protocol(name=value, **facts), rest
