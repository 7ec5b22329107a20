"""live_view: serve the cell's topics to Foxglove, live, over its WebSocket protocol.

A bridge on foxglove-sdk's server: every topic of the graph, or ``topics`` only,
/diagnostics among them, is advertised as a channel named by its fully qualified name, its
schema the type (``sensor_msgs/msg/JointState``) with its ros2msg text and every
dependency's, as the bag's MCAP schemas (:func:`dualarm_sim.bringup.bag.msg_definition`), its
messages CDR as the DDS reader took them (a raw subscription: nothing decoded or
re-encoded), stamped with their reception time.

Clients of both subprotocols connect on ``host``:``port`` (127.0.0.1:8765 by default, the
port Foxglove opens): ``foxglove.sdk.v1`` (Foxglove) and the classic
``foxglove.websocket.v1`` (Lichtblick, older Foxglove Studio). The SDK's server accepts
only the first, so it listens on a free loopback port, and that address is a
:class:`~dualarm_sim.bringup.subprotocol_relay.SubprotocolRelay`'s, which passes each
client's messages to and from it unchanged (the two are one wire format).

An observer of the loop: a topic is subscribed only while a client subscribes to its
channel, best effort and volatile with a small depth (a publisher never waits for it, and
a slow client loses the oldest messages, not the loop's time); a latched topic (its
publishers transient local) reliable and transient local with depth 1, so that a viewer
opened late still gets its value. In Foxglove: Open connection, Foxglove WebSocket, the URL
of :func:`url`.

foxglove-sdk 0.30 has a race: a channel created while a client is connected can be
advertised to it before the server takes subscriptions to it; the client then gets the
status "Unknown channel ID: N" (about 1 cell start in 3 here, for a client that connects
at once) and must subscribe again (the tests' client does; in Foxglove, close and reopen
the panel's topic).
"""

from __future__ import annotations

import math
import threading
import time

import foxglove
from foxglove.websocket import ChannelView, Client
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from dualarm_control.config import ConfigError, ParameterSpec
from dualarm_control.nodes.conversions import message_class
from dualarm_control.nodes.health import wall_timer
from dualarm_control.nodes.parameters import declare_all
from dualarm_control.transport.runner import run_node
from dualarm_sim.bringup.bag import msg_definition
from dualarm_sim.bringup.subprotocol_relay import SubprotocolRelay

DEFAULT_PORT = 8765        # Foxglove's default connection
LOOPBACK = '127.0.0.1'     # where the SDK's server listens, behind the relay
LIVE_VIEW_PARAMETERS = (
    ParameterSpec('host', '127.0.0.1',
                  'address the WebSocket server listens on (127.0.0.1: this machine only)'),
    ParameterSpec('port', DEFAULT_PORT,
                  "the WebSocket server's TCP port (8765: Foxglove's default; 0: a free one, "
                  'logged)', 0, 65535),
    ParameterSpec('topics', [''],
                  "topics to serve (relative ones in the node's namespace); [''] or empty: "
                  'every topic seen'),
    ParameterSpec('discovery_period', 0.5, 'how often to look for new or gone topics [s]',
                  0.05, 10.0),
    ParameterSpec('subscribe_period', 0.1,
                  "how often to follow the clients' subscriptions with the node's own: how "
                  'late a channel starts after a client subscribed, at most [s]', 0.01, 10.0),
)
DEPTH = 10                 # messages a volatile subscription holds for the server
GONE = 3.0                 # [s] a topic absent from the graph this long: its channel closes
WELCOME = 1.0              # [s] a latched value is sent again this long after a client joins
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
OBSERVER = QoSProfile(depth=DEPTH, reliability=ReliabilityPolicy.BEST_EFFORT)


def url(host: str = '127.0.0.1', port: int = DEFAULT_PORT) -> str:
    """Return the WebSocket URL a Foxglove client opens for the server at host:port."""
    return f'ws://{host}:{port}'


def connection_hint(host: str = '127.0.0.1', port: int = DEFAULT_PORT) -> str:
    """Return one line that says where the live view is and how to open it."""
    return (f'live view: {url(host, port)} (in Foxglove: Open connection, Foxglove WebSocket, '
            'this URL)')


class _Subscribers:
    """The channels clients subscribe to, by channel id (the server calls it from its thread)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._counts: dict[int, int] = {}

    def on_subscribe(self, client: Client, channel: ChannelView) -> None:
        del client
        with self._lock:
            self._counts[channel.id] = self._counts.get(channel.id, 0) + 1

    def on_unsubscribe(self, client: Client, channel: ChannelView) -> None:
        del client
        with self._lock:
            left = self._counts.get(channel.id, 0) - 1
            if left > 0:
                self._counts[channel.id] = left
            else:
                self._counts.pop(channel.id, None)

    def counts(self) -> dict[int, int]:
        """Return, by channel id, how many clients subscribe to it (those with one or more)."""
        with self._lock:
            return dict(self._counts)


class LiveView(Node):
    """Serve the graph's topics, raw CDR with their ros2msg schemas, to Foxglove clients."""

    def __init__(self, **kwargs) -> None:
        """Start the server and look for topics (kwargs go to Node)."""
        super().__init__('live_view', **kwargs)
        values = declare_all(self, LIVE_VIEW_PARAMETERS)
        # a relative name is the node's namespace's, as a subscription would take it
        self._wanted = {self.resolve_topic_name(t) for t in values['topics'] if t}
        self._subscribers = _Subscribers()
        self._foxglove = foxglove.Context()
        self._server = foxglove.start_server(
            name='dualarm cell', host=LOOPBACK, port=0, server_listener=self._subscribers,
            context=self._foxglove)
        try:
            self._relay = SubprotocolRelay(values['host'], values['port'],
                                           url(LOOPBACK, self._server.port))
        except OSError as error:        # a port in use, an unknown host
            self._server.stop()
            raise ConfigError(f"cannot serve on {values['host']}:{values['port']} "
                              f"(parameters 'host', 'port'): {error}") from None
        self.url = url(values['host'], self._relay.port)
        self._channels: dict[str, foxglove.Channel] = {}
        self._latched: dict[str, bool] = {}
        self._subs = {}
        self._last: dict[str, bytes] = {}         # the last message of each latched topic
        self._welcome: dict[str, float] = {}      # latched: send _last again until then
        self._client_counts: dict[int, int] = {}  # each channel's clients, at the last look
        self._skipped: set[str] = set()           # topics whose schema text is not to be had
        self._missing_since: dict[str, float] = {}  # served topics not seen in the graph
        self.served: dict[str, int] = {}
        self._discovery_timer = wall_timer(self, values['discovery_period'],
                                           self.discovery_callback)
        self._subscribe_timer = wall_timer(self, values['subscribe_period'],
                                           self.subscribe_callback)
        self.discovery_callback()
        self.get_logger().info(f"serving {sorted(self._wanted) or 'every topic'} on "
                               f'{self.url}')

    def discovery_callback(self) -> None:
        """Advertise the topics new to the graph (one type each), close the gone ones."""
        seen = set()
        for topic, types in self.get_topic_names_and_types():
            if self._wanted and topic not in self._wanted:
                continue
            seen.add(topic)
            if topic in self._channels or topic in self._skipped or len(types) != 1:
                continue
            offered = [info.qos_profile for info in self.get_publishers_info_by_topic(topic)]
            if not offered:
                continue        # only subscribers so far: nothing to serve
            try:
                schema = msg_definition(types[0])
            except (FileNotFoundError, ValueError) as error:
                self._skipped.add(topic)
                self.get_logger().warning(f'not serving {topic}: {error}')
                continue
            self._latched[topic] = any(
                profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for profile in offered)
            self._channels[topic] = foxglove.Channel(
                topic, message_encoding='cdr', context=self._foxglove,
                schema=foxglove.Schema(name=types[0], encoding='ros2msg',
                                       data=schema.encode()))
            self.served[topic] = 0
        now = time.monotonic()
        for topic in self._channels:
            if topic in seen:
                self._missing_since.pop(topic, None)
            else:
                self._missing_since.setdefault(topic, now)
        for topic in [t for t, since in self._missing_since.items() if now - since >= GONE]:
            del self._missing_since[topic]
            self._unsubscribe(topic)
            self._channels.pop(topic).close()
            self.get_logger().info(f'{topic} left the graph: its channel is closed')

    def subscribe_callback(self) -> None:
        """Subscribe the topics clients subscribe to; unsubscribe the others.

        A client that joins a latched topic gets its last value again at every tick for
        WELCOME s (every client of the channel does: a latched value twice is the same
        value). Once was not enough: the server calls ``on_subscribe`` from its own thread,
        and at nice 10 on a busy machine the value logged at once could come before the
        server had the client's subscription, and was lost for good.
        """
        counts, before = self._subscribers.counts(), self._client_counts
        self._client_counts = counts
        now = time.monotonic()
        for topic, channel in self._channels.items():
            if channel.id() not in counts:
                self._unsubscribe(topic)
                continue
            if topic not in self._subs:
                self._subs[topic] = self.create_subscription(
                    message_class(channel.schema_name()), topic,
                    lambda data, c=channel, t=topic: self.message_callback(c, t, data),
                    LATCHED if self._latched[topic] else OBSERVER, raw=True)
            if self._latched[topic] and counts[channel.id()] > before.get(channel.id(), 0):
                self._welcome[topic] = now + WELCOME
            if topic in self._last and self._welcome.get(topic, -math.inf) >= now:
                channel.log(self._last[topic], log_time=time.time_ns())

    def message_callback(self, channel: foxglove.Channel, topic: str, data: bytes) -> None:
        """Hand one serialized message to the server, stamped with its reception time."""
        channel.log(data, log_time=time.time_ns())
        self.served[topic] += 1
        if self._latched[topic]:
            self._last[topic] = data

    def _unsubscribe(self, topic: str) -> None:
        subscription = self._subs.pop(topic, None)
        self._last.pop(topic, None)
        self._welcome.pop(topic, None)
        if subscription is not None:
            self.destroy_subscription(subscription)

    def on_shutdown(self) -> None:
        """Stop the relay and the server (their clients see the connection close)."""
        self._relay.stop()
        self._server.stop()
        self.get_logger().info(f'served {sum(self.served.values())} messages on '
                               f'{sum(1 for n in self.served.values() if n)} topics')


def main(args=None):
    """Run the live view (exit 2 naming the parameter when one is wrong or the port taken)."""
    run_node(LiveView, 'live_view', args)


if __name__ == '__main__':
    main()
