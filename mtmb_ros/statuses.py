"""The statuses an episode ends with: the simulator's contact events and the scenario's results name them.

The statuses are defined here and nowhere else in Python (``mtmb_ros.scenario.result`` re-exports them);
``msg_defs/msg/EpisodeResult.msg`` carries the same strings as its ``STATUS_*`` constants
(``test/test_interfaces.py`` checks that they agree).
"""

from typing import Tuple

TIMEOUT = 'timeout'
FALL = 'fall'
SELF_COLLISION = 'self_collision'
FORBIDDEN_WALL_CONTACT = 'forbidden_wall_contact'
CONTROLLER_FAILURE = 'controller_failure'
INVALID_COMMAND = 'invalid_command'
WORKER_TIMEOUT = 'worker_timeout'   # the worker was lost, not the robot: set by the nodes, never simulated
#: What an episode run by the :class:`~mtmb_ros.scenario.episode.Evaluator` ends with.
EPISODE_STATUSES: Tuple[str, ...] = (TIMEOUT, FALL, SELF_COLLISION, FORBIDDEN_WALL_CONTACT, CONTROLLER_FAILURE,
                                     INVALID_COMMAND)
#: Every status a result can carry, in a fixed order (the status codes of the dataset index it).
STATUSES: Tuple[str, ...] = EPISODE_STATUSES + (WORKER_TIMEOUT,)
