"""Export experiments as a dataset for learning a reflex policy (the paper's next step): NPZ + JSON schema.

One row per evaluation of every given results folder (the whole log, not only the elites, so that a learner
sees failures too), with the situation's features (pre-fault posture, wall, fault), the command, the reached
contacts, the fitness, the status, the behaviour cell and whether the evaluation is an elite / a solution of the
final archive. :data:`SCHEMA` documents every array; it is written beside the NPZ as ``<name>.schema.json``.
Posture features (the robot's joint positions and base pose at the fault time) need the fault-time snapshot,
which is recomputed from the situation's parameters (a few seconds of simulation per situation; ``posture=False``
skips it and fills NaN).
"""

import json
import os
from typing import Dict, List, Optional, Sequence, Tuple, TYPE_CHECKING, TypedDict

import numpy as np

from mtmb_ros.robot.model import RIGHT_LEG_JOINTS
from mtmb_ros.scenario.result import STATUSES
from . import results as res
from .log_row import LogRow
from .situations import FolderSituation
from .summary import Summary, TaskArchive

if TYPE_CHECKING:
    from mtmb_ros.config import Config

FAULT_CODES = {None: 0, 'passive': 1, 'locked': 2, 'amputated': 3}
HANDS = {'right': 0, 'both': 1}
#: A situation of the rows: (situation seed as the folder's summary says, situation id).
SituationKey = Tuple[Optional[int], int]


class ExperimentMeta(TypedDict):
    """A results folder of the dataset (``meta.experiments[k]``: the rows whose ``experiment`` is k)."""

    folder: str                     # absolute path
    algorithm: str
    seed: int
    situation_seed: Optional[int]   # None: a summary written without it


class DatasetMeta(TypedDict):
    """The dataset's ``meta`` (in the NPZ, and in the schema file): its folders and the codes of its arrays."""

    experiments: List[ExperimentMeta]
    statuses: List[str]             # the codes of ``status``
    fault_joints: List[str]         # the columns of ``fault``
    joint_names: List[str]          # the columns of ``posture_q``
    f_max: float
    posture: bool                   # whether the postures were computed (else NaN)


SCHEMA = {
    'format': 'mtmb_ros dataset 1 (numpy .npz, one row per evaluation)',
    'arrays': {
        'experiment': ['int32', '(N,)', 'index into meta.experiments (results folder of the row)'],
        'evaluation': ['int32', '(N,)', 'n of the row in its evaluations.jsonl (1-based)'],
        'situation': ['int32', '(N,)', 'situation id (same situation_seed: same situation across experiments)'],
        'hands': ['int8', '(N,)', '0: right hand only, 1: both hands'],
        'right_hand_offset': ['float64', '(N, 3)', 'm, pre-fault right hand target from its start pose (x, y, z)'],
        'left_hand_offset': ['float64', '(N, 3)', 'm, pre-fault left hand target from its start pose'],
        'wall': ['float64', '(N, 2)', 'wall distance (m) and angle (rad) in the robot start frame'],
        'fault': ['int8', '(N, 6)', 'per right-leg joint (meta.fault_joints): 0 none, 1 passive, 2 locked, '
                                    '3 amputated'],
        'posture_q': ['float64', '(N, J)', 'rad, joint positions at the fault time (meta.joint_names), '
                                           'NaN if not computed'],
        'posture_base': ['float64', '(N, 7)', 'base x y z qw qx qy qz at the fault time, NaN if not computed'],
        'command': ['float64', '(N, 4)', 'm, target wall X, Z (right hand), then X, Z (left hand); NaN for unused'],
        'reached': ['float64', '(N, 4)', 'm, wall X, Z of the first contact per hand; NaN if it never touched'],
        'fitness': ['float64', '(N,)', 's, time of the first stop event (f_max = meta.f_max: timeout)'],
        'status': ['int8', '(N,)', 'index into meta.statuses'],
        'cell': ['int32', '(N, 4)', 'behaviour cell (20 cm squares); -2147483648 where none'],
        'elite': ['bool', '(N,)', 'the row is the elite of its cell in the final archive'],
        'solution': ['bool', '(N,)', 'elite and fitness == f_max'],
    },
}


def export(folders: Sequence[str], path: str, posture: bool = True, config: Optional['Config'] = None) -> int:
    """Write the dataset of the results ``folders`` to ``path`` (.npz) and its schema; return the row count."""
    rows: List[Tuple[int, LogRow, bool]] = []
    meta_exp: List[ExperimentMeta] = []
    sits: Dict[SituationKey, Optional[FolderSituation]] = {}     # None: not in the folder's situations.json
    for k, folder in enumerate(folders):
        summary: Summary = res.read_json(os.path.join(folder, 'summary.json'))
        archives: List[TaskArchive] = res.read_json(os.path.join(folder, 'archives.json'))
        folder_situations: List[FolderSituation] = res.read_json(os.path.join(folder, 'situations.json'))
        situations = {d['id']: d for d in folder_situations}
        elites = {e['evaluation'] for t in archives for e in t['elites']}
        meta_exp.append({'folder': os.path.abspath(folder), 'algorithm': summary['algorithm'],
                         'seed': summary['seed'], 'situation_seed': summary.get('situation_seed')})
        for r in res.read_rows(os.path.join(folder, res.LOG)):
            rows.append((k, r, r.n in elites))
            sits.setdefault((summary.get('situation_seed'), r.situation), situations.get(r.situation))
    n = len(rows)
    from mtmb_ros.config import load_config
    cfg = config or load_config()
    f_max = cfg.scenario.max_time
    postures = _postures(sits, cfg) if posture else {}
    jn = _joint_names()
    out: Dict[str, np.ndarray] = {
        'experiment': np.zeros(n, np.int32), 'evaluation': np.zeros(n, np.int32),
        'situation': np.zeros(n, np.int32), 'hands': np.zeros(n, np.int8),
        'right_hand_offset': np.full((n, 3), np.nan), 'left_hand_offset': np.full((n, 3), np.nan),
        'wall': np.full((n, 2), np.nan), 'fault': np.zeros((n, 6), np.int8),
        'posture_q': np.full((n, len(jn)), np.nan), 'posture_base': np.full((n, 7), np.nan),
        'command': np.full((n, 4), np.nan), 'reached': np.full((n, 4), np.nan), 'fitness': np.zeros(n),
        'status': np.zeros(n, np.int8), 'cell': np.full((n, 4), np.iinfo(np.int32).min, np.int32),
        'elite': np.zeros(n, bool), 'solution': np.zeros(n, bool),
    }
    for i, (k, r, is_elite) in enumerate(rows):
        seed = meta_exp[k]['situation_seed']
        s = sits[(seed, r.situation)]
        out['experiment'][i], out['evaluation'][i], out['situation'][i] = k, r.n, r.situation
        out['hands'][i] = HANDS[r.hands]
        if s is not None and 'wall' in s:       # a Talos situation (the analytic family has none of these features)
            out['right_hand_offset'][i] = s['right_offset']
            out['left_hand_offset'][i] = s['left_offset']
            out['wall'][i] = (s['wall']['distance'], s['wall']['angle'])
        kinds = {j: kind for j, kind in s['faults']} if s is not None and 'faults' in s else {}
        out['fault'][i] = [FAULT_CODES[kinds.get(j)] for j in RIGHT_LEG_JOINTS]
        if (seed, r.situation) in postures:
            out['posture_q'][i], out['posture_base'][i] = postures[(seed, r.situation)]
        out['command'][i, :len(r.command)] = r.command
        for h, col in (('right', 0), ('left', 2)):
            if h in r.reached:
                out['reached'][i, col:col + 2] = r.reached[h]
        out['fitness'][i] = r.fitness
        out['status'][i] = STATUSES.index(r.status)
        if r.cells is not None:
            out['cell'][i, :len(r.cells)] = r.cells
        out['elite'][i] = is_elite
        out['solution'][i] = is_elite and r.fitness >= f_max - 1e-9
    meta: DatasetMeta = {'experiments': meta_exp, 'statuses': list(STATUSES), 'fault_joints': list(RIGHT_LEG_JOINTS),
                         'joint_names': jn, 'f_max': f_max, 'posture': bool(posture)}
    # numpy's annotation lets ``**out`` fill its ``allow_pickle`` flag too, which mypy cannot rule out.
    np.savez_compressed(path, meta=np.array(json.dumps(meta)), **out)  # type: ignore[arg-type]
    schema = dict(SCHEMA, meta=meta)
    with open(os.path.splitext(path)[0] + '.schema.json', 'w') as f:
        json.dump(schema, f, indent=1)
    return n


def _joint_names() -> List[str]:
    from mtmb_ros.robot.model import load_description
    return list(load_description().joint_names)


def _postures(sits: Dict[SituationKey, Optional[FolderSituation]],
              cfg: 'Config') -> Dict[SituationKey, Tuple[np.ndarray, np.ndarray]]:
    """Joint positions and base pose at the fault time of each situation (recomputed: deterministic)."""
    from mtmb_ros.scenario.episode import Evaluator
    from mtmb_ros.scenario.situation import situation_from_dict
    ev = Evaluator(cfg)
    out: Dict[SituationKey, Tuple[np.ndarray, np.ndarray]] = {}
    for key, d in sits.items():
        if d is None or 'wall' not in d:
            continue
        s = situation_from_dict(d, cfg.scenario)
        why = ev.prepare(s)
        if why is None:
            st = s.snapshot.robot
            out[key] = (np.asarray(st.q, dtype=float), np.asarray(st.base_qpos, dtype=float))
    return out


def load(path: str) -> Tuple[Dict[str, np.ndarray], DatasetMeta]:
    """Load a dataset: (dict of arrays, its meta)."""
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files if k != 'meta'}
        meta: DatasetMeta = json.loads(str(z['meta']))
    return arrays, meta
