"""A worker for the analytic task family, answering the Talos worker's protocol in microseconds.

It serves ``run_episode`` and publishes ``episode_result`` like a Talos worker. It lets the optimizer be
tested (and compared over many replications) through the real services and topics without physics; it never
stands in for Talos in the demo or in results.

The situation of a request is situation ``id`` of the analytic family drawn from its ``seed``. Parameters:
``config`` (YAML, empty: defaults; the ``analytic`` and ``scenario`` sections are used) and ``delay`` (s of
wall time before the result is published, to imitate an episode).
"""

import collections
import itertools
import time
from typing import Any, Deque, Dict, List, Optional, Tuple

from rclpy.node import Node

from mtmb_interfaces.msg import EpisodeResult
from mtmb_interfaces.srv import RunEpisode

from mtmb_ros.config import load_config
from mtmb_ros.nodes import convert, guard, spinning
from mtmb_ros.nodes.sim_node import LOCKSTEP_QOS
from mtmb_ros.qd.analytic import AnalyticFamily
from mtmb_ros.scenario.command import check_command
from mtmb_ros.scenario.result import invalid_result


class AnalyticWorker(Node):
    """Serve episodes of the analytic family."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('analytic_worker', **kwargs)
        self.declare_parameter('config', '')
        self.declare_parameter('delay', 0.0)
        self.cfg = load_config(self.get_parameter('config').value or None)
        self.space = self.cfg.commands
        self.families: Dict[int, AnalyticFamily] = {}
        self.ids = itertools.count(int(time.time() * 1000))
        self.queue: Deque[Tuple[float, EpisodeResult]] = collections.deque()
        self.pub = self.create_publisher(EpisodeResult, 'episode_result', LOCKSTEP_QOS)
        self.create_service(RunEpisode, 'run_episode', guard.service(self, self.on_run_episode))
        # Runs only while results wait: an idle worker wakes nobody (32 idle ones at 500 Hz took a core).
        self.timer = self.create_timer(0.002, guard.callback(self, self.flush))
        self.timer.cancel()
        self.get_logger().info('ready')

    def family(self, seed: int) -> AnalyticFamily:
        if seed not in self.families:
            self.families[seed] = AnalyticFamily(0, seed, self.cfg.analytic, self.cfg.behavior)
        return self.families[seed]

    def on_run_episode(self, request: RunEpisode.Request, response: RunEpisode.Response) -> RunEpisode.Response:
        try:
            hands = convert.hands_from_msg(request.hands)
        except ValueError as e:
            response.success, response.message = False, str(e)
            return response
        sid = int(request.situation.id)
        t0 = time.perf_counter()
        cmd, why = check_command(list(request.command), hands, self.cfg.scenario)
        if cmd is None:
            result = invalid_result(sid, hands, list(request.command), why)
        else:
            genome = list(self.space.genome(cmd)) + [0.5, 0.5] * (hands == 'right')
            result = self.family(int(request.situation.seed)).result(sid, hands, cmd, genome)
        result.wall_time = time.perf_counter() - t0
        response.success, response.episode = True, next(self.ids)
        due = time.monotonic() + float(self.get_parameter('delay').value)
        self.queue.append((due, convert.result_to_msg(result, response.episode)))
        if self.timer.is_canceled():
            self.timer.reset()
        return response

    def flush(self) -> None:
        """Publish the results whose time has come (after the service answered)."""
        now = time.monotonic()
        while self.queue and self.queue[0][0] <= now:
            self.pub.publish(self.queue.popleft()[1])
        if not self.queue:
            self.timer.cancel()


def main(args: Optional[List[str]] = None) -> None:
    """Run the analytic worker."""
    spinning.run([AnalyticWorker], args)


if __name__ == '__main__':
    main()
