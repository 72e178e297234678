"""Live topics to Foxglove over its WebSocket protocol (``foxglove-sdk``), without the internet.

:class:`FoxgloveSink` takes the place of a bag writer under :class:`~mtmb_ros.bag.ros.Recorder`: the recorder
subscribes to the topics as they appear (in raw mode, with a QoS every publisher matches: a transient local
``robot_description``, ``tf_static`` or ``robot_meshes`` reaches a viewer that connects later), and each topic
becomes a channel of a ``foxglove-sdk`` WebSocket server: message encoding ``cdr``, schema ``ros2msg`` (the
type's definition as rosbag2 stores it, :func:`~mtmb_ros.bag.mcap_bag.message_definition`), the CDR bytes
unchanged. A latched topic (every publisher transient local) keeps its last message, sent again to each client
that subscribes to it later (by :meth:`FoxgloveSink.flush`, from the caller's loop), as a transient local
subscriber would get it. The server binds to 127.0.0.1 by default; Foxglove connects to ``ws://HOST:PORT``.
"""

import threading
from typing import Any, Dict, Optional, Sequence, Set, Tuple, TYPE_CHECKING

from foxglove.websocket import ServerListener

from mtmb_ros.bag.mcap_bag import BagError, message_definition, Qos, split_type

if TYPE_CHECKING:
    from foxglove import Channel


class _Subscriptions(ServerListener):
    """The server's listener: the topics subscribed to since the last :meth:`take` (from the server's thread)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._topics: Set[str] = set()

    def on_subscribe(self, client: Any, channel: Any) -> None:
        """Note a client's subscription to ``channel``."""
        with self._lock:
            self._topics.add(channel.topic)

    def take(self) -> Set[str]:
        """Return the topics subscribed to since the last call."""
        with self._lock:
            out, self._topics = self._topics, set()
        return out


class FoxgloveSink:
    """A foxglove-sdk WebSocket server whose channels are the recorded topics (the writer API of the recorder)."""

    def __init__(self, host: str = '127.0.0.1', port: int = 8765, name: str = 'mtmb_ros') -> None:
        import foxglove
        self._fg = foxglove
        self.context = foxglove.Context()
        self._subscriptions = _Subscriptions()
        try:
            self.server = foxglove.start_server(name=name, host=host, port=port, context=self.context,
                                                server_listener=self._subscriptions)
        except Exception as e:      # the SDK raises its own error type for a port in use
            raise BagError(f'cannot serve on {host}:{port}: {e}') from None
        self.port = int(self.server.port)
        self._channels: Dict[str, 'Channel'] = {}
        self._running = True
        self._latched: Dict[str, Optional[Tuple[bytes, Optional[int]]]] = {}    # topic -> its last message
        self.counts: Dict[str, int] = {}
        self.types: Dict[str, str] = {}

    def add_topic(self, topic: str, type_name: str, qos_profiles: Sequence[Qos] = ()) -> None:
        """Advertise ``topic`` of ``type_name`` (pkg/msg/Name) as a CDR channel; idempotent."""
        if topic in self._channels:
            return
        pkg, name = split_type(type_name)
        full = f'{pkg}/msg/{name}'
        schema = self._fg.Schema(name=full, encoding='ros2msg', data=message_definition(full).encode())
        self._channels[topic] = self._fg.Channel(topic, schema=schema, message_encoding='cdr', context=self.context)
        self.counts[topic] = 0
        self.types[topic] = full
        if qos_profiles and all(p.get('durability') == 'transient_local' for p in qos_profiles):
            self._latched[topic] = None

    def write(self, topic: str, data: Any, log_time: Optional[int] = None, publish_time: Optional[int] = None) -> None:
        """Send one CDR message of an advertised topic to the clients subscribed to it."""
        data, when = bytes(data), None if log_time is None else int(log_time)
        self._channels[topic].log(data, log_time=when)
        self.counts[topic] += 1
        if topic in self._latched:
            self._latched[topic] = (data, when)

    def flush(self) -> None:
        """Send the last message of each latched topic that a client subscribed to since the last call."""
        for topic in self._subscriptions.take():
            last = self._latched.get(topic)
            if last is not None:
                self._channels[topic].log(last[0], log_time=last[1])

    def close(self) -> None:
        """Stop the server (idempotent)."""
        if self._running:
            for ch in self._channels.values():
                ch.close()
            self.server.stop()
            self._running = False
