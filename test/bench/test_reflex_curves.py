"""bench/reflex_curves.py end to end on the analytic family: three training sets, budgets, seeds, held-out."""

import json
import os
import subprocess
import sys

from ros_session import test_env as ros_test_env

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
#: The reflex benches' default configuration (bench/reflex_curves.py --config), which policy_grids is given too.
REFLEX = os.path.join(ROOT, 'config', 'reflex.yaml')


def _run(script, *args):
    r = subprocess.run([sys.executable, os.path.join(ROOT, 'bench', script), '--analytic', *args], cwd=ROOT,
                       env=ros_test_env(), capture_output=True, text=True, timeout=600, stdin=subprocess.DEVNULL)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    return r.stdout


def test_curves_of_grids_archives_and_both_at_equal_budgets_on_stored_held_out_grids(tmp_path):
    store, out = str(tmp_path / 'store'), str(tmp_path / 'out')
    _run('policy_grids.py', '--out', out, '--sets', '50:3', '--grid', '9', '--both-grid', '3', '--store', store,
         '--jobs', '1', '--config', REFLEX)
    stdout = _run('reflex_curves.py', '--out', out, '--grid-sets', '40:3', '--grid', '5', '--both-grid', '3',
                  '--heldout-grid', '9', '--train-situations', '4', '--chunk', '2', '--evals-per-task', '20',
                  '--heldout', '50:4', '--budgets', '100', '200', '1000', '--seeds', '2', '--store', store,
                  '--jobs', '1', '--ensemble', '1', '--view', 'situation', '--save-models', str(tmp_path / 'models'),
                  '--publish', str(tmp_path / 'pub'))
    lines = [json.loads(x) for x in stdout.strip().splitlines() if x.startswith('{')]
    assert [x['kind'] for x in lines] == ['grids', 'archives', 'both']
    rows = {k: json.load(open(os.path.join(out, f'curves-{k}.json'))) for k in ('grids', 'archives', 'both')}
    assert all(r['missing'] == [[50, 3]] and r['heldout_situations'] == 3 for r in rows.values())
    assert all(r['recipe']['smooth'] == [0.0, 0.0] for r in rows.values())
    grids, archives, both = rows['grids'], rows['archives'], rows['both']
    assert grids['train_episodes'] == 3 * (25 + 81) and archives['train_episodes'] == 4 * 2 * 20
    assert both['train_episodes'] == grids['train_episodes'] + archives['train_episodes']
    assert grids['budgets_below_one_situation'] == [100]             # a grid situation is 106 episodes
    for r in rows.values():
        for p in r['points']:
            assert p['train_episodes'] <= p['budget'] or not p['budget_reached']
            assert [s['seed'] for s in p['seeds']] == [0, 1]
            for s in p['seeds']:
                d = s['measures']['dreflex']
                assert 0 <= d['hits'] <= d['avoidable'] <= 3
    # Every seed's picks are kept: they recount its measures from the store.
    from mtmb_ros.reflex import candidates as cand
    from mtmb_ros.studies.reflex import evaluation, heldout, store as st
    from mtmb_ros.reflex.model import load_model
    fam = evaluation.Family('analytic', REFLEX)
    recs = st.read(store, fam.key(), 50, 9, 3)
    assert grids['heldout_order'] == [[50, i] for i in range(3)]
    held = heldout.HeldOut.from_records([recs[i] for _, i in grids['heldout_order']],
                                        cand.grid('right', fam.cfg.scenario, 9), cand.grid('both', fam.cfg.scenario, 3),
                                        9)
    for p in grids['points']:
        for s in p['seeds']:
            assert heldout.measure(held, heldout.decode(s['picks'])) == s['measures']
    # A log-linear fit needs three distinct training sizes: the archives' two give none.
    assert set(archives['fit']) == {'dreflex', 'wider', 'both'} and archives['fit']['dreflex'] is None
    # Past the data a budget's point repeats the whole set's (trained once).
    last = archives['points'][-1]
    assert not last['budget_reached'] and last['train_situations'] == 4
    # The mixed set's prefixes take its kinds in turns: its 200-episode point has one grid situation and archives.
    p200 = next(p for p in both['points'] if p['budget'] == 200)
    assert 106 < p200['train_episodes'] <= 200
    # Published: each kind's curves as written, its model of the largest budget, and how they were made.
    pub = tmp_path / 'pub'
    for k, r in rows.items():
        assert json.load(open(pub / f'curves-{k}.json')) == r
        assert (pub / f'reflex-{k}.joblib').exists() and (pub / f'reflex-{k}.joblib.json').exists()
        # The saved model picks among the held-out grids its figures were counted on.
        assert {h: len(c) for h, c in load_model(str(pub / f'reflex-{k}.joblib')).candidates.items()} == \
            {'right': 81, 'both': 81}
    assert (pub / 'curves.png').stat().st_size > 10000
    prov = json.load(open(pub / 'provenance.json'))
    assert prov['kinds'] == ['grids', 'archives', 'both'] and '--budgets 100 200 1000' in prov['command']


def test_simulate_only_fills_the_store_with_the_training_data_and_reads_no_held_out_grid(tmp_path):
    store, out = str(tmp_path / 'store'), str(tmp_path / 'out')
    args = ['--out', out, '--grid-sets', '40:2', '--grid', '5', '--both-grid', '3', '--train-situations', '2',
            '--chunk', '2', '--evals-per-task', '10', '--store', store, '--jobs', '1']
    stdout = _run('reflex_curves.py', *args, '--simulate-only')
    assert 'grids: 2 situations, 212 episodes' in stdout and 'archives: 2 situations, 40 episodes' in stdout
    from mtmb_ros.studies.reflex import evaluation, store as st
    assert sorted(st.read(store, evaluation.Family('analytic', REFLEX).key(), 40, 5, 3)) == [0, 1]
    assert not os.path.exists(os.path.join(out, 'curves-grids.json'))
    # The curves run after it simulates nothing: the archives come back from the store.
    import shutil
    shutil.rmtree(os.path.join(out, 'train'))
    _run('policy_grids.py', '--out', out, '--sets', '50:2', '--grid', '9', '--both-grid', '3', '--store', store,
         '--jobs', '1', '--config', REFLEX)
    stdout = _run('reflex_curves.py', *args, '--heldout-grid', '9', '--heldout', '50:2', '--budgets', '50',
                  '--seeds', '1', '--ensemble', '1', '--view', 'situation')
    assert 'restored from the store' in stdout and '(0 run now' in stdout
    with open(os.path.join(out, 'curves-archives.json')) as f:
        assert json.load(f)['train_episodes'] == 40


def test_a_curves_run_needs_held_out_situations_and_budgets():
    r = subprocess.run([sys.executable, os.path.join(ROOT, 'bench', 'reflex_curves.py'), '--analytic',
                        '--grid-sets', '40:2'], cwd=ROOT, env=ros_test_env(), capture_output=True, text=True,
                       timeout=120, stdin=subprocess.DEVNULL)
    assert r.returncode == 2 and 'give --heldout and --budgets (or --simulate-only)' in r.stderr


def test_training_grids_of_another_configuration_of_the_same_task_are_read_under_its_key(tmp_path):
    store, out = str(tmp_path / 'store'), str(tmp_path / 'out')
    other = tmp_path / 'other.yaml'
    other.write_text('controller:\n  qp_warm_start: previous\n')
    _run('policy_grids.py', '--out', out, '--sets', '50:2', '--grid', '9', '--both-grid', '3', '--store', store,
         '--jobs', '1', '--config', REFLEX)
    stdout = _run('reflex_curves.py', '--out', out, '--grid-sets', '40:2', '--grid', '5', '--both-grid', '3',
                  '--grid-config', str(other), '--heldout-grid', '9', '--heldout', '50:2', '--budgets', '500',
                  '--seeds', '1', '--ensemble', '1', '--view', 'situation', '--store', store, '--jobs', '1')
    from mtmb_ros.studies.reflex import evaluation, store as st
    key, grid_key = evaluation.Family('analytic', REFLEX).key(), evaluation.Family('analytic', str(other)).key()
    assert key != grid_key and sorted(st.read(store, grid_key, 40, 5, 3)) == [0, 1]
    assert not st.read(store, key, 40, 5, 3)
    with open(os.path.join(out, 'curves-grids.json')) as f:
        row = json.load(f)
    assert row['key'] == key and row['grid_key'] == grid_key and 'grids' in stdout
    # Another task is refused: its labels would not be this task's.
    bad = tmp_path / 'bad.yaml'
    bad.write_text('scenario:\n  max_time: 8.0\n')
    r = subprocess.run([sys.executable, os.path.join(ROOT, 'bench', 'reflex_curves.py'), '--analytic', '--out', out,
                        '--grid-sets', '40:2', '--grid-config', str(bad), '--simulate-only', '--store', store],
                       cwd=ROOT, env=ros_test_env(), capture_output=True, text=True, timeout=300,
                       stdin=subprocess.DEVNULL)
    assert r.returncode != 0 and 'another task than --config' in r.stderr
