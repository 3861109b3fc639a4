"""``qt node|topic|param|bag info``: the everyday ``ros2`` commands for a running graph.

The ``ros2`` command line is not on PyPI, so the pip underlay has none; these keep its names,
arguments and output close enough that habits carry over (on a full ROS install the real
``ros2`` works on the same graphs). A command finds its graph by ROS domain: ``--domain D``,
else ``ROS_DOMAIN_ID`` when set, else the only domain a ``./qt run`` holds now
(:func:`qt_bringup.domains.held_domains`); with several, it names them and asks for ``--domain``.

The subscriptions are best effort and volatile, so they match every publisher (lockstep,
latched, sensor) without slowing it down: a lockstep graph does not wait for them.
"""
import glob
import os
import sys
import time

import yaml

from qt_bringup.domains import held_domains, user_domain
from qt_bringup.msg_definitions import message_class

DISCOVERY = 3.0  # [s] at most, to listen for what was asked for
STABLE = 0.5     # [s] a listing waits until the graph stayed the same this long
ARRAY_SHOWN = 16  # with --no-arr, arrays longer than this are shown as their length


class LiveError(RuntimeError):
    """What was asked for is not in the graph; the message says what is."""


def graph_domain(domain=None, environ=os.environ, idle=None):
    """The domain to look at (module docstring), ``idle`` when no run is going (None: a
    LiveError); LiveError when it is not clear."""
    if domain is not None:
        return domain
    user = user_domain(environ)
    if user is not None:
        return user
    held = held_domains()
    if len(held) == 1:
        return held[0]
    if not held and idle is not None:
        return idle
    if not held:
        raise LiveError('no ./qt run is going (no ROS domain is held); start one, or give '
                        '--domain D')
    raise LiveError(f'several runs are going, on ROS domains {", ".join(map(str, held))}: '
                    'give --domain D')


class Graph:
    """An rclpy node on the graph's domain, with an executor to spin it (a context manager)."""

    def __init__(self, domain):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node(f'qt_cli_{os.getpid()}', context=self.context,
                                      start_parameter_services=False)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.domain = domain

    def spin(self, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end and self.context.ok():
            self.executor.spin_once(timeout_sec=min(0.05, max(0.0, end - time.monotonic())))

    def wait_for(self, found, timeout=DISCOVERY):
        """Spin until ``found()`` is true (True) or ``timeout`` [s] passed (False)."""
        end = time.monotonic() + timeout
        while not found():
            if time.monotonic() > end:
                return False
            self.spin(0.05)
        return True

    def settled(self):
        """Spin until the nodes and topics seen stayed the same for STABLE (at most
        DISCOVERY)."""
        seen, since, end = None, time.monotonic(), time.monotonic() + DISCOVERY
        while time.monotonic() < end:
            now = (self.nodes(), sorted(self.topics()))
            if now != seen:
                seen, since = now, time.monotonic()
            elif time.monotonic() - since >= STABLE and now[0]:
                return
            self.spin(0.05)

    def nodes(self):
        own = self.node.get_name()
        return sorted(f"{ns.rstrip('/')}/{name}" for name, ns in
                      self.node.get_node_names_and_namespaces() if name != own)

    def topics(self):
        return {name: types for name, types in self.node.get_topic_names_and_types()}

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        import rclpy
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)



def message_data(msg, no_arr=False):
    """A message as plain data (dicts, lists, numbers, strings), arrays elided with no_arr."""
    if hasattr(msg, 'get_fields_and_field_types'):
        return {field: message_data(getattr(msg, field), no_arr)
                for field in msg.get_fields_and_field_types()}
    if isinstance(msg, (bytes, bytearray)) or (hasattr(msg, '__len__') and
                                               not isinstance(msg, str)):
        values = list(msg)
        if no_arr and len(values) > ARRAY_SHOWN:
            return f'<array of {len(values)} values>'
        return [message_data(v, no_arr) for v in values]
    if hasattr(msg, 'item'):  # numpy scalars
        return msg.item()
    return msg


def field_of(data, path):
    for part in path.split('.') if path else ():
        if not isinstance(data, dict) or part not in data:
            raise LiveError(f'no field {part!r} in {path!r}; fields here: '
                            f'{", ".join(data) if isinstance(data, dict) else "none"}')
        data = data[part]
    return data


def _topic_type(graph, topic):
    graph.wait_for(lambda: topic in graph.topics())
    topics = graph.topics()
    if topic not in topics:
        raise LiveError(f'topic {topic} is not in the graph on domain {graph.domain}; topics: '
                        f'{", ".join(sorted(topics)) or "none"}')
    return topics[topic][0]


def _subscribe(graph, topic, callback):
    from rclpy.qos import QoSProfile, ReliabilityPolicy, DurabilityPolicy, HistoryPolicy
    profile = QoSProfile(depth=100, history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.BEST_EFFORT,
                         durability=DurabilityPolicy.VOLATILE)
    return graph.node.create_subscription(message_class(_topic_type(graph, topic)), topic,
                                          callback, profile)


def node_list(args):
    with Graph(graph_domain(args.domain)) as graph:
        graph.settled()
        print('\n'.join(graph.nodes()))
    return 0


def topic_list(args):
    with Graph(graph_domain(args.domain)) as graph:
        graph.settled()
        for name, types in sorted(graph.topics().items()):
            print(f'{name} [{", ".join(types)}]' if args.show_types else name)
    return 0


def topic_echo(args):
    with Graph(graph_domain(args.domain)) as graph:
        received = []
        _subscribe(graph, args.topic, received.append)
        deadline = time.monotonic() + args.timeout if args.timeout else None
        shown = 0
        while graph.context.ok():
            graph.spin(0.05)
            while received:
                data = field_of(message_data(received.pop(0), args.no_arr), args.field)
                text = yaml.safe_dump(data, sort_keys=False, default_flow_style=None,
                                      width=100) if isinstance(data, (dict, list)) else \
                    f'{data}\n'
                print(text + '---', flush=True)
                shown += 1
                if args.once:
                    return 0
            if deadline and time.monotonic() > deadline:
                if not shown:
                    raise LiveError(f'no message on {args.topic} within {args.timeout:g} s')
                return 0
    return 0


def topic_hz(args):
    """A topic's average rate by receipt (wall) time, and by the median period of its header
    stamps (simulated time in a lockstep run), every second."""
    with Graph(graph_domain(args.domain)) as graph:
        arrivals, stamps = [], []

        def on_message(msg):
            arrivals.append(time.monotonic())
            header = getattr(msg, 'header', None)
            if header is not None:
                stamps.append(header.stamp.sec + header.stamp.nanosec * 1e-9)
        _subscribe(graph, args.topic, on_message)
        start = time.monotonic()
        while graph.context.ok():
            graph.spin(1.0)
            if len(arrivals) > 1:
                wall = (len(arrivals) - 1) / (arrivals[-1] - arrivals[0])
                line = f'average rate: {wall:.3f} Hz ({len(arrivals)} messages)'
                periods = sorted(b - a for a, b in zip(stamps, stamps[1:]) if b > a)
                if periods:  # the median period: a message lost (best effort) does not count
                    line += f', by their stamps: {1.0 / periods[len(periods) // 2]:.3f} Hz'
                print(line, flush=True)
            else:
                print(f'no messages on {args.topic} yet', flush=True)
            if args.duration and time.monotonic() - start >= args.duration:
                return 0 if len(arrivals) > 1 else 1
    return 0


def _client(graph, node_name):
    from rclpy.parameter_client import AsyncParameterClient
    name = node_name if node_name.startswith('/') else f'/{node_name}'
    if not graph.wait_for(lambda: name in graph.nodes()):
        raise LiveError(f'node {name} is not in the graph on domain {graph.domain}; nodes: '
                        f'{", ".join(graph.nodes()) or "none"}')
    client = AsyncParameterClient(graph.node, name)
    if not client.wait_for_services(timeout_sec=5.0):
        raise LiveError(f'node {name} answers no parameter service')
    return client, name


def _wait(graph, future, what):
    end = time.monotonic() + 5.0
    while not future.done() and time.monotonic() < end:
        graph.spin(0.05)
    if not future.done():
        raise LiveError(f'{what}: no answer within 5 s')
    return future.result()


def param_list(args):
    with Graph(graph_domain(args.domain)) as graph:
        client, name = _client(graph, args.node)
        result = _wait(graph, client.list_parameters(), f'list the parameters of {name}')
        print(f'{name}:')
        for parameter in sorted(result.result.names):
            print(f'  {parameter}')
    return 0


TYPE_NAMES = {1: 'Boolean', 2: 'Integer', 3: 'Double', 4: 'String', 5: 'Byte array',
              6: 'Boolean array', 7: 'Integer array', 8: 'Double array', 9: 'String array'}


def parameter_value(value):
    """(type name, Python value) of an rcl_interfaces/ParameterValue."""
    from rclpy.parameter import parameter_value_to_python
    return TYPE_NAMES.get(value.type, 'Not set'), parameter_value_to_python(value)


def _parameter_client(graph, node_name, parameter):
    """The parameter client of a node that has ``parameter``; LiveError naming what it has."""
    client, name = _client(graph, node_name)
    listed = _wait(graph, client.list_parameters(), f'list the parameters of {name}')
    if parameter not in listed.result.names:
        raise LiveError(f'{name} has no parameter {parameter!r}; it has: '
                        f'{", ".join(sorted(listed.result.names))}')
    return client, name


def param_get(args):
    with Graph(graph_domain(args.domain)) as graph:
        client, name = _parameter_client(graph, args.node, args.name)
        result = _wait(graph, client.get_parameters([args.name]), f'get {name} {args.name}')
        kind, value = parameter_value(result.values[0])
        print(f'{kind} value is: {value}')
    return 0


def param_set(args):
    """Set a parameter (the value read as YAML, as ``ros2 param set`` does); exit 1 when the
    node refuses it, with its reason."""
    from rclpy.parameter import Parameter
    value = yaml.safe_load(args.value)
    with Graph(graph_domain(args.domain)) as graph:
        client, name = _parameter_client(graph, args.node, args.name)
        result = _wait(graph, client.set_parameters([Parameter(args.name, value=value)]),
                       f'set {name} {args.name}')
        outcome = result.results[0]
        if not outcome.successful:
            print(f'Setting parameter failed: {outcome.reason}', file=sys.stderr)
            return 1
        print('Set parameter successful')
    return 0


def bag_directory(path):
    """The bag directory of a bag or run directory; LiveError when there is none."""
    directory = os.path.join(path, 'bag') if os.path.isdir(os.path.join(path, 'bag')) else path
    if not os.path.isfile(os.path.join(directory, 'metadata.yaml')):
        raise LiveError(f'{path}: no bag (metadata.yaml) here; a run directory or its bag/')
    return directory


def bag_info(args):
    """Files, duration, start, end and per-topic counts of a bag, like ``ros2 bag info``."""
    from pathlib import Path
    from rosbags.highlevel import AnyReader
    directory = bag_directory(args.bag)
    with AnyReader([Path(directory)]) as reader:
        files = sorted(os.path.basename(p) for p in glob.glob(os.path.join(directory, '*.mcap')))
        size = sum(os.path.getsize(os.path.join(directory, f)) for f in files)
        start, end = reader.start_time / 1e9, reader.end_time / 1e9
        print(f'Files:             {", ".join(files)}')
        print(f'Bag size:          {size / 2 ** 20:.1f} MiB')
        print('Storage id:        mcap')
        print(f'Duration:          {end - start:.3f}s')
        print(f'Start:             {start:.3f}')
        print(f'End:               {end:.3f}')
        print(f'Messages:          {reader.message_count}')
        for k, connection in enumerate(sorted(reader.connections, key=lambda c: c.topic)):
            print(f'{"Topic information: " if k == 0 else " " * 19}Topic: {connection.topic} | '
                  f'Type: {connection.msgtype} | Count: {connection.msgcount}')
    return 0
