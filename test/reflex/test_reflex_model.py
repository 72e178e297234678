"""The reflex core: features, grids, training rows, the model chosen by validation, the policy, the model file."""

import json

import numpy as np
import pytest

from mtmb_ros.reflex import candidates as cand
from mtmb_ros.reflex import data, features as feat, model, training
from mtmb_ros.reflex.grid_validation import best as grid_best, best_rule, GridValidation, hand_rule_scores
from mtmb_ros.reflex.grid_validation import policy_score
from mtmb_ros.reflex.model import load_model, ModelFileError
from mtmb_ros.studies.reflex import evaluation


@pytest.fixture(scope='module')
def analytic_runs(tmp_path_factory):
    """Two MTMB-MAP-Elites runs of 4 analytic situations each (seeds 5 and 6), 40 evaluations per task."""
    root = tmp_path_factory.mktemp('reflex-train')
    fam = evaluation.Family('analytic')
    folders = []
    for seed in (5, 6):
        r = evaluation.train_chunk((fam, str(root / f's{seed}'), seed, 4, 40 * 2 * 4, str(root / '.situations')))
        assert r['episodes'] == 320 and r['new_episodes'] == 320
        folders.append(r['folder'])
    return fam, folders


def training_set(fam, folders):
    sets = []
    for f in folders:
        seed, names, feats = evaluation.read_features(f)
        rows = data.from_log_rows(evaluation_rows(f), lambda k, feats=feats: feats.get(k[1]), seed, names, fam.f_max,
                                  'analytic')
        sets.append(rows)
    return data.merge(sets)


def evaluation_rows(folder):
    from mtmb_ros.experiment import results as res
    return res.read_log(f'{folder}/{res.LOG}')


def test_grids_and_what_saves():
    g = cand.right_grid((-0.75, 0.75), (0.25, 1.75), 3)
    assert g.shape == (9, 2) and tuple(g[0]) == (-0.75, 0.25) and tuple(g[-1]) == (0.75, 1.75)
    assert cand.both_grid((-0.75, 0.75), (0.25, 1.75), 2).shape == (16, 4)
    assert cand.saves(10.0, (1, 2), 10.0) and not cand.saves(10.0, None, 10.0) and not cand.saves(9.0, (1, 2), 10.0)


def test_training_rows_from_folders_and_features_files_agree(analytic_runs):
    fam, folders = analytic_runs
    ts = training_set(fam, folders)
    assert len(ts) == 640 and len(ts.groups) == 8 and ts.groups[0] == (5, 0) and ts.groups[-1] == (6, 3)
    assert ts.features.shape == (640, len(feat.ANALYTIC_NAMES)) and 0 < ts.saved.sum() < 640
    assert np.isnan(ts.command[ts.hands == 0, 2:]).all() and not np.isnan(ts.command[ts.hands == 1]).any()
    again = data.from_folders(folders)
    assert again.groups == ts.groups and (again.saved == ts.saved).all() and np.allclose(again.features, ts.features)
    assert again.episodes == ts.episodes and ts.episode_count() == 640       # every evaluation, none reused
    sub = ts.subset([0, 1])
    assert sub.situations() == [0, 1] and len(sub) == (ts.group < 2).sum() > 0
    with pytest.raises(ValueError, match='different features'):
        data.merge([ts, data.TrainingSet(['other'], np.zeros((0, 1)), np.zeros(0, np.int8), np.zeros((0, 4)),
                                         np.zeros(0, bool), np.zeros(0, int))])


def test_train_select_save_and_load(analytic_runs, tmp_path):
    fam, folders = analytic_runs
    ts = training_set(fam, folders)
    sc = fam.cfg.scenario
    grids = {'right': cand.grid('right', sc, 5), 'both': cand.grid('both', sc, 3)}
    m = training.train(ts, grids, folds=3)
    for h in ('right', 'both'):
        meta = m.meta['hands'][h]
        assert meta['estimator'] in model.ESTIMATORS + ('constant',) and meta['grid_candidates'] == len(grids[h])
        assert meta['candidates'] == len(m.candidates[h]) >= len(grids[h])
        if meta['estimator'] != 'constant':
            # Every estimator on every view the analytic features allow; the best top-1, then log loss, wins.
            assert set(meta['validation']) == {f'{v}/{e}' for v in ('situation', 'command') for e in model.ESTIMATORS}
            assert f"{meta['view']}/{meta['estimator']}" == training.best(meta['validation'])
            assert m.views[h] == meta['view']
    x = ts.features[0]
    sel = m.select(x)
    assert len(sel.right.command) == 2 and len(sel.both.command) == 4
    assert 0.0 <= sel.right.probability <= 1.0 and 0.0 <= sel.both.probability <= 1.0
    assert m.hand_rule == 'probability' and 'hand_rule' not in m.meta        # no validation grids: the more probable
    assert sel.best.probability == max(sel.right.probability, sel.both.probability)
    p = m.probabilities(x, 'right', m.candidates['right'])
    assert sel.right.probability == pytest.approx(p.max())
    path = str(tmp_path / 'reflex.joblib')
    m.save(path)
    meta = json.load(open(path + '.json'))
    assert meta['feature_names'] == list(feat.ANALYTIC_NAMES) and meta['meta']['situations'] == 8
    m2 = load_model(path)
    assert m2.select(x) == sel and m2.feature_names == m.feature_names and m2.views == m.views
    # Forced choices: no validation for what is forced.
    forced = training.train(ts, grids, estimator='logistic', view='command', folds=3)
    assert forced.views == {'right': 'command', 'both': 'command'}
    assert all(forced.meta['hands'][h]['validation'] == {} for h in ('right', 'both'))
    with pytest.raises(ValueError, match="view 'reach' is not available"):
        training.train(ts, grids, view='reach')
    # A forced hand rule: the policy offers that hand set's contact whatever the probabilities; the file keeps it.
    right = training.train(ts, grids, estimator='logistic', view='command', folds=3, hand_rule='right')
    assert right.hand_rule == 'right' and right.meta['hand_rule'] == {'chosen': 'right', 'validation': 'forced'}
    assert all(right.select(x).best == right.select(x).right for x in ts.features[:5])
    right.save(str(tmp_path / 'right.joblib'))
    assert load_model(str(tmp_path / 'right.joblib')).hand_rule == 'right'
    with pytest.raises(ValueError, match="hand rule 'left' is not one of"):
        training.train(ts, grids, hand_rule='left')
    with pytest.raises(ValueError, match='expects 6 features'):
        m.select(x[:3])


def test_an_ensemble_with_smoothing_ranks_by_the_robust_score_and_keeps_it_in_its_file(analytic_runs, tmp_path):
    from mtmb_ros.reflex import estimators, robust
    fam, folders = analytic_runs
    ts = training_set(fam, folders)
    sc = fam.cfg.scenario
    grids = {'right': cand.grid('right', sc, 5), 'both': cand.grid('both', sc, 3)}
    smooth = {'right': 0.1, 'both': 0.2}
    m = training.train(ts, grids, estimator='hgb', view='command', ensemble=3, smoothing=smooth, solutions=False)
    assert all(isinstance(m.estimators[h], estimators.Ensemble) for h in data.HANDS if ts.saved[ts.rows(h)].any())
    assert m.smoothing == smooth and m.meta['ensemble'] == 3 and m.meta['smoothing'] == smooth
    assert all(len(m.candidates[h]) == len(grids[h]) for h in data.HANDS)        # the grid alone
    x = ts.features[0]
    box = m.candidates['right']
    expect = robust.scores(lambda c: m.probabilities(x, 'right', c), box, 0.1, box.min(axis=0), box.max(axis=0))
    assert np.allclose(m.scores(x, 'right', box), expect)
    sel = m.select(x)
    assert sel.right.command == tuple(box[int(np.argmax(expect))]) and sel.right.probability == pytest.approx(
        expect.max())
    path = str(tmp_path / 'robust.joblib')
    m.save(path)
    again = load_model(path)
    assert again.smoothing == smooth and again.select(x) == sel
    assert json.load(open(path + '.json'))['smoothing'] == smooth
    with pytest.raises(ValueError, match='ensemble must be >= 1 and smoothing metres >= 0'):
        training.train(ts, grids, estimator='hgb', view='command', smoothing={'right': -1.0})


def test_dense_grid_situations_are_a_row_per_grid_contact():
    x, z = (-0.75, 0.75), (0.25, 1.75)
    grids = {'right': cand.right_grid(x, z, 2), 'both': cand.both_grid(x, z, 2)}
    recs = [{'seed': 9, 'situation': i, 'features': [float(i), 1.0], 'right': [True, False, False, i == 1],
             'both': [k == 3 for k in range(16)]} for i in (1, 0)]
    ts = data.from_grid_records(recs, grids, ['a', 'b'], 'analytic')
    assert len(ts) == 2 * (4 + 16) and ts.groups == [(9, 0), (9, 1)] and ts.family == 'analytic'
    right = ts.rows('right')
    assert ts.saved[right].sum() == 3 and np.allclose(ts.command[right[:4], :2], grids['right'])
    assert np.isnan(ts.command[right, 2:]).all() and ts.saved[ts.rows('both')].sum() == 2
    assert (ts.features[ts.group == 1, 0] == 1.0).all() and data.most_frequent(ts, 'right')[1] == 2
    merged = data.merge([ts, data.from_grid_records(recs[:1], grids, ['a', 'b'], 'analytic')])
    assert len(merged.groups) == 2          # the same situation twice is one group
    with pytest.raises(ValueError, match='has 3 right outcomes for a grid of 4'):
        data.from_grid_records([dict(recs[0], right=[True] * 3)], grids, ['a', 'b'])


def test_grid_validation_chooses_what_saves_most_on_its_grids(analytic_runs, tmp_path):
    # Validation situations of another seed, simulated on the grids: every view x estimator is fitted on all
    # training rows and scored by its policy's saves there; the best is kept as fitted, and the policy picks
    # among the grids alone (what was validated).
    fam, folders = analytic_runs
    ts = training_set(fam, folders)
    sc = fam.cfg.scenario
    grids = {'right': cand.grid('right', sc, 5), 'both': cand.grid('both', sc, 3)}
    recs = [evaluation.test_grid((fam, 77, i, 5, 3, str(tmp_path / f'v{i}.json'))) for i in range(4)]
    gv = GridValidation.from_records(recs, grids)
    m = training.train(ts, grids, grid_validation=gv, estimator='hgb')
    assert m.meta['grid_validation'] == {'situations': 4, 'episodes': 4 * (25 + 81)}
    for h in ('right', 'both'):
        meta = m.meta['hands'][h]
        assert meta['selected_by'] == 'grid validation'
        assert set(meta['validation']) == {'situation/hgb', 'command/hgb'}
        assert f"{meta['view']}/hgb" == grid_best(meta['validation'])
        assert meta['candidates'] == meta['grid_candidates'] == len(grids[h])
        # The score is the policy's: recompute it with the kept estimator on the validation situations.
        p = np.array([m.probabilities(r['features'], h, grids[h]) for r in recs])
        assert policy_score(p, gv.saved[h]) == meta['validation'][f"{meta['view']}/hgb"]
    # The hand rule too is what saves most there, with the kept classifiers; the policy and its file follow it.
    p = {h: np.array([m.probabilities(r['features'], h, grids[h]) for r in recs]) for h in ('right', 'both')}
    assert m.meta['hand_rule']['validation'] == hand_rule_scores(p, gv.saved)
    assert m.hand_rule == m.meta['hand_rule']['chosen'] == best_rule(m.meta['hand_rule']['validation'])
    assert m.select(recs[0]['features']).rule == m.hand_rule
    m.save(str(tmp_path / 'm.joblib'))
    assert load_model(str(tmp_path / 'm.joblib')).hand_rule == m.hand_rule
    forced = training.train(ts, grids, grid_validation=gv, estimator='logistic', view='command')
    right = forced.meta['hands']['right']
    assert right['selected_by'] == 'forced' and right['validation'] == {}
    with pytest.raises(ValueError, match='grid validation has 3 features, the training set 6'):
        training.train(ts, grids, grid_validation=GridValidation(gv.features[:, :3], grids, gv.saved))


def test_top1_is_the_share_of_savable_groups_whose_best_scored_row_saves():
    y = np.array([1, 0, 0, 1, 0, 0, 0])
    p = np.array([0.9, 0.2, 0.8, 0.1, 0.5, 0.3, 0.1])
    g = np.array([0, 0, 1, 1, 2, 2, 2])
    assert training.top1(y, p, g) == 0.5            # group 0 hit, group 1 missed, group 2 has no saved row
    assert training.top1(np.zeros(3), p[:3], g[:3]) is None
    scores = {'a/x': {'top1': 0.5, 'log_loss': 0.3}, 'b/x': {'top1': 0.6, 'log_loss': 0.9},
              'c/x': {'top1': 0.6, 'log_loss': 0.4}}
    assert training.best(scores) == 'c/x'


def test_a_hand_set_of_one_class_gets_its_prior():
    names = ['a', 'b']
    ts = data.TrainingSet(names, np.random.default_rng(0).random((6, 2)), np.array([0, 0, 0, 1, 1, 1], np.int8),
                          np.zeros((6, 4)), np.array([False, False, False, True, False, True]),
                          np.array([0, 1, 2, 0, 1, 2]), [(0, 0), (0, 1), (0, 2)], 'analytic')
    m = training.train(ts, {'right': np.zeros((1, 2)), 'both': np.zeros((1, 4))}, folds=3)
    assert m.meta['hands']['right']['estimator'] == 'constant' and m.select([0.5, 0.5]).right.probability == 0.0
    assert m.meta['hands']['both']['situations_saved'] == 2


def test_most_frequent_contact_counts_situations_not_rows():
    cmd = np.array([[0.05, 1.05, 0, 0], [0.1, 1.1, 0, 0], [0.12, 1.12, 0, 0], [0.5, 0.5, 0, 0], [0.55, 0.5, 0, 0],
                    [0.5, 0.55, 0, 0]])
    # situation 0 saved three times in bin (0, 5), situations 1 and 2 once each in bin (2, 2)
    ts = data.TrainingSet(['a'], np.zeros((6, 1)), np.zeros(6, np.int8), cmd, np.ones(6, bool),
                          np.array([0, 0, 0, 1, 2, 2]), [(0, 0), (0, 1), (0, 2)])
    contact, n = data.most_frequent(ts, 'right', 0.2)
    assert n == 2 and np.allclose(contact, [0.5166667, 0.5166667])
    assert data.most_frequent(ts, 'both') is None


def test_feature_checks_name_the_problem():
    names = feat.talos_names(['j1', 'j2'])
    assert names[:2] == ['q:j1', 'q:j2'] and names[-2:] == ['wall_distance', 'wall_angle'] and len(names) == 11
    x = feat.from_request(names, [0.1, 0.2], [0, 0, 1, 1, 0, 0, 0], 0.6, 0.1)
    assert x.shape == (11,) and x[-2] == 0.6
    bad = [
        (([0.1], [0, 0, 1, 1, 0, 0, 0], 0.6, 0.1), 'expects 11 features'),
        (([0.1, 0.2], [0, 0, 1], 0.6, 0.1), 'base pose has 7 values'),
        (([0.1, 0.2], [0, 0, 1, 1, 0, 0, 0], float('nan'), 0.1), 'NaN or infinite values (wall_distance)'),
        (([], [], 0.0, 0.0), 'empty situation'),
        (([], [], 0.0, 0.0, [1.0] * 11, ['x'] * 11), 'feature names differ'),
        (([], [], 0.0, 0.0, [1.0] * 10), 'expects 11 features'),
        (([], [], 0.0, 0.0, [], ['a']), 'feature_names given without features'),
        (([0.1, 0.2], [0, 0, 1, 0, 0, 0, 0], 0.6, 0.1), 'base orientation (qw qx qy qz) is zero'),
        (([0.1, 0.2], [0, 0, 1, 1, 0, 0, 0], 0.01, 0.1), 'wall_distance 0.01 m: not a wall the robot can face'),
        (([], [], 0.0, 0.0, [0.1, 0.2, 0, 0, 1, 1, 0, 0, 0, 0.02, 0.0]), 'not a wall the robot can face'),
    ]
    for args, message in bad:
        with pytest.raises(ValueError, match=message.replace('(', r'\(').replace(')', r'\)')):
            feat.from_request(names, *args)


def test_model_file_errors(tmp_path):
    import joblib
    with pytest.raises(ModelFileError, match='does not exist'):
        load_model(str(tmp_path / 'none.joblib'))
    with pytest.raises(ModelFileError, match='no model file given'):
        load_model('')
    (tmp_path / 'junk').write_text('not a pickle')
    with pytest.raises(ModelFileError, match='unreadable'):
        load_model(str(tmp_path / 'junk'))
    joblib.dump({'format': 'something else'}, tmp_path / 'other')
    with pytest.raises(ModelFileError, match="has format 'something else'"):
        load_model(str(tmp_path / 'other'))
    joblib.dump({'format': 'mtmb_ros reflex model 2'}, tmp_path / 'format2')
    with pytest.raises(ModelFileError, match="format 'mtmb_ros reflex model 2', expected 'mtmb_ros reflex model 3'"):
        load_model(str(tmp_path / 'format2'))
    import sklearn
    joblib.dump({'format': model.FORMAT, 'versions': {'scikit-learn': sklearn.__version__},
                 'estimators': {'right': None, 'both': None}, 'candidates': {'right': [], 'both': []},
                 'views': {'right': 'situation'}}, tmp_path / 'noview')
    with pytest.raises(ModelFileError, match='has no model for both'):
        load_model(str(tmp_path / 'noview'))
    joblib.dump({'format': model.FORMAT, 'versions': {'scikit-learn': sklearn.__version__},
                 'estimators': {'right': None, 'both': None}, 'candidates': {'right': [], 'both': []},
                 'views': {'right': 'situation', 'both': 'command'}, 'hand_rule': 'left'}, tmp_path / 'rule')
    with pytest.raises(ModelFileError, match="has hand rule 'left'; known: probability, right, both"):
        load_model(str(tmp_path / 'rule'))
    for bad in ({'right': -0.1}, {'both': 'wide'}, ['right']):
        joblib.dump({'format': model.FORMAT, 'versions': {'scikit-learn': sklearn.__version__},
                     'estimators': {'right': None, 'both': None}, 'candidates': {'right': [], 'both': []},
                     'views': {'right': 'situation', 'both': 'command'}, 'smoothing': bad}, tmp_path / 'smooth')
        with pytest.raises(ModelFileError, match='has smoothing .*expected metres >= 0 per hand set'):
            load_model(str(tmp_path / 'smooth'))
    joblib.dump({'format': model.FORMAT, 'versions': {'scikit-learn': '0.1.0'}}, tmp_path / 'old')
    with pytest.raises(ModelFileError, match='written with scikit-learn 0.1.0'):
        load_model(str(tmp_path / 'old'))
