"""One Talos description for both sides: the MuJoCo simulation and the Pinocchio controller model.

Both are built from ``talos_reduced.urdf`` of ``example-robot-data`` (32 actuated joints: torso 2, head 2,
arms 2 x 7, grippers 2, legs 2 x 6). The reduced model is the one D-Reflex and inria_wbc control Talos with;
``talos_full_v2`` adds 14 finger joints that no task here uses and that would only slow both sides down.

Frame conventions, which differ between the two libraries and are converted here only:
- MuJoCo's free-joint quaternion is (w, x, y, z), Pinocchio's is (x, y, z, w);
- MuJoCo's free-joint linear velocity is in the world frame, Pinocchio's in the base (local) frame;
- joints are matched by name, never by index (the two libraries order them differently).
"""

from dataclasses import dataclass
from functools import lru_cache
import importlib.metadata
import os
from typing import Any, Dict, List, Sequence, Tuple
import xml.etree.ElementTree as ET

import numpy as np

ROOT_BODY = 'base_link'
FOOT_BODIES = ('leg_left_6_link', 'leg_right_6_link')
HAND_FRAMES = {'right': 'gripper_right_base_link', 'left': 'gripper_left_base_link'}
HEAD_BODY = 'head_2_link'
TORSO_BODY = 'torso_2_link'
RIGHT_LEG_JOINTS = tuple(f'leg_right_{i}_joint' for i in range(1, 7))


def talos_data_dir() -> str:
    """Return the ``talos_data`` folder that ``example-robot-data`` installs (URDF, SRDF, meshes)."""
    # The wheel ships data only (no Python module), under its cmeel prefix.
    dist = importlib.metadata.distribution('example-robot-data')
    base = str(dist.locate_file('cmeel.prefix/share/example-robot-data/robots/talos_data'))
    if not os.path.isdir(base):
        raise FileNotFoundError(f'talos_data not found at {base}: is example-robot-data installed?')
    return base


@dataclass(frozen=True)
class RobotDescription:
    """What both sides need to know about Talos, read once from the URDF and SRDF."""

    urdf_xml: str                       # URDF with absolute mesh paths and box feet
    joint_names: Tuple[str, ...]        # actuated joints, URDF order (the order used everywhere here)
    lower: np.ndarray
    upper: np.ndarray
    effort: np.ndarray
    velocity: np.ndarray
    armature: np.ndarray                # rotor inertia x gear ratio^2 (SRDF rotor_params)
    half_sitting: np.ndarray            # joint angles, same order as joint_names
    base_height: float                  # half-sitting base height (SRDF)
    disabled_pairs: Tuple[Tuple[str, str], ...]   # SRDF disable_collisions (link, link) pairs
    mesh_assets: Dict[str, bytes]       # unique asset name -> mesh file bytes (MuJoCo side)
    foot_size: Tuple[float, ...]        # (length, width, thickness) of the box feet
    sole_offset: float                  # sole plane below the ankle frame (m, > 0)

    @property
    def n_joints(self) -> int:
        """Return the number of actuated joints."""
        return len(self.joint_names)


#: The parsed URDF / SRDF trees are read as untyped data: their attributes are those of the files shipped with
#: example-robot-data (ElementTree types every attribute as optional).
Xml = Any


def _parse_srdf(path: str) -> Tuple[Tuple[Tuple[str, str], ...], Dict[str, List[float]], Dict[str, float]]:
    root: Xml = ET.parse(path).getroot()
    pairs = tuple((e.get('link1'), e.get('link2')) for e in root.iter('disable_collisions'))
    hs: Dict[str, List[float]] = {}
    for gs in root.iter('group_state'):
        if gs.get('name') == 'half_sitting':
            for j in gs.iter('joint'):
                hs[j.get('name')] = [float(x) for x in j.get('value').split()]
    rotor: Dict[str, float] = {}
    for rp in root.iter('rotor_params'):
        for j in rp.iter('joint'):
            rotor[j.get('name')] = float(j.get('mass')) * float(j.get('gear_ratio')) ** 2
    return pairs, hs, rotor


def _rewrite_urdf(root: Xml, mesh_dir: str, foot_size: Sequence[float],
                  sole_offset: float) -> Dict[str, bytes]:
    """Absolute, unique mesh names (MuJoCo strips folders), no visuals, box feet instead of foot meshes."""
    assets: Dict[str, bytes] = {}
    for link in root.iter('link'):
        for vis in list(link.findall('visual')):
            link.remove(vis)
        name = link.get('name')
        if name in FOOT_BODIES:
            for col in list(link.findall('collision')):
                link.remove(col)
            col = ET.SubElement(link, 'collision')
            length, width, thick = foot_size
            ET.SubElement(col, 'origin', xyz=f'0 0 {-sole_offset + thick / 2}', rpy='0 0 0')
            geom = ET.SubElement(col, 'geometry')
            ET.SubElement(geom, 'box', size=f'{length} {width} {thick}')
            continue
        for mesh in link.iter('mesh'):
            fn = mesh.get('filename')
            rel = fn.split('talos_data/meshes/', 1)[1]
            unique = rel.replace('/', '__')
            path = os.path.join(mesh_dir, rel)
            if unique not in assets:
                with open(path, 'rb') as f:
                    assets[unique] = f.read()
            mesh.set('filename', unique)
    # Drop gazebo / transmission elements: MuJoCo ignores them but they cost parsing time.
    for tag in ('gazebo', 'transmission'):
        for e in list(root.findall(tag)):
            root.remove(e)
    return assets


@lru_cache(maxsize=1)
def load_description(foot_size: Tuple[float, float, float] = (0.21, 0.13, 0.02),
                     sole_offset: float = 0.107) -> RobotDescription:
    """Read Talos from example-robot-data (cached: it is the same for the whole process)."""
    base = talos_data_dir()
    root: Xml = ET.parse(os.path.join(base, 'robots', 'talos_reduced.urdf')).getroot()
    pairs, hs, rotor = _parse_srdf(os.path.join(base, 'srdf', 'talos.srdf'))
    names: List[str] = []
    lo: List[float] = []
    hi: List[float] = []
    eff: List[float] = []
    vel: List[float] = []
    for j in root.iter('joint'):
        if j.get('type') not in ('revolute', 'continuous', 'prismatic'):
            continue
        if j.find('mimic') is not None:
            continue
        lim = j.find('limit')
        names.append(j.get('name'))
        lo.append(float(lim.get('lower')))
        hi.append(float(lim.get('upper')))
        eff.append(float(lim.get('effort')))
        vel.append(float(lim.get('velocity')))
    assets = _rewrite_urdf(root, os.path.join(base, 'meshes'), foot_size, sole_offset)
    half = np.array([hs[n][0] if n in hs else 0.0 for n in names])
    arm = np.array([rotor.get(n, 0.1) for n in names])
    return RobotDescription(
        urdf_xml=ET.tostring(root, encoding='unicode'), joint_names=tuple(names),
        lower=np.array(lo), upper=np.array(hi), effort=np.array(eff), velocity=np.array(vel),
        armature=arm, half_sitting=half, base_height=hs['root_joint'][2], disabled_pairs=pairs,
        mesh_assets=assets, foot_size=tuple(foot_size), sole_offset=sole_offset)


def build_mj_spec(desc: RobotDescription, actuation: str = 'position', kp: float = 5000.0, kv: float = 60.0,
                  joint_damping: float = 0.0) -> Any:
    """Talos as a MuJoCo ``MjSpec``: free-floating base, armature, joint limits, SRDF excludes, one actuator a joint.

    ``actuation`` is ``'position'`` (position servos with gains kp / kv, the paper's set-up) or ``'torque'``
    (motors, for closed-loop torque control). Actuator i drives ``desc.joint_names[i]``; forces are clamped to
    the URDF effort limits in both modes.
    """
    import mujoco
    root = ET.fromstring(desc.urdf_xml)
    mj = ET.SubElement(root, 'mujoco')
    # strippath false + unique asset names: MuJoCo would otherwise merge torso/ and gripper/ base_link meshes.
    ET.SubElement(mj, 'compiler', strippath='false', discardvisual='true', fusestatic='false',
                  balanceinertia='true')
    spec = mujoco.MjSpec.from_string(ET.tostring(root, encoding='unicode'), assets=desc.mesh_assets)
    spec.body(ROOT_BODY).add_freejoint(name='root_joint')
    for i, name in enumerate(desc.joint_names):
        j = spec.joint(name)
        j.armature = float(desc.armature[i])
        j.damping = np.full_like(np.asarray(j.damping, dtype=float), joint_damping) \
            if np.ndim(j.damping) else joint_damping
        j.limited = mujoco.mjtLimited.mjLIMITED_TRUE
        j.range = [desc.lower[i], desc.upper[i]]
        act = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        if actuation == 'position':
            act.set_to_position(kp=kp, kv=kv)
        elif actuation == 'torque':
            act.set_to_motor()
        else:
            raise ValueError(f"actuation must be 'position' or 'torque', not {actuation!r}")
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = [-desc.effort[i], desc.effort[i]]
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
    bodies = {b.name for b in spec.bodies}
    for a, b in desc.disabled_pairs:
        if a in bodies and b in bodies:
            spec.add_exclude(bodyname1=a, bodyname2=b)
    return spec


def build_pin_model(desc: RobotDescription) -> Any:
    """Build the controller's model: the *undamaged* Talos, free-flyer root, from the same URDF."""
    import pinocchio as pin
    model = pin.buildModelFromXML(desc.urdf_xml, pin.JointModelFreeFlyer())
    for i, name in enumerate(desc.joint_names):
        jid = model.getJointId(name)
        model.armature[model.joints[jid].idx_v] = desc.armature[i]
    return model


# D-Reflex's start posture (``inria_start`` of its configurations.srdf, a TSID-converged stance): knees less bent
# than half-sitting, torso pitched forward, elbows bent with the hands in front of the body. Base pose
# (x, y, z, qx, qy, qz, qw) and joint angles; the fingers (not in the reduced model) are left out.
INRIA_START_BASE = (-0.0374385, 0.0, 1.051606, 2.2858e-06, -0.0328617, 6.66461e-05, 0.99946)
INRIA_START: Dict[str, float] = {
    'leg_left_1_joint': -0.000138691, 'leg_left_2_joint': 7.6436e-05, 'leg_left_3_joint': -0.233079,
    'leg_left_4_joint': 0.611222, 'leg_left_5_joint': -0.312407, 'leg_left_6_joint': -8.55702e-05,
    'leg_right_1_joint': -0.000138691, 'leg_right_2_joint': 7.64337e-05, 'leg_right_3_joint': -0.233048,
    'leg_right_4_joint': 0.611226, 'leg_right_5_joint': -0.312443, 'leg_right_6_joint': -8.55679e-05,
    'torso_1_joint': -0.000162128, 'torso_2_joint': 0.0973496, 'arm_left_1_joint': 0.218615,
    'arm_left_2_joint': 0.566335, 'arm_left_3_joint': -0.582134, 'arm_left_4_joint': -1.4169,
    'arm_left_5_joint': 0.315339, 'arm_left_6_joint': 0.0615923, 'arm_left_7_joint': -0.146577,
    'gripper_left_joint': 0.0, 'arm_right_1_joint': -0.218505, 'arm_right_2_joint': -0.566321,
    'arm_right_3_joint': 0.582227, 'arm_right_4_joint': -1.41689, 'arm_right_5_joint': -0.315343,
    'arm_right_6_joint': -0.0617214, 'arm_right_7_joint': -0.146588, 'gripper_right_joint': 0.0,
    'head_1_joint': -0.0041334, 'head_2_joint': 1.98607e-05}
START_POSTURES = ('half_sitting', 'inria_start')


def start_pin(model: Any, desc: RobotDescription, name: str = 'half_sitting') -> np.ndarray:
    """Pinocchio configuration of a start posture (``half_sitting`` or ``inria_start``), soles on the floor."""
    import pinocchio as pin
    if name == 'half_sitting':
        return half_sitting_pin(model, desc)
    if name != 'inria_start':
        raise ValueError(f'unknown start posture {name!r}; known: {START_POSTURES}')
    q = pin.neutral(model)
    q[:7] = INRIA_START_BASE
    q[3:7] /= np.linalg.norm(q[3:7])
    for joint, v in INRIA_START.items():
        q[model.joints[model.getJointId(joint)].idx_q] = v
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    q[2] -= np.mean([data.oMf[model.getFrameId(f)].translation[2] for f in ('left_sole_link', 'right_sole_link')])
    return q


def half_sitting_pin(model: Any, desc: RobotDescription) -> np.ndarray:
    """Pinocchio configuration (nq = 7 + n) of the SRDF half-sitting pose."""
    import pinocchio as pin
    q = pin.neutral(model)
    q[2] = desc.base_height
    for i, name in enumerate(desc.joint_names):
        q[model.joints[model.getJointId(name)].idx_q] = desc.half_sitting[i]
    return q
