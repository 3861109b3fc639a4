"""The Foxglove live view: what the recorder takes, served on a Foxglove WebSocket as it comes.

``./qt run ... --live [PORT]`` (and ``./qt bag play ... --live``) start one. Each recorded topic
becomes a channel with the recorder's own ros2msg definition as its schema and CDR messages, the
serialized bytes as received, so the Foxglove app decodes them as it decodes a rosbag2 MCAP
file: in Foxglove, "Open connection", "Foxglove WebSocket", ``ws://localhost:PORT``. The server
binds to localhost unless another host is given. :class:`LiveView` has the writer interface of
:class:`qt_bringup.bag_writer.BagWriter` (``add_topic``, ``write``) so the recorder feeds it the
same way; :class:`Sinks` feeds several.
"""
import socket

import foxglove

DEFAULT_PORT = 8765  # Foxglove's own default
LOCALHOST = '127.0.0.1'


def port_problem(port, host=LOCALHOST):
    """Why the live view cannot serve on ``host``:``port`` (checked before a run starts, so a
    taken port refuses the run instead of costing its recorder), or None."""
    if not 1 <= port <= 65535:
        return f'--live {port}: a port is 1-65535'
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            probe.bind((host, port))
        except OSError as error:
            return f'--live {port}: cannot serve on {host}:{port}: {error.strerror}'
    return None


class LiveView:
    """A Foxglove WebSocket server with one channel per topic."""

    def __init__(self, port=DEFAULT_PORT, host=LOCALHOST, name='qt'):
        """Serve on ``host``:``port`` (0: any free port, see :attr:`port`: tests); OSError if
        taken."""
        self.context = foxglove.Context()
        try:
            self.server = foxglove.start_server(name=name, host=host, port=port,
                                                context=self.context)
        except RuntimeError as error:  # the SDK reports a port in use so
            raise OSError(f'cannot serve the live view on {host}:{port}: {error}') from None
        self.host = host
        self.channels = {}

    @property
    def port(self):
        return self.server.port

    @property
    def url(self):
        return f'ws://{self.host}:{self.port}'

    def add_topic(self, name, type_name, offered_qos_profiles=(), type_description_hash=None,
                  definition=''):
        """Advertise ``name`` as a channel of ``type_name`` ('pkg/msg/Type') in CDR."""
        schema = foxglove.Schema(name=type_name, encoding='ros2msg',
                                 data=definition.encode('utf-8'))
        self.channels[name] = foxglove.Channel(name, schema=schema, message_encoding='cdr',
                                               context=self.context)

    def write(self, topic, data, log_time_ns, publish_time_ns=None):
        """Send one serialized message to the clients subscribed to ``topic``."""
        self.channels[topic].log(bytes(data), log_time=log_time_ns)

    def close(self):
        self.server.stop()


class Sinks:
    """Several writers fed as one: each topic added to and each message written to all."""

    def __init__(self, *writers):
        self.writers = writers

    def add_topic(self, *args, **kwargs):
        for writer in self.writers:
            writer.add_topic(*args, **kwargs)

    def write(self, *args):
        for writer in self.writers:
            writer.write(*args)
