"""Episodes: saved and lost cases, determinism, bad commands, controller failure."""

import math

import numpy as np
import pytest

from mtmb_ros.scenario import result as res
from mtmb_ros.scenario.command import check_command
from mtmb_ros.scenario.lockstep import ControllerSide, Observation


def test_known_saved_situation_reaches_f_max_with_its_hand_on_the_wall(evaluator, saved_situation):
    assert str(saved_situation.faults) == 'leg_right_1 amputated'
    r = evaluator.evaluate(saved_situation, 'right', (0.0, 1.0))
    assert r.status == res.TIMEOUT and r.fitness == 10.0
    x, z = r.reached['right']
    assert r.cells == (math.floor(x / 0.2), math.floor(z / 0.2))
    lo, hi = evaluator.cfg.scenario.command_bounds('right')
    assert np.all(np.array([x, z]) > lo - 0.3) and np.all(np.array([x, z]) < hi + 0.3)
    assert any('right hand on the wall' in e for e in r.events)


def test_known_bad_case_falls(evaluator, hopeless_situation):
    assert hopeless_situation.faults.amputated == 'leg_right_1_joint'
    r = evaluator.evaluate(hopeless_situation, 'right', (0.0, 1.0))
    assert r.fitness < 10.0
    assert r.status in (res.FALL, res.SELF_COLLISION, res.FORBIDDEN_WALL_CONTACT)


def test_same_inputs_same_result_bit_for_bit(evaluator, saved_situation, hopeless_situation):
    a = evaluator.evaluate(saved_situation, 'both', (0.3, 1.0, 0.6, 1.2))
    evaluator.evaluate(hopeless_situation, 'right', (-0.5, 0.5))   # anything in between
    b = evaluator.evaluate(saved_situation, 'both', (0.3, 1.0, 0.6, 1.2))
    da, db = a.to_dict(), b.to_dict()
    da.pop('wall_time')
    db.pop('wall_time')
    assert da == db


@pytest.mark.parametrize('hands,command,why', [
    ('right', (float('nan'), 1.0), 'NaN'),
    ('right', (0.0, float('inf')), 'NaN or infinite'),
    ('right', (0.0,), '2 values'),
    ('both', (0.0, 1.0), '4 values'),
    ('right', (2.0, 1.0), 'outside the bounds'),
    ('both', (0.0, 1.0, 0.0, 0.1), 'outside the bounds'),
    ('right', ('a', 1.0), 'not numeric'),
    ('left', (0.0, 1.0), "hands must be"),
])
def test_invalid_commands_are_not_simulated(evaluator, saved_situation, hands, command, why):
    steps_before = evaluator.simulator(saved_situation.faults).data.time
    r = evaluator.evaluate(saved_situation, hands, command)
    assert r.status == res.INVALID_COMMAND and r.fitness == 0.0 and r.cells is None
    assert why in r.events[0]
    assert evaluator.simulator(saved_situation.faults).data.time == steps_before


def test_right_task_takes_the_first_two_values_of_a_4d_command(evaluator, saved_situation):
    cmd, why = check_command((0.75, 0.75, 0.1, 0.2), 'right', evaluator.cfg.scenario)
    assert why is None and cmd == (0.75, 0.75)


@pytest.mark.parametrize('lookahead', [1, 16])     # 16: the list of computed steps stops at the failed QP
def test_qp_failure_ends_the_episode_with_a_status(evaluator, saved_situation, monkeypatch, lookahead):
    calls = {'n': 0}
    real = evaluator.ctl.solver.solve

    def failing(*args):
        calls['n'] += 1
        if calls['n'] > 50:
            return np.full(evaluator.ctl.nx, np.nan), False
        return real(*args)
    monkeypatch.setattr(evaluator.ctl.solver, 'solve', failing)
    r = evaluator.evaluate(saved_situation, 'right', (0.0, 1.0), lookahead=lookahead)
    assert r.status == res.CONTROLLER_FAILURE
    assert abs(r.fitness - (saved_situation.fault_time + 50 * evaluator.cfg.sim.control_dt)) < 1e-9


def _same_result(a, b):
    da, db = a.to_dict(), b.to_dict()
    da.pop('wall_time')
    db.pop('wall_time')
    assert da == db


@pytest.mark.parametrize('hands,command', [('right', (0.0, 1.0)), ('both', (0.3, 1.0, 0.6, 1.2))])
def test_computing_ahead_gives_the_step_by_step_result_bit_for_bit(evaluator, saved_situation, monkeypatch,
                                                                   hands, command):
    ref = evaluator.evaluate(saved_situation, hands, command)
    rollbacks = []
    real = evaluator.ctl.rollback
    monkeypatch.setattr(evaluator.ctl, 'rollback', lambda cp: (rollbacks.append(1), real(cp)))
    for n in (7, 16):      # 7: a first touch at a step that no list ends on
        _same_result(evaluator.evaluate(saved_situation, hands, command, lookahead=n), ref)
    if ref.reached:      # a first touch fell inside a list of computed steps at least once: the rollback ran
        assert rollbacks


def test_an_observation_out_of_sequence_is_refused(evaluator, saved_situation):
    side = ControllerSide(evaluator)
    side.start(saved_situation, 'right', (0.0, 1.0))
    side.compute_ahead(Observation(0, False, False))
    outs = side.compute_ahead(Observation(1, False, False), 8)
    assert [o.step for o in outs] == list(range(1, 9))
    with pytest.raises(ValueError, match='without a first touch'):
        side.compute_ahead(Observation(4, False, False), 8)       # a rollback that no touch explains
    with pytest.raises(ValueError, match='expected 9'):
        side.compute_ahead(Observation(12, False, False), 8)
    assert [o.step for o in side.compute_ahead(Observation(4, True, False), 8)] == list(range(4, 12))
    assert evaluator.ctl.in_contact('right')
