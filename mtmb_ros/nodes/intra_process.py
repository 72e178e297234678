"""Intra-process delivery of the lockstep messages between a sim node and a wbc node of one process.

As rclcpp's intra-process communication: when both ends of the lockstep live in one process (the composed
``worker``), the ``episode_start``, ``sim_step`` and ``controller_command`` message objects are handed to the
other node's callback directly: no serialization, no DDS, no executor round (an EventsExecutor ``spin_once``
alone costs 50-100 us here). The topics still exist and both nodes keep their publishers and subscriptions, so
the graph is unchanged, and ``mtmb topic echo /worker_0/sim_step`` still works: a lockstep message also goes
out over DDS whenever a subscriber other than the peer node is matched (the peer drops those DDS copies, it
has the message already). Separate processes (``sim_node`` + ``wbc_node``) use DDS only.

Deliveries are queued, never nested (an episode is thousands of round trips): :func:`spinning.spin` serves
the queue and gives the executor a round (services, timers, parameters) every ``SERVE_EXECUTOR_EVERY`` s.
"""

from collections import deque


class Link:
    """The in-process route of the lockstep topics between two nodes."""

    def __init__(self):
        self.queue = deque()
        self.routes = {}

    def route(self, publisher, callback):
        """Deliver what is sent on ``publisher`` to ``callback`` (the peer node's subscription callback)."""
        self.routes[publisher] = callback

    def send(self, publisher, msg):
        """Queue ``msg`` for the peer; also publish it over DDS if anyone else subscribes to the topic."""
        self.queue.append((self.routes[publisher], msg))
        if publisher.get_subscription_count() > 1:      # the peer's own subscription is one of them
            publisher.publish(msg)


def connect(sim, wbc):
    """Route the lockstep topics of ``sim`` (SimNode) and ``wbc`` (WbcNode) in-process; return the Link."""
    link = Link()
    link.route(sim.pub_start, wbc.on_start)
    link.route(sim.pub_step, wbc.on_step)
    link.route(wbc.pub, sim.on_command)
    sim.link = wbc.link = link
    return link
