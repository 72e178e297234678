"""A learned reflex: from what the robot knows at the fault, pick the wall contact most likely to save it.

The learned reflex's core (no ``rclpy`` here; the ROS node is :mod:`mtmb_ros.nodes.reflex_node`):

- :mod:`~mtmb_ros.reflex.features`: the situation features the robot knows online (its posture at the fault,
  the wall's distance and angle; never the fault itself), for Talos and for the analytic test family;
- :mod:`~mtmb_ros.reflex.candidates`: the dense contact grids the policy scores, and what *saved* means;
- :mod:`~mtmb_ros.reflex.data`: training rows (situation features, hand set, command, saved) from results
  folders of MTMB-MAP-Elites runs;
- :mod:`~mtmb_ros.reflex.model`: the classifiers, the policy that scores candidates and returns the best
  right-hand and both-hands contact, and its model file;
- :mod:`~mtmb_ros.reflex.training`: training them (classifier and view chosen by validation on held-out
  situations);
- :mod:`~mtmb_ros.reflex.grid_validation`: validation situations simulated on the dense grids, and the score
  of a policy on them (what the model is chosen by when the bench has them).

What the reflex's benches measure with it (held-out measures, learning curves, the outcome store) is in
:mod:`mtmb_ros.studies.reflex`.
"""

from .model import Choice, load_model, ModelFileError, ReflexModel, Selection
from .training import train

__all__ = ['Choice', 'load_model', 'ModelFileError', 'ReflexModel', 'Selection', 'train']
