"""bag_recorder: record topics, serialized as they come, to an MCAP bag (rosbag2 profile).

Subscribes raw (no deserialization) to every topic it discovers under its namespace (in the
root namespace: every topic), or to ``topics`` only (resolved in its namespace), and writes
each message with its reception time as log time and, for types that start with a header or
a time stamp, that stamp as publish time (read from the CDR bytes). In a namespace it also
records the graph-wide topics its cell's nodes publish at the root, as a cell at the root
does (``bag.GRAPH_TOPICS``: /rosout, /parameter_events, /diagnostics), but only its own
cell's messages of them: each is read for the node that sent it (a Log's logger name, a
ParameterEvent's node, a DiagnosticStatus's name), since another cell on the domain publishes
on the same topics. A topic whose publishers are transient local is subscribed transient
local, so latched values are kept, and its publishers' QoS (reliability, durability,
history and depth) is what the bag says they offered. Discovery does not carry a writer's
history (rmw reports it unknown, depth 0, which is all rosbag2 writes), so the depth is the
one the cell's publishers keep (:func:`kept_depth`): 1 for a latched topic
(``qos.LATCHED_QOS``), so that a replay gives a late subscriber the newest message only, as
the run did.
Five times a second it publishes ``recorder/status`` (std_msgs/String, JSON:
``{"messages": {topic: count}, "newest_stamp_ns": {topic: stamp}}``, the stamp being the
newest header stamp written), so that whoever stops it can first wait for the last message of
a run to be on disk; on SIGINT it finishes the file and writes metadata.yaml beside it.

Killed (SIGKILL, a crash), it leaves a file that ``bringup.bag.read_messages`` reads
up to its last closed chunk: chunks close as they fill (64 KiB), and at the latest
``flush_period`` (0.5 s) after the oldest message not yet written out, when a timer closes,
writes out and fsyncs the open one even if no message comes. So a kill loses at most the last
``flush_period`` of messages. The bag format is in dualarm_sim/bringup/bag.py.
"""

from __future__ import annotations

import json
from pathlib import Path
import time

from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_parameter_events,
)
from rclpy.serialization import deserialize_message
from std_msgs.msg import String

from dualarm_control.config import ParameterSpec
from dualarm_control.nodes.conversions import message_class
from dualarm_control.nodes.health import wall_timer
from dualarm_control.nodes.parameters import declare_all
from dualarm_control.transport.cdr import cdr_stamp
from dualarm_control.transport.qos import LATCHED_QOS, LOOP_QOS
from dualarm_control.transport.runner import run_node
from dualarm_sim.bringup.bag import (
    BEST_EFFORT,
    GRAPH_TOPICS,
    KEEP_ALL,
    KEEP_LAST,
    RELIABLE,
    TRANSIENT_LOCAL,
    VOLATILE,
    BagWriter,
    cell_topic,
    msg_definition,
    qos_yaml,
)

RECORDER_PARAMETERS = (
    ParameterSpec('path', 'bags/run',
                  'the bag to write: a folder as rosbag2 writes one (PATH/NAME_0.mcap and '
                  'metadata.yaml), or a file ending in .mcap (metadata.yaml beside it)'),
    ParameterSpec('topics', [''], 'topics to record; [""] or empty: every topic seen'),
    ParameterSpec('discovery_period', 0.2, 'how often to look for new topics [s]', 0.01,
                  10.0),
    ParameterSpec('status_period', 0.2, 'how often to publish /recorder/status [s]', 0.01,
                  10.0),
    ParameterSpec('run_file', '',
                  'a JSON file of what the run is ({"run": {...}, "scenario_text": ...}, the '
                  "starter's): into the bag as its dualarm_run metadata and the scenario as an "
                  'attachment; empty: none'),
    ParameterSpec('flush_period', 0.5,
                  'close, write out and fsync the open chunk at the latest this long after '
                  'its first message: what a killed recorder loses at most [s]', 0.01, 10.0),
)
STAMPED_FIRST = ('std_msgs/Header', 'builtin_interfaces/Time')
DEPTH = 1000
# The depth the publishers of the root's graph-wide topics keep: rcl's /rosout profile
# (rcl_qos_profile_rosout_default: keep last 1000, transient local), rclcpp's and rclpy's
# /parameter_events and the cell's /diagnostics (nodes/health.py, depth 10).
GRAPH_DEPTHS = {'/rosout': 1000, '/parameter_events': qos_profile_parameter_events.depth,
                '/diagnostics': 10}


def _starts_with_stamp(type_name: str) -> bool:
    """Return whether a type's first field is a Header or a Time (its stamp comes first)."""
    try:
        text = msg_definition(type_name)
    except (FileNotFoundError, ValueError):
        return False
    for line in text.splitlines():
        line = line.split('#', 1)[0].strip()
        if line:
            return line.split()[0] in STAMPED_FIRST
    return False


class BagRecorder(Node):
    """Record raw messages of the graph to one MCAP file."""

    def __init__(self, **kwargs) -> None:
        """Open the bag and start looking for topics (kwargs go to Node)."""
        super().__init__('bag_recorder', **kwargs)
        values = declare_all(self, RECORDER_PARAMETERS)
        self._wanted = {self.resolve_topic_name(t) for t in values['topics'] if t}
        # in a namespace (a cell of several on one domain) only that cell's topics
        self._namespace = self.get_namespace()
        self._writer = BagWriter(values['path'], flush_period=values['flush_period'])
        if values['run_file']:
            described = json.loads(Path(values['run_file']).read_text())
            self._writer.add_run(described['run'], described.get('scenario_text'))
        self._stamped: dict[str, bool] = {}
        self._subs = {}
        self._senders: dict[str, type] = {}        # graph-wide topic: its message type
        self._newest: dict[str, int] = {}
        self._status_pub = self.create_publisher(String, 'recorder/status', LATCHED_QOS)
        self._discovery_timer = wall_timer(self, values['discovery_period'],
                                                  self.discovery_callback)
        self._status_timer = wall_timer(self, values['status_period'], self.status_callback)
        self._flush_timer = wall_timer(self, values['flush_period'], self.flush_callback)
        self.get_logger().info(f"recording {sorted(self._wanted) or 'every topic'} to "
                               f"{values['path']}")

    def discovery_callback(self) -> None:
        """Subscribe to topics not recorded yet (one type per topic)."""
        for topic, types in self.get_topic_names_and_types():
            if (topic in self._subs or topic == self._status_pub.topic_name or len(types) != 1
                    or cell_topic(topic, self._namespace) is None):
                continue
            if self._wanted and topic not in self._wanted:
                continue
            type_name = types[0]
            msg_type = message_class(type_name)
            offered = [info.qos_profile for info in self.get_publishers_info_by_topic(topic)]
            if not offered:
                continue        # seen by a subscriber only: its QoS is the publisher's to say
            latched = any(profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                          for profile in offered)
            qos = (QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                              durability=DurabilityPolicy.TRANSIENT_LOCAL) if latched
                   else QoSProfile(depth=DEPTH, reliability=LOOP_QOS.reliability))
            self._writer.add_topic(topic, type_name, _offered_yaml(topic, offered, latched))
            self._stamped[topic] = _starts_with_stamp(type_name)
            if topic in GRAPH_TOPICS and self._namespace != '/':
                self._senders[topic] = msg_type     # only this cell's nodes' messages
            self._subs[topic] = self.create_subscription(
                msg_type, topic, lambda data, t=topic: self.message_callback(t, data), qos,
                raw=True)

    def message_callback(self, topic: str, data: bytes) -> None:
        """Write one serialized message (of a graph-wide topic: if this cell's nodes sent it)."""
        if topic in self._senders and not self._from_cell(topic, data):
            return
        received = time.time_ns()
        published = None
        if self._stamped[topic] and len(data) >= 12:
            published = cdr_stamp(data)
            self._newest[topic] = max(published, self._newest.get(topic, published))
        self._writer.write(topic, data, received, published)

    def _from_cell(self, topic: str, data: bytes) -> bool:
        """Return whether a node of this cell sent a graph-wide topic's message."""
        prefix = self._namespace.rstrip('/') + '/'
        return any(sender.startswith(prefix) for sender in
                   _senders(topic, deserialize_message(data, self._senders[topic])))

    @property
    def counts(self) -> dict[str, int]:
        """Return the messages written so far, per topic."""
        return dict(self._writer.counts)

    def status_callback(self) -> None:
        """Say how much was recorded, per topic, and the newest stamp written."""
        self._status_pub.publish(String(data=json.dumps(
            {'messages': self._writer.counts, 'newest_stamp_ns': self._newest})))

    def flush_callback(self) -> None:
        """Close, write out and fsync the open chunk (when traffic is low: none closed it)."""
        self._writer.flush()

    def on_shutdown(self) -> None:
        """Finish the bag (summary, footer, metadata.yaml)."""
        self._writer.close()
        self.get_logger().info(f'wrote {sum(self._writer.counts.values())} messages to '
                               f'{self._writer.path}')


def _senders(topic: str, msg) -> list[str]:
    """Return the full names of the nodes a graph-wide topic's message comes from.

    A Log's logger name ('cell1.plant_simulator'), a ParameterEvent's node
    ('/cell1/plant_simulator'), each DiagnosticStatus's name ('cell1/plant_simulator').
    """
    if topic == '/rosout':
        return ['/' + msg.name.replace('.', '/')]
    if topic == '/parameter_events':
        return [msg.node]
    return ['/' + status.name.lstrip('/') for status in msg.status]


def kept_depth(topic: str, offered: list, latched: bool) -> int:
    """Return how many messages a topic's publishers keep (0: keep all).

    What discovery says when it says it (rmw_fastrtps and rmw_cyclonedds report an unknown
    history and depth 0), else the cell's: the root's graph-wide topics their publishers'
    (:data:`GRAPH_DEPTHS`), a latched topic ``LATCHED_QOS``'s depth, any other ``LOOP_QOS``'s.
    """
    said = [p.depth for p in offered if p.history == HistoryPolicy.KEEP_LAST and p.depth > 0]
    if said:
        return max(said)
    if any(p.history == HistoryPolicy.KEEP_ALL for p in offered):
        return 0
    if topic in GRAPH_DEPTHS:
        return GRAPH_DEPTHS[topic]
    return LATCHED_QOS.depth if latched else LOOP_QOS.depth


def _offered_yaml(topic: str, offered: list, latched: bool) -> str:
    """Return the offered QoS of a topic's publishers as rosbag2 writes it, with its depth."""
    reliable = not offered or any(p.reliability == ReliabilityPolicy.RELIABLE for p in offered)
    depth = kept_depth(topic, offered, latched)
    return qos_yaml(RELIABLE if reliable else BEST_EFFORT,
                    TRANSIENT_LOCAL if latched else VOLATILE,
                    depth=depth, history=KEEP_LAST if depth else KEEP_ALL)


def main(args=None):
    """Run the recorder (exit 2 naming the parameter when one is wrong)."""
    run_node(BagRecorder, 'bag_recorder', args)


if __name__ == '__main__':
    main()
