"""Reading recorded runs back with an independent reader (the ``rosbags`` library).

Every helper here decodes with the type definitions stored in the bag itself, so a bag stays
readable without this workspace's message packages.
"""
import math
from pathlib import Path

import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from qt_common.conventions import stamp_to_ns
from qt_common.wire import header_stamp_ns


def _records(bag_dir, topics=None):
    """(topic, type name, log time [ns], raw bytes, reader) of every message, recorded order."""
    with AnyReader([Path(bag_dir)], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        connections = [c for c in reader.connections if topics is None or c.topic in topics]
        for connection, log_time, raw in reader.messages(connections=connections):
            yield connection.topic, connection.msgtype, log_time, raw, reader


def read_messages(bag_dir, topics=None):
    """{topic: [decoded message, ...]} in recorded order, for ``topics`` (default: all)."""
    result = {}
    for topic, msgtype, _, raw, reader in _records(bag_dir, topics):
        result.setdefault(topic, []).append(reader.deserialize(raw, msgtype))
    return result


def read_raw(bag_dir, topics=None):
    """{topic: [serialized CDR bytes, ...]} in recorded order."""
    result = {}
    for topic, _, _, raw, _ in _records(bag_dir, topics):
        result.setdefault(topic, []).append(bytes(raw))
    return result


def read_raw_with_types(bag_dir, topics=None):
    """{topic: (type name, [(log time [ns], serialized bytes), ...])} in recorded order."""
    result = {}
    for topic, msgtype, log_time, raw, _ in _records(bag_dir, topics):
        result.setdefault(topic, (msgtype, []))[1].append((log_time, bytes(raw)))
    return result


def read_for_summary(bag_dir, decoded, stamped):
    """What a run's summary reads, in one pass over the bag (opening one costs half a second):
    ({topic: [decoded message]} of ``decoded``, {topic: (header stamps [ns], log times [ns])}
    as int64 arrays of ``stamped`` (messages starting with a std_msgs/Header; their payloads
    are not decoded), {topic: message count} of every topic)."""
    messages, stamps, counts = {}, {}, {}
    wanted = set(decoded) | set(stamped)
    with AnyReader([Path(bag_dir)], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        for connection in reader.connections:
            counts[connection.topic] = counts.get(connection.topic, 0) + connection.msgcount
        connections = [c for c in reader.connections if c.topic in wanted]
        for connection, log_time, raw in reader.messages(connections=connections):
            topic = connection.topic
            if topic in decoded:
                messages.setdefault(topic, []).append(
                    reader.deserialize(raw, connection.msgtype))
            if topic in stamped:
                stamps.setdefault(topic, []).append((header_stamp_ns(raw), log_time))
    stamps = {topic: tuple(np.array(pairs, dtype=np.int64).reshape(-1, 2).T)
              for topic, pairs in stamps.items()}
    return messages, stamps, dict(sorted(counts.items()))


def stamps(messages):
    """Header stamps [s] of ``messages`` as an array."""
    return np.array([stamp_to_ns(m.header.stamp) for m in messages], dtype=float) / 1e9


def first_detection(tracks):
    """The stamp [s] of the first qt_msgs/TargetTrack of ``tracks`` with the target detected
    (the acquisition), or None."""
    detected = np.flatnonzero([m.detected for m in tracks])
    return float(stamps(tracks)[detected[0]]) if detected.size else None


def horizontal_distance(t, positions, target):
    """Horizontal distance [m] of ``positions`` (N x 3, at stamps ``t`` [s]) from the target
    whose nav_msgs/Odometry messages are ``target``, interpolated at ``t``."""
    t_target, p_target = odometry_positions(target)
    return np.hypot(*(positions[:, i] - np.interp(t, t_target, p_target[:, i]) for i in (0, 1)))


def state_messages(messages):
    """The recorded vehicle states of decoded ``messages``: the true state (/sim/ground_truth)
    when the plant published it, else /odom (noisy); [] if neither."""
    return messages.get('/sim/ground_truth') or messages.get('/odom', [])


def tilts_deg(messages):
    """Tilt [deg] (angle between body z and world z) of nav_msgs/Odometry messages."""
    return np.degrees([math.acos(max(-1.0, min(1.0, 1 - 2 * (q.x * q.x + q.y * q.y))))
                       for q in (m.pose.pose.orientation for m in messages)])


def odometry_positions(messages):
    """(stamps [s], positions [m] N x 3) of nav_msgs/Odometry messages."""
    return stamps(messages), np.array(
        [[m.pose.pose.position.x, m.pose.pose.position.y, m.pose.pose.position.z]
         for m in messages]).reshape(-1, 3)


def setpoint_positions(messages):
    """(stamps [s], positions [m] N x 3) of qt_msgs/TrajectorySetpoint messages."""
    return stamps(messages), np.array(
        [[m.position.x, m.position.y, m.position.z] for m in messages]).reshape(-1, 3)


def position_errors(odometry, setpoints):
    """(stamps [s], error vectors [m]) of each odometry sample against the set-point in force."""
    t, position = odometry_positions(odometry)
    t_ref, reference = setpoint_positions(setpoints)
    index = np.searchsorted(t_ref, t + 1e-12, side='right') - 1
    keep = index >= 0
    return t[keep], position[keep] - reference[index[keep]]

