"""ROS 2 bags written with rosbags' writer (the reference writer in Python), for the tests.

:func:`write_robot_bag` writes what a robot's controller logs: ``/joint_states``
(``sensor_msgs/msg/JointState``), ``/wrench`` (``geometry_msgs/msg/WrenchStamped``), and
optionally ``/sync`` (``std_msgs/msg/Float64``, the sync pulse it sends) and ``/extra``
(``std_msgs/msg/Float64MultiArray``), each message stamped with its sample time.
"""

import numpy as np


def write_robot_bag(
    path, t, *, q, force_z, sync=None, extra=None, storage="sqlite3", log_delay_s=0.0004
):
    """Write a ROS 2 bag (a folder) with one message per sample on each topic.

    Parameters
    ----------
    path : path-like
        The bag folder to create.
    t : numpy.ndarray
        Unix sample times [s]: the header stamps; the bag's log time is ``t + log_delay_s``.
    q, force_z : numpy.ndarray
        The elbow joint's position [rad] (joint ``elbow``, second of ``shoulder, elbow``) and
        the wrench's force z [N].
    sync, extra : numpy.ndarray, optional
        The ``/sync`` pulse and the two columns of ``/extra``.
    storage : {"sqlite3", "mcap"}
        The storage plug-in.
    """
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    types = store.types
    Time, Header = types["builtin_interfaces/msg/Time"], types["std_msgs/msg/Header"]
    JointState = types["sensor_msgs/msg/JointState"]
    Wrench, WrenchStamped = (
        types["geometry_msgs/msg/Wrench"],
        types["geometry_msgs/msg/WrenchStamped"],
    )
    Vector3, Float64 = types["geometry_msgs/msg/Vector3"], types["std_msgs/msg/Float64"]
    Array, Layout = types["std_msgs/msg/Float64MultiArray"], types["std_msgs/msg/MultiArrayLayout"]
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    with Writer(path, version=9, storage_plugin=plugin) as writer:
        joints = writer.add_connection("/joint_states", JointState.__msgtype__, typestore=store)
        wrench = writer.add_connection("/wrench", WrenchStamped.__msgtype__, typestore=store)
        pulse = sync is not None and writer.add_connection(
            "/sync", Float64.__msgtype__, typestore=store
        )
        more = extra is not None and writer.add_connection(
            "/extra", Array.__msgtype__, typestore=store
        )
        for i, stamp in enumerate(t):
            sec = int(np.floor(stamp))
            header = Header(stamp=Time(sec=sec, nanosec=round((stamp - sec) * 1e9)), frame_id="")
            log = round((stamp + log_delay_s) * 1e9)
            state = JointState(
                header=header,
                name=["shoulder", "elbow"],
                position=np.array([0.1, q[i]]),
                velocity=np.array([0.0, 0.0]),
                effort=np.array([0.0, 0.0]),
            )
            writer.write(joints, log, store.serialize_cdr(state, JointState.__msgtype__))
            zero = Vector3(x=0.0, y=0.0, z=0.0)
            w = WrenchStamped(
                header=header, wrench=Wrench(force=Vector3(x=0.0, y=0.0, z=force_z[i]), torque=zero)
            )
            writer.write(wrench, log, store.serialize_cdr(w, WrenchStamped.__msgtype__))
            if pulse:
                message = Float64(data=float(sync[i]))
                writer.write(pulse, log, store.serialize_cdr(message, Float64.__msgtype__))
            if more:
                message = Array(layout=Layout(dim=[], data_offset=0), data=np.array(extra[i]))
                writer.write(more, log, store.serialize_cdr(message, Array.__msgtype__))
