"""Intra-process delivery of the lockstep between a sim node and a wbc node of one process.

As rclcpp's intra-process communication, but one step further: when both ends of the lockstep live in one process
(the composed ``worker``), what goes on ``episode_start``, ``sim_step`` and ``controller_command`` is handed to the
other node's callback as it is: for the per-step topics, the core objects themselves
(:class:`~mtmb_ros.scenario.lockstep.Observation`, a list of :class:`~mtmb_ros.scenario.lockstep.Output`), with no
message built, no serialization, no DDS and no executor round (an EventsExecutor ``spin_once`` alone costs 50-100 us
here, building and converting the two messages of a step about 30 us). The topics still exist and both nodes keep
their publishers and subscriptions, so the graph is unchanged, and ``mtmb topic echo /worker_0/sim_step`` still
works: a lockstep message is built and published over DDS whenever a subscriber other than the peer node is matched
(the peer drops those DDS copies, it has the data already). Separate processes (``sim_node`` + ``wbc_node``) use DDS
only.

Deliveries are queued, never nested (an episode is thousands of round trips): :func:`spinning.spin` serves
the queue and gives the executor a round (services, timers, parameters) every ``SERVE_EXECUTOR_EVERY`` s.
"""

from collections import deque
from typing import Any, Callable, Deque, Dict, Optional, Tuple, TYPE_CHECKING

from mtmb_ros.nodes import guard
from mtmb_ros.nodes.listeners import Listeners

if TYPE_CHECKING:
    from rclpy.publisher import Publisher

#: A queued delivery: the peer's callback and its arguments.
Delivery = Tuple[Callable[..., Any], Tuple[Any, ...]]


class Link:
    """The in-process route of the lockstep topics between two nodes."""

    def __init__(self, listeners: Optional[Listeners] = None) -> None:
        self.queue: Deque[Delivery] = deque()
        self.routes: Dict['Publisher', Callable[..., Any]] = {}
        self.listeners = listeners if listeners is not None else Listeners()

    def route(self, publisher: 'Publisher', callback: Callable[..., Any]) -> None:
        """Deliver what is sent on ``publisher`` to ``callback`` (the peer node's in-process callback)."""
        self.routes[publisher] = callback

    def monitored(self, publisher: 'Publisher') -> bool:
        """Whether a subscriber other than the peer node listens to ``publisher`` (cached, see Listeners)."""
        return self.listeners.count(publisher) > 1      # the peer's own subscription is one

    def send(self, publisher: 'Publisher', args: Tuple[Any, ...], make_msg: Callable[[], Any]) -> None:
        """Queue ``callback(*args)`` for the peer; publish ``make_msg()`` over DDS too if anyone else listens."""
        self.queue.append((self.routes[publisher], args))
        if self.monitored(publisher):
            publisher.publish(make_msg())


def connect(sim: Any, wbc: Any) -> 'Link':      # Any: sim_node and wbc_node import this module
    """Route the lockstep topics of ``sim`` (SimNode) and ``wbc`` (WbcNode) in-process; return the Link."""
    link = Link(sim.listeners)      # one cache of subscriber counts, cleared by the sim node at each episode start
    # Guarded as the DDS callbacks are: an exception is logged, the process lives on, and the sim node's
    # watchdog ends the episode that lost its answer (worker_timeout).
    link.route(sim.pub_start, guard.callback(wbc, wbc.on_start, 'on_start (in-process)'))
    link.route(sim.pub_step, guard.callback(wbc, wbc.on_observation, 'on_observation (in-process)'))
    link.route(wbc.pub, guard.callback(sim, sim.on_output, 'on_output (in-process)'))
    sim.link = wbc.link = link
    return link
