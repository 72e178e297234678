"""The ``launch`` section of the configuration: the processes ``mtmb up`` starts (mtmb_ros/cli/launch_plan.py).

It lives beside :mod:`mtmb_ros.config`, which reads it, as :mod:`mtmb_ros.experiment_config` does.
"""

from dataclasses import dataclass
from typing import Any, Dict, List, NotRequired, Optional, TypedDict

from mtmb_ros.params import show


class LaunchEntry(TypedDict):
    """An entry of ``launch.nodes``: a node executable to start, where, and how (mtmb_ros/cli/launch_plan.py)."""

    executable: str
    namespace: NotRequired[str]
    name: NotRequired[str]
    nodes: NotRequired[List[str]]               # node names the process creates
    ros_args: NotRequired[List[str]]
    parameters: NotRequired[Dict[str, Any]]     # ROS parameters of the node: any of their types
    cmd: NotRequired[List[str]]                 # a command instead of the registered executable
    per_worker: NotRequired[bool]               # one per worker namespace


@dataclass
class LaunchConfig:
    """The ``launch`` section (``mtmb up``): see mtmb_ros/cli/launch_plan.py."""

    workers: int = 1
    timeout: float = 30.0
    nodes: Optional[List[LaunchEntry]] = None   # None: every registered node (see launch_plan.default_entries)
    restarts: int = 5             # a node that dies is restarted at most this many times, then given up
    restart_delay: float = 1.0    # s before the first restart; doubled at each one, at most 30 s
    discovery_window: float = 3.0  # s to look for the plan's nodes already on the domain before starting any

    @classmethod
    def from_dict(cls, d: Any) -> 'LaunchConfig':
        """Build from a mapping; ``ValueError`` names the key."""
        from mtmb_ros.params import from_mapping
        d = dict(d) if isinstance(d, dict) else d
        cfg: LaunchConfig = from_mapping(cls, d, 'launch')
        return cfg

    def validate(self) -> None:
        if not 1 <= self.workers <= 256:
            raise ValueError(f'launch.workers: expected an integer in [1, 256], got {self.workers}')
        if not 0 < self.timeout <= 3600:
            raise ValueError(f'launch.timeout: expected a number of seconds in (0, 3600], got {self.timeout}')
        if self.nodes is not None and not (isinstance(self.nodes, list) and all(
                isinstance(e, dict) and isinstance(e.get('executable'), str) for e in self.nodes)):
            raise ValueError(f'launch.nodes: expected a list of mappings with an executable, got '
                             f'{show(self.nodes)}')
        if not 0 <= self.restarts <= 1000:
            raise ValueError(f'launch.restarts: expected an integer in [0, 1000], got {self.restarts}')
        if not 0 < self.restart_delay <= 60:
            raise ValueError(f'launch.restart_delay: expected seconds in (0, 60], got {self.restart_delay}')
        if not 0 < self.discovery_window <= 60:
            raise ValueError(f'launch.discovery_window: expected seconds in (0, 60], got {self.discovery_window}')
