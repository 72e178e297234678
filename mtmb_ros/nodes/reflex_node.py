"""Reflex node: answers ``select_contact`` with the contacts a learned reflex model picks for a situation.

Service ``select_contact`` (mtmb_interfaces/SelectContact): the situation as the robot knows it at the fault
(posture, base pose and wall, or the model's feature vector) in; the best right-hand and both-hands contacts
and their predicted probabilities of saving the robot out. Parameter ``model``: the model file
(:mod:`mtmb_ros.reflex.model`, written by ``bench/reflex_curves.py --save-models`` or ``bench/policy.py
--save-model``; by default the published one, results/published/reflex/reflex-both.joblib, when the source
tree has it); setting it loads the new file,
and a file that cannot be used is refused, keeping the model in use. Without a usable model the node stays
up and every request is answered ``success: false`` with the reason.

This node only turns messages into calls of :mod:`mtmb_ros.reflex` (the validation of a request is
:func:`mtmb_ros.reflex.features.from_request`); every callback is wrapped by :mod:`mtmb_ros.nodes.guard`.
"""

import time
from typing import Any, List, Optional, TYPE_CHECKING

from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node

from mtmb_interfaces.msg import ContactTargets
from mtmb_interfaces.srv import SelectContact

from mtmb_ros.nodes import guard, spinning
from mtmb_ros.reflex import features as feat
from mtmb_ros.reflex import published
from mtmb_ros.reflex.model import load_model, ModelFileError, one_thread, ReflexModel

if TYPE_CHECKING:
    from rclpy.parameter import Parameter


class ReflexNode(Node):
    """ROS shell over :class:`mtmb_ros.reflex.model.ReflexModel`."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('reflex_node', **kwargs)
        # One request scores a few hundred rows: one thread answers sooner than OpenMP's team (and spins less).
        self._threads = one_thread()
        self.declare_parameter('model', published.model_path())
        self.model: Optional[ReflexModel] = None
        self.why = 'no model file given (parameter model)'
        self._load(self.get_parameter('model').value)
        self.add_on_set_parameters_callback(self.on_parameters)
        self.create_service(SelectContact, 'select_contact', guard.service(self, self.on_select))
        if self.model is not None:
            m = self.model
            self.get_logger().info(f'ready; model {self.get_parameter("model").value} ({len(m.feature_names)} '
                                   f'features, {m.meta.get("situations", "?")} training situations)')
        else:
            self.get_logger().error(f'no usable model: {self.why}; select_contact refuses until one is set')

    def _load(self, path: str) -> Optional[str]:
        """Load ``path``; return None, or the reason it cannot be used (a model in use is kept)."""
        try:
            model = load_model(path)
        except ModelFileError as e:
            if self.model is None:
                self.why = str(e)
            return str(e)
        self.model, self.why = model, ''
        return None

    def on_parameters(self, params: List['Parameter']) -> SetParametersResult:
        """Load a new model file when ``model`` is set; refuse the change when it cannot be used."""
        for p in params:
            if p.name == 'model':
                try:
                    why = self._load(p.value if isinstance(p.value, str) else '')
                except Exception as e:     # noqa: B902 (a parameter callback must answer)
                    why = f'{type(e).__name__}: {e}'
                if why is not None:
                    return SetParametersResult(successful=False, reason=why)
                self.get_logger().info(f'loaded model {p.value}')
        return SetParametersResult(successful=True)

    def on_select(self, request: SelectContact.Request, response: SelectContact.Response) -> SelectContact.Response:
        t0 = time.perf_counter()
        response.success = False
        if self.model is None:
            response.message = f'no model: {self.why}'
            return response
        try:
            x = feat.from_request(self.model.feature_names, request.posture_q, request.base_pose,
                                  request.wall_distance, request.wall_angle, request.features,
                                  request.feature_names)
            sel = self.model.select(x)       # a view may find more wrong with a situation (reach.py)
        except ValueError as e:
            response.message = f'bad situation: {e}'
            return response
        response.right_command, response.right_probability = list(sel.right.command), sel.right.probability
        response.both_command, response.both_probability = list(sel.both.command), sel.both.probability
        response.best_hands = ContactTargets.HANDS_BOTH if sel.best.hands == 'both' else ContactTargets.HANDS_RIGHT
        response.success, response.message = True, ''
        response.compute_time = time.perf_counter() - t0
        return response


def main(args: Optional[List[str]] = None) -> None:
    """Run the reflex node."""
    spinning.run([ReflexNode], args)


if __name__ == '__main__':
    main()
