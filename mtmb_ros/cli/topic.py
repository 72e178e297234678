"""``mtmb topic list|info|echo|hz|pub``: topics on the graph, in ``ros2 topic``'s formats.

``echo`` and ``hz`` take the message type from the graph when it is not given; ``echo`` says on stderr when
the topic has no publisher yet, and ``--timeout`` bounds its wait. ``pub --once`` / ``--times N`` waits for a
matching subscription first (``-w``, as ``ros2 topic pub``), for at most ``--wait-timeout`` seconds.
"""

import argparse
import statistics
import time
from typing import Any, Dict, List, Optional

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from mtmb_ros import msg_yaml
from mtmb_ros.cli.ros_tools import absolute, add_spin_time, CliError, emit, notice, print_names, Session, SETTLE

#: Seconds ``echo`` / ``hz`` wait for an unknown topic's type when no ``--timeout`` is given.
TYPE_WAIT = 5.0


def add_parser(sub: Any) -> None:
    """Add the ``topic`` command and its verbs to the ``mtmb`` parser."""
    verbs = sub.add_parser('topic', help='topics').add_subparsers(dest='verb', required=True)
    p = verbs.add_parser('list', help='list topics')
    p.add_argument('-t', '--show-types', action='store_true')
    p.add_argument('-c', '--count-topics', action='store_true')
    p.add_argument('--include-hidden-topics', dest='include_hidden', action='store_true')
    add_spin_time(p)
    p = verbs.add_parser('info', help='type and publisher/subscription counts')
    p.add_argument('topic')
    add_spin_time(p, 5.0)
    p = verbs.add_parser('echo', help='print messages as YAML')
    p.add_argument('topic')
    p.add_argument('type', nargs='?', help='message type (default: from the graph)')
    p.add_argument('--once', action='store_true', help='print one message and exit')
    p.add_argument('--count', type=int, default=0, help='exit after N messages')
    p.add_argument('--timeout', type=float, default=0.0,
                   help='give up after S seconds (an error if no message came; default: wait for messages)')
    p = verbs.add_parser('hz', help='print the publishing rate')
    p.add_argument('topic')
    p.add_argument('type', nargs='?')
    p.add_argument('--window', '-w', type=int, default=10000, help='number of intervals averaged')
    p.add_argument('--duration', type=float, default=0.0, help='exit after S seconds')
    p.add_argument('--reports', type=int, default=0, help='exit after N reports (one per second)')
    p.add_argument('--timeout', type=float, default=TYPE_WAIT, help='seconds to wait for the topic and 2 messages')
    p = verbs.add_parser('pub', help='publish a message given as YAML')
    p.add_argument('topic')
    p.add_argument('type')
    p.add_argument('values', nargs='?', default='', help="YAML, e.g. \"{data: 'hi'}\"")
    g = p.add_mutually_exclusive_group()
    g.add_argument('-1', '--once', action='store_true')
    g.add_argument('-t', '--times', type=int, default=0, help='publish N times')
    p.add_argument('-r', '--rate', type=float, default=1.0, help='Hz (default 1)')
    p.add_argument('-w', '--wait-matching-subscriptions', type=int, default=None,
                   help='wait for N matching subscriptions before publishing (default 1 with --once/--times, '
                        'else 0)')
    p.add_argument('--wait-timeout', type=float, default=10.0,
                   help='seconds to wait for them; then nothing is published and the command fails (default 10)')


def cmd_list(args: argparse.Namespace) -> int:
    """mtmb topic list [-t] [-c]."""
    return print_names(args, lambda s: s.topics(args.include_hidden), args.count_topics)


def cmd_info(args: argparse.Namespace) -> int:
    """mtmb topic info TOPIC."""
    topic = absolute(args.topic)
    with Session() as s:
        s.spin_until(lambda: topic in s.topics(), args.spin_time)
        types = s.topics().get(topic)
        if not types:
            raise CliError(f"unknown topic '{topic}'")
        s.spin_for(SETTLE)
        pubs = s.node.count_publishers(topic)
        subs = s.node.count_subscribers(topic)
    emit(args, f"Type: {'; '.join(types)}")
    emit(args, f'Publisher count: {pubs}')
    emit(args, f'Subscription count: {subs}')
    return 0


def topic_type(s: Session, topic: str, type_name: Optional[str], timeout: float) -> Any:
    """Return the message class of topic: type_name if given, else the graph's type (waiting for it)."""
    if type_name:
        return msg_yaml.get_interface(type_name)
    found: Dict[str, List[str]] = {}

    def ready() -> bool:
        types = s.topics().get(topic)
        if types:
            found['types'] = types
        return bool(types)
    if not s.spin_until(ready, min(1.0, timeout)):
        notice(f"topic '{topic}' is not on the graph yet: waiting up to {timeout:g} s for its type")
        if not s.spin_until(ready, max(0.0, timeout - 1.0)):
            raise CliError(f"topic '{topic}' does not appear to be published yet (waited {timeout:g} s); "
                           'give its type to subscribe anyway')
    if len(found['types']) > 1:
        raise CliError(f"topic '{topic}' has several types ({', '.join(found['types'])}); give one")
    return msg_yaml.get_interface(found['types'][0])


def qos_for(s: Session, topic: str, depth: int = 10) -> QoSProfile:
    """Return a QoS that matches the topic's publishers (reliable/transient-local only if they all are)."""
    infos = s.node.get_publishers_info_by_topic(topic)
    reliable = bool(infos) and all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
    latched = bool(infos) and all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
    return QoSProfile(depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def cmd_echo(args: argparse.Namespace) -> int:
    """mtmb topic echo TOPIC [TYPE] [--once] [--count N] [--timeout S]."""
    topic = absolute(args.topic)
    limit = 1 if args.once else args.count
    end = time.monotonic() + args.timeout if args.timeout else None
    with Session() as s:
        cls = topic_type(s, topic, args.type, args.timeout or TYPE_WAIT)
        if not s.spin_until(lambda: s.node.count_publishers(topic) > 0, 1.0):
            until = f'up to {args.timeout:g} s' if end is not None else 'until one comes (--timeout S to give up)'
            notice(f"no publisher on '{topic}' yet: waiting {until}")
        received: List[Any] = []

        def callback(msg: Any) -> None:
            received.append(msg)
            emit(args, msg_yaml.msg_to_yaml(msg) + '---')
        s.node.create_subscription(cls, topic, callback, qos_for(s, topic))
        while not (limit and len(received) >= limit):
            if end is not None and time.monotonic() >= end:
                if not received:
                    raise CliError(f"no message on '{topic}' within {args.timeout:g} s")
                break
            s.executor.spin_once(timeout_sec=0.1)
    return 0


def hz_report(stamps: List[float], window: int) -> Optional[str]:
    """Return ros2's rate report for the arrival times stamps (last window intervals), or None if < 2."""
    stamps = stamps[-(window + 1):]
    if len(stamps) < 2:
        return None
    deltas = [b - a for a, b in zip(stamps, stamps[1:])]
    mean = sum(deltas) / len(deltas)
    std = statistics.pstdev(deltas)
    return (f'average rate: {1.0 / mean:.3f}\n'
            f'\tmin: {min(deltas):.3f}s max: {max(deltas):.3f}s std dev: {std:.5f}s window: {len(stamps)}')


def cmd_hz(args: argparse.Namespace) -> int:
    """mtmb topic hz TOPIC [TYPE] [--window N] [--duration S] [--reports N]."""
    topic = absolute(args.topic)
    with Session() as s:
        cls = topic_type(s, topic, args.type, args.timeout)
        stamps: List[float] = []

        def on_message(_msg: Any, info: Any) -> None:
            # The middleware's reception time, not the callback's: a busy machine delays the executor and
            # serves queued messages in a burst, which skewed a 1 s window by up to 50%.
            t = info.get('received_timestamp', 0) if isinstance(info, dict) else 0
            stamps.append(t * 1e-9 if t else time.monotonic())
        # rclpy passes the message info to a callback of two parameters; its annotation names only the other form.
        s.node.create_subscription(cls, topic, on_message, qos_for(s, topic), raw=True)  # type: ignore[arg-type]
        start = time.monotonic()
        next_report = start + 1.0
        reports = 0
        while True:
            now = time.monotonic()
            if args.duration and now - start >= args.duration:
                break
            if args.reports and reports >= args.reports:
                break
            if now >= next_report:
                next_report += 1.0
                text = hz_report(stamps, args.window)
                if text is None:
                    if now - start >= args.timeout:
                        raise CliError(f"fewer than 2 messages on '{topic}' within {args.timeout:g} s")
                    continue
                emit(args, text)
                reports += 1
                del stamps[:-(args.window + 1)]
            s.executor.spin_once(timeout_sec=0.02)
    if reports == 0:
        raise CliError(f"fewer than 2 messages on '{topic}'")
    return 0


def cmd_pub(args: argparse.Namespace) -> int:
    """mtmb topic pub TOPIC TYPE [YAML] [--once | --times N] [--rate R] [-w N] [--wait-timeout S]."""
    topic = absolute(args.topic)
    cls = msg_yaml.get_interface(args.type)
    if msg_yaml.split_type(args.type)[1] != 'msg':
        raise CliError(f"'{args.type}' is not a message type")
    msg = msg_yaml.yaml_to_msg(cls, args.values)
    times = 1 if args.once else args.times
    wait_subs = args.wait_matching_subscriptions
    if wait_subs is None:
        wait_subs = 1 if times else 0
    if wait_subs < 0:
        raise CliError(f'-w must be >= 0, got {wait_subs}')
    with Session() as s:
        pub = s.node.create_publisher(cls, topic, QoSProfile(depth=10))
        if wait_subs and pub.get_subscription_count() < wait_subs:
            emit(args, f'Waiting for at least {wait_subs} matching subscription(s)...')
            if not s.spin_until(lambda: pub.get_subscription_count() >= wait_subs, args.wait_timeout):
                raise CliError(f"{pub.get_subscription_count()} of {wait_subs} matching subscription(s) on "
                               f"'{topic}' after {args.wait_timeout:g} s: nothing published "
                               '(-w 0 publishes without waiting)')
        emit(args, 'publisher: beginning loop')
        count = 0
        period = 1.0 / args.rate if args.rate > 0 else 1.0
        next_time = time.monotonic()
        while not (times and count >= times):
            now = time.monotonic()
            if now < next_time:
                s.executor.spin_once(timeout_sec=min(next_time - now, 0.05))
                continue
            count += 1
            emit(args, f'publishing #{count}: {msg!r}\n')
            pub.publish(msg)
            next_time += period
        pub.wait_for_all_acked()  # reliable delivery of the last message before the process exits
    return 0


COMMANDS = {'list': cmd_list, 'info': cmd_info, 'echo': cmd_echo, 'hz': cmd_hz, 'pub': cmd_pub}
