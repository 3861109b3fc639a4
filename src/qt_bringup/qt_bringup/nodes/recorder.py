"""Recorder node: records every topic of the ROS graph, raw, into a rosbag2 MCAP bag.

Parameters: ``output_dir`` (the bag directory to create; required, must not exist),
``discovery_period`` [s] (how often the graph is searched for new topics), ``exclude_topics``
(fully qualified names not to record), ``live_port`` (-1, the default: none; else every
recorded message is also served there on a Foxglove WebSocket, qt_bringup.live_view; 0: any
free port, the address is in the log; ``qt run --live`` gives a port) and ``live_host``
(127.0.0.1).

Like ``ros2 bag record --all``, it subscribes to each topic that has a publisher once it
appears, requesting what all its publishers offer (reliable only if all are reliable,
transient local only if all are), with a keep-last 5000 reader queue, and writes the offered
profiles into the bag. It does not record what it publishes itself: it has no /rosout
publisher (its log goes to the console) and no parameter services. For speed it keeps one
rcl wait set and takes serialized messages straight from the subscriptions, with no executor,
in batches (``BATCH_PERIOD``).
On SIGINT or SIGTERM it drains until 0.3 s pass without a message (at most 3 s; a second
signal ends the drain at once), closes the bag and exits 0.
"""

import os
import sys
import time

import rclpy
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from rclpy.exceptions import InvalidParameterValueException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.parameter import Parameter
from rclpy.qos import (
    DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy)
from rclpy.signals import SignalHandlerOptions

from qt_bringup.bag_writer import BagWriter
from qt_bringup.live_view import LOCALHOST, LiveView, Sinks
from qt_bringup.msg_definitions import message_class, message_definition, type_hash
from qt_common.node_main import DELIVERED, StopRequest, end_if_stuck

READER_DEPTH = 5000
MAX_WAIT_NS = 100_000_000      # bounds how long a signal waits to be seen
# After a take the recorder sleeps this long, so that it wakes once per batch of messages, not
# once per message (the log time is the middleware's receive time, which this does not move).
BATCH_PERIOD = 0.01            # [s]
DRAIN_QUIET_NS = 300_000_000
DRAIN_MAX_NS = 3_000_000_000


def _rmw_time(duration):
    """rosbag2's {sec, nsec} of an rclpy Duration."""
    return {'sec': duration.nanoseconds // 10**9, 'nsec': duration.nanoseconds % 10**9}


def offered_qos(profile):
    """rosbag2's (metadata version 9) YAML mapping of an offered rclpy QoSProfile."""
    return {
        'history': HistoryPolicy(profile.history).name.lower(),
        'depth': profile.depth,
        'reliability': ReliabilityPolicy(profile.reliability).name.lower(),
        'durability': DurabilityPolicy(profile.durability).name.lower(),
        'deadline': _rmw_time(profile.deadline),
        'lifespan': _rmw_time(profile.lifespan),
        'liveliness': LivelinessPolicy(profile.liveliness).name.lower(),
        'liveliness_lease_duration': _rmw_time(profile.liveliness_lease_duration),
        'avoid_ros_namespace_conventions': profile.avoid_ros_namespace_conventions,
    }


def reader_qos(offers):
    """The reader QoS rosbag2 adapts to these offers, with a deep keep-last queue."""
    reliable = all(p.reliability == ReliabilityPolicy.RELIABLE for p in offers)
    latched = all(p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in offers)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=READER_DEPTH,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)



class Recorder:
    """Discovers topics, subscribes raw, and moves every message into the bag writer."""

    def __init__(self, node, writer, exclude):
        """Record the graph seen by node into writer, except the topics in exclude."""
        self.node = node
        self.writer = writer
        self.done = set(exclude)   # topics subscribed, skipped or excluded
        self.subscriptions = {}    # handle pointer -> (subscription, topic)
        self.wait_set = None
        self.last_time = 0

    def _offers(self, topic):
        """QoS profiles offered by the topic's publishers other than this node."""
        me = (self.node.get_name(), self.node.get_namespace())
        return [info.qos_profile for info in self.node.get_publishers_info_by_topic(topic)
                if (info.node_name, info.node_namespace) != me]

    def discover(self):
        """Subscribe to each new topic that has a publisher."""
        for topic, types in self.node.get_topic_names_and_types():
            if topic in self.done:
                continue
            offers = self._offers(topic)
            if offers:
                self.done.add(topic)
                self._subscribe(topic, types, offers)

    def _subscribe(self, topic, types, offers):
        """Subscribe to one topic and add it to the bag, or say once why it is skipped."""
        log = self.node.get_logger()
        if len(types) != 1:
            log.warning(f'not recording {topic}: it has several types {types}')
            return
        try:
            msg_type = message_class(types[0])
            definition, digest = message_definition(types[0]), type_hash(types[0])
        except (ImportError, AttributeError, ValueError) as error:
            log.warning(f'not recording {topic}: cannot resolve type {types[0]}: {error}')
            return
        qos = reader_qos(offers)
        if qos.reliability == ReliabilityPolicy.BEST_EFFORT and any(
                p.reliability == ReliabilityPolicy.RELIABLE for p in offers):
            log.warning(f'{topic}: some publishers are best effort: recording it best effort')
        self.writer.add_topic(topic, types[0], [offered_qos(p) for p in offers],
                              type_description_hash=digest, definition=definition)
        sub = self.node.create_subscription(msg_type, topic, lambda _: None, qos, raw=True)
        self.subscriptions[sub.handle.pointer] = (sub, topic)
        self.wait_set = _rclpy.WaitSet(len(self.subscriptions), 0, 0, 0, 0, 0,
                                       self.node.context.handle)
        log.debug(f'recording {topic} ({types[0]})')

    def wait_and_take(self, timeout_ns):
        """Wait up to timeout_ns for messages, write all that are there in the order they were
        received (their log time is the middleware's receive time); return how many."""
        if self.wait_set is None:
            time.sleep(timeout_ns / 1e9)
            return 0
        wait_set = self.wait_set
        wait_set.clear_entities()
        for sub, _ in self.subscriptions.values():
            wait_set.add_subscription(sub.handle)
        wait_set.wait(timeout_ns)
        batch = []
        for pointer in wait_set.get_ready_entities('subscription'):
            sub, topic = self.subscriptions[pointer]
            take, msg_type = sub.handle.take_message, sub.msg_type
            while (taken := take(msg_type, True)) is not None:
                data, info = taken
                batch.append((info['received_timestamp'], topic, data, info['source_timestamp']))
        batch.sort(key=lambda item: item[0])
        write, last = self.writer.write, self.last_time
        for received, topic, data, source in batch:
            last = max(last, received)  # log times never decrease in the file
            write(topic, data, last, source)
        self.last_time = last
        return len(batch)

    def record(self, stop, period_ns):
        """Record until a signal, discovering every period_ns; then drain."""
        next_discovery = time.monotonic_ns()
        while not stop.count:
            now = time.monotonic_ns()
            if now >= next_discovery:
                self.discover()
                next_discovery = now + period_ns
            if self.wait_and_take(min(next_discovery - now, MAX_WAIT_NS)):
                time.sleep(BATCH_PERIOD)
        self.drain(stop)

    def drain(self, stop):
        """Take messages until none came for DRAIN_QUIET_NS (bounded, or a second signal)."""
        deadline = time.monotonic_ns() + DRAIN_MAX_NS
        while stop.count < 2 and time.monotonic_ns() < deadline:
            if not self.wait_and_take(DRAIN_QUIET_NS):
                return


def _parameters(node):
    """(output_dir, discovery period [ns], excluded topics, live port, live host), or a
    ValueError saying why not."""
    output_dir = node.declare_parameter('output_dir', '').value
    try:
        period = node.declare_parameter('discovery_period', 0.1, ParameterDescriptor(
            description='seconds between searches of the graph for new topics',
            floating_point_range=[FloatingPointRange(from_value=0.01, to_value=10.0)])).value
    except InvalidParameterValueException as error:
        raise ValueError(f'discovery_period must be within [0.01, 10] s: {error}') from None
    exclude = node.declare_parameter('exclude_topics', Parameter.Type.STRING_ARRAY).value or []
    live_port = node.declare_parameter('live_port', -1).value
    live_host = node.declare_parameter('live_host', LOCALHOST).value
    if not output_dir:
        raise ValueError('parameter output_dir is required (the bag directory to create)')
    if type(live_port) is not int or not -1 <= live_port <= 65535:
        raise ValueError(f'live_port = {live_port!r}: -1 (no live view), 0 (any free port) or '
                         f'a port 1-65535')
    return output_dir, int(period * 1e9), exclude, live_port, live_host


def _run(node, stop):
    """Record into the bag named by the parameters; return the exit status."""
    log = node.get_logger()
    live = None
    try:
        output_dir, period_ns, exclude, live_port, live_host = _parameters(node)
        if live_port >= 0:
            live = LiveView(live_port, live_host)
        writer = BagWriter(output_dir)
    except (ValueError, OSError) as error:
        log.error(f'cannot record: {error}')
        if live is not None:
            live.close()
        return 1
    with writer:
        log.info(f'recording every topic into {writer.directory}'
                 + (f' except {", ".join(exclude)}' if exclude else ''))
        if live is not None:
            log.info(f'live view at {live.url} (Foxglove: Open connection, Foxglove '
                     f'WebSocket)')
        try:
            Recorder(node, writer if live is None else Sinks(writer, live),
                     exclude).record(stop, period_ns)
        finally:
            if live is not None:
                live.close()
    counts = writer.topic_counts()
    log.info(f'recorded {sum(counts.values())} messages into {writer.directory}: '
             + ', '.join(f'{topic} {count}' for topic, count in counts.items()))
    return 0


def main(args=None):
    """Entry point: ``recorder --ros-args -p output_dir:=bags/run1``."""
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = StopRequest()
    node = rclpy.create_node('recorder', enable_rosout=False, start_parameter_services=False)
    try:
        status = _run(node, stop)
        if status == 0:  # the bag is closed: for the bring-up, should destroy_node hang
            print(f'stopping: {DELIVERED}; the bag is closed', file=sys.stderr, flush=True)
    finally:
        end_if_stuck(os.getpid())
        node.destroy_node()
        rclpy.try_shutdown()
    sys.exit(status)


if __name__ == '__main__':
    main()
