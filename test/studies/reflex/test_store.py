"""The outcome store: grid records survive a round trip, merge by situation, and give the same bytes."""

import gzip

import pytest

from mtmb_ros.studies.reflex import store


def _rec(seed, i, right, both, grid=2, both_grid=2):
    return {'seed': seed, 'situation': i, 'grid': grid, 'both_grid': both_grid, 'features': [0.5, -1.25],
            'describe': None, 'right': right, 'both': both, 'episodes': len(right) + len(both), 'seconds': 1.5}


RIGHT = [True, False, False, True]
BOTH = [False] * 15 + [True]


def test_records_round_trip_and_merge_by_situation(tmp_path):
    a, b = _rec(7, 0, RIGHT, BOTH), _rec(7, 2, [False] * 4, [True] * 16)
    assert store.read(str(tmp_path), 'k', 7, 2, 2) == {}
    assert store.write(str(tmp_path), 'k', [b]) == 1
    store.write(str(tmp_path), 'k', [a])
    held = store.read(str(tmp_path), 'k', 7, 2, 2)
    assert held == {0: a, 2: b}
    store.write(str(tmp_path), 'k', [_rec(7, 2, RIGHT, BOTH)])          # a record again replaces it
    assert store.read(str(tmp_path), 'k', 7, 2, 2)[2]['right'] == RIGHT
    assert store.read(str(tmp_path), 'k', 8, 2, 2) == {} and store.read(str(tmp_path), 'other', 7, 2, 2) == {}


def test_the_same_records_give_the_same_bytes(tmp_path):
    recs = [_rec(7, 1, RIGHT, BOTH), _rec(7, 0, RIGHT, BOTH)]
    store.write(str(tmp_path / 'x'), 'k', recs)
    store.write(str(tmp_path / 'y'), 'k', recs[::-1])
    px, py = (store.path(str(tmp_path / d), 'k', 7, 2, 2) for d in 'xy')
    assert open(px, 'rb').read() == open(py, 'rb').read()
    lines = gzip.open(px, 'rt').read().splitlines()
    assert [store.decode(line)['situation'] for line in lines] == [0, 1]
    assert '"right": "1001"' in lines[0]


def test_a_record_of_other_grids_or_bits_is_refused(tmp_path):
    store.write(str(tmp_path), 'k', [_rec(7, 0, RIGHT, BOTH)])
    p = store.path(str(tmp_path), 'k', 7, 2, 2)
    text = gzip.open(p, 'rt').read()
    with gzip.open(p, 'wt') as f:
        f.write(text.replace('"1001"', '"101"'))
    with pytest.raises(ValueError, match='not of seed 7 on grids 2 x 2'):
        store.read(str(tmp_path), 'k', 7, 2, 2)
    with pytest.raises(ValueError, match="'right' is not a 0/1 string"):
        store.decode(text.replace('"1001"', '"10x1"'))


def test_a_training_folder_is_kept_and_restored_once(tmp_path):
    folder = tmp_path / 'work' / 'mtmb-ss3'
    folder.mkdir(parents=True)
    (folder / 'log.jsonl').write_text('{"n": 1}\n')
    (folder / 'features.json').write_text('{}\n')
    with pytest.raises(FileNotFoundError, match='no situations.json'):
        store.save_folder(str(tmp_path / 'st'), 'k', str(folder), ['log.jsonl', 'situations.json'])
    files = ['log.jsonl', 'features.json']
    store.save_folder(str(tmp_path / 'st'), 'k', str(folder), files)
    elsewhere = tmp_path / 'new' / 'mtmb-ss3'
    assert store.restore_folder(str(tmp_path / 'st'), 'k', str(elsewhere), files)
    assert (elsewhere / 'log.jsonl').read_text() == '{"n": 1}\n' and (elsewhere / 'features.json').exists()
    assert not store.restore_folder(str(tmp_path / 'st'), 'k', str(elsewhere), files)     # it has them now
    assert not store.restore_folder(str(tmp_path / 'st'), 'k', str(tmp_path / 'new' / 'other'), files)
