"""The in-process lockstep route of a composed worker (mtmb_ros/nodes/intra_process.py), with stand-in nodes."""

from mtmb_ros.nodes import intra_process
from mtmb_ros.nodes.listeners import Listeners


class Publisher:
    def __init__(self):
        self.published = []

    def get_subscription_count(self):
        return 1          # the peer node only

    def publish(self, msg):
        self.published.append(msg)


class Logger:
    def __init__(self):
        self.errors = []

    def error(self, text):
        self.errors.append(text)


class Node:
    def __init__(self, fail=False):
        self.logger, self.fail, self.calls = Logger(), fail, []
        self.pub_start, self.pub_step, self.pub = Publisher(), Publisher(), Publisher()
        self.listeners = Listeners()

    def get_logger(self):
        return self.logger

    def _called(self, *args):
        self.calls.append(args)
        if self.fail:
            raise RuntimeError('broken callback')

    on_start = on_observation = on_output = _called


def serve(link):
    while link.queue:
        callback, args = link.queue.popleft()
        callback(*args)


def test_deliveries_reach_the_peer_in_order_without_dds_copies():
    sim, wbc = Node(), Node()
    link = intra_process.connect(sim, wbc)
    link.send(sim.pub_start, ('start',), lambda: 'start msg')
    link.send(wbc.pub, (7, 0, None), lambda: 'ready msg')
    link.send(sim.pub_step, (7, 'obs'), lambda: 'step msg')
    serve(link)
    assert wbc.calls == [('start',), (7, 'obs')] and sim.calls == [(7, 0, None)]
    assert not sim.pub_start.published and not wbc.pub.published      # nobody else listens: no DDS copy
    assert sim.link is link and wbc.link is link


def test_an_exception_in_a_delivered_callback_is_logged_not_fatal():
    # As a DDS callback: the spin loop must go on (the sim node's watchdog then ends the episode).
    sim, wbc = Node(), Node(fail=True)
    link = intra_process.connect(sim, wbc)
    link.send(sim.pub_step, (3, 'obs'), lambda: 'step msg')
    link.send(sim.pub_start, ('start',), lambda: 'start msg')
    serve(link)
    assert len(wbc.calls) == 2 and len(wbc.logger.errors) == 2
    assert 'on_observation (in-process)' in wbc.logger.errors[0] and 'broken callback' in wbc.logger.errors[0]
    assert not sim.logger.errors
