"""The optimizer's link to one worker namespace: the RunEpisode client and the EpisodeResult subscription."""

from typing import Any

from mtmb_interfaces.msg import EpisodeResult
from mtmb_interfaces.srv import RunEpisode

from mtmb_ros.nodes import guard
from mtmb_ros.nodes.sim_node import LOCKSTEP_QOS

#: The service type that makes a namespace a worker (``<namespace>/run_episode``).
RUN_EPISODE_TYPE = 'mtmb_interfaces/srv/RunEpisode'


class RosWorker:
    """The ROS side of one worker namespace: its service client and its result subscription."""

    def __init__(self, node: Any, ns: str, name: str) -> None:    # node: the OptimizerNode (it imports this module)
        self.ns, self.name = ns, name
        self.cli = node.create_client(RunEpisode, f'{ns}/run_episode')
        self.sub = node.create_subscription(EpisodeResult, f'{ns}/episode_result',
                                            guard.callback(node, lambda m: node.on_result(name, m), 'on_result'),
                                            LOCKSTEP_QOS)

    def ready(self) -> bool:
        return self.cli.service_is_ready() and self.sub.get_publisher_count() > 0
