"""The life of an experiment in the optimizer node, without ROS: its phases, its preparation, its status texts.

The node (:mod:`mtmb_ros.nodes.optimizer_node`) holds one :class:`Phase`; it prepares an experiment with
:func:`prepare_situations` off the executor's thread, then opens the :class:`~mtmb_ros.experiment.runner.Experiment`.
While an experiment holds the node, a marker file in the results root names its folder (:class:`ActiveMarker`):
a clean end removes it, a killed or crashed node leaves it, and the restarted node resumes that folder.
"""

import enum
import os
from typing import Callable, Dict, List, Optional, Sequence, Tuple, TYPE_CHECKING

from mtmb_ros.experiment import results as res
from mtmb_ros.experiment import situations as sits

if TYPE_CHECKING:
    from mtmb_ros.experiment.request import StartPlan
    from mtmb_ros.experiment.summary import Summary
    from mtmb_ros.scenario.situation import Situation


class Phase(enum.Enum):
    """The one state of the node (what ``get_status`` reports is derived from it)."""

    IDLE = 'idle'              # no experiment yet, or the last one was stopped
    PREPARING = 'preparing'    # sampling the situations (in a thread)
    RUNNING = 'running'        # dispatching evaluations
    STOPPING = 'stopping'      # writing the results, or waiting for the preparation to end
    DONE = 'done'
    FAILED = 'failed'

    @property
    def busy(self) -> bool:
        """Return True while an experiment holds the node (a start is refused)."""
        return self in (Phase.PREPARING, Phase.RUNNING, Phase.STOPPING)


class Cancelled(Exception):
    """The preparation was stopped."""


def prepare_situations(plan: 'StartPlan', progress: Callable[[int, int], None]
                       ) -> Tuple[Optional[List['Situation']], Sequence[sits.FolderSituation]]:
    """Return (situations, meta) of a planned start (:func:`mtmb_ros.experiment.request.plan_start`).

    ``situations`` are the Talos situations (core objects, read back from the cache under the results root or
    sampled: seconds each), None for the analytic family; ``meta`` their ``situations.json`` rows.
    ``progress(i, n)`` is called with 0 first, then after each situation sampled; it may raise
    :class:`Cancelled` to stop the preparation.
    """
    cfg = plan.cfg
    progress(0, cfg.experiment.situations)
    if cfg.experiment.family == 'talos':
        core = sits.talos_situations(cfg, cache_dir=os.path.join(plan.root, '.situations'), progress=progress)
        return core, [s.describe() for s in core]
    return None, sits.analytic_meta(cfg)


def running_text(workers: int, resumed: int = 0) -> str:
    """Return the status message of a running experiment on ``workers`` workers, resumed after ``resumed``."""
    after = f' (resumed after {resumed} evaluations)' if resumed else ''
    return f'running on {workers} worker(s){after}' if workers else f'waiting for a worker{after}'


def finished_text(summary: 'Summary') -> str:
    """Return the status message of an experiment whose results are written (``summary.json``'s content)."""
    return (f"{summary['state']}: {summary['evaluations']} evaluations, "
            f"{summary['tasks_solved_pct']:.1f}% tasks solved, "
            f"{summary['solutions_per_solved_task']:.2f} solutions per solved task")


class ActiveMarker:
    """The file naming the experiment a node holds: ``<root>/.active<node name with dots>[.d<domain>].json``.

    One per optimizer node name and ROS domain, so that optimizers sharing a results root (two launches on two
    domains, or two namespaces) never resume each other's experiment; a restarted node (same name, same
    domain) finds its own. A node removes the marker only when it names the experiment this node marked
    (:meth:`clear`): a node that holds nothing leaves any marker alone.
    """

    def __init__(self, root: str, node_name: str, domain_id: Optional[int] = None) -> None:
        tag = '' if domain_id is None else f'.d{int(domain_id)}'
        self.path = os.path.join(root, '.active' + node_name.replace('/', '.') + tag + '.json')
        self.held: Optional[Dict[str, str]] = None

    def mark(self, folder: str, experiment_id: str) -> None:
        """Name ``folder`` as the experiment to resume if the node dies before it ends (atomic write)."""
        self.held = {'results_dir': folder, 'experiment_id': experiment_id}
        res.write_json(self.path, self.held)

    def read(self) -> Optional[str]:
        """Return the folder of an interrupted experiment, or None; ValueError if the marker is unreadable."""
        if not os.path.exists(self.path):
            return None
        try:
            d = res.read_json(self.path)
            folder = d['results_dir']
        except (OSError, ValueError, KeyError, TypeError) as e:
            raise ValueError(f'{self.path}: unreadable ({type(e).__name__}: {e})') from None
        if not isinstance(folder, str) or not folder:
            raise ValueError(f'{self.path}: results_dir is not a folder name: {folder!r}')
        return folder

    def clear(self, force: bool = False) -> None:
        """Remove the marker if it names the experiment this node marked (``force``: whatever it names).

        Called when the experiment ended, was stopped or failed, and at a clean shutdown; idempotent.
        """
        held, self.held = self.held, None
        if not force:
            try:
                if held is None or res.read_json(self.path) != held:
                    return
            except (OSError, ValueError):
                return
        try:
            os.remove(self.path)
        except FileNotFoundError:
            pass
