"""ROS 2 bags in MCAP, rosbag2's default storage format, without rosbag2 (which is not on PyPI) and without rclpy.

A file written here is what ``ros2 bag record -s mcap`` writes: profile ``ros2``; one schema per message
type, named ``pkg/msg/Name``, encoding ``ros2msg``, whose text is the type's ``.msg`` definition followed by
those of the types it uses (each after a line of 80 ``=`` and ``MSG: pkg/msg/Name``), as rosbag2 stores them;
one channel per topic with message encoding ``cdr`` and the ``offered_qos_profiles`` of its publishers in the
channel metadata (YAML, as rosbag2 writes it), which a player uses to offer the same QoS (e.g. transient local
for ``robot_description``); messages are the CDR bytes as they came off the wire, with their receive time as
log time and their source time as publish time; each channel's ``topic_type_hash`` (the type's RIHS01 hash,
from its ``.json`` type description); zstd-compressed chunks with indexes and statistics; at the end, rosbag2's
``rosbag2`` metadata record (the bag's ``metadata.yaml`` text, :mod:`mtmb_ros.bag.rosbag2`). Foxglove,
``ros2 bag`` with the MCAP plugin, ``mcap_ros2``'s and rosbags' readers read it.

``.msg`` files are found through the ament index (``AMENT_PREFIX_PATH``, the venv's ``share/``).
"""

import os
import re
import time
from typing import Any, BinaryIO, cast, Dict, Iterable, Iterator, List, Mapping, Optional, Sequence, Tuple, TypedDict

import yaml

SEPARATOR = '=' * 80
PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16', 'int32',
              'uint32', 'int64', 'uint64', 'string', 'wstring', 'time', 'duration'}
PROFILE = 'ros2'
LIBRARY = 'mtmb_ros bag (mcap)'
_INFINITE = {'sec': 9223372036, 'nsec': 854775807}


class BagError(Exception):
    """A bag that cannot be written or read (the message says why)."""


def _share_dirs() -> List[str]:
    dirs = []
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if prefix:
            dirs.append(os.path.join(prefix, 'share'))
    import sys
    dirs.append(os.path.join(sys.prefix, 'share'))
    return dirs


def msg_file(type_name: str) -> str:
    """Path of the ``.msg`` file of ``pkg/msg/Name`` (or ``pkg/Name``)."""
    pkg, name = split_type(type_name)
    for share in _share_dirs():
        path = os.path.join(share, pkg, 'msg', f'{name}.msg')
        if os.path.exists(path):
            return path
    raise BagError(f'no definition of {pkg}/msg/{name} under {", ".join(_share_dirs())}')


def type_hash(type_name: str) -> str:
    """Return the RIHS01 type hash of ``pkg/msg/Name`` from its installed ``.json`` type description ('' if none)."""
    import json
    path = msg_file(type_name)[:-len('.msg')] + '.json'
    try:
        with open(path) as f:
            hashes = json.load(f)['type_hashes']
    except (OSError, ValueError, KeyError):
        return ''
    pkg, name = split_type(type_name)
    return next((h['hash_string'] for h in hashes if h.get('type_name') == f'{pkg}/msg/{name}'), '')


def split_type(type_name: str) -> Tuple[str, str]:
    """Return (pkg, Name) of ``pkg/msg/Name`` or ``pkg/Name``; ``BagError`` if it is not a message type."""
    parts = type_name.strip('/').split('/')
    if len(parts) == 3 and parts[1] == 'msg':
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise BagError(f'not a message type: {type_name!r} (expected pkg/msg/Name)')


def _field_types(text: str, pkg: str) -> List[str]:
    """Message types (pkg/msg/Name) the fields of a definition use, in order."""
    out = []
    for line in text.splitlines():
        line = line.split('#', 1)[0].strip()
        if not line:
            continue
        ftype = line.split()[0]
        if '=' in line.split(None, 1)[-1] and line.split(None, 1)[0] in PRIMITIVES:
            continue        # a constant
        base = re.sub(r'\[.*\]$', '', ftype)
        base = re.sub(r'<=\d+$', '', base)
        if base in PRIMITIVES:
            continue
        if base == 'Header':
            base = 'std_msgs/Header'
        dep_pkg, dep_name = split_type(base) if '/' in base else (pkg, base)
        out.append(f'{dep_pkg}/msg/{dep_name}')
    return out


class Qos(TypedDict, total=False):
    """An offered QoS profile, policies by name (rosbag2's ``offered_qos_profiles`` rows); any may be missing."""

    history: str
    depth: int
    reliability: str
    durability: str
    liveliness: str
    deadline: Dict[str, int]                    # sec, nsec
    lifespan: Dict[str, int]
    liveliness_lease_duration: Dict[str, int]
    avoid_ros_namespace_conventions: bool


class TopicInfo(TypedDict):
    """A topic of :func:`info`: its type, message count, serialization and offered QoS profiles."""

    topic: str
    type: str
    count: int
    serialization_format: str
    offered_qos_profiles: List[Qos]


class BagInfo(TypedDict):
    """What :func:`info` says of a bag."""

    path: str
    size: int
    profile: str
    library: str
    storage: str
    messages: int
    start_ns: int
    end_ns: int
    duration: float                             # s
    topics: List[TopicInfo]


def message_definition(type_name: str) -> str:
    """rosbag2's ``ros2msg`` schema text of ``type_name``: its definition, then each type it uses once."""
    pkg, name = split_type(type_name)
    with open(msg_file(type_name)) as f:
        main = f.read()
    parts, seen = [main.rstrip('\n')], {f'{pkg}/msg/{name}'}
    todo = _field_types(main, pkg)
    while todo:
        dep = todo.pop(0)
        if dep in seen:
            continue
        seen.add(dep)
        dpkg, _ = split_type(dep)
        with open(msg_file(dep)) as f:
            text = f.read()
        parts.append(f'{SEPARATOR}\nMSG: {dep}\n{text.rstrip(chr(10))}')
        todo.extend(_field_types(text, dpkg))
    return '\n'.join(parts) + '\n'


def qos_yaml(profiles: Iterable[Qos]) -> str:
    """rosbag2's ``offered_qos_profiles`` text of a list of dicts (history, depth, reliability, durability)."""
    rows: List[Qos] = []
    for p in profiles:
        rows.append({'history': p.get('history', 'keep_last'), 'depth': int(p.get('depth', 10)),
                     'reliability': p.get('reliability', 'reliable'),
                     'durability': p.get('durability', 'volatile'),
                     'deadline': dict(_INFINITE), 'lifespan': dict(_INFINITE),
                     'liveliness': p.get('liveliness', 'automatic'),
                     'liveliness_lease_duration': dict(_INFINITE), 'avoid_ros_namespace_conventions': False})
    return yaml.safe_dump(rows, sort_keys=False) if rows else ''


def parse_qos(text: Optional[str]) -> List[Qos]:
    """Return the list of dicts of an ``offered_qos_profiles`` text (strings or rosbag2's older integer codes)."""
    try:
        rows = yaml.safe_load(text or '') or []
    except yaml.YAMLError:
        return []
    codes = {'reliability': {1: 'reliable', 2: 'best_effort'}, 'durability': {1: 'transient_local', 2: 'volatile'},
             'history': {1: 'keep_last', 2: 'keep_all'}}
    out: List[Qos] = []
    for r in rows if isinstance(rows, list) else []:
        if not isinstance(r, dict):
            continue
        for k, table in codes.items():
            if isinstance(r.get(k), int):
                r[k] = table.get(r[k], 'system_default')
        out.append(cast(Qos, r))      # rosbag2's rows: the policies by name (unknown keys kept as read)
    return out


class BagWriter:
    """Write a ROS 2 MCAP bag: :meth:`add_topic` once per topic, then :meth:`write` serialized messages."""

    def __init__(self, path: str) -> None:
        from mcap.writer import CompressionType, Writer
        self.path = path
        self._f: Optional[BinaryIO] = open(path, 'wb')
        self._w = Writer(self._f, compression=CompressionType.ZSTD)
        self._w.start(profile=PROFILE, library=LIBRARY)
        self._schemas: Dict[str, int] = {}
        self._channels: Dict[str, int] = {}
        self.counts: Dict[str, int] = {}
        self.types: Dict[str, str] = {}
        self.hashes: Dict[str, str] = {}
        self.qos: Dict[str, List[Qos]] = {}
        self.start_ns: Optional[int] = None
        self.end_ns: Optional[int] = None

    def add_topic(self, topic: str, type_name: str, qos_profiles: Sequence[Qos] = ()) -> int:
        """Register ``topic`` of ``type_name`` (pkg/msg/Name) with the QoS its publishers offer; idempotent."""
        if topic in self._channels:
            return self._channels[topic]
        pkg, name = split_type(type_name)
        full = f'{pkg}/msg/{name}'
        if full not in self._schemas:
            self._schemas[full] = self._w.register_schema(full, 'ros2msg', message_definition(full).encode())
        digest = type_hash(full)
        cid = self._w.register_channel(topic, 'cdr', self._schemas[full],
                                       {'offered_qos_profiles': qos_yaml(qos_profiles), 'topic_type_hash': digest})
        self._channels[topic] = cid
        self.counts[topic] = 0
        self.types[topic] = full
        self.hashes[topic] = digest
        self.qos[topic] = [p.copy() for p in qos_profiles]
        return cid

    def write(self, topic: str, data: Any, log_time: Optional[int] = None, publish_time: Optional[int] = None) -> None:
        """Append one CDR-serialized message of a registered topic (times in ns since the epoch)."""
        if topic not in self._channels:
            raise BagError(f'topic {topic} was not added')
        log_time = time.time_ns() if log_time is None else int(log_time)
        self._w.add_message(self._channels[topic], log_time=log_time, data=bytes(data),
                            publish_time=log_time if publish_time is None else int(publish_time),
                            sequence=self.counts[topic])
        self.counts[topic] += 1
        self.start_ns = log_time if self.start_ns is None else min(self.start_ns, log_time)
        self.end_ns = log_time if self.end_ns is None else max(self.end_ns, log_time)

    def close(self, metadata: Optional[Mapping[str, str]] = None) -> None:
        """Write the ``rosbag2`` metadata record (if given), the summary, and close the file (idempotent)."""
        if self._f is not None:
            if metadata is not None:
                self._w.add_metadata('rosbag2', dict(metadata))
            self._w.finish()
            self._f.close()
            self._f = None

    def __enter__(self) -> 'BagWriter':
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def _reader(f: BinaryIO) -> Any:
    from mcap.reader import make_reader
    return make_reader(f)


def info(path: str) -> BagInfo:
    """Summary of a bag: size, start / end / duration (s), message count, and per topic its type and count."""
    from mcap.exceptions import McapError
    try:
        with open(path, 'rb') as f:
            r = _reader(f)
            header = r.get_header()
            summary = r.get_summary()
            if summary is None:
                raise BagError(f'{path}: no summary section (the recording did not finish cleanly)')
    except (McapError, ValueError) as e:
        raise BagError(f'{path}: not a readable MCAP file: {e}') from None
    st = summary.statistics
    schemas = summary.schemas
    topics: List[TopicInfo] = []
    for cid, ch in sorted(summary.channels.items(), key=lambda kv: kv[1].topic):
        sch = schemas.get(ch.schema_id)
        topics.append({'topic': ch.topic, 'type': sch.name if sch else '', 'count':
                       int(st.channel_message_counts.get(cid, 0)) if st else 0,
                       'serialization_format': ch.message_encoding,
                       'offered_qos_profiles': parse_qos(ch.metadata.get('offered_qos_profiles', ''))})
    start = int(st.message_start_time) if st and st.message_count else 0
    end = int(st.message_end_time) if st and st.message_count else 0
    return {'path': path, 'size': os.path.getsize(path), 'profile': header.profile, 'library': header.library,
            'storage': 'mcap', 'messages': int(st.message_count) if st else 0, 'start_ns': start, 'end_ns': end,
            'duration': (end - start) / 1e9, 'topics': topics}


def read_raw(path: str, topics: Optional[Sequence[str]] = None
             ) -> Iterator[Tuple[str, str, int, int, bytes, List[Qos]]]:
    """Yield (topic, type, log_time ns, publish_time ns, CDR bytes, offered QoS dicts), in log-time order."""
    with open(path, 'rb') as f:
        r = _reader(f)
        for schema, channel, message in r.iter_messages(topics=topics, log_time_order=True):
            yield (channel.topic, schema.name if schema else '', message.log_time, message.publish_time,
                   message.data, parse_qos(channel.metadata.get('offered_qos_profiles', '')))


def read_decoded(path: str, topics: Optional[Sequence[str]] = None) -> Iterator[Tuple[str, int, Any]]:
    """Yield (topic, log_time ns, decoded message) with ``mcap_ros2``'s decoder (no ROS needed)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    with open(path, 'rb') as f:
        r = make_reader(f, decoder_factories=[DecoderFactory()])
        for _schema, channel, message, decoded in r.iter_decoded_messages(topics=topics, log_time_order=True):
            yield channel.topic, message.log_time, decoded


def format_info(i: BagInfo) -> str:
    """``ros2 bag info``-like text of :func:`info`."""
    def stamp(ns: int) -> str:
        sec, frac = divmod(ns, 1000000000)
        return f'{time.strftime("%b %d %Y %H:%M:%S", time.gmtime(sec))}.{frac:09d} UTC ({sec}.{frac:09d})'
    lines = [f'Files:             {os.path.basename(i["path"])}',
             f'Bag size:          {_size(i["size"])}',
             f'Storage id:        {i["storage"]} (profile {i["profile"]}, written by {i["library"]})',
             f'Duration:          {i["duration"]:.9f}s',
             f'Start:             {stamp(i["start_ns"])}',
             f'End:               {stamp(i["end_ns"])}',
             f'Messages:          {i["messages"]}']
    width = max([len(t['topic']) for t in i['topics']] + [1])
    for k, t in enumerate(i['topics']):
        head = 'Topic information: ' if k == 0 else ' ' * 19
        lines.append(f'{head}Topic: {t["topic"]:<{width}} | Type: {t["type"]} | Count: {t["count"]} | '
                     f'Serialization Format: {t["serialization_format"]}')
    if not i['topics']:
        lines.append('Topic information: (none)')
    return '\n'.join(lines)


def _size(n: float) -> str:
    for unit in ('B', 'KiB', 'MiB'):
        if n < 1024:
            return f'{n:.1f} {unit}' if unit != 'B' else f'{n} B'
        n /= 1024
    return f'{n:.1f} GiB'
