"""bench/policy_grids.py on the analytic family: grids simulated into the store, then read from it, not rerun."""

import gzip
import json
import os
import subprocess
import sys

import pytest
from ros_session import test_env as ros_test_env

SCRIPT = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), 'bench',
                      'policy_grids.py')


def _run(out, st, *sets, grid=4, both=2):
    cmd = [sys.executable, SCRIPT, '--analytic', '--out', str(out), '--store', str(st), '--grid', str(grid),
           '--both-grid', str(both), '--jobs', '1', '--sets', *sets]
    r = subprocess.run(cmd, env=ros_test_env(), capture_output=True, text=True, timeout=600, stdin=subprocess.DEVNULL)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    return json.loads(r.stdout.strip().splitlines()[-1])


def test_grids_go_to_the_store_and_a_new_folder_reads_them(tmp_path):
    st = tmp_path / 'store'
    row = _run(tmp_path / 'a', st, '1500:3', '1501:2')
    assert row['bench'] == 'policy_grids'
    assert [(s['seed'], s['situations']) for s in row['sets']] == [(1500, 3), (1501, 2)]
    assert all(s['episodes'] == s['situations'] * (16 + 16) for s in row['sets'])
    path = st / f"c{row['key']}" / 's1500-g4-b2.jsonl.gz'
    lines = [json.loads(x) for x in gzip.open(path, 'rt').read().splitlines()]
    assert [x['situation'] for x in lines] == [0, 1, 2] and all(len(x['right']) == 16 for x in lines)
    assert row['sets'][0]['avoidable'] == sum('1' in x['right'] or '1' in x['both'] for x in lines)
    # The store is read, not simulated again: a situation made unavoidable there is unavoidable in a new folder.
    saved = next(x for x in lines if '1' in x['right'] or '1' in x['both'])
    saved['right'], saved['both'] = '0' * 16, '0' * 16
    with gzip.open(path, 'wt') as f:
        f.write(''.join(json.dumps(x) + '\n' for x in lines))
    again = _run(tmp_path / 'b', st, '1500:3')
    assert again['sets'][0]['avoidable'] == row['sets'][0]['avoidable'] - 1
    cached = json.load(open(tmp_path / 'b' / 'test' / f"c{row['key']}" / f"s1500-{saved['situation']}-g4-b2.json"))
    assert not any(cached['right']) and not any(cached['both'])


def test_the_right_hand_grid_alone_holds_the_coarse_one(tmp_path):
    # --both-grid 0: a finer right-hand grid alone (D-Reflex's 21 x 21 for the 11 x 11 one). Every other point of
    # a 7 x 7 grid is the 4 x 4 grid's, and the simulation is deterministic: the same outcomes there.
    st = tmp_path / 'store'
    coarse = _run(tmp_path / 'a', st, '1500:3')
    fine = _run(tmp_path / 'a', st, '1500:3', grid=7, both=0)
    assert fine['sets'][0]['episodes'] == 3 * 49 and fine['both_grid'] == 0
    read = {}
    for g, b in ((4, 2), (7, 0)):
        path = st / f"c{coarse['key']}" / f's1500-g{g}-b{b}.jsonl.gz'
        read[g] = [json.loads(x) for x in gzip.open(path, 'rt').read().splitlines()]
    assert all(x['both'] == '' for x in read[7])
    for c, f in zip(read[4], read[7]):
        fm = [[f['right'][7 * i + j] for j in range(7)] for i in range(7)]
        assert ''.join(fm[i][j] for i in range(0, 7, 2) for j in range(0, 7, 2)) == c['right']
    with pytest.raises(AssertionError):
        _run(tmp_path / 'a', st, '1500:1', both=1)
