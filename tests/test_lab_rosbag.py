"""`armweight convert` on ROS 2 bags (SQLite and MCAP), written with rosbags' writer.

The MCAP bag is read a second time with the ``mcap`` package, which armweight's reader does
not use, and its CDR payloads are decoded here by hand (the encapsulation header, then the
fields with their alignment): the header stamps, the force values and the message counts must
be those of the conversion.
"""

import json
import struct

import numpy as np
import pandas as pd
import pytest
from ros_bags import write_robot_bag

from armweight.cli import main

BASE = 1_700_000_000.0
N = 1500


def _signals():
    t = BASE + np.arange(N) / 1000.0
    tau = t - BASE
    return t, 0.4 * np.sin(2 * tau), 15 + np.cos(3 * tau), np.c_[tau, -tau]


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_joint_state_wrench_and_arrays(tmp_path, storage):
    t, q, fz, extra = _signals()
    bag = tmp_path / "robot"
    write_robot_bag(bag, t, q=q, force_z=fz, extra=extra, storage=storage)
    out = tmp_path / "block.parquet"
    argv = [
        "convert",
        str(bag),
        "--map",
        "/joint_states.position[elbow]=q",
        "--map",
        "/wrench.force.z=F",
        "--out",
        str(out),
    ]
    assert main(argv) == 0
    got = pd.read_parquet(out)
    side = json.loads(out.with_suffix(".json").read_text())
    assert len(got) == N
    np.testing.assert_array_equal(got["q"], q)
    np.testing.assert_array_equal(got["F"], fz)
    # times are the header stamps (ns resolution), not the bag's log times (0.4 ms later)
    t0 = side["convert"]["alignment"]["t0_reference_s"]
    assert t0 == pytest.approx(BASE, abs=1e-6)
    np.testing.assert_allclose(got["t"], t - BASE, atol=1e-6)
    assert side["sample_rate_hz"] == pytest.approx(1000.0, rel=1e-6)
    assert side["convert"]["alignment"]["clock"] == "unix"
    # a message without a header is timed by the bag's log time: 0.4 ms after the stamps
    out = tmp_path / "extra.parquet"
    assert main(["convert", str(bag), "--map", "/extra.data[1]=minus_t", "--out", str(out)]) == 0
    got = pd.read_parquet(out)
    np.testing.assert_array_equal(got["minus_t"], extra[:, 1])
    side = json.loads(out.with_suffix(".json").read_text())
    assert side["convert"]["alignment"]["t0_reference_s"] == pytest.approx(BASE + 4e-4, abs=1e-6)


def test_joint_by_index_is_the_same_joint(tmp_path):
    t, q, fz, _ = _signals()
    bag = tmp_path / "robot"
    write_robot_bag(bag, t, q=q, force_z=fz)
    out = tmp_path / "a.csv"
    assert (
        main(["convert", str(bag), "--map", "/joint_states.position[1]=q", "--out", str(out)]) == 0
    )
    np.testing.assert_array_equal(pd.read_csv(out)["q"], q)


def _wrench_from_cdr(raw: bytes):
    """(stamp [s], force z [N]) of a CDR-encoded geometry_msgs/msg/WrenchStamped."""
    assert raw[:2] == b"\x00\x01"  # CDR, little-endian
    body = raw[4:]
    sec, nanosec, length = struct.unpack_from("<iII", body, 0)
    at = 12 + length
    at += -at % 8  # doubles are 8-aligned from the start of the body
    force = struct.unpack_from("<3d", body, at)
    return sec + nanosec * 1e-9, force[2]


def test_mcap_bag_against_the_mcap_reader(tmp_path):
    from mcap.reader import make_reader

    t, q, fz, _ = _signals()
    bag = tmp_path / "robot"
    write_robot_bag(bag, t, q=q, force_z=fz, storage="mcap")
    out = tmp_path / "f.parquet"
    assert main(["convert", str(bag), "--map", "/wrench.force.z=F", "--out", str(out)]) == 0
    got = pd.read_parquet(out)
    t0 = json.loads(out.with_suffix(".json").read_text())["convert"]["alignment"]["t0_reference_s"]
    stamps, forces, counts = [], [], {}
    with open(next(bag.glob("*.mcap")), "rb") as handle:
        for _, channel, message in make_reader(handle).iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if channel.topic == "/wrench":
                stamp, force = _wrench_from_cdr(message.data)
                stamps.append(stamp)
                forces.append(force)
    assert counts == {"/joint_states": N, "/wrench": N}
    np.testing.assert_array_equal(got["F"], forces)
    np.testing.assert_allclose(got["t"] + t0, stamps, atol=1e-6)


def test_any_message_type_gives_its_numeric_fields(tmp_path):
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    types = store.types
    Imu, Header, Time = (
        types[t]
        for t in ("sensor_msgs/msg/Imu", "std_msgs/msg/Header", "builtin_interfaces/msg/Time")
    )
    Quaternion, Vector3 = types["geometry_msgs/msg/Quaternion"], types["geometry_msgs/msg/Vector3"]
    bag = tmp_path / "imu"
    rate = np.arange(200) * 0.01
    with Writer(bag, version=9) as writer:
        imu = writer.add_connection("/imu", Imu.__msgtype__, typestore=store)
        for i in range(200):
            stamp = Time(sec=1_700_000_000 + i // 100, nanosec=(i % 100) * 10_000_000)
            message = Imu(
                header=Header(stamp=stamp, frame_id="arm"),
                orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0),
                orientation_covariance=np.full(9, float(i)),
                angular_velocity=Vector3(x=0.0, y=0.0, z=rate[i]),
                angular_velocity_covariance=np.zeros(9),
                linear_acceleration=Vector3(x=0.0, y=0.0, z=9.81),
                linear_acceleration_covariance=np.zeros(9),
            )
            writer.write(
                imu,
                1_700_000_000_000_000_000 + i * 10_000_000,
                store.serialize_cdr(message, Imu.__msgtype__),
            )
    out = tmp_path / "imu.parquet"
    assert (
        main(
            [
                "convert",
                str(bag),
                "--map",
                "/imu.angular_velocity.z=dq",
                "--map",
                "/imu.orientation_covariance[4]=c4",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    got = pd.read_parquet(out)
    np.testing.assert_array_equal(got["dq"], rate)
    np.testing.assert_array_equal(got["c4"], np.arange(200.0))
    np.testing.assert_allclose(got["t"], np.arange(200) * 0.01, atol=1e-9)
    units = {
        m["destination"]: m["unit_source"]
        for m in json.loads(out.with_suffix(".json").read_text())["convert"]["mapping"]
    }
    assert units == {"dq": "rad/s", "c4": ""}
