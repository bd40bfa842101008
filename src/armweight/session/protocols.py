"""Protocols as data: TOML files compiled into the session host's schedule.

A protocol is a TOML file (schema 1, ``docs/session.md``, "Protocols as data"); the shipped
ones are in ``armweight/data/protocols/``, one per protocol of the papers:

- ``v-calibration``: V section 2.1, "Identification protocol" (20 poses, 5 s holds);
- ``v-excitation``: the robot alone on five sines, to identify V(14) (V section 2.2);
- ``v-block``: V section 2.3.1, 30 pointing movements then static holds, under the law;
- ``j-sensitivity``: J's 27 calibration poses of the sensitivity analysis, 6 s holds;
- ``j-estimation``: J's estimation poses P1 and P2 only (sensitivity poses 14 and 20);
- ``j-efficacy``: J's efficacy comparison, per pose the passive condition then the law.

:func:`load_protocol` reads and checks a file, :func:`compile_protocol` turns it into the list
of :class:`~armweight.session.schedule.Segment` the host walks, for one device (its joints and
rate) and one set of overrides of the protocol's ``[parameters]``. The compiled schedules
reproduce the offline simulators' timing and labels (:mod:`armweight.sim.protocols`,
:mod:`armweight.sim.arm_protocols`) after a leading ``approach`` move from wherever the device
is; ``tests/test_session_protocols.py`` compares them.
"""

import math
import tomllib
from dataclasses import dataclass
from importlib.resources import files
from pathlib import Path

import numpy as np
import pandas as pd

from armweight.errors import ArmweightError
from armweight.io.protocol import PROTOCOL_NAMES
from armweight.session.checks import STEP_KEYS as _CHECK_KEYS
from armweight.session.checks import parse_check, resolve_check
from armweight.session.schedule import CONTROLLERS, CUES, Segment, check_schedule

__all__ = [
    "DEVICES",
    "Parameter",
    "Repeat",
    "SessionProtocol",
    "Step",
    "compile_protocol",
    "list_protocols",
    "load_protocol",
    "parse_overrides",
    "shipped_protocols",
]

#: The device kinds a protocol is written for: V's 1-DoF elbow, or a multi-DoF arm robot
#: (the shipped ARMin-like one has 5 joints).
DEVICES = ("sagittal", "arm")

_SCHEMA = 1
_REFERENCES = ("hold", "move", "table")
_FROM = ("device", "previous")
_AT = ("first-pose", "excitation-start")
_POSE_SOURCES = ("linspace_deg", "angles_deg", "anatomical_deg", "set")
_POSE_SETS = ("j-sensitivity", "j-efficacy")
_TOP_KEYS = ("schema", "name", "description", "device", "produces", "parameters", "poses",
             "targets", "excitation", "steps")  # fmt: skip
_STEP_KEYS = ("phase", "controller", "duration", "reference", "from", "at", "cue", "pose",
              "movement", "target", "hand_over", "skip_first", *_CHECK_KEYS)  # fmt: skip
_REPEAT_KEYS = ("repeat", "sequence", "cycle", "count", "do")


def _shipped_dir() -> Path:
    return Path(str(files("armweight") / "data" / "protocols"))


def shipped_protocols() -> tuple:
    """The names of the protocols shipped with armweight, sorted.

    Returns
    -------
    tuple of str

    Examples
    --------
    >>> "v-calibration" in shipped_protocols()
    True
    """
    return tuple(sorted(p.stem for p in _shipped_dir().glob("*.toml")))


@dataclass(frozen=True)
class Parameter:
    """A protocol parameter that an override may change.

    Attributes
    ----------
    name : str
        Its key, e.g. ``"hold_s"`` (a suffix ``_s``: seconds).
    default : int or float
        Its value unless overridden; an int default takes whole numbers only.
    min, max : float or None
        Inclusive bounds (None: none).
    doc : str
        What it is, with its unit and the paper's value.
    """

    name: str
    default: int | float
    min: float | None = None
    max: float | None = None
    doc: str = ""

    def allowed(self) -> str:
        """What values it takes, in words (for error messages)."""
        kind = "a whole number" if isinstance(self.default, int) else "a number"
        bounds = []
        if self.min is not None:
            bounds.append(f"≥ {self.min:g}")
        if self.max is not None:
            bounds.append(f"≤ {self.max:g}")
        return " ".join([kind, " and ".join(bounds)]).strip()

    def check(self, value):
        """``value`` (a number or its text) as this parameter's type, or a one-line error.

        Parameters
        ----------
        value : int, float or str

        Returns
        -------
        int or float
        """
        whole = isinstance(self.default, int)
        parsed = None
        if isinstance(value, str):
            try:
                parsed = int(value) if whole else float(value)
            except ValueError:
                parsed = None
        elif isinstance(value, int | float) and not isinstance(value, bool):
            if not whole:
                parsed = float(value)
            elif isinstance(value, int) or (math.isfinite(value) and value == int(value)):
                parsed = int(value)
        ok = parsed is not None and math.isfinite(parsed)
        ok = ok and (self.min is None or parsed >= self.min)
        ok = ok and (self.max is None or parsed <= self.max)
        if not ok:
            raise ArmweightError(f"{self.name} must be {self.allowed()}, got {value!r}")
        return parsed


@dataclass(frozen=True)
class Step:
    """One step of a protocol: a stretch of one controller, one reference and one cue.

    A value given as text (``duration``, ``hand_over``) is the name of a parameter.

    Attributes
    ----------
    phase : str
        The step's name, written in the ``phase`` label.
    controller : str
        One of :data:`~armweight.session.schedule.CONTROLLERS`.
    duration : float or str
        How long [s], or a parameter's name.
    reference : str
        For ``controller = "position"``: ``"hold"`` (default), ``"move"`` or ``"table"``;
        else ``"none"``.
    move_from : str
        A move's start: ``"previous"`` (where the previous position step went, default) or
        ``"device"`` (wherever the device is: the approach).
    at : str or None
        Outside a ``repeat``: the target or place the step is about (a ``[targets]`` name,
        ``"first-pose"``, ``"excitation-start"``); inside, the loop's item is.
    cue : str
        A key of :data:`~armweight.session.schedule.CUES`; ``"target"`` adds the item's LED.
    pose, movement : int or str
        Labels: an integer (−1: none), ``"number"`` (the pose's own number) or ``"index"``
        (the loop's count from 0).
    target : bool
        Label the item's angle [rad] in ``target``.
    hand_over : float or str
        A law step's blend from the position mode [s], or a parameter's name.
    skip_first : bool
        Inside a ``repeat``: not for its first item.
    check : dict or None
        A position hold's relaxation check (``check = "relaxed"``): its ``extend``,
        ``attempts`` and ``stale`` (numbers or parameter names), :mod:`armweight.session.checks`.
    """

    phase: str
    controller: str
    duration: float | str
    reference: str = "none"
    move_from: str = "previous"
    at: str | None = None
    cue: str = "none"
    pose: int | str = -1
    movement: int | str = -1
    target: bool = False
    hand_over: float | str = 0.0
    skip_first: bool = False
    check: dict | None = None


@dataclass(frozen=True)
class Repeat:
    """Steps run once per item: per pose of ``[poses]``, or per target of a sequence.

    Attributes
    ----------
    over : str
        ``"poses"`` or ``"targets"``.
    sequence : tuple of str or None
        ``over == "targets"``: the targets in order, or
    cycle : tuple of str or None
        the targets taken in turn, ``count`` of them.
    count : int, str or None
        With ``cycle``: how many items, or a parameter's name.
    do : tuple of Step
        The steps of one item.
    """

    over: str
    do: tuple
    sequence: tuple | None = None
    cycle: tuple | None = None
    count: int | str | None = None


@dataclass(frozen=True)
class SessionProtocol:
    """A protocol read from its TOML file and checked (:func:`load_protocol`).

    Attributes
    ----------
    name : str
    description : str
        One line, with its source in the papers.
    device : str
        One of :data:`DEVICES`.
    produces : str
        The recording's sidecar protocol (:data:`armweight.io.protocol.PROTOCOL_NAMES`).
    parameters : tuple of Parameter
        What overrides may change.
    steps : tuple of Step or Repeat
        In order.
    poses, targets, excitation : dict or None
        The file's ``[poses]``, ``[targets]`` and ``[excitation]`` tables, checked.
    source : str
        The file it was read from.
    """

    name: str
    description: str
    device: str
    produces: str
    parameters: tuple
    steps: tuple
    poses: dict | None = None
    targets: dict | None = None
    excitation: dict | None = None
    source: str = ""

    @property
    def defaults(self) -> dict:
        """Parameter name → default value."""
        return {p.name: p.default for p in self.parameters}

    def resolve(self, overrides=None) -> dict:
        """The parameters' values: the defaults with ``overrides`` checked and applied.

        Parameters
        ----------
        overrides : dict, optional
            Parameter name → value (a number, or its text as on a command line).

        Returns
        -------
        dict
            Every parameter's name → value.

        Raises
        ------
        ArmweightError
            An unknown name (the message lists the known ones) or a value out of bounds.

        Examples
        --------
        >>> load_protocol("v-calibration").resolve({"hold_s": "2"})["hold_s"]
        2.0
        """
        values = self.defaults
        by_name = {p.name: p for p in self.parameters}
        for key, value in dict(overrides or {}).items():
            if key not in by_name:
                known = ", ".join(sorted(by_name)) or "no parameters"
                raise ArmweightError(
                    f"unknown override {key!r} for protocol {self.name}; it takes {known}"
                )
            try:
                values[key] = by_name[key].check(value)
            except ArmweightError as error:
                raise ArmweightError(f"override {error}") from None
        return values


def parse_overrides(items) -> dict:
    """``KEY=VALUE`` texts (as on a command line) → a dict for :func:`compile_protocol`.

    Values stay text; :meth:`SessionProtocol.resolve` checks and converts them.

    Parameters
    ----------
    items : iterable of str

    Returns
    -------
    dict

    Examples
    --------
    >>> parse_overrides(["hold_s=2", "poses=5"])
    {'hold_s': '2', 'poses': '5'}
    """
    out = {}
    for item in items or ():
        key, sep, value = str(item).partition("=")
        key, value = key.strip(), value.strip()
        if not sep or not key or not value:
            raise ArmweightError(f"an override is KEY=VALUE (e.g. hold_s=2), got {item!r}")
        out[key] = value
    return out


# -- Loading -----------------------------------------------------------------------------------


def load_protocol(name_or_path) -> SessionProtocol:
    """A shipped protocol by name, or a user's TOML file by path, read and checked.

    Parameters
    ----------
    name_or_path : str or os.PathLike
        A name of :func:`shipped_protocols` (e.g. ``"v-calibration"``), or the path of a
        ``.toml`` file in the same schema (``docs/session.md``).

    Returns
    -------
    SessionProtocol

    Raises
    ------
    ArmweightError
        An unknown name (the message lists the shipped ones), a missing or unreadable file,
        TOML that does not parse (the file and the parser's message) or a schema error (the
        key and what it takes).

    Examples
    --------
    >>> p = load_protocol("v-calibration")
    >>> p.device, p.produces, p.defaults["hold_s"]
    ('sagittal', 'calibration', 5.0)
    """
    text = str(name_or_path)
    looks_like_path = (
        isinstance(name_or_path, Path) or text.endswith(".toml") or "/" in text or "\\" in text
    )
    if looks_like_path:
        path = Path(name_or_path)
        if not path.is_file():
            raise ArmweightError(f"{path}: no such protocol file")
    else:
        path = _shipped_dir() / f"{text}.toml"
        if not path.is_file():
            raise ArmweightError(
                f"unknown protocol {text!r}; the shipped protocols are "
                f"{', '.join(shipped_protocols())} (or give the path of a .toml file)"
            )
    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError:
        raise ArmweightError(f"{path}: not a text file (UTF-8)") from None
    except OSError as error:
        raise ArmweightError(f"{path}: cannot read it ({error.strerror})") from None
    except tomllib.TOMLDecodeError as error:
        raise ArmweightError(f"{path}: not valid TOML: {error}") from None
    return _parse(raw, str(path) if looks_like_path else path.name)


class _Checker:
    """Schema checks with messages that name the file and the key."""

    def __init__(self, source):
        self.source = source

    def fail(self, where, message):
        raise ArmweightError(f"{self.source}: {where} {message}")

    def table(self, table, where):
        if not isinstance(table, dict):
            self.fail(where, "must be a table")

    def keys(self, table, allowed, where):
        self.table(table, where)
        for key in table:
            if key not in allowed:
                self.fail(f"{where}.{key}" if where else key,
                          f"is not a key of the schema; allowed: {', '.join(allowed)}")  # fmt: skip

    def text(self, value, where, choices=None):
        if not isinstance(value, str) or not value.strip() or "\n" in value:
            self.fail(where, f"must be one line of text, got {value!r}")
        if choices is not None and value not in choices:
            self.fail(where, f"must be one of {', '.join(choices)}, got {value!r}")
        return value

    def number(self, value, where, *, low=None, strict=False, whole=False):
        bad = isinstance(value, bool) or not isinstance(value, int | float)
        bad = bad or not math.isfinite(value) or (whole and not isinstance(value, int))
        if not bad and low is not None:
            bad = value <= low if strict else value < low
        if bad:
            kind = "a whole number" if whole else "a number"
            bound = "" if low is None else f" {'>' if strict else '≥'} {low:g}"
            self.fail(where, f"must be {kind}{bound}, got {value!r}")
        return value

    def value(self, value, where, parameters, *, low=None, strict=False, whole=False):
        """A number, or a parameter's name."""
        if isinstance(value, str):
            if value not in parameters:
                known = ", ".join(parameters) or "none"
                self.fail(where, f"names no parameter: {value!r} (parameters: {known})")
            if whole and not isinstance(parameters[value].default, int):
                self.fail(where, f"needs a whole-number parameter, {value!r} is not one")
            return value
        return self.number(value, where, low=low, strict=strict, whole=whole)


def _parse(raw, source) -> SessionProtocol:
    c = _Checker(source)
    c.keys(raw, _TOP_KEYS, "")
    for key in ("schema", "name", "description", "device", "produces", "steps"):
        if key not in raw:
            c.fail(key, "is missing")
    if raw["schema"] != _SCHEMA or isinstance(raw["schema"], bool):
        c.fail("schema", f"must be {_SCHEMA}, got {raw['schema']!r}")
    name = c.text(raw["name"], "name")
    description = c.text(raw["description"], "description")
    device = c.text(raw["device"], "device", DEVICES)
    produces = c.text(raw["produces"], "produces", PROTOCOL_NAMES)
    parameters = _parse_parameters(c, raw.get("parameters", {}))
    by_name = {p.name: p for p in parameters}
    poses = _parse_poses(c, raw["poses"], by_name, device) if "poses" in raw else None
    targets = _parse_targets(c, raw["targets"], device) if "targets" in raw else None
    excitation = None
    if "excitation" in raw:
        if device != "sagittal":
            c.fail("excitation", "is for a sagittal device (a 1-joint robot range)")
        excitation = _parse_excitation(c, raw["excitation"], by_name)
    context = {"poses": poses, "targets": targets, "excitation": excitation}
    if not isinstance(raw["steps"], list) or not raw["steps"]:
        c.fail("steps", "must be a non-empty list of [[steps]] tables")
    steps = []
    for k, step in enumerate(raw["steps"]):
        where = f"steps[{k}]"
        if isinstance(step, dict) and "repeat" in step:
            steps.append(_parse_repeat(c, step, where, by_name, context))
        else:
            steps.append(_parse_step(c, step, where, by_name, context, loop=None))
    return SessionProtocol(name=name, description=description, device=device, produces=produces,
                           parameters=parameters, steps=tuple(steps), poses=poses,
                           targets=targets, excitation=excitation, source=source)  # fmt: skip


def _parse_parameters(c, table) -> tuple:
    c.table(table, "parameters")
    out = []
    for key, spec in table.items():
        where = f"parameters.{key}"
        if not key.isidentifier():
            c.fail(where, "must be a name of letters, digits and _")
        c.keys(spec, ("default", "min", "max", "doc"), where)
        if "default" not in spec:
            c.fail(where, "needs a default")
        default = c.number(spec["default"], f"{where}.default")
        bounds = {b: c.number(spec[b], f"{where}.{b}") for b in ("min", "max") if b in spec}
        doc = c.text(spec["doc"], f"{where}.doc") if "doc" in spec else ""
        parameter = Parameter(key, default, bounds.get("min"), bounds.get("max"), doc)
        try:
            parameter.check(default)
        except ArmweightError as error:
            c.fail(f"{where}.default", f"is out of its bounds: {error}")
        out.append(parameter)
    return tuple(out)


def _parse_poses(c, table, parameters, device) -> dict:
    keys = (*_POSE_SOURCES, "count", "select", "number_from", "order", "seed")
    c.keys(table, keys, "poses")
    given = [k for k in _POSE_SOURCES if k in table]
    if len(given) != 1:
        c.fail("poses", f"needs exactly one of {', '.join(_POSE_SOURCES)}")
    source = given[0]
    value = table[source]
    where = f"poses.{source}"
    if source in ("anatomical_deg", "set") and device != "arm":
        c.fail(where, "is for an arm device (J's anatomical angles)")
    if source == "linspace_deg" and device != "sagittal":
        c.fail(where, "is for a sagittal device (one joint)")
    if source == "set":
        c.text(value, where, _POSE_SETS)
    elif source == "linspace_deg":
        if not isinstance(value, list) or len(value) != 2:
            c.fail(where, "must be [lowest, highest] angles [deg]")
        for v in value:
            c.number(v, where)
        if "count" not in table:
            c.fail("poses.count", "is missing (a linspace needs it)")
    else:
        if not isinstance(value, list) or not value:
            c.fail(where, "must be a non-empty list of poses")
        for k, pose in enumerate(value):
            if device == "sagittal" and source == "angles_deg":
                c.number(pose, f"{where}[{k}]")
            else:
                if not isinstance(pose, list) or not pose:
                    c.fail(f"{where}[{k}]", "must be a list of angles [deg]")
                for v in pose:
                    c.number(v, f"{where}[{k}]")
    out = {"source": source, "value": value}
    if "count" in table:
        out["count"] = c.value(table["count"], "poses.count", parameters, low=0, whole=True)
    if "select" in table:
        select = table["select"]
        if not isinstance(select, list) or not select:
            c.fail("poses.select", "must be a non-empty list of pose numbers")
        out["select"] = [c.number(v, "poses.select", whole=True) for v in select]
    out["number_from"] = c.number(table.get("number_from", 0), "poses.number_from", low=0,
                                  whole=True)  # fmt: skip
    out["order"] = c.text(table.get("order", "listed"), "poses.order", ("listed", "shuffled"))
    if out["order"] == "shuffled":
        if "seed" not in table:
            c.fail("poses.seed", "is missing (a shuffled order needs it)")
        out["seed"] = c.value(table["seed"], "poses.seed", parameters, low=0, whole=True)
    elif "seed" in table:
        c.fail("poses.seed", 'is only for order = "shuffled"')
    return out


def _parse_targets(c, table, device) -> dict:
    c.table(table, "targets")
    if not table:
        c.fail("targets", "must name at least one target")
    out = {}
    for name, spec in table.items():
        where = f"targets.{name}"
        c.keys(spec, ("led", "angle_deg"), where)
        if "angle_deg" not in spec:
            c.fail(where, "needs angle_deg")
        angle = spec["angle_deg"]
        if device == "sagittal":
            angles = [c.number(angle, f"{where}.angle_deg")]
        else:
            if not isinstance(angle, list) or not angle:
                c.fail(f"{where}.angle_deg", "must be a list of joint angles [deg]")
            angles = [c.number(v, f"{where}.angle_deg") for v in angle]
        led = None
        if "led" in spec:
            led = c.number(spec["led"], f"{where}.led", low=0, whole=True)
            if led >= CUES["target"]:
                c.fail(f"{where}.led", f"must be below {CUES['target']}, got {led}")
        out[name] = {"angles_deg": angles, "led": led}
    return out


def _parse_excitation(c, table, parameters) -> dict:
    c.keys(table, ("periods_s", "margin_rad", "ramp_s", "seed"), "excitation")
    for key in ("periods_s", "margin_rad", "ramp_s", "seed"):
        if key not in table:
            c.fail(f"excitation.{key}", "is missing")
    periods = table["periods_s"]
    if not isinstance(periods, list) or not periods:
        c.fail("excitation.periods_s", "must be a non-empty list of periods [s]")
    return {
        "periods_s": [c.number(p, "excitation.periods_s", low=0, strict=True) for p in periods],
        "margin_rad": c.number(table["margin_rad"], "excitation.margin_rad", low=0),
        "ramp_s": c.number(table["ramp_s"], "excitation.ramp_s", low=0, strict=True),
        "seed": c.value(table["seed"], "excitation.seed", parameters, low=0, whole=True),
    }


def _parse_repeat(c, table, where, parameters, context) -> Repeat:
    c.keys(table, _REPEAT_KEYS, where)
    over = c.text(table["repeat"], f"{where}.repeat", ("poses", "targets"))
    if context[over] is None:
        c.fail(f"{where}.repeat", f"repeats over {over}, but the file has no [{over}]")
    sequence = cycle = count = None
    if over == "poses":
        for key in ("sequence", "cycle", "count"):
            if key in table:
                c.fail(f"{where}.{key}", 'is only for repeat = "targets"')
    else:
        if ("sequence" in table) == ("cycle" in table):
            c.fail(where, "needs either sequence (the targets in order) or cycle and count")
        key = "sequence" if "sequence" in table else "cycle"
        names = table[key]
        if not isinstance(names, list) or not names:
            c.fail(f"{where}.{key}", "must be a non-empty list of target names")
        for n in names:
            c.text(n, f"{where}.{key}", tuple(context["targets"]))
        if key == "sequence":
            sequence = tuple(names)
            if "count" in table:
                c.fail(f"{where}.count", "is only for a cycle")
        else:
            cycle = tuple(names)
            if "count" not in table:
                c.fail(f"{where}.count", "is missing (a cycle needs it)")
            count = c.value(table["count"], f"{where}.count", parameters, low=0, whole=True)
    body = table.get("do")
    if not isinstance(body, list) or not body:
        c.fail(f"{where}.do", "must be a non-empty list of [[steps.do]] tables")
    do = []
    for k, step in enumerate(body):
        if isinstance(step, dict) and "repeat" in step:
            c.fail(f"{where}.do[{k}]", "cannot repeat again (one level of repeat)")
        do.append(_parse_step(c, step, f"{where}.do[{k}]", parameters, context, loop=over))
    return Repeat(over=over, do=tuple(do), sequence=sequence, cycle=cycle, count=count)


def _parse_step(c, table, where, parameters, context, *, loop) -> Step:
    c.keys(table, _STEP_KEYS, where)
    for key in ("phase", "controller", "duration"):
        if key not in table:
            c.fail(f"{where}.{key}", "is missing")
    phase = c.text(table["phase"], f"{where}.phase")
    controller = c.text(table["controller"], f"{where}.controller", CONTROLLERS)
    duration = c.value(table["duration"], f"{where}.duration", parameters, low=0, strict=True)
    if controller == "position":
        reference = c.text(table.get("reference", "hold"), f"{where}.reference", _REFERENCES)
    else:
        if "reference" in table:
            c.fail(f"{where}.reference", 'is only for controller = "position"')
        reference = "none"
    move_from = c.text(table.get("from", "previous"), f"{where}.from", _FROM)
    if "from" in table and reference != "move":
        c.fail(f"{where}.from", 'is only for reference = "move"')
    if reference == "table" and context["excitation"] is None:
        c.fail(f"{where}.reference", "is a table, but the file has no [excitation]")
    # What the step is about: the loop's item inside a repeat, else `at`.
    at = None
    if "at" in table:
        if loop is not None:
            c.fail(f"{where}.at", "is given by the repeat inside one")
        targets = tuple(context["targets"] or ())
        at = c.text(table["at"], f"{where}.at", (*targets, *_AT))
        if at == "first-pose" and context["poses"] is None:
            c.fail(f"{where}.at", "is first-pose, but the file has no [poses]")
        if at == "excitation-start" and context["excitation"] is None:
            c.fail(f"{where}.at", "is excitation-start, but the file has no [excitation]")
    # The kind of the step's item: "poses", "targets", "place" (the excitation's start), None.
    item = loop or {None: None, "first-pose": "poses", "excitation-start": "place"}.get(at)
    item = item or ("targets" if at is not None else None)
    if reference in ("hold", "move") and item is None:
        c.fail(where, f"is a {reference}: give at (where to) or put it inside a repeat")
    cue = c.text(table.get("cue", "none"), f"{where}.cue", tuple(CUES))
    if cue == "target":
        leds = [t["led"] for t in (context["targets"] or {}).values()]
        if item != "targets" or None in leds:
            c.fail(f"{where}.cue", "is target: the step needs a target with an led")
    labels = {}
    for key in ("pose", "movement"):
        value = table.get(key, -1)
        if isinstance(value, str):
            c.text(value, f"{where}.{key}", ("number", "index"))
            if value == "index" and loop is None:
                c.fail(f"{where}.{key}", "is index, which only a step inside a repeat has")
            if value == "number" and item not in ("poses", "targets"):
                c.fail(f"{where}.{key}", "is number: the step needs a pose (at or a repeat)")
        else:
            c.number(value, f"{where}.{key}", low=-1, whole=True)
        labels[key] = value
    target = table.get("target", False)
    if not isinstance(target, bool):
        c.fail(f"{where}.target", f"must be true or false, got {target!r}")
    if target and item != "targets":
        c.fail(f"{where}.target", "is true: the step needs a target (at or a repeat)")
    if target and any(len(t["angles_deg"]) != 1 for t in context["targets"].values()):
        c.fail(f"{where}.target", "labels a single angle: a sagittal device's targets")
    hand_over = table.get("hand_over", 0.0)
    if "hand_over" in table:
        if controller != "law":
            c.fail(f"{where}.hand_over", 'is only for controller = "law"')
        hand_over = c.value(hand_over, f"{where}.hand_over", parameters, low=0)
    skip_first = table.get("skip_first", False)
    if not isinstance(skip_first, bool):
        c.fail(f"{where}.skip_first", f"must be true or false, got {skip_first!r}")
    if skip_first and loop is None:
        c.fail(f"{where}.skip_first", "is only for a step inside a repeat")
    check = parse_check(c, table, where, parameters, controller=controller, reference=reference)
    return Step(phase=phase, controller=controller, duration=duration, reference=reference,
                move_from=move_from, at=at, cue=cue, pose=labels["pose"],
                movement=labels["movement"], target=target, hand_over=hand_over,
                skip_first=skip_first, check=check)  # fmt: skip


# -- Compiling ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Item:
    """What a step is about: a pose or a target (joint angles [rad], its number, LED)."""

    q: tuple
    number: int = -1
    led: int | None = None
    angle: float = math.nan


def compile_protocol(protocol, *, joints, rate_hz, overrides=None, reading=None,
                     robot=None) -> list:  # fmt: skip
    """A protocol as the session host's schedule: one :class:`Segment` per step and item.

    Parameters
    ----------
    protocol : SessionProtocol, str or os.PathLike
        Loaded, or a name or path for :func:`load_protocol`.
    joints : int
        The device's joints: 1 for a sagittal protocol, the robot's (5 for the shipped
        ARMin-like robot) for an arm one.
    rate_hz : float
        The device's rate [Hz]; every duration is rounded to whole periods.
    overrides : dict, optional
        Parameter name → value (:meth:`SessionProtocol.resolve`, :func:`parse_overrides`).
    reading : {"vertical-90", "neutral-0"}, optional
        How J's axis 3 maps to the robot's joints
        (:data:`armweight.sim.arm_protocols.POSE_READINGS`; default its
        ``DEFAULT_POSE_READING``); for J's anatomical poses.
    robot : AbleRobot or ArmRobot, optional
        The device: a sagittal protocol's excitation stays inside its ``q_range_rad``
        (default :class:`~armweight.sim.able.AbleRobot`); an arm protocol's joints are its
        ``nq`` (default the shipped ARMin-like :class:`~armweight.arm.robot.ArmRobot`).

    Returns
    -------
    list of Segment
        Checked by :func:`~armweight.session.schedule.check_schedule`.

    Raises
    ------
    ArmweightError
        A bad override, a device the protocol is not for (its kind or joints), a step shorter
        than one period, or poses the robot cannot take.

    Examples
    --------
    >>> segments = compile_protocol("v-calibration", joints=1, rate_hz=1000.0,
    ...                             overrides={"poses": 4})
    >>> [(s.phase, s.duration_s, s.pose) for s in segments[:4]]
    [('approach', 3.0, -1), ('hold', 5.0, 0), ('move', 2.0, -1), ('hold', 5.0, 1)]
    """
    if not isinstance(protocol, SessionProtocol):
        protocol = load_protocol(protocol)
    values = protocol.resolve(overrides)
    if isinstance(joints, bool) or not isinstance(joints, int | np.integer) or joints < 1:
        raise ArmweightError(f"joints must be a whole number ≥ 1, got {joints!r}")
    joints = int(joints)
    if isinstance(rate_hz, bool) or not (isinstance(rate_hz, int | float) and rate_hz > 0
                                         and math.isfinite(rate_hz)):  # fmt: skip
        raise ArmweightError(f"rate_hz must be a number > 0 [Hz], got {rate_hz!r}")
    rate_hz = float(rate_hz)
    robot = _device(protocol, joints, robot)
    places = _places(protocol, values, joints, robot, reading)
    segments = _walk(protocol, values, places, rate_hz, robot)
    check_schedule(segments, joints=joints, rate_hz=rate_hz)
    return segments


def _device(protocol, joints, robot):
    """The robot, checked against the protocol's device kind and the device's joints."""
    if protocol.device == "sagittal":
        if joints != 1:
            raise ArmweightError(
                f"protocol {protocol.name} is for a sagittal (1-joint) device; this device has "
                f"{joints} joints"
            )
        if robot is None:
            from armweight.sim.able import AbleRobot

            robot = AbleRobot()
        return robot
    if robot is None:
        from armweight.arm.robot import ArmRobot

        robot = ArmRobot()
    nq = getattr(robot, "nq", None)
    if nq is None:
        raise ArmweightError(f"protocol {protocol.name} is for an arm robot (an ArmRobot)")
    if joints != nq:
        raise ArmweightError(
            f"protocol {protocol.name} is for the arm robot's {nq} joints; this device has {joints}"
        )
    return robot


def _count(value, values):
    return int(values[value]) if isinstance(value, str) else int(value)


def _pose_items(protocol, values, joints, robot, reading) -> list:
    spec = protocol.poses
    source, raw = spec["source"], spec["value"]
    where = f"protocol {protocol.name}: poses"
    if source == "linspace_deg":
        n = _count(spec["count"], values)
        q = [(float(v),) for v in np.linspace(*np.deg2rad(raw), n)]
    elif source == "angles_deg" and protocol.device == "sagittal":
        q = [(float(np.deg2rad(v)),) for v in raw]
    elif source == "angles_deg":
        if any(len(p) != joints for p in raw):
            raise ArmweightError(f"{where}: every pose needs {joints} joint angles [deg]")
        q = [tuple(float(v) for v in np.deg2rad(p)) for p in raw]
    else:
        from armweight.sim.arm_protocols import (
            DEFAULT_POSE_READING,
            J_EFFICACY_POSES_DEG,
            J_SENSITIVITY_POSES_DEG,
            anatomical_to_joints,
            has_anatomical_joints,
        )

        if source == "set":
            sets = {"j-sensitivity": J_SENSITIVITY_POSES_DEG,
                    "j-efficacy": tuple(J_EFFICACY_POSES_DEG.values())}  # fmt: skip
            raw = sets[raw]
        if not has_anatomical_joints(robot):
            raise ArmweightError(
                f"{where} are J's anatomical angles, for the shipped ARMin-like robot's joints; "
                "this robot's joints differ"
            )
        if any(len(p) != 5 for p in raw):
            raise ArmweightError(f"{where}: a J pose has five anatomical angles [deg]")
        reading = DEFAULT_POSE_READING if reading is None else reading
        q = [tuple(float(v) for v in anatomical_to_joints(p, reading=reading)) for p in raw]
    items = [_Item(q=p, number=spec["number_from"] + k) for k, p in enumerate(q)]
    if "select" in spec:
        by_number = {item.number: item for item in items}
        missing = [n for n in spec["select"] if n not in by_number]
        if missing:
            raise ArmweightError(
                f"{where}.select: no pose numbered {missing[0]} (they are "
                f"{items[0].number}..{items[-1].number})"
            )
        items = [by_number[n] for n in spec["select"]]
    if "count" in spec and source != "linspace_deg":
        n = _count(spec["count"], values)
        if n > len(items):
            key = spec["count"] if isinstance(spec["count"], str) else "poses.count"
            raise ArmweightError(f"{key}={n}: protocol {protocol.name} has {len(items)} poses")
        items = items[:n]
    if not items:
        raise ArmweightError(f"{where}: none to hold (a count of 0?)")
    if spec["order"] == "shuffled":
        # The order simulate_efficacy (armweight.sim.arm_protocols) draws first from this rng.
        order = np.random.default_rng([_count(spec["seed"], values), 11]).permutation(len(items))
        items = [items[int(k)] for k in order]
    return items


def _excitation(protocol, values, robot, n, rate_hz) -> np.ndarray:
    """The excitation's ``(q_ref, dq_ref)`` rows: simulate_robot_excitation's trajectory
    (:func:`armweight.sim.protocols.excitation_trajectory`) with the protocol's numbers."""
    from armweight.sim.protocols import excitation_trajectory

    spec = protocol.excitation
    q_range = getattr(robot, "q_range_rad", None)
    if q_range is None:
        raise ArmweightError(f"protocol {protocol.name} needs a robot with q_range_rad")
    lo, hi = q_range
    if not (hi - lo) / 2 - spec["margin_rad"] > 0:
        raise ArmweightError(
            f"protocol {protocol.name}: excitation.margin_rad leaves no room in the robot's range"
        )
    rng = np.random.default_rng([_count(spec["seed"], values), 4])
    q_ref, dq_ref = excitation_trajectory(
        q_range, np.arange(n) * (1.0 / rate_hz), rng=rng, periods_s=spec["periods_s"],
        margin_rad=spec["margin_rad"], ramp_s=spec["ramp_s"],
    )  # fmt: skip
    return np.column_stack([q_ref, dq_ref])


def _places(protocol, values, joints, robot, reading) -> dict:
    """The items steps can be about: the poses, the targets, the excitation's start."""
    places = {}
    if protocol.poses is not None:
        places["poses"] = _pose_items(protocol, values, joints, robot, reading)
    for name, spec in (protocol.targets or {}).items():
        angles = spec["angles_deg"]
        if len(angles) != joints:
            raise ArmweightError(
                f"protocol {protocol.name}: target {name} needs {joints} joint angles [deg]"
            )
        q = tuple(float(np.deg2rad(v)) for v in angles)
        places[name] = _Item(q=q, led=spec["led"], angle=q[0] if joints == 1 else math.nan)
    if protocol.excitation is not None:
        lo, hi = robot.q_range_rad
        places["excitation-start"] = _Item(q=((lo + hi) / 2,))
    return places


def _periods(protocol, step, value, rate_hz) -> int:
    n = round(value * rate_hz)
    if n < 1:
        named = f" ({step.duration})" if isinstance(step.duration, str) else ""
        raise ArmweightError(
            f"protocol {protocol.name}: step {step.phase!r} lasts {value:g} s{named}, less than "
            f"one period at {rate_hz:g} Hz"
        )
    return n


def _walk(protocol, values, places, rate_hz, robot) -> list:
    segments = []
    state = {"last_q": None}

    def emit(step, item, index):
        value = values[step.duration] if isinstance(step.duration, str) else step.duration
        n = _periods(protocol, step, float(value), rate_hz)
        q_from = q_to = table = None
        if step.reference in ("hold", "move"):
            q_to = item.q
        if step.reference == "move" and step.move_from == "previous":
            q_from = state["last_q"]
            if q_from is None:
                raise ArmweightError(
                    f"protocol {protocol.name}: step {step.phase!r} moves from the previous "
                    'pose, but no step went anywhere before it (from = "device"?)'
                )
        if step.reference == "table":
            table = _excitation(protocol, values, robot, n, rate_hz)
            state["last_q"] = (float(table[-1, 0]),)
        if q_to is not None:
            state["last_q"] = q_to
        labels = {}
        for key in ("pose", "movement"):
            label = getattr(step, key)
            labels[key] = {"number": item.number if item else -1, "index": index}.get(label, label)
        hand_over = values[step.hand_over] if isinstance(step.hand_over, str) else step.hand_over
        if not (math.isfinite(hand_over) and hand_over >= 0):
            raise ArmweightError(
                f"protocol {protocol.name}: step {step.phase!r} hands over in {hand_over:g} s "
                f"({step.hand_over}); a hand-over lasts 0 s or more"
            )
        segments.append(Segment(
            controller=step.controller,
            duration_s=n / rate_hz,
            reference=step.reference,
            q_from=q_from,
            q_to=q_to,
            table=table,
            cue=CUES[step.cue] + (item.led if step.cue == "target" else 0),
            pose=int(labels["pose"]),
            movement=int(labels["movement"]),
            target=item.angle if step.target else math.nan,
            phase=step.phase,
            hand_over_s=float(hand_over),
            check=resolve_check(step.check, values),
        ))  # fmt: skip

    for step in protocol.steps:
        if isinstance(step, Step):
            item = places["poses"][0] if step.at == "first-pose" else places.get(step.at)
            emit(step, item, -1)
            continue
        if step.over == "poses":
            items = places["poses"]
        elif step.sequence is not None:
            items = [places[name] for name in step.sequence]
        else:
            n = _count(step.count, values)
            items = [places[step.cycle[k % len(step.cycle)]] for k in range(n)]
        for index, item in enumerate(items):
            for sub in step.do:
                if not (sub.skip_first and index == 0):
                    emit(sub, item, index)
    return segments


# -- The table of shipped protocols ------------------------------------------------------------


def list_protocols() -> pd.DataFrame:
    """The shipped protocols, one row each.

    Returns
    -------
    pandas.DataFrame
        ``name``, ``device``, ``produces`` (the sidecar's protocol), ``duration_s`` (the
        compiled schedule at the defaults, approach included, at 1 kHz on the default robot)
        and ``description`` (one line, with the source in the papers).

    Examples
    --------
    >>> table = list_protocols()
    >>> table.loc[table["name"] == "v-calibration", "duration_s"].item()
    141.0
    """
    rows = []
    arm = None  # the shipped arm robot, built once
    for name in shipped_protocols():
        protocol = load_protocol(name)
        robot = None
        if protocol.device == "arm":
            from armweight.arm.robot import ArmRobot

            robot = arm = arm or ArmRobot()
        joints = 1 if robot is None else robot.nq
        segments = compile_protocol(protocol, joints=joints, rate_hz=1000.0, robot=robot)
        rows.append({
            "name": protocol.name,
            "device": protocol.device,
            "produces": protocol.produces,
            "duration_s": round(sum(s.duration_s for s in segments), 3),
            "description": protocol.description,
        })  # fmt: skip
    return pd.DataFrame(rows, columns=["name", "device", "produces", "duration_s", "description"])
