"""A new stop rule is one class and one registration: the episodes stop on it and derive its outcome."""

from typing import Optional

import pytest

from mtmb_ros.config import load_config
from mtmb_ros.experiment.situations import sample_situation
from mtmb_ros.scenario import stop_rules
from mtmb_ros.scenario.episode import Evaluator

COMMANDS = [('right', (0.0, 1.0)), ('both', (0.3, 1.0, -0.3, 1.0))]
MAX_TIME = 5.0          # s: a second after the fault, enough for the rule below


class HalfSecond(stop_rules.StopRule):
    """A rule as a contributor writes one: a self-collision half a second after the fault, whatever happens."""

    name, words = 'half_second', 'half a second'

    def fire(self, probe: stop_rules.Probe) -> Optional[str]:
        return 'the test rule' if probe.t >= 4.5 - 1e-9 else None


def test_the_paper_rules_keep_their_names_and_order():
    assert stop_rules.RULE_SETS == ('arm_spheres', 'model_spheres', 'none', 'robot_meshes')
    assert stop_rules.ORDER == ('diverged', 'contact', 'robot_meshes', 'model_spheres', 'arm_spheres', 'height_gap',
                                'controller_failure', 'timeout')
    with pytest.raises(ValueError, match='once'):
        stop_rules.register(type('Again', (stop_rules.StopRule,), {'name': 'arm_spheres'}))


def test_a_registered_rule_stops_episodes_and_an_all_rules_episode_derives_its_outcome():
    with stop_rules.registered(HalfSecond):         # the one registration line (a module would use @register)
        assert 'half_second' in stop_rules.RULE_SETS
        assert stop_rules.ORDER.index('arm_spheres') < stop_rules.ORDER.index('half_second') \
            < stop_rules.ORDER.index('height_gap')
        every = Evaluator(load_config(), all_rules=['half_second', 'none'])
        alone = Evaluator(load_config(overrides={'scenario': {'stop_rules': 'half_second'}}))
        situation = sample_situation(3, 0, every)
        assert 'half_second' not in situation.prefault     # it fires after the fault only
        stopped = 0
        for hands, cmd in COMMANDS:
            run = alone.evaluate(situation, hands, cmd, max_time=MAX_TIME)
            both = every.evaluate(situation, hands, cmd, max_time=MAX_TIME, all_rules=True)
            assert set(both.outcomes) == {'half_second', 'none'}
            o = both.outcomes['half_second']
            assert (o.fitness, o.status) == (run.fitness, run.status)
            assert o.cells == run.cells
            assert both.outcomes['none'].fitness == both.fitness
            if run.status == 'self_collision':
                stopped += 1
                assert run.fitness == pytest.approx(4.5) and o.event in run.events
                assert o.event == 'self_collision (half a second) at 4.500 s: the test rule'
        assert stopped > 0          # the rule stopped an episode (else nothing was tested)
    assert 'half_second' not in stop_rules.RULE_SETS and 'half_second' not in stop_rules.ORDER
    with pytest.raises(ValueError, match='stop_rules must be one of'):
        load_config(overrides={'scenario': {'stop_rules': 'half_second'}})


class Counted(HalfSecond):
    """The half-second rule, counting how often an episode asks it."""

    name, words = 'counted', 'counted'
    calls = 0

    def fire(self, probe: stop_rules.Probe) -> Optional[str]:
        type(self).calls += 1
        return super().fire(probe)


def test_a_rule_that_fired_is_not_asked_again_and_one_that_is_not_active_stops_nothing():
    ev = Evaluator(load_config())                   # stop_rules: none
    situation = sample_situation(3, 0, ev)
    plain = [ev.evaluate(situation, hands, cmd, max_time=MAX_TIME) for hands, cmd in COMMANDS]
    with stop_rules.registered(Counted):
        for (hands, cmd), before in zip(COMMANDS, plain):
            Counted.calls = 0
            run = ev.evaluate(situation, hands, cmd, max_time=MAX_TIME)
            assert (run.status, run.fitness, run.cells) == (before.status, before.fitness, before.cells)
            steps = int(round((run.fitness - situation.fault_time) / ev.cfg.sim.control_dt))
            # Asked at every control period up to its first event (step 250, at 4.5 s), then no more.
            assert Counted.calls == min(steps, 250) and steps > 250
