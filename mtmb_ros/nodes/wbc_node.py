"""Whole-body controller node: the QP controller on the undamaged Talos model, in lockstep with a sim node.

It subscribes to ``episode_start`` (the situation, hands and the wall contact target(s) under evaluation) and
to ``sim_step`` (contact events and, in closed loop, the robot's state), and answers each with a
``controller_command`` (position-servo targets by default, torques in closed-loop actuation). Its weights,
gains and QP backend come from the ``controller`` section of the config file (parameter ``config``), the same
file the simulation node reads: both nodes recompute a situation's fault-time snapshot, which must agree.
The controller values are exposed read-only as ROS parameters (``mtmb param get /wbc_node hand_weight``).
Parameter ``lookahead``: control periods answered per ``sim_step`` in open loop (0, the default: 16 across
processes, 1 in a composed worker, where a round trip costs next to nothing). The periods after the observed one
are computed on the assumption that no hand touches the wall for the first time; at such a touch the sim node
sends that step and the controller rolls back to it, so the result is the step-by-step one, bit for bit
(:meth:`~mtmb_ros.scenario.lockstep.ControllerSide.compute_ahead`).
In a composed worker the lockstep messages to and from the sim node of the same process are delivered
in-process (:mod:`mtmb_ros.nodes.intra_process`; DDS copies, sent only for monitors, are dropped here).
"""

import json
from typing import Any, Callable, List, Optional, Sequence, TYPE_CHECKING

from rclpy.node import Node

from mtmb_interfaces.msg import ControllerCommand, EpisodeStart, SimStep

from mtmb_ros.config import load_config
from mtmb_ros.nodes import convert, guard, spinning
from mtmb_ros.nodes.sim_node import LOCKSTEP_QOS
from mtmb_ros.scenario.episode import Evaluator
from mtmb_ros.scenario.lockstep import ControllerSide, Observation, Output

if TYPE_CHECKING:
    from rcl_interfaces.msg import SetParametersResult
    from rclpy.parameter import Parameter

    from mtmb_ros.nodes.intra_process import Link

DDS_LOOKAHEAD = 16      # a round trip across processes is ~250 us here, half a control step (bench/ros_overhead.py)


class WbcNode(Node):
    """ROS shell over :class:`ControllerSide`."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('wbc_node', **kwargs)
        self.declare_parameter('config', '')
        self.declare_parameter('lookahead', 0)
        cfg = load_config(self.get_parameter('config').value or None)
        self.ev = Evaluator(cfg)
        for key, value in sorted(cfg.raw.get('controller', {}).items()):
            if key == 'torque_limits':
                value = bool(self.ev.ctl.torque_rows)     # null (auto) shown as what it resolved to
            elif value is None:
                value = 'null'
            elif isinstance(value, dict):
                value = json.dumps(value)
            elif isinstance(value, list):
                value = [float(v) for v in value]
            self.declare_parameter(key, value)
        self.add_on_set_parameters_callback(self._read_only)
        self.side = ControllerSide(self.ev)
        self.sc = cfg.scenario
        self.episode, self.stepping = None, False
        self.link: Optional['Link'] = None  # an intra_process.Link when the sim node runs in this process
        self.pub = self.create_publisher(ControllerCommand, 'controller_command', LOCKSTEP_QOS)
        self.create_subscription(EpisodeStart, 'episode_start', self._dds(self.on_start), LOCKSTEP_QOS)
        self.create_subscription(SimStep, 'sim_step', self._dds(self.on_step), LOCKSTEP_QOS)
        self.get_logger().info(f'ready (backend {cfg.wbc.backend}, '
                               f'{"open loop" if cfg.wbc.open_loop else "closed loop"})')

    def _read_only(self, params: List['Parameter']) -> 'SetParametersResult':
        from rcl_interfaces.msg import SetParametersResult
        for p in params:
            if p.name == 'lookahead' and (not isinstance(p.value, int) or p.value < 0):
                return SetParametersResult(successful=False, reason='lookahead must be an integer >= 0')
        names = [p.name for p in params if p.name not in ('use_sim_time', 'lookahead')]
        if names:
            return SetParametersResult(successful=False, reason='controller parameters come from the config file '
                                       'shared with the simulation node; restart both with another config')
        return SetParametersResult(successful=True)

    def _dds(self, callback: Callable[[Any], None]) -> Callable[..., None]:
        """Return the DDS callback: ``callback``, unless linked (then the sim node's messages come in-process)."""
        def on_dds(msg: Any) -> None:
            if self.link is None:
                callback(msg)
        return guard.callback(self, on_dds, callback.__name__)   # a malformed message is logged, never fatal

    def _send_ready(self, episode: int) -> None:
        msg = ControllerCommand(episode=episode, step=ControllerCommand.STEP_READY, ok=True)
        if self.link is None:
            self.pub.publish(msg)
        else:
            self.link.send(self.pub, (episode, ControllerCommand.STEP_READY, None), lambda: msg)

    def _send_outputs(self, episode: int, outs: Sequence[Output]) -> None:
        if self.link is None:
            self.pub.publish(convert.outputs_to_msg(outs, episode))
        else:
            self.link.send(self.pub, (episode, outs[0].step, outs), lambda: convert.outputs_to_msg(outs, episode))

    def lookahead(self) -> int:
        """Control periods to answer per observation (the parameter, 0 resolved by the route)."""
        n = self.get_parameter('lookahead').value
        return n if n > 0 else (1 if self.link is not None else DDS_LOOKAHEAD)

    def on_start(self, msg: EpisodeStart) -> None:
        """Restore the fault-time state of the episode's situation and answer ready."""
        if msg.episode == self.episode:
            if not self.stepping:     # a repeated start: our ready answer may have been lost
                self._send_ready(msg.episode)
            return
        try:
            s = self.ev.prepared(convert.situation_from_msg(msg.situation, self.sc))
            self.side.start(s, convert.hands_from_msg(msg.hands), tuple(msg.command))
        except ValueError as e:
            self.get_logger().error(f'episode {msg.episode}: {e}')
            self.episode = None
            return          # the simulation node's watchdog ends the episode
        self.episode, self.stepping = msg.episode, False
        self.periods = self.lookahead()     # read once per episode: a step is too short for a parameter lookup
        self._send_ready(msg.episode)

    def on_step(self, msg: SimStep) -> None:
        """Take a ``sim_step`` message from DDS (separate processes)."""
        self.on_observation(msg.episode, convert.observation_from_msg(msg))

    def on_observation(self, episode: int, obs: Observation) -> None:
        """Answer one control period (``obs``: a core Observation, from DDS or in-process)."""
        if episode != self.episode:
            return
        self.stepping = True
        try:
            outs = self.side.compute_ahead(obs, self.periods)
        except ValueError as e:       # an observation out of sequence: no answer, the sim node's watchdog ends it
            self.get_logger().error(f'episode {episode}: {e}')
            return
        self._send_outputs(episode, outs)


def main(args: Optional[List[str]] = None) -> None:
    """Run the controller node."""
    spinning.run([WbcNode], args)


if __name__ == '__main__':
    main()
