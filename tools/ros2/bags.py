#!/usr/bin/env python3
"""ROS 2 test bags from wirecal bench runs, written by an independent writer.

PyPI's `mcap` reads the bench's own logs (JSON messages); `mcap-ros2-support`
writes what a ROS 2 cell would have recorded of the same run: the joint
encoder angles as sensor_msgs/msg/JointState on /joint_states, the wire
readings or the tracker's points beside them, with the message definitions
ROS 2 ships (dependencies after `===` lines, as rosbag2 writes them). The
bench's replay of its own log gives `expected.json`, what the bags' import
must reproduce (tests/it/ros2.rs). Run by tools/ros2/make-bags.sh.

usage: bags.py WIRES_RUN WIRES_REPLAY TRACKER_RUN TRACKER_REPLAY OUT_DIR
"""

import json
import random
import sys
import tomllib
from pathlib import Path

from mcap.reader import make_reader
from mcap_ros2.writer import Writer

# A recording's clock: 2025-12-18 (ROS time is Unix time), the stamps the
# bench's times after it; the recorder logs each message 250 µs later.
EPOCH_NS = 1_766_000_000 * 10**9
LATENCY_NS = 250_000
# Small chunks, so that a damaged one loses only a few seconds.
CHUNK = 32 * 1024

TIME = """# This message communicates ROS Time defined here:
# https://design.ros2.org/articles/clock_and_time.html

# The seconds component, valid over all int32 values.
int32 sec

# The nanoseconds component, valid in the range [0, 10e9).
uint32 nanosec
"""

HEADER = """# Standard metadata for higher-level stamped data types.
# This is generally used to communicate timestamped data
# in a particular coordinate frame.

# Two-integer timestamp that is expressed as seconds and nanoseconds.
builtin_interfaces/Time stamp

# Transform frame with which this data is associated.
string frame_id
"""

JOINT_STATE = """# This is a message that holds data to describe the state of a set of torque controlled joints.
#
# The state of each joint (revolute or prismatic) is defined by:
#  * the position of the joint (rad or m),
#  * the velocity of the joint (rad/s or m/s) and
#  * the effort that is applied in the joint (Nm or N).

std_msgs/Header header

string[] name
float64[] position
float64[] velocity
float64[] effort
"""

MULTI_ARRAY = """# This was originally provided as an example message.
# It is deprecated as of Foxy
# It is recommended to create your own semantically meaningful message.
# However if you would like to continue using this please use the equivalent in example_msgs.

# Please look at the MultiArrayLayout message definition for
# documentation on all multiarrays.

MultiArrayLayout  layout        # specification of data layout
float64[]         data          # array of data
"""

LAYOUT = """# This was originally provided as an example message.
# The multiarray declares a generic multi-dimensional array of a
# particular data type.

MultiArrayDimension[] dim # Array of dimension properties
uint32 data_offset        # padding bytes at front of data
"""

DIMENSION = """# This was originally provided as an example message.

string label   # label of given dimension
uint32 size    # size of given dimension (in type units)
uint32 stride  # stride of given dimension
"""

POINT_STAMPED = """# This represents a Point with reference coordinate frame and timestamp

std_msgs/Header header
Point point
"""

POINT = """# This contains the position of a point in free space
float64 x
float64 y
float64 z
"""

POSE_STAMPED = """# A Pose with reference coordinate frame and timestamp

std_msgs/Header header
Pose pose
"""

POSE = """# A representation of pose in free space, composed of position and orientation.

Point position
Quaternion orientation
"""

QUATERNION = """# This represents an orientation in free space in quaternion form.

float64 x 0
float64 y 0
float64 z 0
float64 w 1
"""

STRING = """# This was originally provided as an example message.

string data
"""

FLOAT32_ARRAY = MULTI_ARRAY.replace("float64[]", "float32[]")


def definition(top, *deps):
    """A message definition with its dependencies, as rosbag2 stores it."""
    text = top
    for name, dep in deps:
        text += "\n" + "=" * 80 + "\nMSG: " + name + "\n" + dep
    return text


DEFS = {
    "sensor_msgs/msg/JointState": definition(
        JOINT_STATE, ("std_msgs/Header", HEADER), ("builtin_interfaces/Time", TIME)
    ),
    "std_msgs/msg/Float64MultiArray": definition(
        MULTI_ARRAY,
        ("std_msgs/MultiArrayLayout", LAYOUT),
        ("std_msgs/MultiArrayDimension", DIMENSION),
    ),
    "std_msgs/msg/Float32MultiArray": definition(
        FLOAT32_ARRAY,
        ("std_msgs/MultiArrayLayout", LAYOUT),
        ("std_msgs/MultiArrayDimension", DIMENSION),
    ),
    "geometry_msgs/msg/PointStamped": definition(
        POINT_STAMPED,
        ("std_msgs/Header", HEADER),
        ("builtin_interfaces/Time", TIME),
        ("geometry_msgs/Point", POINT),
    ),
    "geometry_msgs/msg/PoseStamped": definition(
        POSE_STAMPED,
        ("std_msgs/Header", HEADER),
        ("builtin_interfaces/Time", TIME),
        ("geometry_msgs/Pose", POSE),
        ("geometry_msgs/Point", POINT),
        ("geometry_msgs/Quaternion", QUATERNION),
    ),
    "std_msgs/msg/String": STRING,
}


def read_run(run):
    """The bench log's joint samples, wire readings and counts, tracker points, metadata."""
    out = {"joints": [], "lengths": {}, "counts": {}, "points": [], "meta": None}
    with open(Path(run) / "log.mcap", "rb") as f:
        for _, channel, message in make_reader(f).iter_messages():
            m = json.loads(message.data)
            t = message.log_time
            if channel.topic == "/joint/encoder":
                out["joints"].append((t, m["position_rad"]))
            elif channel.topic == "/wire/length":
                out["lengths"][t] = m["length_m"]
            elif channel.topic == "/wire/counts":
                out["counts"][t] = m["counts"]
            elif channel.topic == "/tracker/points":
                out["points"].append((t, m["reflectors"], m["points_m"]))
            elif channel.topic == "/run/metadata":
                out["meta"] = m
    out["joints"].sort(key=lambda s: s[0])
    return out


def stamp(t_ns):
    t = EPOCH_NS + t_ns
    return {"sec": t // 10**9, "nanosec": t % 10**9}


class Bag:
    """One bag: message definitions registered once, each topic numbered 1, 2, …"""

    def __init__(self, path):
        self.file = open(path, "wb")
        self.writer = Writer(self.file, chunk_size=CHUNK)
        self.schemas = {}
        self.sequence = {}

    def write(self, topic, datatype, message, t_ns, text=None):
        key = (datatype, text)
        if key not in self.schemas:
            self.schemas[key] = self.writer.register_msgdef(datatype, text or DEFS[datatype])
        seq = self.sequence.get(topic, 0) + 1
        self.sequence[topic] = seq
        log = EPOCH_NS + t_ns + LATENCY_NS
        self.writer.write_message(
            topic, self.schemas[key], message, log_time=log, publish_time=log, sequence=seq
        )

    def close(self):
        self.writer.finish()
        self.file.close()


def joint_state(t, names, positions):
    return {
        "header": {"stamp": stamp(t), "frame_id": ""},
        "name": names,
        "position": positions,
        "velocity": [],
        "effort": [],
    }


def joint_names(meta):
    """The robot's joint names, as its asset gives them (the doghi stand-in's q1..q6)."""
    return [j["name"] for j in tomllib.loads(meta["robot"]["text"])["joint"]]


def sensor_names(meta):
    """The rig's first sensors' names, as its asset gives them."""
    rig = tomllib.loads(meta["rig"]["text"])
    return [s["name"] for s in rig["sensor"]][: meta["sensors"]]


def wires_bags(run, out):
    names = joint_names(run["meta"])
    sensors = sensor_names(run["meta"])
    samples = [(t, q) for t, q in run["joints"] if t in run["lengths"]]
    assert len(samples) == len(run["joints"]), "every joint sample has its wire readings"
    for t in run["lengths"]:
        assert all(v is not None for v in run["lengths"][t]), "every reading is a number"

    # The baseline: wires as JointState in metres, header stamps.
    bag = Bag(out / "wires.mcap")
    for t, q in samples:
        bag.write("/joint_states", "sensor_msgs/msg/JointState", joint_state(t, names, q), t)
        bag.write("/wire_sensors", "sensor_msgs/msg/JointState", joint_state(t, sensors, run["lengths"][t]), t)
    bag.close()

    # The joint names in a new order in every message, a gripper joint among
    # them, and every 25th message a gripper controller's own (its joint alone).
    rng = random.Random(36)
    bag = Bag(out / "shuffled.mcap")
    for k, (t, q) in enumerate(samples):
        pairs = list(zip(names + ["finger"], q + [0.01]))
        rng.shuffle(pairs)
        bag.write("/joint_states", "sensor_msgs/msg/JointState",
                  joint_state(t, [p[0] for p in pairs], [p[1] for p in pairs]), t)
        if k % 25 == 0:
            bag.write("/joint_states", "sensor_msgs/msg/JointState", joint_state(t, ["finger"], [0.01]), t)
        order = sensors[::-1]
        lengths = dict(zip(sensors, run["lengths"][t]))
        bag.write("/wire_sensors", "sensor_msgs/msg/JointState",
                  joint_state(t, order, [lengths[s] for s in order]), t)
    bag.close()

    # Other topics beside them (a log, a clicked point, a gripper's joints),
    # and the wires as a Float64MultiArray of counts: no header, so the log time.
    bag = Bag(out / "extra-topics.mcap")
    for k, (t, q) in enumerate(samples):
        if k % 50 == 0:
            bag.write("/chatter", "std_msgs/msg/String", {"data": "sample %d" % k}, t)
            bag.write("/clicked_point", "geometry_msgs/msg/PointStamped",
                      {"header": {"stamp": stamp(t), "frame_id": "map"}, "point": {"x": 1.0, "y": 2.0, "z": 3.0}}, t)
        bag.write("/gripper/joint_states", "sensor_msgs/msg/JointState", joint_state(t, ["finger"], [0.01]), t)
        bag.write("/joint_states", "sensor_msgs/msg/JointState", joint_state(t, names, q), t)
        counts = [float(c) for c in run["counts"][t]]
        layout = {"dim": [{"label": "sensor", "size": len(counts), "stride": len(counts)}], "data_offset": 0}
        bag.write("/wire_counts", "std_msgs/msg/Float64MultiArray", {"layout": layout, "data": counts}, t)
    bag.close()

    # Wrong types: the wires as Float32MultiArray; the joints' definition with float32 positions.
    bag = Bag(out / "wrong-type.mcap")
    for t, q in samples[:20]:
        bag.write("/joint_states", "sensor_msgs/msg/JointState", joint_state(t, names, q), t)
        layout = {"dim": [], "data_offset": 0}
        bag.write("/wire_sensors", "std_msgs/msg/Float32MultiArray",
                  {"layout": layout, "data": run["lengths"][t]}, t)
    bag.close()
    bag = Bag(out / "wrong-definition.mcap")
    text = DEFS["sensor_msgs/msg/JointState"].replace("float64[] position", "float32[] position")
    for t, q in samples[:20]:
        bag.write("/joint_states", "sensor_msgs/msg/JointState", joint_state(t, names, q), t, text=text)
        bag.write("/wire_sensors", "sensor_msgs/msg/JointState", joint_state(t, sensors, run["lengths"][t]), t)
    bag.close()


def tracker_bag(run, out):
    names = joint_names(run["meta"])
    bag = Bag(out / "tracker.mcap")
    # The tracker sights the reflectors one after another, 2 ms apart, the
    # last when the bench read them; every message in time order.
    messages = [(t, 0, q) for t, q in run["joints"]]
    for tp, reflectors, xyz in run["points"]:
        for k, (r, p) in enumerate(zip(reflectors, xyz)):
            messages.append((tp - (len(reflectors) - 1 - k) * 2_000_000, 1, (r, p)))
    for t, kind, m in sorted(messages, key=lambda m: (m[0], m[1])):
        if kind == 0:
            bag.write("/joint_states", "sensor_msgs/msg/JointState", joint_state(t, names, m), t)
            continue
        r, p = m
        header = {"stamp": stamp(t), "frame_id": r}
        point = {"x": p[0], "y": p[1], "z": p[2]}
        bag.write("/tracker", "geometry_msgs/msg/PointStamped", {"header": header, "point": point}, t)
        pose = {"position": point, "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}
        bag.write("/tracker_pose", "geometry_msgs/msg/PoseStamped", {"header": header, "pose": pose}, t)
    bag.close()


def expected(replay, run):
    """What the bench's replay of its own log gave: windows, splits, estimates."""
    report = json.load(open(Path(replay) / "report.json"))
    info = json.load(open(Path(replay) / "replay.json"))
    splits = []
    for s in report["splits"]:
        splits.append({
            "calibration_poses": s["calibration_poses"],
            "before_rms": s["before_calibration"]["rms"],
            "runs": [{
                "method": r["method"],
                "rms": r["calibration"]["rms"],
                "parameters": {p["name"]: p["estimate"] for p in r["parameters"]},
            } for r in s["runs"]],
        })
    first = run["joints"][0][0] * 1e-9
    return {
        "poses": report["poses"],
        "infeasible": [p["pose"] for p in report["infeasible"]],
        # From the first joint sample, as an import counts its times.
        "windows": [[w["start_s"] - first, w["end_s"] - first, w["samples"]] for w in info["windows"]],
        "splits": splits,
    }


def main():
    wires_run, wires_replay, tracker_run, tracker_replay, out = sys.argv[1:6]
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    wires = read_run(wires_run)
    tracker = read_run(tracker_run)
    wires_bags(wires, out)
    tracker_bag(tracker, out)
    golden = {"wires": expected(wires_replay, wires), "tracker": expected(tracker_replay, tracker)}
    assert not golden["wires"]["infeasible"], "the wire run measured every pose (a bag cannot mark one)"
    with open(out / "expected.json", "w") as f:
        json.dump(golden, f, indent=1, sort_keys=True)
        f.write("\n")


if __name__ == "__main__":
    main()
