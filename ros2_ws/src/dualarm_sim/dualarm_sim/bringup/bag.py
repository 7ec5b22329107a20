"""MCAP bags in the rosbag2 ``ros2`` profile: write, describe, read (mcap, no rclpy).

What rosbag2 and Foxglove expect, and what :class:`BagWriter` writes:

- profile ``ros2``; one schema per message type, encoding ``ros2msg``, whose data is the
  type's full .msg text with every dependency appended after a line of 80 ``=`` and
  ``MSG: pkg/Name`` (what ``mcap_ros2`` and rosbag2 parse);
- one channel per topic, message encoding ``cdr``, metadata ``offered_qos_profiles``
  (YAML, as rosbag2 writes it: the publishers' own QoS, :func:`qos_yaml`, history and depth
  included, so that a latched topic is replayed transient local and keeps as many messages
  for a late subscriber as it did live: :func:`offered_profile`), the same in metadata.yaml;
- each message with its log time (reception) and publish time (the header stamp when it
  has one) in nanoseconds;
- what the run was (:meth:`BagWriter.add_run`): an MCAP metadata record ``dualarm_run``
  (the scenario's path, the strategy, and each node's resolved parameters as JSON, by node
  name) and the scenario file as an attachment, read back by :func:`read_run`;
- small chunks (64 KiB by default) closed as they fill, and closed anyway once the oldest
  message not yet written out is ``flush_period`` old (0.5 s of wall time by default):
  checked at each write and by :meth:`BagWriter.flush_if_due` or :meth:`BagWriter.flush`,
  which the recorder calls from a timer so that it holds when traffic is low. Each closed
  chunk goes straight to the operating system (no buffer in this process), and a timed
  flush also fsyncs the file. So a recorder killed mid-run (SIGKILL included) leaves a file
  readable up to its last closed chunk, losing at most the open one: the messages of the
  last ``flush_period``. A finished file also has its summary and footer, and a
  ``metadata.yaml`` beside it.

A bag is a folder as rosbag2 writes it (``run/`` holding ``run_0.mcap`` and
``metadata.yaml``: :func:`bag_layout`), or for a path ending in ``.mcap`` that one file
with metadata.yaml beside it; the readers take either (:func:`bag_file`).

The .msg texts come from the installed packages (``share/<pkg>/msg/<Name>.msg`` on
AMENT_PREFIX_PATH), as the ROS 2 wheels and a system ROS install them; their dependencies
are found by rosidl_adapter's .msg parser.
"""

from __future__ import annotations

from collections.abc import Iterator
import os
from pathlib import Path
import re
import struct
import time
from typing import NamedTuple

from mcap.exceptions import McapError
from mcap.records import Attachment, Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer
from rosidl_adapter.parser import parse_message_string

SEPARATOR = '=' * 80
DEFAULT_QOS = ('- history: 3\n  depth: 0\n  reliability: 1\n  durability: 2\n'
               '  deadline:\n    sec: 2147483647\n    nsec: 4294967295\n'
               '  lifespan:\n    sec: 2147483647\n    nsec: 4294967295\n'
               '  liveliness: 1\n  liveliness_lease_duration:\n    sec: 2147483647\n'
               '    nsec: 4294967295\n  avoid_ros_namespace_conventions: false\n')


RUN_METADATA = 'dualarm_run'     # the MCAP metadata record of what the run was
# rmw's enum values, as rosbag2 writes them (rmw_qos_*_policy_e)
RELIABLE, BEST_EFFORT = 1, 2
TRANSIENT_LOCAL, VOLATILE = 1, 2
KEEP_LAST, KEEP_ALL, HISTORY_UNKNOWN = 1, 2, 3
# What a cell's nodes publish at the root whatever their namespace (rcl's /rosout and
# /parameter_events, the cell's /diagnostics): a cell in a namespace records them as a cell
# at the root does, named as they are.
GRAPH_TOPICS = ('/diagnostics', '/parameter_events', '/rosout')


class OfferedQos(NamedTuple):
    """One offered QoS profile of a bag's topic, numbered as rmw numbers its policies."""

    reliability: int = RELIABLE
    durability: int = VOLATILE
    history: int = HISTORY_UNKNOWN
    depth: int = 0              # 0 with HISTORY_UNKNOWN: the recorder could not tell


def qos_yaml(reliability: int = RELIABLE, durability: int = VOLATILE, depth: int = 0,
             history: int = 3) -> str:
    """Return one offered QoS profile as rosbag2's ``offered_qos_profiles`` YAML.

    ``reliability`` and ``durability`` as rmw numbers them (1 reliable / transient local,
    2 best effort / volatile), ``history`` too (1 keep last ``depth`` messages, 2 keep all,
    3 unknown, with depth 0); deadline, lifespan and liveliness at rmw's defaults.
    """
    return (f'- history: {int(history)}\n  depth: {int(depth)}\n'
            f'  reliability: {int(reliability)}\n  durability: {int(durability)}\n'
            + DEFAULT_QOS.split('  durability: 2\n', 1)[1])


def offered_profile(qos_text: str) -> OfferedQos:
    """Return the first profile of an ``offered_qos_profiles`` text (defaults where silent).

    DDS discovery does not carry a writer's history: rosbag2 writes what the graph says,
    history 3 (unknown) and depth 0, and so do bags recorded before the recorder wrote the
    depth its publishers keep (:mod:`dualarm_sim.bringup.bag_recorder`).
    """
    values: dict[str, int] = {}
    for line in qos_text.splitlines():
        key, _, value = line.strip().lstrip('- ').partition(':')
        if key in OfferedQos._fields and key not in values and value.strip():
            values[key] = int(value)
    return OfferedQos(**values)


def offered_qos(qos_text: str) -> tuple[int, int]:
    """Return (reliability, durability) of an ``offered_qos_profiles`` text (its first)."""
    profile = offered_profile(qos_text)
    return profile.reliability, profile.durability


def bag_layout(path: str | Path) -> Path:
    """Return the MCAP file to write for a bag at ``path``.

    A folder as rosbag2 writes one (``NAME/NAME_0.mcap``, metadata.yaml in it), or a path
    ending in ``.mcap`` as that file.
    """
    path = Path(path)
    return path if path.suffix == '.mcap' else path / f'{path.name}_0.mcap'


def bag_file(path: str | Path) -> Path:
    """Return the MCAP file of a bag: a folder's (its metadata.yaml's, else its one .mcap).

    FileNotFoundError when there is none.
    """
    path = Path(path)
    if path.is_file():
        return path
    if path.is_dir():
        metadata = path / 'metadata.yaml'
        if metadata.is_file():
            match = re.search(r'relative_file_paths:\s*\n\s*-\s*(\S+)', metadata.read_text())
            if match and (path / match.group(1)).is_file():
                return path / match.group(1)
        files = sorted(path.glob('*.mcap'))
        if len(files) == 1:
            return files[0]
        raise FileNotFoundError(f'{path}: a folder without one .mcap file in it')
    raise FileNotFoundError(f'no such bag: {path}')


def _msg_file(package: str, name: str) -> Path:
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        candidate = Path(prefix) / 'share' / package / 'msg' / f'{name}.msg'
        if candidate.is_file():
            return candidate
    raise FileNotFoundError(f'{package}/msg/{name}.msg not found on AMENT_PREFIX_PATH')


def _split(type_name: str) -> tuple[str, str]:
    """Return (package, Name) of 'pkg/msg/Name' or 'pkg/Name'."""
    parts = type_name.split('/')
    if len(parts) == 3 and parts[1] == 'msg':
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise ValueError(f'not a message type name: {type_name!r}')


def _field_types(text: str, package: str, name: str) -> list[str]:
    """Return the complex field types of ``package/name``'s .msg ``text``, as 'pkg/Name'.

    The text is read by rosidl_adapter's parser, the one rosidl's generators use.
    """
    spec = parse_message_string(package, name, text)
    return [f'{field.type.pkg_name}/{field.type.type}' for field in spec.fields
            if not field.type.is_primitive_type()]


def msg_definition(type_name: str) -> str:
    """Return the ros2msg schema text of a type: its .msg and every dependency's."""
    package, name = _split(type_name)
    root = _msg_file(package, name).read_text()
    parts, seen = [root.rstrip('\n')], {f'{package}/{name}'}
    queue = _field_types(root, package, name)
    while queue:
        dependency = queue.pop(0)
        if dependency in seen:
            continue
        seen.add(dependency)
        dep_package, dep_name = _split(dependency)
        text = _msg_file(dep_package, dep_name).read_text()
        parts.append(f'{SEPARATOR}\nMSG: {dep_package}/{dep_name}\n{text.rstrip(chr(10))}')
        queue.extend(_field_types(text, dep_package, dep_name))
    return '\n'.join(parts) + '\n'


def _ros2_type(type_name: str) -> str:
    package, name = _split(type_name)
    return f'{package}/msg/{name}'


class _DirectStream:
    """A binary file whose every write goes to the operating system at once.

    The mcap writer hands a whole record (a chunk, its message indexes) to ``write``; with
    no buffer in this process, a record written is in the OS's page cache and survives a
    SIGKILL of the process (mcap would wrap a raw file in a ``BufferedWriter``, which is why
    this is not an ``io.RawIOBase``).
    """

    def __init__(self, path: Path) -> None:
        self._file = open(path, 'wb', buffering=0)

    def write(self, data: bytes) -> int:
        view = memoryview(data)
        while view:
            view = view[self._file.write(view):]
        return len(data)

    def tell(self) -> int:
        return self._file.tell()

    def flush(self) -> None:
        """Do nothing: nothing is buffered here."""

    def fsync(self) -> None:
        os.fsync(self._file.fileno())

    def close(self) -> None:
        self._file.close()


class BagWriter:
    """Write one MCAP file in the ros2 profile (see the module doc)."""

    def __init__(self, path: str | Path, chunk_size: int = 64 * 1024,
                 flush_period: float = 0.5, fsync: bool = True) -> None:
        """Open the bag at ``path`` (:func:`bag_layout`; folders are made), start the file.

        :param chunk_size: close a chunk once it holds this much [bytes]
        :param flush_period: close the open chunk once its oldest message not written out is
            this old [s, wall time]; checked at each :meth:`write` and :meth:`flush_if_due`
            (call that or :meth:`flush` from a timer, so that it holds when no message comes)
        :param fsync: fsync the file at each :meth:`flush` and at :meth:`close`
        """
        if not flush_period > 0:
            raise ValueError(f'flush_period must be > 0 s, got {flush_period!r}')
        self.path = bag_layout(path)                  # the .mcap file
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.flush_period = float(flush_period)
        self._fsync = fsync
        self._stream = _DirectStream(self.path)
        self._writer = Writer(self._stream, chunk_size=chunk_size,
                              compression=CompressionType.ZSTD)
        self._writer.start(profile='ros2', library='dualarm_sim.bringup.bag')
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, tuple[int, str]] = {}
        self._qos: dict[str, str] = {}
        self.counts: dict[str, int] = {}
        self.first_ns: int | None = None
        self.last_ns = 0
        self._open_since: float | None = None   # monotonic time of the oldest unflushed message

    def add_topic(self, topic: str, type_name: str, qos_yaml: str = DEFAULT_QOS) -> None:
        """Declare a topic and its type (once) before writing its messages."""
        ros2_type = _ros2_type(type_name)
        if ros2_type not in self._schemas:
            self._schemas[ros2_type] = self._writer.register_schema(
                ros2_type, 'ros2msg', msg_definition(ros2_type).encode())
        if topic not in self._channels:
            channel = self._writer.register_channel(
                topic, 'cdr', self._schemas[ros2_type], {'offered_qos_profiles': qos_yaml})
            self._channels[topic] = (channel, ros2_type)
            self._qos[topic] = qos_yaml
            self.counts[topic] = 0

    def add_run(self, run: dict, scenario_text: str | None = None) -> None:
        """Record what the run was: ``run`` as metadata ``dualarm_run``, the scenario file.

        ``run``'s values go in as JSON (MCAP metadata holds strings), e.g. ``parameters``:
        each node's resolved parameters by node name.
        """
        import json

        self._writer.add_metadata(RUN_METADATA, {key: json.dumps(value)
                                                 for key, value in run.items()})
        if scenario_text is not None:
            now = time.time_ns()
            self._writer.add_attachment(now, now, 'scenario.yaml', 'application/yaml',
                                        scenario_text.encode())

    def write(self, topic: str, data: bytes, log_time_ns: int,
              publish_time_ns: int | None = None) -> None:
        """Write one serialized (CDR) message of a declared topic."""
        channel, _ = self._channels[topic]
        self._writer.add_message(channel, log_time_ns, data,
                                 publish_time_ns if publish_time_ns is not None
                                 else log_time_ns, self.counts[topic])
        self.counts[topic] += 1
        self.first_ns = log_time_ns if self.first_ns is None else min(self.first_ns,
                                                                      log_time_ns)
        self.last_ns = max(self.last_ns, log_time_ns)
        if self._open_since is None:
            self._open_since = time.monotonic()
        else:
            self.flush_if_due()

    def flush_if_due(self) -> bool:
        """Flush when the oldest message not flushed is ``flush_period`` old; say if so."""
        if (self._open_since is None
                or time.monotonic() - self._open_since < self.flush_period):
            return False
        self.flush()
        return True

    def flush(self) -> None:
        """Close the open chunk (if it holds a message), write it out and fsync the file.

        What was written before is then on disk: a process killed after this loses none of it.
        """
        if self._open_since is None:
            return
        self._writer.flush()
        if self._fsync:
            self._stream.fsync()
        self._open_since = None

    def close(self) -> None:
        """Finish the file (summary and footer) and write metadata.yaml beside it."""
        self._writer.finish()
        if self._fsync:
            self._stream.fsync()
        self._stream.close()
        write_metadata(self.path, {t: (ros2_type, self.counts[t], self._qos[t])
                                   for t, (_, ros2_type) in self._channels.items()},
                       self.first_ns or 0, self.last_ns)


def write_metadata(path: Path, topics: dict[str, tuple[str, int, str]], first_ns: int,
                   last_ns: int) -> Path:
    """Write rosbag2's metadata.yaml for one MCAP file (version 9, Jazzy).

    :param topics: by name, the type, the message count and the offered QoS YAML.
    """
    lines = ['rosbag2_bagfile_information:', '  version: 9', '  storage_identifier: mcap',
             '  duration:', f'    nanoseconds: {max(last_ns - first_ns, 0)}',
             '  starting_time:', f'    nanoseconds_since_epoch: {first_ns}',
             f'  message_count: {sum(count for _, count, _ in topics.values())}',
             '  topics_with_message_count:']
    for topic, (type_name, count, qos_text) in sorted(topics.items()):
        qos = qos_text.replace('\n', '\\n')
        lines += ['    - topic_metadata:', f'        name: {topic}',
                  f'        type: {type_name}', '        serialization_format: cdr',
                  f'        offered_qos_profiles: "{qos}"', '        type_description_hash: ""',
                  f'      message_count: {count}']
    lines += ['  compression_format: ""', '  compression_mode: ""',
              '  relative_file_paths:', f'    - {path.name}', '  files:',
              f'    - path: {path.name}', '      starting_time:',
              f'        nanoseconds_since_epoch: {first_ns}', '      duration:',
              f'        nanoseconds: {max(last_ns - first_ns, 0)}',
              f'      message_count: {sum(count for _, count, _ in topics.values())}',
              '  custom_data: ~', '  ros_distro: jazzy']
    target = path.parent / 'metadata.yaml'
    target.write_text('\n'.join(lines) + '\n')
    return target


def _records(path: str | Path) -> Iterator[object]:
    """Yield a bag's MCAP records in file order, as far as they are whole.

    A stream of records, chunk by chunk, without the summary: a finished file whole, and
    one cut short (a killed recorder) up to its last complete chunk.
    """
    with open(bag_file(path), 'rb') as stream:
        try:
            yield from StreamReader(stream).records
        except (McapError, EOFError, struct.error):
            return                      # the tail of a file cut short: all before it read


def read_run(path: str | Path) -> dict | None:
    """Return a bag's ``dualarm_run`` metadata (JSON values decoded) and its scenario text.

    None when the bag has none (a bag not written by the cell's recorder). The scenario
    file's text, if attached, is under ``scenario_text``.
    """
    import json

    run, text = None, None
    for record in _records(path):
        if isinstance(record, Metadata) and record.name == RUN_METADATA:
            run = {key: json.loads(value) for key, value in record.metadata.items()}
        elif isinstance(record, Attachment) and record.name == 'scenario.yaml':
            text = record.data.decode(errors='replace')
    if run is not None and text is not None:
        run['scenario_text'] = text
    return run


def run_namespace(path: str | Path) -> str:
    """Return the namespace of the cell a bag recorded ('/' for a bag that does not say)."""
    return (read_run(path) or {}).get('namespace', '/')


def read_topics(path: str | Path) -> dict[str, tuple[str, str]]:
    """Return each topic of a bag with its type and offered QoS YAML, as far as readable.

    From a finished file's summary (its end only); a file cut short is read through.
    """
    from mcap.reader import make_reader

    with open(bag_file(path), 'rb') as stream:
        try:
            summary = make_reader(stream).get_summary()
        except (McapError, EOFError, struct.error):
            summary = None
    if summary is not None:
        return {channel.topic: (summary.schemas[channel.schema_id].name
                                if channel.schema_id in summary.schemas else '',
                                channel.metadata.get('offered_qos_profiles', DEFAULT_QOS))
                for channel in sorted(summary.channels.values(), key=lambda c: c.id)}
    schemas: dict[int, str] = {}
    topics: dict[str, tuple[str, str]] = {}
    for record in _records(path):
        if isinstance(record, Schema):
            schemas[record.id] = record.name
        elif isinstance(record, Channel):
            topics.setdefault(record.topic, (
                schemas.get(record.schema_id, ''),
                record.metadata.get('offered_qos_profiles', DEFAULT_QOS)))
    return topics


def cell_topic(topic: str, namespace: str = '/') -> str | None:
    """Return a recorded topic's name in its cell ('/cell1/leader/x' -> '/leader/x').

    None for a topic outside ``namespace`` (the cell's, as its run recorded it); in the
    root namespace every topic is the cell's, as it is, and in any the graph-wide ones a
    cell's nodes publish at the root (:data:`GRAPH_TOPICS`, /rosout) are, as they are.
    """
    if namespace in ('', '/') or topic in GRAPH_TOPICS:
        return topic
    prefix = namespace.rstrip('/') + '/'
    return topic[len(prefix) - 1:] if topic.startswith(prefix) else None


def read_messages(path: str | Path, namespace: str = '/'
                  ) -> Iterator[tuple[str, str, bytes, int, int]]:
    """Yield (topic, type, cdr bytes, log time, publish time) in file order.

    Reads the file as a stream of records, chunk by chunk, without its summary: a finished
    file whole, and one cut short (a killed recorder) up to its last complete chunk. With a
    cell's ``namespace`` only its topics, named as in the cell (:func:`cell_topic`).
    """
    schemas: dict[int, str] = {}
    channels: dict[int, tuple[str | None, int]] = {}
    for record in _records(path):
        if isinstance(record, Schema):
            schemas[record.id] = record.name
        elif isinstance(record, Channel):
            channels[record.id] = (cell_topic(record.topic, namespace), record.schema_id)
        elif isinstance(record, Message):
            topic, schema_id = channels[record.channel_id]
            if topic is not None:
                yield (topic, schemas.get(schema_id, ''), record.data, record.log_time,
                       record.publish_time)
