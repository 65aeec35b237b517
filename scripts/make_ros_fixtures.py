#!/usr/bin/env python3
"""Writes the ROS bag fixtures of crates/formats/roboqc_rosbag/tests/fixtures/.

Every bag is written by the ecosystem's own writers, never by roboqc:
- rosbag2 folders (MCAP and SQLite storage) and ROS 1 bags by `rosbags` (its rosbag2 and
  rosbag1 writers and its CDR / ROS 1 serialisers);
- bare MCAP files by `mcap` + `mcap-ros2-support` (Foxglove's writer and CDR serialiser).
Defects are then made the way they happen: a file cut short (a crashed recorder), a byte
flipped inside a chunk (a bad copy), messages not published (a dropped-message gap), a
`message_definitions` table that an older rosbag2 (Humble) never wrote.

Run with the project venv:
    /root/.cache/roboqc-venv/bin/pip install rosbags mcap mcap-ros2-support
    /root/.cache/roboqc-venv/bin/python scripts/make_ros_fixtures.py [OUT_DIR]
`--pixels [OUT_DIR]` writes only the pixel fixtures (`pixels/`: camera frames the pixel checks
decode from bag messages; JPEGs by Pillow); `--kinds [OUT_DIR]` only `panda.mcap` and `control.bag` (column kinds). The bench (`cargo bench -p roboqc_rosbag`) uses `--bench SIZE_MB OUT.mcap [--joints-only]` to
write one large bag.
"""
import io
import shutil
import sqlite3
import struct
import sys
import zlib
from pathlib import Path

import numpy as np
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin, Writer as Writer2
from rosbags.typesys import Stores, get_typestore

T0 = 1_700_000_000_000_000_000  # log time of the first message, ns since the epoch
JOINTS = ["shoulder", "elbow", "wrist"]


def png(width, height):
    """A real PNG (8-bit RGB) of a small gradient."""
    rows = b"".join(b"\0" + bytes((x * 40 + y * 20) % 256 for x in range(width) for _ in range(3)) for y in range(height))
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(rows)) + chunk(b"IEND", b""))


class Ros2Messages:
    """Builds ROS 2 (Humble) messages with the rosbags type store."""

    def __init__(self):
        self.ts = get_typestore(Stores.ROS2_HUMBLE)
        self.t = self.ts.types

    def stamp(self, nanos):
        return self.t["builtin_interfaces/msg/Time"](sec=nanos // 10**9, nanosec=nanos % 10**9)

    def header(self, nanos, frame="base_link"):
        return self.t["std_msgs/msg/Header"](stamp=self.stamp(nanos), frame_id=frame)

    def vec(self, x, y, z):
        return self.t["geometry_msgs/msg/Vector3"](x=x, y=y, z=z)

    def quat(self):
        return self.t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)

    def joint_state(self, nanos, i):
        return self.t["sensor_msgs/msg/JointState"](
            header=self.header(nanos), name=JOINTS,
            position=np.array([0.1 * i, -0.05 * i, 0.5], dtype=np.float64),
            velocity=np.array([0.1, -0.05, 0.0], dtype=np.float64),
            effort=np.array([], dtype=np.float64))

    def image(self, nanos, i):
        data = np.full(4 * 3 * 3, i % 256, dtype=np.uint8)
        return self.t["sensor_msgs/msg/Image"](header=self.header(nanos, "camera"), height=3, width=4,
                                                 encoding="rgb8", is_bigendian=0, step=12, data=data)

    def compressed(self, nanos):
        return self.t["sensor_msgs/msg/CompressedImage"](header=self.header(nanos, "camera"), format="png",
                                                           data=np.frombuffer(png(4, 3), dtype=np.uint8))

    def camera_info(self, nanos):
        roi = self.t["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
        return self.t["sensor_msgs/msg/CameraInfo"](
            header=self.header(nanos, "camera"), height=3, width=4, distortion_model="plumb_bob",
            d=np.zeros(5), k=np.array([2.0, 0, 2, 0, 2.0, 1.5, 0, 0, 1]), r=np.eye(3).ravel(),
            p=np.zeros(12), binning_x=0, binning_y=0, roi=roi)

    def twist(self, i):
        return self.t["geometry_msgs/msg/Twist"](linear=self.vec(0.1 * i, 0.0, 0.0), angular=self.vec(0.0, 0.0, 0.2))

    def pose(self, nanos, i):
        pose = self.t["geometry_msgs/msg/Pose"](position=self.t["geometry_msgs/msg/Point"](x=0.3 + 0.001 * i, y=0.0, z=0.2),
                                                orientation=self.quat())
        return self.t["geometry_msgs/msg/PoseStamped"](header=self.header(nanos), pose=pose)

    def wrench(self, nanos, i):
        wrench = self.t["geometry_msgs/msg/Wrench"](force=self.vec(0.0, 0.0, -9.81 + 0.01 * i), torque=self.vec(0.0, 0.0, 0.0))
        return self.t["geometry_msgs/msg/WrenchStamped"](header=self.header(nanos, "ft_sensor"), wrench=wrench)

    def imu(self, nanos):
        return self.t["sensor_msgs/msg/Imu"](header=self.header(nanos, "imu"), orientation=self.quat(),
                                             orientation_covariance=np.zeros(9), angular_velocity=self.vec(0.0, 0.0, 0.01),
                                             angular_velocity_covariance=np.zeros(9), linear_acceleration=self.vec(0.0, 0.0, 9.81),
                                             linear_acceleration_covariance=np.zeros(9))

    def tf(self, nanos, i):
        transform = self.t["geometry_msgs/msg/Transform"](translation=self.vec(0.4, 0.0, 0.3 + 0.001 * i), rotation=self.quat())
        stamped = self.t["geometry_msgs/msg/TransformStamped"](header=self.header(nanos, "base_link"), child_frame_id="tool0", transform=transform)
        return self.t["tf2_msgs/msg/TFMessage"](transforms=[stamped])

    def trajectory(self, nanos, i):
        point = self.t["trajectory_msgs/msg/JointTrajectoryPoint"](
            positions=np.array([0.1 * i + 0.01, -0.05 * i, 0.5]), velocities=np.array([], dtype=np.float64),
            accelerations=np.array([], dtype=np.float64), effort=np.array([], dtype=np.float64),
            time_from_start=self.t["builtin_interfaces/msg/Duration"](sec=0, nanosec=100_000_000))
        return self.t["trajectory_msgs/msg/JointTrajectory"](header=self.header(nanos), joint_names=JOINTS, points=[point])

    def gripper(self, i):
        return self.t["std_msgs/msg/Float64"](data=0.04 if i < 10 else 0.0)

    def temperature(self, nanos):
        return self.t["sensor_msgs/msg/Temperature"](header=self.header(nanos, "motor"), temperature=35.0, variance=0.0)


CORE = ("/joint_states", "/camera/image_raw", "/cmd_vel")


def robot_messages(m, seconds=0.6, drop=range(15, 20), topics=None):
    """(topic, type, log time, message) of a 0.6 s teleop recording: joint states at 50 Hz with
    messages 15–19 not published (a 120 ms gap), camera at 10 Hz, commands at 25 Hz."""
    out = []
    for i in range(int(50 * seconds)):
        log = T0 + i * 20_000_000
        if i not in drop:
            out.append(("/joint_states", "sensor_msgs/msg/JointState", log, m.joint_state(log - 2_000_000, i)))
        out.append(("/wrench", "geometry_msgs/msg/WrenchStamped", log + 1_000, m.wrench(log - 1_000_000, i)))
        if i % 5 == 0:
            out.append(("/camera/image_raw", "sensor_msgs/msg/Image", log + 3_000_000, m.image(log - 30_000_000, i)))
            out.append(("/camera/image_raw/compressed", "sensor_msgs/msg/CompressedImage", log + 4_000_000, m.compressed(log - 30_000_000)))
            out.append(("/imu", "sensor_msgs/msg/Imu", log + 5_000, m.imu(log)))
            out.append(("/tf", "tf2_msgs/msg/TFMessage", log + 6_000, m.tf(log, i)))
            out.append(("/ee_pose", "geometry_msgs/msg/PoseStamped", log + 7_000, m.pose(log, i)))
            out.append(("/motor/temperature", "sensor_msgs/msg/Temperature", log + 8_000, m.temperature(log)))
        if i % 2 == 0:
            out.append(("/cmd_vel", "geometry_msgs/msg/Twist", log + 9_000, m.twist(i)))
            out.append(("/arm_controller/joint_trajectory", "trajectory_msgs/msg/JointTrajectory", log + 10_000, m.trajectory(log, i)))
            out.append(("/gripper/command", "std_msgs/msg/Float64", log + 11_000, m.gripper(i)))
        if i == 0:
            out.append(("/camera/camera_info", "sensor_msgs/msg/CameraInfo", log + 12_000, m.camera_info(log)))
    out.sort(key=lambda item: item[2])
    return [item for item in out if topics is None or item[0] in topics]


def write_rosbag2(path, messages, m, storage, custom=None, compress_messages=False):
    from rosbags.rosbag2 import CompressionFormat, CompressionMode
    shutil.rmtree(path, ignore_errors=True)
    writer = Writer2(path, version=9, storage_plugin=storage)
    if compress_messages:
        writer.set_compression(CompressionMode.MESSAGE, CompressionFormat.ZSTD)
    with writer:
        for key, value in (custom or {}).items():
            writer.set_custom_data(key, value)
        connections = {}
        for topic, msgtype, log, msg in messages:
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, msgtype, typestore=m.ts)
            writer.write(connections[topic], log, m.ts.serialize_cdr(msg, msgtype))


def write_bare_mcap(path, messages, m, compression, chunk_size=1024):
    """A bare ros2-profile MCAP from Foxglove's writer (schemas as ros2msg text from rosbags)."""
    from mcap.writer import CompressionType
    from mcap_ros2.writer import Writer
    kind = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}[compression]
    with open(path, "wb") as out:
        writer = Writer(out, chunk_size=chunk_size, compression=kind)
        schemas = {}
        for topic, msgtype, log, msg in messages:
            if msgtype not in schemas:
                schemas[msgtype] = writer.register_msgdef(msgtype, ros2msg_text(m, msgtype))
            writer.write_message(topic=topic, schema=schemas[msgtype], message=to_dict(msg),
                                 log_time=log, publish_time=log)
        writer.finish()


def ros2msg_text(m, msgtype):
    """The `ros2msg` schema text rosbag2 embeds: the type, then `MSG:` sections."""
    return m.ts.generate_msgdef(msgtype, ros_version=2)[0]


def to_dict(msg):
    """rosbags message objects → plain dicts/lists for mcap-ros2-support's serialiser."""
    if isinstance(msg, np.ndarray):
        return msg.tobytes() if msg.dtype == np.uint8 else msg.tolist()
    if isinstance(msg, (list, tuple)):
        return [to_dict(item) for item in msg]
    if hasattr(msg, "__dataclass_fields__"):
        return {name: to_dict(getattr(msg, name)) for name in msg.__dataclass_fields__}
    return msg


def write_ros1(path, compression, chunk_threshold=None):
    """A ROS 1 bag with the same robot topics, through rosbags' ROS 1 writer."""
    ts = get_typestore(Stores.ROS1_NOETIC)
    t = ts.types
    Path(path).unlink(missing_ok=True)
    writer = Writer1(path)
    if compression != "none":
        writer.set_compression({"lz4": Writer1.CompressionFormat.LZ4, "bz2": Writer1.CompressionFormat.BZ2}[compression])
    if chunk_threshold:
        writer.chunk_threshold = chunk_threshold
    with writer:
        js = writer.add_connection("/joint_states", "sensor_msgs/msg/JointState", typestore=ts)
        img = writer.add_connection("/camera/image_raw", "sensor_msgs/msg/Image", typestore=ts)
        cmd = writer.add_connection("/arm/command", "std_msgs/msg/Float64MultiArray", typestore=ts)
        for i in range(20):
            log = T0 + i * 25_000_000
            stamp = t["builtin_interfaces/msg/Time"](sec=(log - 1_000_000) // 10**9, nanosec=(log - 1_000_000) % 10**9)
            header = t["std_msgs/msg/Header"](seq=i, stamp=stamp, frame_id="base")
            msg = t["sensor_msgs/msg/JointState"](header=header, name=JOINTS, position=np.array([0.01 * i, 0.2, -0.3]),
                                                  velocity=np.array([0.4, 0.0, 0.0]), effort=np.array([1.0, 2.0, 3.0]))
            writer.write(js, log, ts.serialize_ros1(msg, "sensor_msgs/msg/JointState"))
            dims = [t["std_msgs/msg/MultiArrayDimension"](label="joints", size=3, stride=3)]
            layout = t["std_msgs/msg/MultiArrayLayout"](dim=dims, data_offset=0)
            command = t["std_msgs/msg/Float64MultiArray"](layout=layout, data=np.array([0.01 * i + 0.01, 0.2, -0.3]))
            writer.write(cmd, log + 1_000, ts.serialize_ros1(command, "std_msgs/msg/Float64MultiArray"))
            if i % 4 == 0:
                image = t["sensor_msgs/msg/Image"](header=header, height=2, width=2, encoding="mono8", is_bigendian=0,
                                                   step=2, data=np.array([i, i, i, i], dtype=np.uint8))
                writer.write(img, log + 2_000, ts.serialize_ros1(image, "sensor_msgs/msg/Image"))


def split_rosbag2(path, m):
    """A rosbag2 split into two MCAP files, as `ros2 bag record --max-bag-duration` leaves it:
    two bags written by rosbags, the second's file moved into the first and metadata.yaml listing
    both (counts summed), since rosbags' writer does not split by itself."""
    from ruamel.yaml import YAML  # rosbags' own YAML library
    yaml = YAML(typ="safe")
    messages = robot_messages(m, drop=(), topics=CORE)
    half = len(messages) // 2
    first, second = Path(str(path) + "_a"), Path(str(path) + "_b")
    write_rosbag2(first, messages[:half], m, StoragePlugin.MCAP)
    write_rosbag2(second, messages[half:], m, StoragePlugin.MCAP)
    shutil.rmtree(path, ignore_errors=True)
    path.mkdir(parents=True)
    shutil.move(first / f"{first.name}.mcap", path / "split_0.mcap")
    shutil.move(second / f"{second.name}.mcap", path / "split_1.mcap")
    meta_a = yaml.load((first / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    meta_b = yaml.load((second / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    counts = {}
    for info in (meta_a, meta_b):
        for topic in info["topics_with_message_count"]:
            name = topic["topic_metadata"]["name"]
            counts.setdefault(name, dict(topic))["message_count"] = counts.get(name, {}).get("message_count", 0)
    for info in (meta_a, meta_b):
        for topic in info["topics_with_message_count"]:
            counts[topic["topic_metadata"]["name"]]["message_count"] += topic["message_count"]
    meta = dict(meta_a)
    meta["relative_file_paths"] = ["split_0.mcap", "split_1.mcap"]
    files_a, files_b = meta_a["files"][0], meta_b["files"][0]
    files_a["path"], files_b["path"] = "split_0.mcap", "split_1.mcap"
    meta["files"] = [files_a, files_b]
    meta["message_count"] = meta_a["message_count"] + meta_b["message_count"]
    meta["topics_with_message_count"] = list(counts.values())
    meta["duration"] = {"nanoseconds": files_b["starting_time"]["nanoseconds_since_epoch"] + files_b["duration"]["nanoseconds"]
                        - files_a["starting_time"]["nanoseconds_since_epoch"]}
    text = io.StringIO()
    yaml.dump({"rosbag2_bagfile_information": meta}, text)
    (path / "metadata.yaml").write_text(text.getvalue())
    shutil.rmtree(first)
    shutil.rmtree(second)


def flip_byte_in_second_chunk(path):
    """Flips one byte inside the records of the second chunk (opcode 0x06) of an uncompressed MCAP."""
    data = bytearray(Path(path).read_bytes())
    at, seen = 8, 0
    while at < len(data):
        opcode, length = data[at], struct.unpack_from("<Q", data, at + 1)[0]
        if opcode == 0x06:
            seen += 1
            if seen == 2:
                # chunk body: start, end, uncompressed size (3×u64), crc u32, compression string, records length u64
                body = at + 9
                compression_len = struct.unpack_from("<I", data, body + 28)[0]
                records = body + 32 + compression_len + 8
                data[records + 40] ^= 0xFF
                Path(path).write_bytes(bytes(data))
                return
        at += 9 + length
    raise SystemExit("no second chunk")


URDF = """<robot name="fixture_arm">
  <joint name="%s" type="revolute"><limit lower="-1.0" upper="1.0" effort="10" velocity="2"/></joint>
  <joint name="%s" type="revolute"><limit lower="-2.0" upper="2.0" effort="10" velocity="2"/></joint>
</robot>"""


def write_urdf_bag(out, m):
    """A bare MCAP whose latched /robot_description URDF limits the first joint to ±1 rad, which
    the joint states exceed (they reach 2.9 rad): limits the dataset declares itself."""
    text = m.t["std_msgs/msg/String"](data=URDF % (JOINTS[0], JOINTS[1]))
    messages = [("/robot_description", "std_msgs/msg/String", T0 - 1_000, text)]
    messages += robot_messages(m, topics=CORE)
    write_bare_mcap(out / "urdf.mcap", messages, m, "zstd", chunk_size=2048)


PANDA_ARM = [f"panda_joint{k}" for k in range(1, 8)]
PANDA_FINGERS = ["panda_finger_joint1", "panda_finger_joint2"]


def write_panda_bag(out, m):
    """A bare MCAP of a Franka Panda as its ROS 2 driver publishes it: `/joint_states` with all
    three arrays (position, velocity, effort) over the seven arm joints and the two finger
    joints, the arm controller's trajectory command (arm joints and one finger), `/tf` from
    `panda_link0` to `panda_hand` and a base `/odom`: what each column measures comes from the
    field and the joint or frame name (column kinds)."""
    joints = PANDA_ARM + PANDA_FINGERS
    messages = []
    for i in range(10):
        log = T0 + i * 100_000_000
        position = [0.01 * i * (k + 1) for k in range(7)] + [0.04 - 0.002 * i] * 2
        messages.append(("/joint_states", "sensor_msgs/msg/JointState", log, m.t["sensor_msgs/msg/JointState"](
            header=m.header(log - 1_000_000), name=joints,
            position=np.array(position, dtype=np.float64),
            velocity=np.array([0.1 * (k + 1) for k in range(7)] + [-0.02] * 2, dtype=np.float64),
            effort=np.array([2.0 * (k + 1) for k in range(7)] + [5.0] * 2, dtype=np.float64))))
        point = m.t["trajectory_msgs/msg/JointTrajectoryPoint"](
            positions=np.array(position[:8], dtype=np.float64), velocities=np.array([], dtype=np.float64),
            accelerations=np.array([], dtype=np.float64), effort=np.array([], dtype=np.float64),
            time_from_start=m.t["builtin_interfaces/msg/Duration"](sec=0, nanosec=100_000_000))
        messages.append(("/panda_arm_controller/joint_trajectory", "trajectory_msgs/msg/JointTrajectory", log + 1_000,
                         m.t["trajectory_msgs/msg/JointTrajectory"](header=m.header(log), joint_names=joints[:8],
                                                                     points=[point])))
        transform = m.t["geometry_msgs/msg/Transform"](translation=m.vec(0.3, 0.0, 0.5 - 0.001 * i), rotation=m.quat())
        hand = m.t["geometry_msgs/msg/TransformStamped"](header=m.header(log, "panda_link0"), child_frame_id="panda_hand",
                                                          transform=transform)
        messages.append(("/tf", "tf2_msgs/msg/TFMessage", log + 2_000, m.t["tf2_msgs/msg/TFMessage"](transforms=[hand])))
        pose = m.t["geometry_msgs/msg/PoseWithCovariance"](
            pose=m.t["geometry_msgs/msg/Pose"](position=m.t["geometry_msgs/msg/Point"](x=0.01 * i, y=0.0, z=0.0),
                                               orientation=m.quat()), covariance=np.zeros(36))
        twist = m.t["geometry_msgs/msg/TwistWithCovariance"](twist=m.twist(1), covariance=np.zeros(36))
        messages.append(("/odom", "nav_msgs/msg/Odometry", log + 3_000, m.t["nav_msgs/msg/Odometry"](
            header=m.header(log, "odom"), child_frame_id="base_footprint", pose=pose, twist=twist)))
    write_bare_mcap(out / "panda.mcap", messages, m, "zstd", chunk_size=4096)


CONTROL_MSGS = {
    "control_msgs/msg/GripperCommand": "float64 position\nfloat64 max_effort",
    "control_msgs/msg/GripperCommandGoal": "control_msgs/GripperCommand command",
    "control_msgs/msg/GripperCommandActionGoal":
        "std_msgs/Header header\nactionlib_msgs/GoalID goal_id\ncontrol_msgs/GripperCommandGoal goal",
    "control_msgs/msg/JointTolerance": "string name\nfloat64 position\nfloat64 velocity\nfloat64 acceleration",
    "control_msgs/msg/FollowJointTrajectoryGoal":
        "trajectory_msgs/JointTrajectory trajectory\ncontrol_msgs/JointTolerance[] path_tolerance\n"
        "control_msgs/JointTolerance[] goal_tolerance\nduration goal_time_tolerance",
    "control_msgs/msg/FollowJointTrajectoryActionGoal":
        "std_msgs/Header header\nactionlib_msgs/GoalID goal_id\ncontrol_msgs/FollowJointTrajectoryGoal goal",
    "control_msgs/msg/JointJog":
        "std_msgs/Header header\nstring[] joint_names\nfloat64[] displacements\nfloat64[] velocities\nfloat64 duration",
}


def write_control_bag(path):
    """A ROS 1 bag of `control_msgs` commands as MoveIt and ros_control send them: trajectory
    goals to the arm controller (arm joints and a finger), gripper command goals, and servo
    `JointJog` velocities (definitions from control_msgs 1.5 on noetic; rosbags' type store has
    no control_msgs, so they are registered here)."""
    from rosbags.typesys import get_types_from_msg
    ts = get_typestore(Stores.ROS1_NOETIC)
    types = {}
    for name, text in CONTROL_MSGS.items():
        types.update(get_types_from_msg(text, name))
    ts.register(types)
    t = ts.types
    Path(path).unlink(missing_ok=True)
    writer = Writer1(path)
    with writer:
        goal_topic = writer.add_connection("/arm_controller/follow_joint_trajectory/goal",
                                           "control_msgs/msg/FollowJointTrajectoryActionGoal", typestore=ts)
        grip_topic = writer.add_connection("/gripper_controller/gripper_cmd/goal",
                                           "control_msgs/msg/GripperCommandActionGoal", typestore=ts)
        jog_topic = writer.add_connection("/servo_node/delta_joint_cmds", "control_msgs/msg/JointJog", typestore=ts)
        zero = t["builtin_interfaces/msg/Duration"](sec=0, nanosec=0)
        for i in range(8):
            log = T0 + i * 250_000_000
            stamp = t["builtin_interfaces/msg/Time"](sec=log // 10**9, nanosec=log % 10**9)
            header = t["std_msgs/msg/Header"](seq=i, stamp=stamp, frame_id="")
            goal_id = t["actionlib_msgs/msg/GoalID"](stamp=stamp, id=f"goal-{i}")
            point = t["trajectory_msgs/msg/JointTrajectoryPoint"](
                positions=np.array([0.1 * i, -0.2, 0.3, 0.04 - 0.005 * i]), velocities=np.array([], dtype=np.float64),
                accelerations=np.array([], dtype=np.float64), effort=np.array([], dtype=np.float64),
                time_from_start=t["builtin_interfaces/msg/Duration"](sec=1, nanosec=0))
            trajectory = t["trajectory_msgs/msg/JointTrajectory"](header=header, joint_names=JOINTS + ["finger_joint"],
                                                                   points=[point])
            goal = t["control_msgs/msg/FollowJointTrajectoryGoal"](trajectory=trajectory, path_tolerance=[],
                                                                   goal_tolerance=[], goal_time_tolerance=zero)
            msg = t["control_msgs/msg/FollowJointTrajectoryActionGoal"](header=header, goal_id=goal_id, goal=goal)
            writer.write(goal_topic, log, ts.serialize_ros1(msg, "control_msgs/msg/FollowJointTrajectoryActionGoal"))
            command = t["control_msgs/msg/GripperCommand"](position=0.08 if i % 2 else 0.0, max_effort=40.0)
            grip = t["control_msgs/msg/GripperCommandActionGoal"](
                header=header, goal_id=goal_id, goal=t["control_msgs/msg/GripperCommandGoal"](command=command))
            writer.write(grip_topic, log + 1_000, ts.serialize_ros1(grip, "control_msgs/msg/GripperCommandActionGoal"))
            jog = t["control_msgs/msg/JointJog"](header=header, joint_names=JOINTS, displacements=np.array([], dtype=np.float64),
                                                 velocities=np.array([0.1, 0.0, -0.1 * i]), duration=0.0)
            writer.write(jog_topic, log + 2_000, ts.serialize_ros1(jog, "control_msgs/msg/JointJog"))


def noise(rng, height, width, channels):
    """A textured frame: not black, not frozen, well exposed (uniform noise)."""
    shape = (height, width, channels) if channels > 1 else (height, width)
    return rng.integers(16, 240, shape, dtype=np.uint8)


def jpeg_bytes(pixels):
    from PIL import Image as PilImage
    buffer = io.BytesIO()
    PilImage.fromarray(pixels).save(buffer, format="JPEG", quality=90)
    return buffer.getvalue()


def png16(values):
    """A 16-bit grey PNG (Pillow)."""
    from PIL import Image as PilImage
    buffer = io.BytesIO()
    PilImage.fromarray(values.astype(np.uint16)).save(buffer, format="PNG")
    return buffer.getvalue()


def write_pixel_fixtures(out):
    """Camera frames for the pixel checks, one defect per camera, 2.4 s at 10 Hz:
    - pixels/defects_mcap/ (rosbags rosbag2, MCAP storage):
      /camera/color/image_raw rgb8 32x24, frames 8-15 all black (8 of 24: black_frames);
      /camera/color/image_raw/compressed JPEG 32x24, frame 5 cut to half its bytes (a truncated
      JPEG: undecodable_frames); /camera/depth/image_raw 16UC1 (mm) 32x24 with the left 8
      columns 0 (25% invalid: depth_holes); /joint_states at 10 Hz.
    - pixels/clean.bag (rosbags ROS 1 writer, lz4 chunks of 8 KB): /camera/rgb/image_raw bgr8 32x24 and
      /camera/depth/image_raw mono16 (millimetres, as RealSense bags publish depth), and the same
      depth as compressed_depth_image_transport sends it (16UC1 and 32FC1 `compressedDepth png`),
      12 frames, every pixel valid: no pixel finding.
    """
    out = Path(out) / "pixels"
    out.mkdir(parents=True, exist_ok=True)
    m = Ros2Messages()
    rng = np.random.default_rng(7)
    messages = []
    for i in range(24):
        log = T0 + i * 100_000_000
        header = m.header(log - 30_000_000, "camera")
        colour = np.zeros((24, 32, 3), dtype=np.uint8) if 8 <= i < 16 else noise(rng, 24, 32, 3)
        messages.append(("/camera/color/image_raw", "sensor_msgs/msg/Image", log + 1_000,
                         m.t["sensor_msgs/msg/Image"](header=header, height=24, width=32, encoding="rgb8",
                                                      is_bigendian=0, step=32 * 3, data=colour.ravel())))
        encoded = jpeg_bytes(noise(rng, 24, 32, 3))
        if i == 5:
            encoded = encoded[: len(encoded) // 2]
        messages.append(("/camera/color/image_raw/compressed", "sensor_msgs/msg/CompressedImage", log + 2_000,
                         m.t["sensor_msgs/msg/CompressedImage"](header=header, format="jpeg",
                                                                data=np.frombuffer(encoded, dtype=np.uint8))))
        depth = rng.integers(500, 1500, (24, 32), dtype=np.uint16)
        depth[:, :8] = 0
        messages.append(("/camera/depth/image_raw", "sensor_msgs/msg/Image", log + 3_000,
                         m.t["sensor_msgs/msg/Image"](header=header, height=24, width=32, encoding="16UC1",
                                                      is_bigendian=0, step=32 * 2,
                                                      data=np.frombuffer(depth.astype("<u2").tobytes(), dtype=np.uint8))))
        messages.append(("/joint_states", "sensor_msgs/msg/JointState", log, m.joint_state(log - 2_000_000, i)))
    write_rosbag2(out / "defects_mcap", sorted(messages, key=lambda item: item[2]), m, StoragePlugin.MCAP)

    ts = get_typestore(Stores.ROS1_NOETIC)
    t = ts.types
    path = out / "clean.bag"
    path.unlink(missing_ok=True)
    writer = Writer1(path)
    writer.set_compression(Writer1.CompressionFormat.LZ4)
    writer.chunk_threshold = 8 * 1024  # several chunks: reading some frames seeks to theirs
    with writer:
        rgb = writer.add_connection("/camera/rgb/image_raw", "sensor_msgs/msg/Image", typestore=ts)
        dep = writer.add_connection("/camera/depth/image_raw", "sensor_msgs/msg/Image", typestore=ts)
        dmm = writer.add_connection("/camera/depth/image_raw/compressedDepth", "sensor_msgs/msg/CompressedImage",
                                    typestore=ts)
        dinv = writer.add_connection("/camera/depth_registered/image_raw/compressedDepth",
                                     "sensor_msgs/msg/CompressedImage", typestore=ts)
        for i in range(12):
            log = T0 + i * 100_000_000
            stamp = t["builtin_interfaces/msg/Time"](sec=log // 10**9, nanosec=log % 10**9)
            header = t["std_msgs/msg/Header"](seq=i, stamp=stamp, frame_id="camera")
            colour = noise(rng, 24, 32, 3)
            writer.write(rgb, log + 1_000, ts.serialize_ros1(t["sensor_msgs/msg/Image"](
                header=header, height=24, width=32, encoding="bgr8", is_bigendian=0, step=32 * 3,
                data=colour.ravel()), "sensor_msgs/msg/Image"))
            depth = rng.integers(500, 1500, (24, 32), dtype=np.uint16)
            writer.write(dep, log + 2_000, ts.serialize_ros1(t["sensor_msgs/msg/Image"](
                header=header, height=24, width=32, encoding="mono16", is_bigendian=0, step=32 * 2,
                data=np.frombuffer(depth.astype("<u2").tobytes(), dtype=np.uint8)), "sensor_msgs/msg/Image"))
            # compressed_depth_image_transport: a 12-byte header (format int32, depthQuantA,
            # depthQuantB float32), then a 16-bit PNG: millimetres for 16UC1, quantised inverse
            # depth for 32FC1 (its defaults: depth_max 10 m, depth_quantization 100).
            quant_a = 100.0 * (100.0 + 1.0)
            quant_b = 1.0 - quant_a / 10.0
            inverse = np.round(quant_a / (depth / 1000.0) + quant_b).astype(np.uint16)
            for conn, fmt, values, (qa, qb) in ((dmm, "16UC1; compressedDepth png", depth, (0.0, 0.0)),
                                                (dinv, "32FC1; compressedDepth png", inverse, (quant_a, quant_b))):
                payload = struct.pack("<iff", 0, qa, qb) + png16(values)
                writer.write(conn, log + 3_000, ts.serialize_ros1(t["sensor_msgs/msg/CompressedImage"](
                    header=header, format=fmt, data=np.frombuffer(payload, dtype=np.uint8)),
                    "sensor_msgs/msg/CompressedImage"))
    for file in sorted(out.rglob("*")):
        if file.is_file():
            print(f"{file.relative_to(out.parent)}: {file.stat().st_size} bytes")


def main():
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parent.parent / "crates/formats/roboqc_rosbag/tests/fixtures"
    out.mkdir(parents=True, exist_ok=True)
    write_pixel_fixtures(out)
    m = Ros2Messages()
    messages = robot_messages(m)
    custom = {"operator": "alice", "task": "pick the red cube", "rig": "bench-2"}
    write_rosbag2(out / "ros2_mcap", messages, m, StoragePlugin.MCAP, custom)
    write_rosbag2(out / "ros2_db3", messages, m, StoragePlugin.SQLITE3, custom)
    # rosbag2 before Iron wrote no message definitions: the reader must fall back on its own.
    with sqlite3.connect(out / "ros2_db3" / "ros2_db3.db3") as db:
        db.execute("DROP TABLE message_definitions")
    db.close()
    with sqlite3.connect(out / "ros2_db3" / "ros2_db3.db3") as db:
        db.execute("VACUUM")
    split_rosbag2(out / "split_mcap", m)
    write_rosbag2(out / "zstd_messages", robot_messages(m, topics=CORE), m, StoragePlugin.SQLITE3,
                  compress_messages=True)
    core = robot_messages(m, topics=CORE)
    write_bare_mcap(out / "lz4.mcap", core, m, "lz4", chunk_size=2048)
    write_bare_mcap(out / "truncated.mcap", core, m, "zstd", chunk_size=2048)
    data = (out / "truncated.mcap").read_bytes()
    (out / "truncated.mcap").write_bytes(data[: int(len(data) * 0.3)])
    write_bare_mcap(out / "bad_crc.mcap", core, m, "none", chunk_size=2048)
    flip_byte_in_second_chunk(out / "bad_crc.mcap")
    # Two takes 2 s apart in one recording, each announced on /episode_start.
    take = robot_messages(m, seconds=0.3, drop=(), topics=CORE)
    later = [(topic, msgtype, log + 2_300_000_000, msg) for topic, msgtype, log, msg in take]
    marker = m.t["std_msgs/msg/String"]
    starts = [("/episode_start", "std_msgs/msg/String", T0 - 1_000, marker(data="take 1")),
              ("/episode_start", "std_msgs/msg/String", T0 + 2_300_000_000 - 1_000, marker(data="take 2"))]
    write_bare_mcap(out / "two_takes.mcap", sorted(take + later + starts, key=lambda item: item[2]), m, "zstd", chunk_size=2048)
    write_urdf_bag(out, m)
    write_panda_bag(out, m)
    write_control_bag(out / "control.bag")
    write_ros1(out / "lz4.bag", "lz4")
    write_ros1(out / "bz2.bag", "bz2")
    write_ros1(out / "plain.bag", "none", chunk_threshold=1024)
    data = (out / "plain.bag").read_bytes()
    (out / "truncated.bag").write_bytes(data[: int(len(data) * 0.5)])
    (out / "plain.bag").unlink()
    from mcap.writer import Writer as PlainWriter
    with open(out / "json.mcap", "wb") as handle:
        writer = PlainWriter(handle)
        writer.start(profile="", library="make_ros_fixtures.py via mcap")
        schema = writer.register_schema(name="Mouse", encoding="jsonschema", data=b'{"type":"object"}')
        channel = writer.register_channel(topic="mouse", message_encoding="json", schema_id=schema)
        for i in range(5):
            writer.add_message(channel_id=channel, log_time=T0 + i * 10**8, publish_time=T0 + i * 10**8,
                               data=('{"x": %d}' % i).encode())
        writer.finish()
    for path in sorted(out.rglob("*")):
        if path.is_file():
            print(f"{path.relative_to(out)}: {path.stat().st_size} bytes")


def bench(size_mb, path, joints_only=False):
    """A large ros2-profile MCAP: 7-joint states at 500 Hz and 640×480 rgb8 images at ~30 Hz
    (or, with `joints_only`, only the joint states: many small messages)."""
    from mcap.writer import CompressionType
    from mcap_ros2.writer import Writer
    m = Ros2Messages()
    joint_schema = ros2msg_text(m, "sensor_msgs/msg/JointState")
    image_schema = ros2msg_text(m, "sensor_msgs/msg/Image")
    pixels = bytes(np.random.default_rng(0).integers(0, 255, 640 * 480 * 3, dtype=np.uint8))
    target = size_mb * 1024 * 1024
    with open(path, "wb") as out:
        writer = Writer(out, chunk_size=4 * 1024 * 1024, compression=CompressionType.NONE)
        js = writer.register_msgdef("sensor_msgs/msg/JointState", joint_schema)
        img = writer.register_msgdef("sensor_msgs/msg/Image", image_schema)
        i = 0
        while out.tell() < target:
            log = T0 + i * 2_000_000
            stamp = {"sec": log // 10**9, "nanosec": log % 10**9}
            writer.write_message("/joint_states", js, {"header": {"stamp": stamp, "frame_id": "base"},
                                 "name": [f"j{k}" for k in range(7)], "position": [0.001 * i] * 7,
                                 "velocity": [0.1] * 7, "effort": [0.0] * 7}, log_time=log, publish_time=log)
            if i % 17 == 0 and not joints_only:
                writer.write_message("/camera/image_raw", img, {"header": {"stamp": stamp, "frame_id": "cam"},
                                     "height": 480, "width": 640, "encoding": "rgb8", "is_bigendian": 0,
                                     "step": 1920, "data": pixels}, log_time=log, publish_time=log)
            i += 1
        writer.finish()


if __name__ == "__main__":
    if len(sys.argv) in (4, 5) and sys.argv[1] == "--bench":
        bench(int(sys.argv[2]), sys.argv[3], joints_only=sys.argv[4:] == ["--joints-only"])
    elif len(sys.argv) in (2, 3) and sys.argv[1] == "--kinds":
        kinds_out = (Path(sys.argv[2]) if len(sys.argv) == 3 else
                     Path(__file__).resolve().parent.parent / "crates/formats/roboqc_rosbag/tests/fixtures")
        write_panda_bag(kinds_out, Ros2Messages())
        write_control_bag(kinds_out / "control.bag")
    elif len(sys.argv) in (2, 3) and sys.argv[1] == "--pixels":
        write_pixel_fixtures(sys.argv[2] if len(sys.argv) == 3 else
                             Path(__file__).resolve().parent.parent / "crates/formats/roboqc_rosbag/tests/fixtures")
    else:
        main()
