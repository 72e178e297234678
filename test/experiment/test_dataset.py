"""The dataset export: one row per evaluation, features and outcomes as the schema says."""

import json
import os

import numpy as np

from mtmb_ros.config import load_config
from mtmb_ros.experiment import dataset
from mtmb_ros.experiment.evaluators import analytic_evaluator, analytic_family
from mtmb_ros.experiment.runner import Experiment, run_serial


def test_export_of_analytic_experiments(tmp_path):
    folders = []
    for seed in (1, 2):
        cfg = load_config(overrides={'experiment': {'family': 'analytic', 'situations': 3, 'budget': 90,
                                                    'seed': seed}})
        folder = str(tmp_path / f's{seed}')
        exp = Experiment(folder, cfg)
        run_serial(exp, analytic_evaluator(analytic_family(cfg)))
        exp.finish(plots=False)
        folders.append(folder)
    path = str(tmp_path / 'data.npz')
    assert dataset.export(folders, path, posture=False, config=cfg) == 180
    arrays, meta = dataset.load(path)
    assert set(arrays) == set(dataset.SCHEMA['arrays'])
    assert all(arrays[k].shape[0] == 180 for k in arrays)
    assert meta['experiments'][1]['seed'] == 2 and meta['fault_joints'][0] == 'leg_right_1_joint'
    # right-hand rows have NaN for the left hand's command; elites match the archives
    right = arrays['hands'] == 0
    assert np.isnan(arrays['command'][right, 2:]).all() and not np.isnan(arrays['command'][:, :2]).any()
    n_elites = sum(len(t['elites']) for f in folders for t in json.load(open(os.path.join(f, 'archives.json'))))
    assert arrays['elite'].sum() == n_elites
    assert (arrays['fitness'][arrays['solution']] == 10.0).all()
    assert (arrays['cell'][arrays['elite'], 0] > np.iinfo(np.int32).min).all()
    schema = json.load(open(tmp_path / 'data.schema.json'))
    assert 'posture_q' in schema['arrays'] and schema['meta']['statuses'][0] == 'timeout'


def test_talos_rows_carry_the_situation_and_its_fault_time_posture(tmp_path):
    from mtmb_ros.experiment.situations import sample_situation
    from mtmb_ros.scenario.episode import Evaluator
    d = sample_situation(3, 0, Evaluator(load_config())).describe()   # the draw of test/scenario's saved situation
    folder = tmp_path / 'talos'
    folder.mkdir()
    (folder / 'situations.json').write_text(json.dumps([d]))
    (folder / 'summary.json').write_text(json.dumps({'algorithm': 'mtmb', 'seed': 1, 'situation_seed': 0}))
    archive = [{'task': 0, 'situation': d['id'], 'hands': 'right', 'elites': [{'evaluation': 1}]}]
    (folder / 'archives.json').write_text(json.dumps(archive))
    row = {'n': 1, 'ask': 0, 'asked': 1, 'task': 0, 'situation': d['id'], 'hands': 'right', 'origin': 'random',
           'parents': [], 'genome': [0.5, 0.5, 0.5, 0.5], 'command': [0.0, 1.0], 'fitness': 10.0,
           'status': 'timeout', 'cells': [0, 4], 'reached': {'right': [0.04, 0.93]}, 'events': [], 'worker': 'w',
           'episode': 1, 'wall_time': 1.0, 'time': 1.7e9, 'insert': 'new'}
    (folder / 'evaluations.jsonl').write_text(json.dumps(row) + '\n')
    path = str(tmp_path / 'talos.npz')
    assert dataset.export([str(folder)], path, posture=True) == 1
    a, meta = dataset.load(path)
    assert np.allclose(a['wall'][0], [d['wall']['distance'], d['wall']['angle']])
    kinds = dict((j, k) for j, k in d['faults'])
    assert list(a['fault'][0]) == [dataset.FAULT_CODES[kinds.get(j)] for j in meta['fault_joints']]
    assert a['solution'][0] and np.allclose(a['reached'][0, :2], [0.04, 0.93])
    assert np.isfinite(a['posture_q'][0]).all() and 0.5 < a['posture_base'][0, 2] < 1.2    # base height (m)
