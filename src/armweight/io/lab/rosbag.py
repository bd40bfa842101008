"""ROS 2 bags (a bag folder with ``metadata.yaml``, or one ``.mcap`` or ``.db3`` file), read
with ``rosbags``.

Each topic is a stream; its channels are the numeric fields of its messages, by their path
(``header``, text and lists of messages left out), with the units of the common ones:

===================================  ===================================================
message type                         channels (unit)
===================================  ===================================================
``sensor_msgs/msg/JointState``       ``position[i]`` (rad), ``velocity[i]`` (rad/s),
                                     ``effort[i]`` (N·m); ``position[<joint name>]`` too
``geometry_msgs/msg/WrenchStamped``  ``force.x``, ``force.y``, ``force.z`` (N),
 and ``Wrench``                      ``torque.x``, ``torque.y``, ``torque.z`` (N·m)
``std_msgs/msg/*MultiArray``         ``data[i]`` (no unit; the layout is left out)
``std_msgs/msg/Float64`` and other   ``data`` (no unit)
 numeric ``std_msgs``
any other type                       each numeric field: ``angular_velocity.x`` (rad/s),
                                     ``temperature``, ``orientation_covariance[4]``...
===================================  ===================================================

so a channel is named ``<topic>.<field>``: ``/joint_states.position[3]``. The length of an
array field is its first message's. Times are ``unix``
seconds: the message's ``header.stamp`` where it has one, else the time the bag logged it.
Rates are estimated (messages over the bag's duration). Bags whose messages carry no type
definitions are read with the ROS 2 Humble types.

Memory: messages are read one at a time; only the fields asked for are kept, 8 bytes per
sample per channel (plus one time stamp per message).
"""

from array import array
from pathlib import Path

import numpy as np

from armweight.errors import ArmweightError
from armweight.io.lab.channels import Channel, Samples

__all__ = ["list_rosbag", "read_rosbag"]

_JOINT = "sensor_msgs/msg/JointState"
# Units of the fields of common messages, by the field's first name (after ``wrench.``).
_FIELD_UNITS = {"force": "N", "torque": "N·m", "angular_velocity": "rad/s"}
_JOINT_UNITS = {"position": "rad", "velocity": "rad/s", "effort": "N·m"}


def _reader(path: Path):
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    try:
        reader = AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE))
        reader.open()
    except Exception as exc:  # rosbags' reader errors share no public base
        text = " ".join(str(exc).split())[:80]
        raise ArmweightError(f"{path.name}: cannot be read as a ROS 2 bag ({text})") from None
    return reader


def _walk(value, path=()):
    """The paths (attribute names and indices) of a message's numeric fields, ``header``,
    strings and lists of messages left out."""
    if isinstance(value, bool | int | float | np.number):
        yield path
    elif isinstance(value, np.ndarray):
        if value.dtype.kind in "biuf":
            for i in range(value.size):
                yield (*path, i)
    elif hasattr(value, "__dataclass_fields__"):
        for name in value.__dataclass_fields__:
            if name != "header" and not (name == "layout" and path == ()):
                yield from _walk(getattr(value, name), (*path, name))


def _label(path) -> str:
    text = ""
    for step in path:
        text += f"[{step}]" if isinstance(step, int) else (f".{step}" if text else step)
    return text


def _fields(msgtype, message):
    """[(label, unit, alias or None, path)] of a message's numeric fields."""
    if msgtype == _JOINT:
        names = list(message.name)
        out = []
        for field, unit in _JOINT_UNITS.items():
            for i in range(len(getattr(message, field))):
                alias = f"{field}[{names[i]}]" if i < len(names) and names[i] else None
                out.append((f"{field}[{i}]", unit, alias, (field, i)))
        return out
    out = []
    for path in _walk(message):
        # WrenchStamped: its wrench's fields by their own names, as an unstamped Wrench's
        shown = path[1:] if msgtype == "geometry_msgs/msg/WrenchStamped" else path
        unit = _FIELD_UNITS.get(str(shown[0]), "")
        out.append((_label(shown), unit, None, path))
    return out


def _value(message, path, names_index):
    """The value at ``path``; a JointState's ``(field, joint name)`` looked up by name."""
    if len(path) == 2 and isinstance(path[1], str) and names_index:
        values = getattr(message, path[0])
        index = names_index.get(path[1], -1)
        return float(values[index]) if 0 <= index < len(values) else np.nan
    value = message
    for step in path:
        if isinstance(step, int):
            if step >= len(value):
                return np.nan
            value = value[step]
        else:
            value = getattr(value, step)
    return float(value)


def _stamp_ns(message, log_ns) -> int:
    header = getattr(message, "header", None)
    if header is not None:
        return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec
    return log_ns


def _layout(reader, path: Path):
    """{channel name: (Channel, connection, key)} from the first message of each topic."""
    duration = max((reader.end_time - reader.start_time) * 1e-9, 1e-9)
    out = {}
    for connection in reader.connections:
        first = next(reader.messages(connections=[connection]), None)
        if first is None:
            continue
        message = reader.deserialize(first[2], connection.msgtype)
        count = connection.msgcount
        rate = (count - 1) / duration if count > 1 else None
        for label, unit, alias, key in _fields(connection.msgtype, message):
            topic = connection.topic
            aliases = (f"{topic}.{alias}",) if alias else ()
            channel = Channel(f"{topic}.{label}", label, topic, rate, unit, count, "unix", aliases)
            out[channel.name] = (channel, connection, key, alias)
    return out


def list_rosbag(path) -> list[Channel]:
    """The numeric channels of a ROS 2 bag.

    Parameters
    ----------
    path : str or os.PathLike
        The bag folder, or its ``.mcap`` or ``.db3`` file.

    Returns
    -------
    list of Channel
        One per numeric field of each supported topic, on the ``unix`` clock.
    """
    path = Path(path)
    reader = _reader(path)
    try:
        return [entry[0] for entry in _layout(reader, path).values()]
    finally:
        reader.close()


def read_rosbag(path, channels) -> list[Samples]:
    """The samples of some channels of a ROS 2 bag, reading its messages one at a time.

    Parameters
    ----------
    path : str or os.PathLike
        The bag folder, or its ``.mcap`` or ``.db3`` file.
    channels : sequence of Channel
        Channels of :func:`list_rosbag`.

    Returns
    -------
    list of Samples
        Times [s] after a whole unix second (``epoch_s``): the header stamps, else the log
        times; values in the field's unit.
    """
    path = Path(path)
    reader = _reader(path)
    try:
        layout = _layout(reader, path)
        wanted = [layout[c.name] for c in channels]
        connections = {id(w[1]): w[1] for w in wanted}
        # typed arrays: 8 bytes per stamp and per value while the messages stream by
        times = {key: array("q") for key in connections}
        values = {k: array("d") for k in range(len(wanted))}
        by_connection = {}
        for k, (_, connection, key, alias) in enumerate(wanted):
            # A JointState channel is read by joint name when the joint has one (the order of
            # the names may change between messages), else by index.
            if alias is not None:
                key = (key[0], alias[alias.index("[") + 1 : -1])
            by_connection.setdefault(id(connection), []).append((k, key))
        for connection, log_ns, raw in reader.messages(connections=list(connections.values())):
            message = reader.deserialize(raw, connection.msgtype)
            joint = connection.msgtype == _JOINT
            index = {n: i for i, n in enumerate(message.name)} if joint else {}
            times[id(connection)].append(_stamp_ns(message, log_ns))
            for k, key in by_connection[id(connection)]:
                values[k].append(_value(message, key, index))
        # Integer nanoseconds after a whole-second epoch: exact, then float64 seconds.
        epoch = min((t[0] for t in times.values() if len(t)), default=0) // 1_000_000_000
        out = []
        for k, (channel, connection, *_) in enumerate(wanted):
            stamps = np.frombuffer(times[id(connection)], dtype=np.int64) - epoch * 1_000_000_000
            out.append(
                Samples(
                    stamps * 1e-9,
                    np.frombuffer(values[k], dtype=float).copy(),
                    channel,
                    float(epoch),
                )
            )
        return out
    finally:
        reader.close()
