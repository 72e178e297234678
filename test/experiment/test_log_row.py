"""The evaluation log's rows: every published line reads and writes back to the same bytes.

A folder logged by the runner of bc902f5 (before the typed rows) resumes exactly.
"""

import glob
import gzip
import json
import os
import shutil

import pytest

from mtmb_ros.config import load_config
from mtmb_ros.experiment import results as res
from mtmb_ros.experiment.evaluators import analytic_evaluator, analytic_family
from mtmb_ros.experiment.log_row import LogRow
from mtmb_ros.experiment.runner import Experiment, run_serial
from mtmb_ros.qd.base import Parent

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
OLD = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'data', 'log_bc902f5')
PUBLISHED = sorted(glob.glob(os.path.join(ROOT, 'results', 'published', '**', 'evaluations.jsonl*'), recursive=True))
EXPERIMENT = {'family': 'analytic', 'situations': 3, 'budget': 80, 'algorithm': 'mtmb', 'checkpoint_every': 10}


def lines(path):
    with (gzip.open(path, 'rt') if path.endswith('.gz') else open(path)) as f:
        return f.read().splitlines()


@pytest.mark.skipif(not PUBLISHED, reason='nothing published')
def test_every_published_log_line_reads_and_writes_back_to_the_same_bytes():
    shapes = set()
    for path in PUBLISHED:
        for line in lines(path):
            row = LogRow.from_json(line)
            assert row.to_json() == line, (path, row.n)
            shapes.add(row.parents is None)
    assert shapes == {True, False}          # logs with and without the parents of the asks were both read


def test_a_row_is_typed_and_a_malformed_line_is_named():
    row = LogRow.from_json(lines(os.path.join(OLD, 'full', res.LOG))[-1])
    assert row.n == 80 and isinstance(row.genome, tuple) and all(isinstance(p, Parent) for p in row.parents or ())
    assert row.outcome().cell == row.cells and row.result().command == row.command
    with pytest.raises(ValueError, match='line 3: no fitness'):
        LogRow.from_json(json.dumps({k: v for k, v in json.loads(row.to_json()).items() if k != 'fitness'} | {'n': 3}))
    with pytest.raises(ValueError, match='JSON object'):
        LogRow.from_json('[1, 2]')


def test_a_finished_folder_of_bc902f5_replays_to_its_archives_and_keeps_its_log(tmp_path):
    folder = tmp_path / 'full'
    shutil.copytree(os.path.join(OLD, 'full'), folder)
    before = (folder / res.LOG).read_bytes()
    exp = Experiment(str(folder), load_config(overrides={'experiment': EXPERIMENT}))
    assert exp.resumed == 80 and exp.done
    assert exp.archives() == res.read_json(str(folder / 'archives.json'))
    summary = exp.finish(plots=False)
    assert summary == res.read_json(os.path.join(OLD, 'full', 'summary.json'))
    assert (folder / res.LOG).read_bytes() == before


def test_a_killed_folder_of_bc902f5_resumes_to_the_uninterrupted_run(tmp_path):
    folder = tmp_path / 'cut'
    shutil.copytree(os.path.join(OLD, 'cut'), folder)
    before = (folder / res.LOG).read_bytes()
    cfg = load_config(overrides={'experiment': EXPERIMENT})
    exp = Experiment(str(folder), cfg)
    assert exp.resumed == 45 and not exp.done
    run_serial(exp, analytic_evaluator(analytic_family(cfg)))
    exp.finish(plots=False)
    assert (folder / res.LOG).read_bytes().startswith(before)
    strip = ('time', 'wall_time')
    got, want = (lines(os.path.join(f, res.LOG)) for f in (folder, os.path.join(OLD, 'full')))
    assert [{k: v for k, v in json.loads(g).items() if k not in strip} for g in got] == \
           [{k: v for k, v in json.loads(w).items() if k not in strip} for w in want]
    assert res.read_json(str(folder / 'archives.json')) == res.read_json(os.path.join(OLD, 'full', 'archives.json'))
