"""What the sim node shows of a simulation to whoever subscribes: clock, joint states, the URDF, viewer frames.

``clock`` (rosgraph_msgs/Clock) and ``joint_states`` (sensor_msgs/JointState: names, positions, velocities,
actuator efforts) every ``monitor_every`` control periods (0: never), reliable with a history of 1000 so that a
reader that falls behind loses nothing of an episode; ``robot_description`` (std_msgs/String, transient local:
the URDF, for viewers), once at start-up; with a viewer rate > 0 (Hz of simulated time), the viewer's frames
(:mod:`mtmb_ros.nodes.viewer`) at that rate, at an episode's start and end and at a reset. Messages are built
only while something subscribes (:class:`~mtmb_ros.nodes.listeners.Listeners`).
"""

import os
import sys
from typing import Any, Dict, List, Sequence

import numpy as np
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from mtmb_ros.nodes import convert
from mtmb_ros.nodes.listeners import Listeners
from mtmb_ros.nodes.viewer import Viewer
from mtmb_ros.scenario.lockstep import SimulationSide
from mtmb_ros.viz.markers import next_frame_step

DESCRIPTION_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
# Monitoring outruns real time by several times: a reliable reader that stalls for a moment (a loaded machine, a
# recorder) is re-sent only what the writer still holds, so the writer holds a whole episode (10 s at
# monitor_every 10 is 500 samples). KEEP_LAST never blocks the simulation.
MONITOR_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
NEVER = sys.maxsize         # the step of the next viewer frame when there is none


class SimMonitor:
    """The sim node's monitoring publishers and its viewer's frame schedule, over its :class:`SimulationSide`."""

    def __init__(self, node: Node, side: SimulationSide, joint_names: Sequence[str], monitor_every: int,
                 viewer_rate: float) -> None:
        self.side = side
        self.pub_clock = node.create_publisher(Clock, 'clock', MONITOR_QOS)
        self.pub_joints = node.create_publisher(JointState, 'joint_states', MONITOR_QOS)
        # The URDF for viewers (latched, as robot_state_publisher does), with its package:// mesh URIs.
        self.pub_description = node.create_publisher(String, 'robot_description', DESCRIPTION_QOS)
        self.pub_description.publish(String(data=robot_description()))
        self._joints = JointState(name=list(joint_names))
        self.listeners = Listeners()     # monitoring messages are built only when someone subscribes
        self.every = monitor_every       # read per step: a copy of the parameter
        self.viewer = Viewer(node, self.listeners.count)
        self.view_next, self.view_last = NEVER, -1     # steps of the next and the last viewer frame
        self.targets: Dict[str, np.ndarray] = {}
        self.rate = viewer_rate

    def set_rate(self, rate: float, running: bool) -> None:
        """Take a new viewer rate: in a running episode, frames start now, stop, or follow the new rate."""
        self.rate = rate
        if not running or rate == 0:
            self.view_next = NEVER
        elif self.view_next == NEVER:
            self.begin()
        else:
            self.view_next = next_frame_step(self.view_last, rate, self.side.dt)

    def step(self, force: bool = False) -> None:
        """Publish clock and joint states every monitor_every steps, and viewer frames, to whoever subscribes."""
        if self.side.k >= self.view_next:
            self.frame()
        every = self.every
        if not force and (every <= 0 or self.side.k % every):
            return
        d = self.side.sim.data
        t = float(d.time)
        clock = Clock()
        convert.set_time(clock.clock, t)
        if force or self.listeners.count(self.pub_clock):
            self.pub_clock.publish(clock)
        if force or self.listeners.count(self.pub_joints):
            st = self.side.sim.state()
            js = self._joints
            js.header.stamp = clock.clock
            js.position = np.nan_to_num(st.q, nan=0.0).tolist()
            js.velocity = np.nan_to_num(st.v, nan=0.0).tolist()
            js.effort = self._efforts()
            self.pub_joints.publish(js)

    def reset(self) -> None:
        """Show the robot just put at a situation's fault time (no targets, no episode to follow)."""
        self.step(force=True)
        if self.rate > 0:
            self.targets = {}
            self.begin()
            self.view_next = NEVER

    def start_episode(self, targets: Dict[str, np.ndarray]) -> None:
        """Follow an episode that starts now, towards the hand ``targets``."""
        self.targets = targets
        if self.rate > 0:
            self.begin()

    def end_episode(self) -> None:
        """End the episode: its last frame, if the viewer follows it, is this step."""
        if self.view_next != NEVER:
            if self.view_last != self.side.k:
                self.frame()
            self.view_next = NEVER

    def begin(self) -> None:
        """Build the markers of the simulator's scene as it is now, publish its first frame, schedule the next."""
        self.viewer.begin(self.side.sim.model, self.side.sim.data, self.targets, self.rate)
        self.frame()

    def frame(self) -> None:
        """Publish the viewer frame of the current step (if something subscribes) and schedule the next one."""
        k = self.side.k
        self.viewer.frame(self.side.sim.data)
        self.view_last = k
        self.view_next = next_frame_step(k, self.rate, self.side.dt)

    def _efforts(self) -> List[float]:
        """Actuator forces in description order (0 for amputated joints)."""
        sim = self.side.sim
        e = np.zeros(len(sim.desc.joint_names))
        e[sim.present] = sim.data.actuator_force[sim._act]
        return e.tolist()


def robot_description() -> str:
    """Return the Talos URDF the robot is built from (example-robot-data's talos_reduced.urdf), as it ships."""
    from mtmb_ros.robot.model import talos_data_dir
    with open(os.path.join(talos_data_dir(), 'robots', 'talos_reduced.urdf')) as f:
        return f.read()


def check_param(name: str, value: Any) -> str:
    """Return why ``value`` is not valid for monitoring parameter ``name`` ('' if it is, or not one of them)."""
    if name == 'monitor_every' and (isinstance(value, bool) or not isinstance(value, int) or value < 0):
        return f'monitor_every must be an integer >= 0, got {value!r}'
    if name == 'viewer_rate':
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 <= value <= 1e4:
            return f'viewer_rate must be a rate in Hz of simulated time in [0, 10000] (0: off), got {value!r}'
    return ''
