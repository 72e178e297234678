"""The ROS side of bags (rclpy): record topics into an MCAP bag, play a bag back (``mtmb bag record|play``).

:class:`Recorder` subscribes to topics as they appear on the graph, in raw mode (the CDR bytes go to the file
unchanged), with a QoS that matches every publisher (reliable only if all of them are, transient local only if
all of them are: a latched ``robot_description`` is recorded too), and stores the publishers' offered QoS.
:class:`Player` publishes a bag's messages in log-time order, with the recorded QoS (transient local stays
transient local), at ``rate`` times the recorded pace, optionally publishing ``/clock`` (rosgraph_msgs/Clock)
with the bag's time just before each message (``ros2 bag play --clock``), so that nodes with
``use_sim_time`` follow the bag's time.
"""

import time
from typing import Any, Callable, Dict, List, Optional, Sequence

from rclpy.duration import Duration
from rclpy.publisher import Publisher
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.subscription import Subscription

from mtmb_ros.bag import mcap_bag
from mtmb_ros.msg_yaml import get_interface


def _name(policy: Any) -> str:
    return policy.name.lower() if hasattr(policy, 'name') else str(policy)


def offered(info: Any) -> mcap_bag.Qos:
    """Return the QoS dict of a publisher's ``TopicEndpointInfo`` (as :func:`mcap_bag.qos_yaml` stores it)."""
    q = info.qos_profile
    return {'history': _name(q.history), 'depth': int(q.depth), 'reliability': _name(q.reliability),
            'durability': _name(q.durability), 'liveliness': _name(q.liveliness)}


def recording_qos(profiles: Sequence[mcap_bag.Qos], depth: int = 1000) -> QoSProfile:
    """Return the subscription QoS that every offered profile matches."""
    reliable = bool(profiles) and all(p['reliability'] == 'reliable' for p in profiles)
    latched = bool(profiles) and all(p['durability'] == 'transient_local' for p in profiles)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def playing_qos(profiles: Sequence[mcap_bag.Qos], depth: int = 1000) -> QoSProfile:
    """Return the publisher QoS of a recorded topic: its first publisher's reliability and durability.

    A volatile topic gets a deep history (``depth``), so that a burst played faster than a subscriber reads is
    not overwritten before it is delivered; a transient local one keeps its recorded depth (what a late
    subscriber receives).
    """
    p: mcap_bag.Qos = profiles[0] if profiles else {}
    rel = ReliabilityPolicy.BEST_EFFORT if p.get('reliability') == 'best_effort' else ReliabilityPolicy.RELIABLE
    recorded = max(int(p.get('depth', 1) or 1), 1)
    if p.get('durability') == 'transient_local':
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=recorded, reliability=rel,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=max(recorded, depth), reliability=rel,
                      durability=DurabilityPolicy.VOLATILE)


class Recorder:
    """Record ``topics`` (absolute names), or every topic with ``all_topics``, from ``node`` into ``writer``.

    Call :meth:`poll` now and then (e.g. from a timer): it subscribes to the topics that have appeared.
    ``writer`` is a :class:`~mtmb_ros.bag.mcap_bag.BagWriter` or anything with its ``add_topic`` and ``write``
    (:class:`~mtmb_ros.bag.live.FoxgloveSink`).
    """

    def __init__(self, node: Any, writer: Any, topics: Sequence[str] = (), all_topics: bool = False,
                 include_hidden: bool = False, log: Optional[Callable[[str], None]] = None,
                 exclude: Sequence[str] = ()) -> None:
        self.node, self.writer = node, writer
        self.exclude = set(exclude)     # with all_topics: topics whose last name is one of these are left out
        self.wanted = [t if t.startswith('/') else '/' + t for t in topics]
        self.all, self.hidden = all_topics, include_hidden
        self.subs: Dict[str, Optional[Subscription]] = {}
        self.log: Callable[[str], None] = log or (lambda text: None)
        self.counts: Dict[str, int] = {}

    def poll(self) -> int:
        """Subscribe to the wanted topics that are on the graph now; return how many are subscribed."""
        for topic, types in self.node.get_topic_names_and_types():
            if topic in self.subs:
                continue
            if self.all:
                if not self.hidden and any(p.startswith('_') for p in topic.split('/')):
                    continue
                if topic.rsplit('/', 1)[-1] in self.exclude:
                    continue
            elif topic not in self.wanted:
                continue
            pubs = self.node.get_publishers_info_by_topic(topic)
            if not pubs:
                continue            # a subscription only: wait for a publisher (and its QoS)
            type_name = types[0]
            try:
                cls = get_interface(type_name)
                self.writer.add_topic(topic, type_name, [offered(p) for p in pubs])
            except (mcap_bag.BagError, ImportError, AttributeError, ValueError) as e:
                self.log(f'not recording {topic} ({type_name}): {e}')
                self.subs[topic] = None
                continue
            self.counts[topic] = 0
            self.subs[topic] = self.node.create_subscription(
                cls, topic, self._callback(topic), recording_qos([offered(p) for p in pubs]), raw=True)
            self.log(f'Subscribed to topic {topic} ({type_name})')
        return sum(1 for s in self.subs.values() if s is not None)

    def _callback(self, topic: str) -> Callable[[bytes, Any], None]:
        def on_message(data: bytes, info: Any) -> None:
            received = _get(info, 'received_timestamp') or time.time_ns()
            source = _get(info, 'source_timestamp') or received
            self.writer.write(topic, data, log_time=received, publish_time=source)
            self.counts[topic] += 1
            if self.counts[topic] == 1:
                self.log(f'First message on {topic}')
        return on_message

    def missing(self) -> List[str]:
        """Wanted topics not subscribed yet."""
        return [t for t in self.wanted if t not in self.subs]

    def close(self) -> None:
        """Destroy the subscriptions."""
        for s in self.subs.values():
            if s is not None:
                self.node.destroy_subscription(s)
        self.subs = {}


def _get(info: Any, key: str) -> Any:
    if isinstance(info, dict):
        return info.get(key)
    return getattr(info, key, None)


class Player:
    """Publish the messages of a bag from ``node``, in log-time order."""

    def __init__(self, node: Any, path: str, topics: Optional[Sequence[str]] = None, rate: float = 1.0,
                 clock: bool = False) -> None:
        if not rate > 0:
            raise ValueError(f'rate must be > 0, got {rate}')
        self.node, self.path, self.rate, self.clock = node, path, float(rate), clock
        self.info = mcap_bag.info(path)
        wanted = None if not topics else {t if t.startswith('/') else '/' + t for t in topics}
        self.topics = [t for t in self.info['topics'] if wanted is None or t['topic'] in wanted]
        if wanted and not self.topics:
            raise ValueError(f'none of {sorted(wanted)} is in {path}')
        self.pubs: Dict[str, Publisher] = {}
        for t in self.topics:
            cls = get_interface(t['type'])
            self.pubs[t['topic']] = node.create_publisher(cls, t['topic'], playing_qos(t['offered_qos_profiles']))
        self.clock_pub: Any = None
        if clock:
            from rosgraph_msgs.msg import Clock
            self.clock_pub = node.create_publisher(Clock, '/clock', playing_qos([]))
        self.published = {t: 0 for t in self.pubs}

    def wait_for_subscribers(self, spin: Callable[[float], Any], timeout: float) -> List[str]:
        """Wait until every topic has a subscriber (``spin(dt)`` runs the executor); return the ones without."""
        end = time.monotonic() + timeout
        while True:
            alone = [t for t, p in self.pubs.items() if p.get_subscription_count() == 0]
            if not alone or time.monotonic() > end:
                return alone
            spin(0.05)

    def play(self, spin: Callable[[float], Any], should_stop: Callable[[], bool] = lambda: False) -> int:
        """Publish every message at its recorded pace / rate; return the number published."""
        from rosgraph_msgs.msg import Clock
        start_wall: Optional[float] = None
        start_log, n = 0, 0
        for topic, _type, log_time, _pub, data, _qos in mcap_bag.read_raw(self.path, list(self.pubs) or None):
            if should_stop():
                break
            if start_wall is None:
                start_wall, start_log = time.monotonic(), log_time
            due = start_wall + (log_time - start_log) / 1e9 / self.rate
            while True:
                wait = due - time.monotonic()
                if wait <= 0:
                    break
                spin(min(wait, 0.05))
            if self.clock_pub is not None:
                c = Clock()
                c.clock.sec, c.clock.nanosec = divmod(int(log_time), 1000000000)
                self.clock_pub.publish(c)
            self.pubs[topic].publish(data)
            self.published[topic] += 1
            n += 1
        return n

    def wait_for_acks(self, timeout: float = 5.0) -> bool:
        """Wait until the reliable subscribers have acknowledged everything; return True if they all did."""
        ok = True
        for p in list(self.pubs.values()) + ([self.clock_pub] if self.clock_pub is not None else []):
            ok = p.wait_for_all_acked(Duration(seconds=timeout)) and ok
        return ok
