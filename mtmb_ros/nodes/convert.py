"""The one place where mtmb_interfaces messages become core objects and back."""

import array
from typing import Any, List, Optional, Sequence, TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from mtmb_interfaces.msg import ContactTargets, ControllerCommand, EpisodeResult, Fault, SimStep, Situation
from mtmb_ros.robot import faults as core_faults
from mtmb_ros.scenario.lockstep import Observation, Output
from mtmb_ros.scenario.result import EpisodeResult as CoreResult, Points
from mtmb_ros.scenario.situation import situation_from_dict
from mtmb_ros.sim.simulator import RobotState

if TYPE_CHECKING:
    from mtmb_ros.scenario.situation import ScenarioConfig, Situation as CoreSituation

KIND_TO_CORE = {Fault.PASSIVE: core_faults.PASSIVE, Fault.LOCKED: core_faults.LOCKED,
                Fault.AMPUTATED: core_faults.AMPUTATED}
KIND_TO_MSG = {v: k for k, v in KIND_TO_CORE.items()}
HANDS_TO_CORE = {ContactTargets.HANDS_RIGHT: 'right', ContactTargets.HANDS_BOTH: 'both'}
HANDS_TO_MSG = {v: k for k, v in HANDS_TO_CORE.items()}


def set_time(stamp: Any, t: float) -> Any:
    """Fill a builtin_interfaces/Time from seconds (rounded to the nanosecond, nanosec < 1e9)."""
    ns = int(round(float(t) * 1e9))
    stamp.sec, stamp.nanosec = ns // 1_000_000_000, ns % 1_000_000_000
    return stamp


def hands_from_msg(value: int) -> str:
    """Return 'right' or 'both'; ``ValueError`` on another value."""
    try:
        return HANDS_TO_CORE[int(value)]
    except KeyError:
        raise ValueError(f'hands must be {ContactTargets.HANDS_RIGHT} (right) or '
                         f'{ContactTargets.HANDS_BOTH} (both), got {value}') from None


def situation_from_msg(m: Situation, scenario_cfg: 'ScenarioConfig') -> 'CoreSituation':
    """Return a core Situation (no snapshot yet); ``ValueError`` names what is wrong."""
    faults = []
    for f in m.faults:
        if f.kind not in KIND_TO_CORE:
            raise ValueError(f'fault on {f.joint!r}: unknown kind {f.kind}')
        faults.append([f.joint, KIND_TO_CORE[f.kind]])
    p = m.right_hand_offset
    q = m.left_hand_offset
    return situation_from_dict({
        'id': m.id, 'seed': m.seed, 'right_offset': [p.x, p.y, p.z], 'left_offset': [q.x, q.y, q.z],
        'wall': {'distance': m.wall.distance, 'angle': m.wall.angle}, 'faults': faults,
        'fault_time': m.fault_time if m.fault_time > 0 else scenario_cfg.fault_time}, scenario_cfg)


def situation_to_msg(s: 'CoreSituation') -> Situation:
    """Return the Situation message of a core situation."""
    m = Situation(id=int(s.id), seed=int(s.seed), fault_time=float(s.fault_time))
    m.right_hand_offset.x, m.right_hand_offset.y, m.right_hand_offset.z = (float(v) for v in s.right_offset)
    m.left_hand_offset.x, m.left_hand_offset.y, m.left_hand_offset.z = (float(v) for v in s.left_offset)
    m.wall.distance, m.wall.angle = float(s.wall.distance), float(s.wall.angle)
    c = s.wall.center
    m.wall.pose.position.x, m.wall.pose.position.y, m.wall.pose.position.z = (float(v) for v in c)
    qw, qx, qy, qz = s.wall.quat_wxyz
    o = m.wall.pose.orientation
    o.w, o.x, o.y, o.z = float(qw), float(qx), float(qy), float(qz)
    m.faults = [Fault(joint=f.joint, kind=KIND_TO_MSG[f.kind]) for f in s.faults.faults]
    return m


def analytic_situation_msg(i: int, seed: int) -> Situation:
    """Return the Situation message of situation ``i`` of the analytic family drawn from ``seed``."""
    return Situation(id=int(i), seed=int(seed))


def result_to_msg(r: 'CoreResult', episode: int) -> EpisodeResult:
    """Return the EpisodeResult message of a core result."""
    m = EpisodeResult(episode=int(episode), situation_id=int(r.situation_id), hands=HANDS_TO_MSG.get(r.hands, 0),
                      command=[float(c) for c in r.command], fitness=float(r.fitness), status=r.status,
                      cells=[int(c) for c in (r.cells or ())], events=list(r.events), wall_time=float(r.wall_time))
    for hand, field in (('right', 'right_contact'), ('left', 'left_contact')):
        if hand in r.reached:
            setattr(m, f'{hand}_reached', True)
            pt = getattr(m, field)
            pt.x, pt.z = (float(v) for v in r.reached[hand])
    return m


def result_from_msg(m: EpisodeResult) -> 'CoreResult':
    """Return the core result of an EpisodeResult message (what ``Experiment.record`` takes).

    A hand code other than right / both (a worker of another version) gives ``hands`` '': the experiment
    records the hands of its own task.
    """
    reached: Points = {}
    if m.right_reached:
        reached['right'] = (float(m.right_contact.x), float(m.right_contact.z))
    if m.left_reached:
        reached['left'] = (float(m.left_contact.x), float(m.left_contact.z))
    return CoreResult(int(m.situation_id), HANDS_TO_CORE.get(int(m.hands), ''), tuple(float(c) for c in m.command),
                      float(m.fitness), str(m.status), reached,
                      tuple(int(c) for c in m.cells) if len(m.cells) else None, list(m.events), float(m.wall_time),
                      episode=int(m.episode))


def _f64(values: ArrayLike) -> 'array.array[float]':
    """Return float64 values as the array.array a float64[] field stores (one bytes copy, same bits)."""
    return array.array('d', np.ascontiguousarray(values, dtype=np.float64).tobytes())


def observation_to_msg(obs: Observation, episode: int, t: float) -> SimStep:
    """Return the SimStep message of an observation at simulated time ``t``."""
    m = SimStep(episode=int(episode), step=int(obs.step), touch_right=bool(obs.touch_right),
                touch_left=bool(obs.touch_left))
    set_time(m.stamp, t)
    if obs.state is not None:
        st = obs.state
        m.base_qpos, m.base_qvel, m.q, m.v = _f64(st.base_qpos), _f64(st.base_qvel), _f64(st.q), _f64(st.v)
    return m


def observation_from_msg(m: SimStep) -> Observation:
    """Return the core Observation of a SimStep message."""
    st: Optional[RobotState] = None
    if len(m.q):
        st = RobotState(m.stamp.sec + m.stamp.nanosec * 1e-9, np.asarray(m.base_qpos), np.asarray(m.base_qvel),
                        np.asarray(m.q), np.asarray(m.v))
    return Observation(int(m.step), bool(m.touch_right), bool(m.touch_left), st)


def outputs_to_msg(outs: Sequence[Output], episode: int) -> ControllerCommand:
    """Return the ControllerCommand message of consecutive controller outputs (see ControllerSide.compute_ahead)."""
    n = len(outs)
    last = outs[-1]
    width = len(next((o.command for o in outs if o.command is not None), ()))
    cmd = np.zeros((n, width))
    for i, o in enumerate(outs):
        if o.command is not None:
            cmd[i] = o.command
    return ControllerCommand(episode=int(episode), step=int(outs[0].step), periods=n, ok=bool(last.ok),
                             command=_f64(cmd.ravel()), head_height=_f64([o.head_height for o in outs]),
                             base_height=_f64([o.base_height for o in outs]),
                             relaxed_steps=array.array('I', [int(o.relaxed_steps) for o in outs]))


def outputs_from_msg(m: ControllerCommand) -> List[Output]:
    """Return the core Outputs of a ControllerCommand message (an empty list for the ready answer)."""
    n = int(m.periods)
    if n == 0:
        return []
    if len(m.head_height) != n or len(m.base_height) != n or len(m.relaxed_steps) != n or len(m.command) % n:
        raise ValueError(f'malformed controller command: {n} periods, {len(m.command)} command values, '
                         f'{len(m.head_height)} / {len(m.base_height)} / {len(m.relaxed_steps)} per-period values')
    cmd = np.asarray(m.command).reshape(n, -1)
    heads, bases, relaxed = np.asarray(m.head_height), np.asarray(m.base_height), np.asarray(m.relaxed_steps)
    return [Output(int(m.step) + i, bool(m.ok) or i < n - 1, cmd[i] if (m.ok or i < n - 1) else None,
                   float(heads[i]), float(bases[i]), int(relaxed[i])) for i in range(n)]
