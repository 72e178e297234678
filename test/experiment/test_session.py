"""The optimizer's phase machine in-process (no ROS, no threads): a fake shell, a fake clock, work run on demand."""

import json
import os

import pytest

from mtmb_ros.config import raw_config
from mtmb_ros.experiment import evaluators
from mtmb_ros.experiment.lifecycle import ActiveMarker, Phase
from mtmb_ros.experiment.pool import WorkerPool
from mtmb_ros.experiment.session import Session

ANALYTIC = json.dumps({'experiment': {'family': 'analytic'}})
BUDGET = 40


class Shell:
    """What the node would do, recorded: evaluations sent, phases published, log lines."""

    def __init__(self):
        self.session = None
        self.sent, self.phases, self.logs, self.finals = [], [], [], 0
        self.encode_error = None

    def encode_situations(self, core, cfg):
        if self.encode_error is not None:
            raise self.encode_error
        return [f'situation {i}' for i in range(cfg.experiment.situations)]

    def send(self, name, ask, situation, hands, command):
        self.sent.append((name, ask, situation, hands, command))

    def status_changed(self):
        self.phases.append((self.session.phase, self.session.message))

    def final_progress(self):
        self.finals += 1

    def log(self, level, text):
        self.logs.append((level, text))


class Rig:
    """A session over a fake shell, a fake clock and a spawn that runs the slow work when :meth:`work` says so."""

    def __init__(self, root, workers=('/a', '/b'), marker=None):
        self.shell, self.now, self.spawned, self.episode = Shell(), [0.0], [], 0
        self.marker = marker or ActiveMarker(root, '/opt/optimizer_node', 7)
        self.pool = WorkerPool(episode_timeout=5.0)     # start() sets the configuration's
        self.s = Session(self.shell, raw_config(), root, self.marker, self.pool, clock=lambda: self.now[0],
                         spawn=self.spawned.append, plots=False)
        self.shell.session = self.s
        for w in workers:
            self.pool.seen(w, True)

    def work(self):
        """Run what was spawned (the preparation, the final write), then one tick."""
        while self.spawned:
            self.spawned.pop(0)()
        self.s.tick()

    def start(self, **fields):
        a = self.s.start({'algorithm': 'random', 'budget': BUDGET, 'seed': 3, 'config_yaml': ANALYTIC, **fields})
        assert a.success, a.message
        return a

    def answer(self, n=None, skip=()):
        """Let the workers answer and return the next ``n`` evaluations (all, when None); return how many."""
        done = 0
        while self.shell.sent and (n is None or done < n):
            name, ask, _, _, _ = self.shell.sent.pop(0)
            if name in skip:
                continue
            exp = self.s.exp
            self.episode += 1
            result = evaluators.analytic_evaluator(evaluators.analytic_family(exp.cfg))(
                exp.task_of(ask), exp.command_of(ask), ask.genome)
            self.s.accepted(name, ask, True, self.episode, '')
            self.s.result(name, self.episode, result)
            done += 1
        return done

    def rows(self):
        with open(os.path.join(self.s.results_dir, 'evaluations.jsonl')) as f:
            return [json.loads(line) for line in f]


@pytest.fixture
def root(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)     # experiment.results_root (default: results) is relative to the working directory
    return str(tmp_path)


def test_start_runs_over_both_workers_to_the_exact_budget_then_done(root):
    r = Rig(root)
    a = r.start()
    assert r.s.phase is Phase.PREPARING and os.path.exists(r.marker.path)
    assert not r.s.start({}).success                     # busy: a second start is refused
    r.work()
    assert r.s.phase is Phase.RUNNING and r.s.message == 'running on 2 worker(s)'
    assert [x[0] for x in r.shell.sent] == ['/a', '/b'] and r.shell.sent[0][2].startswith('situation ')
    assert r.answer() == BUDGET
    r.s.tick()
    assert r.s.phase is Phase.STOPPING
    r.work()
    assert r.s.phase is Phase.DONE and r.s.message.startswith('done: 40 evaluations')
    assert r.shell.finals == 1 and not os.path.exists(r.marker.path)
    rows = r.rows()
    assert len(rows) == BUDGET and sorted(x['ask'] for x in rows) == list(range(BUDGET))
    assert {x['worker'] for x in rows} == {'/a', '/b'} and a.results_dir == r.s.results_dir


def test_stop_keeps_the_results_and_a_start_on_the_folder_resumes(root):
    r = Rig(root)
    r.start()
    r.work()
    r.answer(12)
    assert r.s.stop().success and r.s.phase is Phase.STOPPING
    assert r.s.stop().message.endswith('is already stopping')
    r.work()
    assert r.s.phase is Phase.IDLE and r.s.message.startswith('stopped: 12 evaluations')
    assert not r.s.stop().success                       # nothing runs
    r.shell.sent.clear()
    r.start(results_dir=r.s.results_dir)
    r.work()
    assert r.s.exp.resumed == 12 and r.s.message == 'running on 2 worker(s) (resumed after 12 evaluations)'
    r.answer()
    r.s.tick()
    r.work()
    assert r.s.phase is Phase.DONE
    rows = r.rows()
    assert len(rows) == BUDGET and sorted(x['ask'] for x in rows) == list(range(BUDGET))


def test_a_killed_optimizer_resumes_from_its_marker(root):
    r = Rig(root)
    r.start()
    r.work()
    r.answer(9)
    r.s.exp.log.f.close()          # killed: the marker stays, the log is flushed
    again = Rig(root, marker=ActiveMarker(root, '/opt/optimizer_node', 7))
    again.s.resume_interrupted()
    again.work()
    assert again.s.phase is Phase.RUNNING and again.s.exp.resumed == 9
    assert ('info', f'resuming the interrupted experiment in {r.s.results_dir}: experiment '
                    f'{r.s.exp_id} resuming') in again.shell.logs


def test_a_lost_worker_gives_its_evaluation_back_and_nothing_is_lost_or_counted_twice(root):
    r = Rig(root)
    r.start()
    r.work()
    lost = next(x for x in r.shell.sent if x[0] == '/b')[1]
    r.pool.seen('/b', False)                            # /b left the graph
    r.s.tick()
    assert any(level == 'warn' and text.startswith('/b: left the graph') for level, text in r.shell.logs)
    assert r.s.message == 'running on 1 worker(s)'
    r.answer(skip=('/b',))
    r.s.tick()
    r.work()
    rows = r.rows()
    assert r.s.phase is Phase.DONE and len(rows) == BUDGET
    assert {x['worker'] for x in rows} == {'/a'} and lost.id in [x['ask'] for x in rows]
    assert sorted(x['ask'] for x in rows) == list(range(BUDGET))


def test_a_silent_worker_times_out_and_a_refusal_is_run_elsewhere(root):
    r = Rig(root)
    r.start()
    r.work()
    (_, ask_a, *_), (_, ask_b, *_) = r.shell.sent
    r.shell.sent.clear()
    r.s.accepted('/b', ask_b, False, 0, 'busy')          # /b refuses: benched, its ask goes back
    assert r.s.exp.retry[0] is ask_b
    timeout = r.pool.episode_timeout                    # the configuration's
    r.now[0] = timeout + 1.0                            # /a silent for longer than that
    r.s.tick()
    assert any(text.startswith(f'/a: no result after {timeout:g} s') for _, text in r.shell.logs)
    r.now[0] = timeout + 100.0                          # both back from the bench
    r.s.tick()
    assert {x[1].id for x in r.shell.sent} == {ask_a.id, ask_b.id}
    r.answer()
    r.s.tick()
    r.work()
    assert len(r.rows()) == BUDGET


def test_a_failed_preparation_is_the_status_and_the_next_start_works(root):
    r = Rig(root)
    r.shell.encode_error = RuntimeError('no situations')
    r.start()
    r.work()
    assert (r.s.phase, r.s.message) == (Phase.FAILED, 'could not start: no situations')
    assert not os.path.exists(r.marker.path) and r.shell.logs[-1][0] == 'error'
    r.shell.encode_error = None
    r.start()
    r.work()
    assert r.s.phase is Phase.RUNNING


def test_stop_during_the_preparation_ends_it_and_leaves_the_folder_resumable(root):
    r = Rig(root)
    r.start()
    assert r.s.stop().message.endswith('resumes it')
    assert r.s.phase is Phase.STOPPING
    r.work()                                            # the preparation sees the cancel at its first situation
    assert r.s.phase is Phase.IDLE and r.s.message.startswith('stopped while preparing')
    assert not r.shell.sent and not os.path.exists(r.marker.path)
    assert os.path.exists(os.path.join(r.s.results_dir, 'identity.json'))


def test_a_bad_request_changes_nothing(root):
    r = Rig(root)
    a = r.s.start({'budget': 'many'})
    assert not a.success and a.message.startswith('bad request: budget') and r.s.phase is Phase.IDLE
    assert r.shell.phases == [] and not r.spawned


def test_a_failed_record_fails_the_experiment_not_the_optimizer(root):
    r = Rig(root)
    r.start()
    r.work()
    r.s.exp.log.f.close()                               # e.g. a full disk
    r.answer(1)
    assert r.s.phase is Phase.FAILED and r.s.message.startswith('recording a result failed: ValueError')
    assert not os.path.exists(r.marker.path) and r.pool.running() == {}
