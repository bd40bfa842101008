"""ROS 2 bags (a bag folder with ``metadata.yaml``, or one ``.mcap`` or ``.db3`` file), read
with ``rosbags``.

Each topic is a stream; its channels are the numeric fields of its messages:

===================================  ===================================================
message type                         channels (unit)
===================================  ===================================================
``sensor_msgs/msg/JointState``       ``position[i]`` (rad), ``velocity[i]`` (rad/s),
                                     ``effort[i]`` (N·m); ``position[<joint name>]`` too
``geometry_msgs/msg/WrenchStamped``  ``force.x``, ``force.y``, ``force.z`` (N),
 and ``Wrench``                      ``torque.x``, ``torque.y``, ``torque.z`` (N·m)
``std_msgs/msg/*MultiArray``         ``data[i]`` (no unit)
``std_msgs/msg/Float64`` and other   ``data`` (no unit)
 numeric ``std_msgs``
===================================  ===================================================

so a channel is named ``<topic>.<field>``: ``/joint_states.position[3]``. Times are ``unix``
seconds: the message's ``header.stamp`` where it has one, else the time the bag logged it.
Rates are estimated (messages over the bag's duration). Bags whose messages carry no type
definitions are read with the ROS 2 Humble types.

Memory: messages are read one at a time; only the fields asked for are kept, 8 bytes per
sample per channel (plus one time stamp per message).
"""

from pathlib import Path

import numpy as np

from armweight.errors import ArmweightError
from armweight.io.lab.channels import Channel, Samples

__all__ = ["list_rosbag", "read_rosbag"]

_JOINT = "sensor_msgs/msg/JointState"
_WRENCH = ("geometry_msgs/msg/WrenchStamped", "geometry_msgs/msg/Wrench")
# The numeric std_msgs types: a scalar ``data`` field, or an array one for the MultiArrays.
_NUMBERS = (
    "Float64",
    "Float32",
    "Int8",
    "Int16",
    "Int32",
    "Int64",
    "UInt8",
    "UInt16",
    "UInt32",
    "UInt64",
)
_SCALARS = {f"std_msgs/msg/{t}" for t in (*_NUMBERS, "Bool")}
_ARRAYS = {f"std_msgs/msg/{t}MultiArray" for t in _NUMBERS}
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


def _fields(msgtype, message):
    """[(label, unit, alias or None, getter)] of a message's numeric fields."""
    if msgtype == _JOINT:
        names = list(message.name)
        out = []
        for field, unit in _JOINT_UNITS.items():
            for i in range(len(getattr(message, field))):
                alias = f"{field}[{names[i]}]" if i < len(names) and names[i] else None
                out.append((f"{field}[{i}]", unit, alias, (field, i)))
        return out
    if msgtype in _WRENCH:
        return [
            (f"{part}.{axis}", "N" if part == "force" else "N·m", None, (part, axis))
            for part in ("force", "torque")
            for axis in "xyz"
        ]
    if msgtype in _ARRAYS:
        return [(f"data[{i}]", "", None, ("data", i)) for i in range(len(message.data))]
    if msgtype in _SCALARS:
        return [("data", "", None, ("data", None))]
    return []


def _value(msgtype, message, key, names_index):
    field, index = key
    if msgtype in _WRENCH:
        wrench = message.wrench if hasattr(message, "wrench") else message
        return float(getattr(getattr(wrench, field), index))
    values = getattr(message, field)
    if index is None:
        return float(values)
    if isinstance(index, str):
        index = names_index.get(index, -1)
        return float(values[index]) if 0 <= index < len(values) else np.nan
    return float(values[index]) if index < len(values) else np.nan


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
        if connection.msgtype not in (_JOINT, *_WRENCH, *_SCALARS, *_ARRAYS):
            continue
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
        times = {key: [] for key in connections}
        values = {k: [] for k in range(len(wanted))}
        by_connection = {}
        for k, (_, connection, key, alias) in enumerate(wanted):
            # A JointState channel is read by joint name when the joint has one (the order of
            # the names may change between messages), else by index.
            if alias is not None:
                key = (key[0], alias[alias.index("[") + 1 : -1])
            by_connection.setdefault(id(connection), []).append((k, key))
        for connection, log_ns, raw in reader.messages(connections=list(connections.values())):
            message = reader.deserialize(raw, connection.msgtype)
            index = {n: i for i, n in enumerate(getattr(message, "name", ()))}
            times[id(connection)].append(_stamp_ns(message, log_ns))
            for k, key in by_connection[id(connection)]:
                values[k].append(_value(connection.msgtype, message, key, index))
        # Integer nanoseconds after a whole-second epoch: exact, then float64 seconds.
        epoch = min((t[0] for t in times.values() if t), default=0) // 1_000_000_000
        out = []
        for k, (channel, connection, *_) in enumerate(wanted):
            stamps = np.asarray(times[id(connection)], dtype=np.int64) - epoch * 1_000_000_000
            out.append(
                Samples(stamps * 1e-9, np.asarray(values[k], dtype=float), channel, float(epoch))
            )
        return out
    finally:
        reader.close()
