"""Simulation node: Talos in MuJoCo, owner of simulated time, in lockstep with a controller node.

Services: ``run_episode`` (mtmb_interfaces/RunEpisode: starts an episode; its EpisodeResult, with the same
episode id, is published on ``episode_result``) and ``reset_scenario`` (mtmb_interfaces/ResetScenario: put the
robot at a situation's fault time and publish its state). Lockstep: it publishes ``episode_start``, waits for the
controller's ready answer on ``controller_command``, then publishes ``sim_step`` and advances the physics only
by the control periods whose commands have arrived, so results never depend on machine speed. A command message
may answer several periods (computed ahead by the controller): the node applies them in turn and sends the next
``sim_step`` after the last, or at once at a hand's first wall touch, which the controller did not foresee.
A controller that stays silent for ``step_timeout`` s, or leaves the graph, ends the episode with
``worker_timeout``. Across processes the node watches its peer: an episode is refused (``no controller: ...``)
while no controller publishes on ``controller_command``, or while the only ones are those that went silent
(a killed process stays on the graph until its DDS lease expires; one that answers again counts again).
Monitoring: ``clock`` (rosgraph_msgs/Clock) and ``joint_states`` (sensor_msgs/JointState) every
``monitor_every`` control periods (0: never; reliable, a history of 1000 so that a reader that falls behind loses
nothing of an episode); ``robot_description`` (std_msgs/String, transient local: the
URDF, for viewers). With ``viewer_rate`` > 0 (Hz of simulated time; 0, the default: nothing is built, and a
step costs one comparison), a viewer (:mod:`mtmb_ros.nodes.viewer`): ``tf`` (tf2_msgs/TFMessage, the moving
joints) and ``markers`` (visualization_msgs/MarkerArray, frame ``world``: the wall and the hand targets) at that
rate, at an episode's start and end and at a reset; ``tf_static`` and ``robot_meshes`` (the robot's triangles
in its links' frames), transient local, when they change.
Parameters: ``config`` (YAML file, empty: defaults), ``step_timeout``, ``ready_timeout``, ``monitor_every``,
``viewer_rate``.

In a composed worker the lockstep messages to and from the wbc node of the same process are delivered
in-process (:mod:`mtmb_ros.nodes.intra_process`); they go out over DDS as well only when another subscriber
(a monitor) is matched. Alone in its process, the node speaks DDS only.
"""

import time
from typing import Any, List, Optional, Sequence, Set, TYPE_CHECKING

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from mtmb_interfaces.msg import ControllerCommand, EpisodeResult, EpisodeStart, SimStep
from mtmb_interfaces.srv import ResetScenario, RunEpisode

from mtmb_ros.config import load_config
from mtmb_ros.nodes import convert, guard, spinning
from mtmb_ros.nodes.sim_monitor import check_param as monitor_param, DESCRIPTION_QOS, robot_description, SimMonitor
from mtmb_ros.scenario.command import check_command, hand_targets
from mtmb_ros.scenario.episode import Evaluator
from mtmb_ros.scenario.lockstep import Observation, Output, SimulationSide
from mtmb_ros.scenario.result import invalid_result, WORKER_TIMEOUT

if TYPE_CHECKING:
    from rcl_interfaces.msg import SetParametersResult
    from rclpy.parameter import Parameter

    from mtmb_interfaces.msg import Situation as SituationMsg

    from mtmb_ros.nodes.intra_process import Link
    from mtmb_ros.scenario.situation import Situation

LOCKSTEP_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
IDLE, WAITING, RUNNING = 'idle', 'waiting for the controller', 'running'
__all__ = ['DESCRIPTION_QOS', 'LOCKSTEP_QOS', 'main', 'robot_description', 'SimNode']


class SimNode(Node):
    """ROS shell over :class:`SimulationSide`."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('sim_node', **kwargs)
        self.declare_parameter('config', '')
        self.declare_parameter('step_timeout', 2.0)
        self.declare_parameter('ready_timeout', 60.0)
        self.declare_parameter('monitor_every', 10)
        self.declare_parameter('viewer_rate', 0.0, ParameterDescriptor(dynamic_typing=True))   # 30 or 30.0
        cfg = load_config(self.get_parameter('config').value or None)
        self.ev = Evaluator(cfg)
        self.side = SimulationSide(self.ev)
        self.sc = cfg.scenario
        # Episode ids start at the wall clock in ms, so that a restarted sim node never reuses an id that a
        # controller that stayed up still holds as its current episode.
        self.state, self.episode, self.last_seen = IDLE, int(time.time() * 1000), 0.0
        self.pub_start = self.create_publisher(EpisodeStart, 'episode_start', LOCKSTEP_QOS)
        self.pub_step = self.create_publisher(SimStep, 'sim_step', LOCKSTEP_QOS)
        self.pub_result = self.create_publisher(EpisodeResult, 'episode_result', LOCKSTEP_QOS)
        self.link: Optional['Link'] = None  # an intra_process.Link when the wbc node runs in this process
        self.cmd_sub = self.create_subscription(ControllerCommand, 'controller_command',
                                                guard.callback(self, self._on_command_dds), LOCKSTEP_QOS)
        self.silent: Set[bytes] = set()  # endpoint ids of controllers that stopped answering (see controller_present)
        self.create_service(RunEpisode, 'run_episode', guard.service(self, self.on_run_episode))
        self.create_service(ResetScenario, 'reset_scenario', guard.service(self, self.on_reset))
        self.create_timer(0.05, guard.callback(self, self.watchdog))
        for name in ('step_timeout', 'ready_timeout', 'monitor_every', 'viewer_rate'):
            why = _check_param(name, self.get_parameter(name).value)
            if why:
                raise ValueError(why)
        self.mon = SimMonitor(self, self.side, self.ev.desc.joint_names, self.get_parameter('monitor_every').value,
                              float(self.get_parameter('viewer_rate').value))
        self.listeners = self.mon.listeners     # the subscriber counts, shared with an intra-process link
        self.add_on_set_parameters_callback(self._on_params)
        self.get_logger().info('ready')

    def _on_params(self, params: List['Parameter']) -> 'SetParametersResult':
        from rcl_interfaces.msg import SetParametersResult
        for p in params:
            why = _check_param(p.name, p.value)
            if why:
                return SetParametersResult(successful=False, reason=why)
        for p in params:
            if p.name == 'monitor_every':
                self.mon.every = p.value
            if p.name == 'viewer_rate':
                self.mon.set_rate(float(p.value), self.state == RUNNING)
        return SetParametersResult(successful=True)

    def controller_present(self) -> bool:
        """Return True if a controller that has not gone silent publishes on controller_command (or one is linked)."""
        if self.link is not None:
            return True
        gids = {bytes(i.endpoint_gid) for i in self.get_publishers_info_by_topic(self.cmd_sub.topic_name)}
        return bool(gids - self.silent)

    # -- situations -------------------------------------------------------------------------------------
    def situation(self, msg: 'SituationMsg') -> 'Situation':
        """Return the prepared core situation of a message (cached); ``ValueError`` if unusable."""
        return self.ev.prepared(convert.situation_from_msg(msg, self.sc))

    # -- services ---------------------------------------------------------------------------------------
    def on_run_episode(self, request: RunEpisode.Request, response: RunEpisode.Response) -> RunEpisode.Response:
        """Start an episode (answer at once); its result comes on episode_result."""
        if self.state != IDLE:
            response.success, response.message = False, f'busy: episode {self.episode} is {self.state}'
            return response
        if not self.controller_present():
            response.success = False
            response.message = (f'no controller: nothing that answers publishes on {self.cmd_sub.topic_name}'
                                + (' (the last one went silent)' if self.silent else ''))
            return response
        try:
            hands = convert.hands_from_msg(request.hands)
            situation = self.situation(request.situation)
            max_time = float(request.max_time) if request.max_time > 0 else None
            if max_time is not None and not situation.fault_time < max_time < 1e4:
                raise ValueError(f'max_time {max_time} s must be after the fault ({situation.fault_time} s)')
        except ValueError as e:
            response.success, response.message = False, str(e)
            return response
        self.episode += 1
        response.success, response.episode = True, self.episode
        cmd, why = check_command(list(request.command), hands, self.sc)
        if cmd is None:
            self.pub_result.publish(convert.result_to_msg(
                invalid_result(situation.id, hands, list(request.command), why), self.episode))
            response.message = f'invalid_command: {why}'
            return response
        self.current = (situation, hands, cmd, max_time)
        self.t0 = time.perf_counter()
        self.start_msg = EpisodeStart(episode=self.episode, situation=convert.situation_to_msg(situation),
                                      hands=request.hands, command=list(cmd))
        self.listeners.clear()      # a monitor that subscribed since the last episode gets all of this one
        self._send_start()
        self.state, self.last_seen = WAITING, time.monotonic()
        self.last_start = self.last_seen
        response.message = f'episode {self.episode} started'
        return response

    def on_reset(self, request: ResetScenario.Request, response: ResetScenario.Response) -> ResetScenario.Response:
        """Put the robot at the situation's fault time (no controller needed)."""
        try:
            s = self.situation(request.situation)
            hands = convert.hands_from_msg(request.hands)
        except ValueError as e:
            response.success, response.message = False, str(e)
            return response
        if self.state != IDLE:
            response.success, response.message = False, f'busy: episode {self.episode} is {self.state}'
            return response
        self.side.start(s, hands, (0.0, 1.0) * 2)
        self.mon.reset()
        response.success, response.message = True, f'situation {s.id} at its fault time ({s.faults})'
        t = float(self.side.sim.data.time)
        convert.set_time(response.sim_time, t)
        return response

    # -- lockstep ---------------------------------------------------------------------------------------
    def _send_start(self) -> None:
        """Send the episode start: in-process to a linked wbc node (and DDS if monitored), else over DDS."""
        msg = self.start_msg
        if self.link is None:
            self.pub_start.publish(msg)
        else:
            self.link.send(self.pub_start, (msg,), lambda: msg)

    def _send_step(self, obs: Observation) -> None:
        """Send the observation of a step: the core object in-process when linked, a message over DDS else."""
        t = self.current[0].fault_time + obs.step * self.side.dt
        episode = self.episode
        if self.link is None:
            self.pub_step.publish(convert.observation_to_msg(obs, episode, t))
        else:
            self.link.send(self.pub_step, (episode, obs), lambda: convert.observation_to_msg(obs, episode, t))

    def _on_command_dds(self, msg: ControllerCommand) -> None:
        if self.link is None:       # linked: the peer's commands arrive in-process, this is a monitoring copy
            self.silent.clear()     # a controller answers: it is not dead
            self.on_command(msg)

    def on_command(self, msg: ControllerCommand) -> None:
        """Take a ``controller_command`` message from DDS (separate processes)."""
        if self.state == IDLE or msg.episode != self.episode:
            return
        ready = msg.step == ControllerCommand.STEP_READY
        try:
            outs = None if ready else convert.outputs_from_msg(msg)
        except ValueError as e:
            self.get_logger().error(f'episode {msg.episode}: {e}')
            return          # the watchdog ends the episode if no good command follows
        self.on_output(msg.episode, msg.step, outs)

    def on_output(self, episode: int, step: int, outs: Optional[Sequence[Output]]) -> None:
        """Advance by the controller's answer (``outs``: core Outputs of consecutive periods; None: ready)."""
        if self.state == IDLE or episode != self.episode:
            return
        self.last_seen = time.monotonic()
        if self.state == WAITING:
            if step != ControllerCommand.STEP_READY:
                return
            situation, hands, cmd, max_time = self.current
            obs: Optional[Observation] = self.side.start(situation, hands, cmd, max_time)
            self.state = RUNNING
            self.mon.start_episode(hand_targets(situation.wall, hands, cmd, self.sc.target_offset))
        else:
            if step != self.side.k or not outs:
                if step == ControllerCommand.STEP_READY:
                    return          # a second ready answer (to a repeated episode start)
                self.get_logger().warn(f'ignored a command for step {step} (at step {self.side.k})')
                return
            obs = self.side.advance_many(outs, self.mon.step)
        if obs is None:         # the episode ended (start always gives the first observation)
            self.finish()
            return
        self._send_step(obs)

    def finish(self, status: Optional[str] = None, why: Optional[str] = None) -> None:
        """Publish the result of the current episode and go idle."""
        if status is not None:
            if self.state == WAITING:
                situation, hands, cmd, _ = self.current
                result = invalid_result(situation.id, hands, cmd, why)
                result.status, result.command = status, cmd
                result.fitness = situation.fault_time
            else:
                self.side.abort(status, why or status)
                result = self.side.result()
        else:
            result = self.side.result()
        result.wall_time = time.perf_counter() - self.t0
        self.mon.end_episode()              # the viewer follows this episode: its last frame is the end
        self.state = IDLE
        self.pub_result.publish(convert.result_to_msg(result, self.episode))

    def watchdog(self) -> None:
        """End an episode whose controller stopped answering."""
        if self.state == IDLE:
            return
        if self.state == WAITING and time.monotonic() - self.last_start > 0.5:
            # A controller that (re)joined just now may not have been matched yet when the start went out.
            self._send_start()
            self.last_start = time.monotonic()
        limit = self.get_parameter('ready_timeout' if self.state == WAITING else 'step_timeout').value
        gone = not self.controller_present()
        if gone or time.monotonic() - self.last_seen > limit:
            why = 'the controller left the graph' if gone else \
                f'no answer from the controller for {limit:g} s ({self.state})'
            self.get_logger().warn(f'episode {self.episode}: {why}')
            if self.link is None:
                # Refuse episodes until a controller answers again or a new one appears.
                self.silent = {bytes(i.endpoint_gid)
                               for i in self.get_publishers_info_by_topic(self.cmd_sub.topic_name)}
            self.finish(WORKER_TIMEOUT, why)


def _check_param(name: str, value: Any) -> Optional[str]:
    """Return why ``value`` is not valid for parameter ``name`` (None if it is, or not one of ours)."""
    if name in ('step_timeout', 'ready_timeout'):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value <= 3600:
            return f'{name} must be a number of seconds in (0, 3600], got {value!r}'
    return monitor_param(name, value) or None


def main(args: Optional[List[str]] = None) -> None:
    """Run the simulation node."""
    spinning.run([SimNode], args)


if __name__ == '__main__':
    main()
