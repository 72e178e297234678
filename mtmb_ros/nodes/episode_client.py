"""Run episodes on a worker over ROS: call its ``run_episode`` service, wait for the matching ``episode_result``.

Used by the optimizer, the tests and the benchmarks; it is not a node of its own (it borrows one).
"""

import time
from typing import Dict, Sequence, TYPE_CHECKING

from mtmb_interfaces.msg import EpisodeResult, Situation
from mtmb_interfaces.srv import RunEpisode

from mtmb_ros.nodes.sim_node import LOCKSTEP_QOS

if TYPE_CHECKING:
    from rclpy.executors import Executor
    from rclpy.node import Node


class EpisodeError(RuntimeError):
    """The worker refused the episode (bad request, busy) or did not answer."""


class EpisodeClient:
    """Client of one worker namespace (``'/worker_0'``, or ``''`` for the root)."""

    def __init__(self, node: 'Node', namespace: str = '') -> None:
        ns = namespace.rstrip('/')
        self.node = node
        self.cli = node.create_client(RunEpisode, f'{ns}/run_episode')
        self.results: Dict[int, EpisodeResult] = {}
        self.sub = node.create_subscription(EpisodeResult, f'{ns}/episode_result', self._on_result, LOCKSTEP_QOS)

    def _on_result(self, msg: EpisodeResult) -> None:
        self.results[msg.episode] = msg

    def wait_ready(self, executor: 'Executor', timeout: float = 30.0) -> None:
        """Wait for the service and for the result topic to be connected."""
        end = time.monotonic() + timeout
        while not (self.cli.service_is_ready() and self.sub.get_publisher_count() > 0):
            if time.monotonic() > end:
                raise EpisodeError(f'no worker at {self.cli.srv_name} after {timeout:g} s')
            executor.spin_once(timeout_sec=0.05)

    def start(self, executor: 'Executor', situation: Situation, hands: int, command: Sequence[float],
              max_time: float = 0.0, timeout: float = 120.0, controller_wait: float = 10.0) -> int:
        """Start an episode; return its id (``EpisodeError`` if refused).

        A sim node refuses while its controller is not on its graph yet (``no controller``): a controller that
        just started is asked again for up to ``controller_wait`` s.
        """
        req = RunEpisode.Request(situation=situation, hands=hands, command=[float(c) for c in command],
                                 max_time=float(max_time))
        patience = time.monotonic() + controller_wait
        while True:
            fut = self.cli.call_async(req)
            end = time.monotonic() + timeout
            while not fut.done():
                if time.monotonic() > end:
                    raise EpisodeError(f'{self.cli.srv_name} did not answer in {timeout:g} s')
                executor.spin_once(timeout_sec=0.05)
            resp = fut.result()
            if resp.success:
                return resp.episode
            if not resp.message.startswith('no controller') or time.monotonic() > patience:
                raise EpisodeError(resp.message)
            executor.spin_once(timeout_sec=0.2)

    def wait(self, executor: 'Executor', episode: int, timeout: float = 600.0) -> EpisodeResult:
        """Spin until the result of ``episode`` arrives; return it."""
        end = time.monotonic() + timeout
        while episode not in self.results:
            if time.monotonic() > end:
                raise EpisodeError(f'no result for episode {episode} after {timeout:g} s')
            executor.spin_once(timeout_sec=0.05)
        return self.results.pop(episode)

    def run(self, executor: 'Executor', situation: Situation, hands: int, command: Sequence[float],
            max_time: float = 0.0, timeout: float = 600.0) -> EpisodeResult:
        """Start an episode and wait for its result."""
        return self.wait(executor, self.start(executor, situation, hands, command, max_time), timeout)
