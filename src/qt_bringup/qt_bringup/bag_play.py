"""``./qt bag play BAG``: a recorded run's messages published again, as ``ros2 bag play`` does.

Each topic is published with the QoS its publishers offered in the run (the bag's metadata:
reliability, durability, liveliness and its lease, lifespan), as the bytes recorded, in the
order and at the pace of their log times (``--rate`` scales the pace), so the header stamps
are those of the run. ``--topics`` plays only those. ``--clock`` also publishes ``/clock``
(the run's simulated time: the latest header stamp played, each time it advances) for nodes
with ``use_sim_time``; a bag that recorded ``/clock`` plays its own. ``--live [PORT]`` serves
what is played on a Foxglove WebSocket (qt_bringup.live_view). The graph is found as the other
tools find it (``--domain``, ``ROS_DOMAIN_ID``, the only ``./qt run`` going), else domain 0.
Played into a lockstep node started with the run's parameters, the node computes what it
computed in the run (``tests/test_bag_play.py``); ``./qt replay`` also compares the outputs.
"""
import time
from pathlib import Path

from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile
from rclpy.qos import ReliabilityPolicy
from rosbags.highlevel import AnyReader

from qt_bringup.live import Graph, LiveError, bag_directory, graph_domain
from qt_bringup.live_view import LiveView, port_problem
from qt_bringup.msg_definitions import message_class, message_definition
from qt_common.wire import header_stamp_ns

DEPTH = 1000           # history kept per publisher: late-joining durable readers get the start
FLUSH_TIMEOUT = 5.0    # [s] at the end, the wait for every reader to acknowledge
MATCH_TIMEOUT = 3.0    # [s] at the start, the wait for the readers in the graph to match
INFINITE_NS = 9223372036854775807  # how rosbag2 writes an unset deadline, lifespan or lease
CLOCK = '/clock'


def _duration(time):
    nanoseconds = time.sec * 1_000_000_000 + time.nsec
    return None if nanoseconds >= INFINITE_NS else Duration(nanoseconds=nanoseconds)


def recorded_qos(offered):
    """The QoSProfile to publish with, from the first profile a topic's publishers offered
    (rosbags Qos); keep-last DEPTH, since the offered history is not reported."""
    first = offered[0]
    profile = QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=DEPTH,
        reliability=ReliabilityPolicy(first.reliability.value),
        durability=DurabilityPolicy(first.durability.value),
        liveliness=LivelinessPolicy(first.liveliness.value))
    for name in ('deadline', 'lifespan', 'liveliness_lease_duration'):
        value = _duration(getattr(first, name))
        if value is not None:
            setattr(profile, name, value)
    return profile


def read_bag(directory, topics=None):
    """({topic: (type name, QoSProfile)}, [(log time [ns], topic, bytes)] in log-time order)
    of the bag's ``topics`` (default: all); LiveError naming what is not in the bag."""
    with AnyReader([Path(directory)]) as reader:
        recorded = {c.topic: c for c in reader.connections}
        missing = sorted(set(topics or ()) - set(recorded))
        if missing:
            raise LiveError(f'{", ".join(missing)}: not in the bag; it holds '
                            f'{", ".join(sorted(recorded))}')
        connections = [c for c in reader.connections if topics is None or c.topic in topics]
        kinds = {c.topic: (c.msgtype, recorded_qos(c.ext.offered_qos_profiles))
                 for c in connections}
        messages = [(log_time, connection.topic, bytes(raw))
                    for connection, log_time, raw in reader.messages(connections=connections)]
    messages.sort(key=lambda message: message[0])
    return kinds, messages


def play(node, kinds, messages, rate=1.0, clock=False, live=None, log=print):
    """Publish ``messages`` (:func:`read_bag`) from ``node`` at ``rate`` times their pace, with
    a /clock when ``clock`` (unless the bag has one), and into ``live`` (a LiveView whose
    channels are :func:`advertise`\ d) when given; return how many were played."""
    publishers = {topic: node.create_publisher(message_class(type_name), topic, profile)
                  for topic, (type_name, profile) in kinds.items()}
    clock_publisher = None
    if clock and CLOCK not in kinds:
        from rosgraph_msgs.msg import Clock
        from qt_common import qos
        clock_publisher = node.create_publisher(Clock, CLOCK, qos.CLOCK)
    stamped = {topic: _has_header(type_name) for topic, (type_name, _) in kinds.items()}
    _wait_for_matches(node, publishers.values())
    sim_time = -1
    start_wall, start_log = time.monotonic_ns(), messages[0][0] if messages else 0
    for log_time, topic, data in messages:
        delay = start_wall + (log_time - start_log) / rate - time.monotonic_ns()
        if delay > 0:
            time.sleep(delay / 1e9)
        publishers[topic].publish(data)
        if live is not None:
            live.write(topic, data, log_time)
        if clock_publisher is not None and stamped[topic]:
            stamp = header_stamp_ns(data)
            if stamp > sim_time:
                sim_time = stamp
                message = Clock()
                message.clock.sec, message.clock.nanosec = divmod(stamp, 1_000_000_000)
                clock_publisher.publish(message)
    deadline = time.monotonic() + FLUSH_TIMEOUT
    for publisher in list(publishers.values()) + [clock_publisher] * (clock_publisher is not None):
        left = max(0.0, deadline - time.monotonic())
        if not publisher.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))):
            log(f'bag play: {publisher.topic_name}: not every reader acknowledged within '
                f'{FLUSH_TIMEOUT:g} s')
    return len(messages)


def advertise(live, kinds):
    """A channel on ``live`` for each topic of ``kinds`` (:func:`read_bag`)."""
    for topic, (type_name, _) in kinds.items():
        live.add_topic(topic, type_name, definition=message_definition(type_name))


def _wait_for_matches(node, publishers, timeout=MATCH_TIMEOUT):
    """Wait (at most ``timeout`` [s]) until each publisher has matched every subscription its
    topic has in the graph, so that the first messages go to readers already matched."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and any(
            p.get_subscription_count() < node.count_subscribers(p.topic_name)
            for p in publishers):
        time.sleep(0.01)


def _has_header(type_name):
    """Whether the first field of messages of ``type_name`` is a std_msgs/Header."""
    fields = message_class(type_name).get_fields_and_field_types()
    return next(iter(fields.values()), None) == 'std_msgs/Header'


def bag_play(args):
    """The ``./qt bag play`` command; returns its exit status."""
    if args.rate <= 0:
        raise LiveError(f'--rate {args.rate:g}: the pace factor must be > 0')
    directory = bag_directory(args.bag)
    kinds, messages = read_bag(directory, args.topics)
    domain = graph_domain(args.domain, idle=0)
    if args.live is not None and port_problem(args.live, args.live_host):
        raise LiveError(port_problem(args.live, args.live_host))
    live = None if args.live is None else LiveView(args.live, args.live_host)
    try:
        if live is not None:
            advertise(live, kinds)
        with Graph(domain) as graph:
            graph.settled()  # the readers already there are discovered before the first message
            if live is not None:
                print(f'live view: {live.url} (Foxglove: Open connection, Foxglove WebSocket)',
                      flush=True)
            print(f'playing {len(messages)} messages of {len(kinds)} topics on ROS domain '
                  f'{domain} at {args.rate:g}x', flush=True)
            played = play(graph.node, kinds, messages, args.rate, args.clock, live)
            print(f'played {played} messages', flush=True)
        return 0
    finally:
        if live is not None:
            live.close()
