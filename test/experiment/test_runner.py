"""Experiments on the analytic family: exact budgets, the results folder, resume after a kill, lost workers."""

import json
import os

import pytest

from mtmb_ros.config import load_config
from mtmb_ros.experiment.evaluators import analytic_evaluator, analytic_family
from mtmb_ros.experiment.folder import new_folder
from mtmb_ros.experiment.runner import Experiment, run_serial
from mtmb_ros.scenario.result import EpisodeResult


def config(**exp):
    base = {'family': 'analytic', 'situations': 4, 'budget': 120, 'algorithm': 'mtmb', 'checkpoint_every': 10}
    return load_config(overrides={'experiment': {**base, **exp}})


def run_all(folder, cfg, plots=False):
    exp = Experiment(str(folder), cfg)
    run_serial(exp, analytic_evaluator(analytic_family(cfg)))
    return exp, exp.finish(plots=plots)


def log_rows(folder):
    with open(os.path.join(folder, 'evaluations.jsonl')) as f:
        return [json.loads(line) for line in f]


@pytest.mark.parametrize('algorithm', ['mtmb', 'random', 'grid', 'taskwise'])
def test_budget_is_counted_exactly_and_the_folder_is_complete(tmp_path, algorithm):
    cfg = config(algorithm=algorithm)
    exp, s = run_all(tmp_path, cfg)
    rows = log_rows(tmp_path)
    assert len(rows) == s['evaluations'] == exp.alg.budget
    # grid: 120 / 8 tasks = 15 points per task at most: 3 x 4 = 12 (right hand), 1 x 2 x 2 x 2 = 8 (both)
    assert s['evaluations'] == (4 * (12 + 8) if algorithm == 'grid' else 120)
    for key in ('algorithm', 'seed', 'budget', 'evaluations', 'tasks', 'tasks_solved_pct',
                'solutions_per_solved_task', 'statuses', 'curve', 'per_task'):
        assert key in s
    assert s['tasks'] == 8 and s['budget'] == 120 and s['state'] == 'done'
    assert sum(s['statuses'].values()) == s['evaluations']
    for key in ('task', 'command', 'fitness', 'cells', 'status', 'worker', 'wall_time', 'genome', 'asked'):
        assert key in rows[0]
    assert [r['n'] for r in rows] == list(range(1, len(rows) + 1))
    arch = json.load(open(tmp_path / 'archives.json'))
    assert sum(len(t['elites']) for t in arch) == s['elites']
    assert s['curve'][-1]['evaluations'] == s['evaluations']


def kill_after(folder, cfg, n, pending=0):
    """Run ``n`` evaluations, leave ``pending`` more asked but never told, and drop the process state."""
    exp = Experiment(str(folder), cfg)
    ev = analytic_evaluator(analytic_family(cfg))
    for _ in range(n):
        a = exp.next_ask()
        exp.record(a, ev(exp.task_of(a), exp.command_of(a), a.genome), 'in-process')
    for _ in range(pending):
        exp.next_ask()
    exp.log.f.close()      # what a killed process leaves: the flushed lines, no final summary, no lock


@pytest.mark.parametrize('algorithm', ['mtmb', 'taskwise'])
def test_resume_after_a_kill_gives_the_uninterrupted_result(tmp_path, algorithm):
    cfg = config(algorithm=algorithm)
    _, ref = run_all(tmp_path / 'ref', cfg)
    ref_rows = log_rows(tmp_path / 'ref')
    kill_after(tmp_path / 'cut', cfg, 37, pending=3)
    with open(tmp_path / 'cut' / 'evaluations.jsonl', 'a') as f:
        f.write('{"n": 38, "ask": 37, "tas')                # torn by the kill in mid-line
    exp, s = run_all(tmp_path / 'cut', cfg)
    assert exp.resumed == 37
    rows = log_rows(tmp_path / 'cut')
    assert len(rows) == ref['evaluations'] == 120             # none lost, none twice
    strip = ('time', 'wall_time')
    assert [{k: v for k, v in r.items() if k not in strip} for r in rows] == \
           [{k: v for k, v in r.items() if k not in strip} for r in ref_rows]
    assert json.load(open(tmp_path / 'cut' / 'archives.json')) == json.load(open(tmp_path / 'ref' / 'archives.json'))
    assert s['resumed_from'] == 37


def test_resuming_a_finished_experiment_runs_nothing(tmp_path):
    cfg = config()
    _, first = run_all(tmp_path, cfg)
    exp, s = run_all(tmp_path, cfg)
    assert exp.resumed == 120 and s['evaluations'] == 120 and len(log_rows(tmp_path)) == 120
    # The summary is the run's that ran: its rate and timings are not overwritten by a resume that ran nothing.
    assert first['evaluations_per_second'] > 0 and first['resumed_from'] == 0
    assert s == first == json.load(open(tmp_path / 'summary.json'))


def test_a_folder_of_another_experiment_is_refused(tmp_path):
    kill_after(tmp_path, config(), 5)
    with pytest.raises(ValueError, match='another experiment.*seed'):
        Experiment(str(tmp_path), config(seed=1))


def test_a_lost_worker_reruns_the_ask_then_records_it(tmp_path):
    cfg = config(worker_retries=2)
    exp = Experiment(str(tmp_path), cfg)
    a = exp.next_ask()
    lost = EpisodeResult(0, 'right', (0.0, 1.0), 4.0, 'worker_timeout')
    assert exp.record(a, lost) is None                        # retried, not counted
    assert exp.next_ask() is a and exp.evaluations == 0
    assert exp.record(a, lost) is None
    assert exp.next_ask() is a
    row = exp.record(a, lost)                                 # retries spent: recorded
    assert row.status == 'worker_timeout' and row.n == 1 and exp.evaluations == 1
    b = exp.next_ask()
    assert b.id == 1


def test_same_seed_same_archive_and_plots_are_written(tmp_path):
    cfg = config(algorithm='mtmb', seed=4)
    run_all(tmp_path / 'a', cfg, plots=True)
    run_all(tmp_path / 'b', cfg)
    assert json.load(open(tmp_path / 'a' / 'archives.json')) == json.load(open(tmp_path / 'b' / 'archives.json'))
    pngs = sorted(os.listdir(tmp_path / 'a' / 'plots'))
    assert 'progress.png' in pngs and 'archive_situation_0.png' in pngs and len(pngs) == 1 + 4
    assert all(os.path.getsize(tmp_path / 'a' / 'plots' / p) > 5000 for p in pngs)


def test_new_folder_names_never_collide(tmp_path):
    a = new_folder(str(tmp_path), 'mtmb', 3, clock=lambda: 0.0)
    os.makedirs(a)
    b = new_folder(str(tmp_path), 'mtmb', 3, clock=lambda: 0.0)
    assert a.endswith('mtmb-s3-19700101-000000') and b == a + '-2'


def run_async(exp, ev, rng, in_flight=3, stop_after=None):
    """Keep ``in_flight`` asks running and complete them in a random order (several workers)."""
    running, told = [], 0
    while not exp.done:
        while len(running) < in_flight:
            a = exp.next_ask()
            if a is None:
                break
            running.append(a)
        if stop_after is not None and told >= stop_after:
            return running
        a = running.pop(int(rng.integers(len(running))))
        exp.record(a, ev(exp.task_of(a), exp.command_of(a), a.genome), 'w')
        told += 1
    return running


def test_asynchronous_resume_loses_and_repeats_nothing(tmp_path):
    import numpy as np
    cfg = config(algorithm='mtmb', budget=150)
    ev = analytic_evaluator(analytic_family(cfg))
    exp = Experiment(str(tmp_path), cfg)
    lost = run_async(exp, ev, np.random.default_rng(0), stop_after=61)
    assert len(lost) == 3
    exp.log.f.close()      # killed: its flushed lines stay, the kernel drops its lock
    exp2 = Experiment(str(tmp_path), cfg)
    # What was running runs again: those asked before the last logged result from the retry queue, the
    # others by asking again (the replayed generator makes the same asks).
    assert {a.id for a in exp2.retry} <= {a.id for a in lost} and exp2.retry
    again = [exp2.next_ask() for _ in lost]
    assert sorted(a.id for a in again) == sorted(a.id for a in lost)
    assert all(np.array_equal(a.genome, b.genome) for a, b in zip(sorted(again, key=lambda a: a.id),
                                                                  sorted(lost, key=lambda a: a.id)))
    for a in again:
        exp2.record(a, ev(exp2.task_of(a), exp2.command_of(a), a.genome), 'w')
    run_async(exp2, ev, np.random.default_rng(1))
    exp2.finish(plots=False)
    rows = log_rows(tmp_path)
    assert sorted(r['ask'] for r in rows) == list(range(150))
    assert [r['n'] for r in rows] == list(range(1, 151))


def test_reused_episodes_give_the_result_of_running_them(tmp_path):
    # Grid search on fixed situations: a second replication (another seed, another task order) runs the same
    # episodes; with reuse_episodes it takes them from the first one's log and ends with the same archives.
    first, second, fresh = tmp_path / 'grid-r0', tmp_path / 'grid-r1', tmp_path / 'alone' / 'grid-r1'
    run_all(first, config(algorithm='grid', seed=1))
    exp, s = run_all(second, config(algorithm='grid', seed=2, reuse_episodes=True))
    _, s_fresh = run_all(fresh, config(algorithm='grid', seed=2))
    rows, rows_fresh = log_rows(second), log_rows(fresh)
    assert s['reused_episodes'] == s['evaluations'] == len(rows) and {r['worker'] for r in rows} == {'reused'}
    strip = ('worker', 'wall_time', 'time', 'episode')
    assert [{k: v for k, v in r.items() if k not in strip} for r in rows] == \
        [{k: v for k, v in r.items() if k not in strip} for r in rows_fresh]
    assert json.load(open(second / 'archives.json')) == json.load(open(fresh / 'archives.json'))
    assert s['mean_episode_wall_time'] == 0.0 and s_fresh['reused_episodes'] == 0
    # Another task set-up (here another command range) is not reused.
    other = load_config(overrides={'experiment': {'family': 'analytic', 'situations': 4, 'budget': 120,
                                                  'algorithm': 'grid', 'seed': 3, 'reuse_episodes': True},
                                   'scenario': {'command_x': [-0.7, 0.7]}})
    _, s_other = run_all(tmp_path / 'grid-r2', other)
    assert s_other['reused_episodes'] == 0
    # Sections that do not change an episode (the algorithms' parameters, the report's) may differ.
    report = load_config(overrides={'experiment': {'family': 'analytic', 'situations': 4, 'budget': 120,
                                                   'algorithm': 'grid', 'seed': 4, 'reuse_episodes': True},
                                    'compare': {'replications': 5}, 'algorithms': {'taskwise': {'init_elites': 2}}})
    _, s_report = run_all(tmp_path / 'grid-r3', report)
    assert s_report['reused_episodes'] == s_report['evaluations']
    # MTMB's commands are continuous: reuse finds nothing to take, and the run is that of reuse off.
    _, s_mtmb = run_all(tmp_path / 'mtmb-r0', config(algorithm='mtmb', seed=1, reuse_episodes=True))
    assert s_mtmb['reused_episodes'] == 0


def test_a_second_writer_of_an_open_folder_is_refused_and_the_log_is_untouched(tmp_path):
    from mtmb_ros.experiment.results import FolderBusy
    cfg = config()
    first = Experiment(str(tmp_path), cfg)
    ev = analytic_evaluator(analytic_family(cfg))
    for _ in range(5):
        a = first.next_ask()
        first.record(a, ev(first.task_of(a), first.command_of(a), a.genome), 'in-process')
    before = (tmp_path / 'evaluations.jsonl').read_bytes()
    with pytest.raises(FolderBusy, match='being written by another experiment'):
        Experiment(str(tmp_path), cfg)
    assert (tmp_path / 'evaluations.jsonl').read_bytes() == before
    run_serial(first, ev)                                      # the first writer goes on, alone
    first.finish(plots=False)
    exp, s = run_all(tmp_path, cfg)                            # closed: the folder resumes
    assert exp.resumed == 120 and [r['n'] for r in log_rows(tmp_path)] == list(range(1, 121))


def test_a_killed_writer_leaves_no_lock(tmp_path):
    import signal
    import subprocess
    import sys
    holder = subprocess.Popen([sys.executable, '-c', (
        'import sys, time; from mtmb_ros.experiment.results import EvalLog; '
        'log = EvalLog(sys.argv[1]); print("held", flush=True); time.sleep(60)'),
        str(tmp_path / 'evaluations.jsonl')], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == 'held'
        from mtmb_ros.experiment.results import FolderBusy
        with pytest.raises(FolderBusy):
            Experiment(str(tmp_path), config())
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait(10)
    exp, s = run_all(tmp_path, config())
    assert s['evaluations'] == 120


def test_a_failed_final_summary_still_releases_the_folder(tmp_path, monkeypatch):
    cfg = config()
    exp = Experiment(str(tmp_path), cfg)
    run_serial(exp, analytic_evaluator(analytic_family(cfg)))

    def disk_full(state):
        raise OSError('No space left on device')
    monkeypatch.setattr(exp, 'checkpoint', disk_full)
    with pytest.raises(OSError):
        exp.finish(plots=False)
    again, s = run_all(tmp_path, cfg)                          # the same process resumes it
    assert again.resumed == 120 and s['evaluations'] == 120


def test_a_file_system_without_locks_still_writes(tmp_path, monkeypatch):
    import errno
    import fcntl

    def no_locks(fd, op):
        raise OSError(errno.ENOLCK, 'No locks available')
    monkeypatch.setattr(fcntl, 'flock', no_locks)
    exp, s = run_all(tmp_path, config())
    assert s['evaluations'] == 120 and len(log_rows(tmp_path)) == 120


def test_a_childs_logged_parents_are_elites_of_the_archives_when_it_was_asked(tmp_path):
    # Several asks in flight, told in a random order: each child's parents are read from the archives as they
    # are when it is asked, and the log row names them by task, cell and the evaluation that made them.
    import numpy as np
    cfg = config(algorithm='mtmb', budget=300)
    ev = analytic_evaluator(analytic_family(cfg))
    exp = Experiment(str(tmp_path), cfg)
    rng, running, at_ask = np.random.default_rng(3), [], {}
    while not exp.done:
        while len(running) < 4:
            a = exp.next_ask()
            if a is None:
                break
            at_ask[a.id] = [exp.alg.archive[p.task].elites.get(tuple(p.cell)) for p in a.parents]
            running.append(a)
        a = running.pop(int(rng.integers(len(running))))
        exp.record(a, ev(exp.task_of(a), exp.command_of(a), a.genome), 'w')
    exp.finish(plots=False)
    rows = {r['ask']: r for r in log_rows(tmp_path)}
    children = [r for r in rows.values() if r['origin'] == 'variation']
    assert len(children) > 200 and all(r['parents'] == [] for r in rows.values() if r['origin'] == 'random')
    by_n = {r['n']: r for r in rows.values()}
    for r in children:
        assert len(r['parents']) == 2
        for p, elite in zip(r['parents'], at_ask[r['ask']]):
            assert elite is not None and elite.evaluation == p['evaluation']
            made = by_n[p['evaluation']]        # the parent's own row: its task and cell, inserted
            assert (made['task'], made['cells'], made['insert'] in ('new', 'improved')) == (p['task'], p['cell'], True)
    # Replayed from its seed, the log's parents are the ones the algorithm makes again (a resume checks them).
    again = Experiment(str(tmp_path), cfg)
    assert again.evaluations == 300
    again.log.close()
