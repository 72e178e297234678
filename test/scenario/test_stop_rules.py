"""Stop rules: one episode run past the self-collision events gives the outcome of a run under each rule set."""

import pytest

from mtmb_ros.config import load_config
from mtmb_ros.experiment.situations import sample_situation
from mtmb_ros.qd.behavior import BehaviorSpace
from mtmb_ros.scenario import stop_rules
from mtmb_ros.scenario.episode import Evaluator

COMMANDS = [('right', (0.0, 1.0)), ('right', (-0.5, 0.5)), ('right', (0.75, 0.75)), ('right', (0.4, 1.6)),
            ('both', (0.3, 1.0, -0.3, 1.0)), ('both', (0.6, 0.6, 0.0, 1.4))]
BEHAVIOR = BehaviorSpace()


def _config(rule):
    # Every evaluator here simulates robot-robot contacts, so the physics is the same under every rule set.
    return load_config(overrides={'scenario': {'stop_rules': rule}, 'simulation': {'self_contacts': True}})


@pytest.fixture(scope='module')
def rule_evaluators():
    return {r: Evaluator(_config(r)) for r in stop_rules.RULE_SETS}


@pytest.fixture(scope='module')
def situations(rule_evaluators):
    # Drawn under the loosest rule set, so that every rule set's evaluator can run them.
    return [sample_situation(i, 0, rule_evaluators['none']) for i in (3, 6)]


def test_derived_outcomes_equal_runs_under_each_rule_set(rule_evaluators, situations):
    evaluator = Evaluator(_config('none'), all_rules=True)
    differ = 0
    for situation in situations:
        for hands, cmd in COMMANDS:
            r = evaluator.evaluate(situation, hands, cmd, all_rules=True)
            assert set(r.outcomes) == set(stop_rules.RULE_SETS)
            for rule, ev in rule_evaluators.items():
                run = ev.evaluate(situation, hands, cmd)
                o = r.outcomes[rule]
                assert (o.fitness, o.status) == (run.fitness, run.status), (situation.id, hands, cmd, rule)
                assert o.reached == run.reached
                assert o.cells == run.cells
                assert o.event in run.events or run.status == 'timeout'
            differ += len({(o.status, o.fitness) for o in r.outcomes.values()}) > 1
    assert differ > 0      # the rule sets disagree on some of these episodes (else nothing was tested)


def test_robot_meshes_without_self_contacts_is_the_same_rule(rule_evaluators, situations):
    """On D-Reflex's physics (no robot-robot forces) the robot-mesh rule detects the contacts.

    Up to the first one the motion is the same as with them, so its outcomes equal those of the self-contact
    physics, and the default physics' all-rules episode derives them too.
    """
    detecting = Evaluator(load_config(overrides={'scenario': {'stop_rules': 'robot_meshes'}}))
    default = Evaluator(load_config(), all_rules=True)
    situation = situations[0]
    stopped = 0
    for hands, cmd in COMMANDS:
        want = rule_evaluators['robot_meshes'].evaluate(situation, hands, cmd)
        got = detecting.evaluate(situation, hands, cmd)
        assert (got.fitness, got.status, got.reached, got.events) == (want.fitness, want.status, want.reached,
                                                                      want.events), (hands, cmd)
        o = default.evaluate(situation, hands, cmd, all_rules=True).outcomes['robot_meshes']
        assert (o.fitness, o.status) == (want.fitness, want.status), (hands, cmd)
        stopped += want.status == 'self_collision'
    assert stopped > 0      # the rule stopped some of these episodes (else nothing was detected)


def test_the_none_rule_is_the_all_rules_episode_itself(hopeless_situation):
    evaluator = Evaluator(load_config(), all_rules=True)
    r = evaluator.evaluate(hopeless_situation, 'right', (0.0, 1.0), all_rules=True)
    assert set(r.outcomes) == set(stop_rules.RULE_SETS)
    assert (r.outcomes['none'].status, r.outcomes['none'].fitness) == (r.status, r.fitness)


def test_all_rules_needs_an_evaluator_that_sees_every_rule(evaluator, hopeless_situation):
    # The default evaluator does not look for robot-mesh contacts: its robot_meshes outcome would be made up.
    with pytest.raises(ValueError, match='all_rules=True'):
        evaluator.evaluate(hopeless_situation, 'right', (0.0, 1.0), all_rules=True)


def test_a_tie_goes_to_the_event_checked_first():
    end = stop_rules.Event(10, 'contact', 'fall', 4.02, 'fall')
    first = {'robot_meshes': stop_rules.Event(10, 'robot_meshes', 'self_collision', 4.02, 'mesh'),
             'model_spheres': stop_rules.Event(9, 'model_spheres', 'self_collision', 4.018, 'spheres')}
    touches = {'right': (10, (0.1, 1.0))}
    assert stop_rules.derive(end, first, touches, ('right',), BEHAVIOR, 'robot_meshes').status == 'fall'
    o = stop_rules.derive(end, first, touches, ('right',), BEHAVIOR, 'model_spheres')
    assert o.status == 'self_collision' and o.fitness == 4.018 and o.reached == {} and o.cells is None
    gap = stop_rules.Event(9, 'height_gap', 'fall', 4.018, 'gap')
    assert stop_rules.derive(gap, first, touches, ('right',), BEHAVIOR, 'model_spheres').status == 'self_collision'


def test_unknown_rule_set_is_refused():
    with pytest.raises(ValueError, match='stop_rules'):
        load_config(overrides={'scenario': {'stop_rules': 'spheres'}})
    # robot_meshes no longer needs physical self-contacts: its evaluator detects them.
    ev = Evaluator(load_config(overrides={'scenario': {'stop_rules': 'robot_meshes'}}))
    assert ev.simulator(None).sees_self_contacts and not ev.cfg.sim.self_contacts


def test_an_episode_watching_some_rule_sets_gives_their_outcomes_of_the_full_one(situations):
    # The campaign's shared episodes watch its rule sets only: the same outcomes, without the robot-mesh pass.
    full = Evaluator(load_config(), all_rules=True)
    some = Evaluator(load_config(), all_rules=('none', 'arm_spheres'))
    assert not some.detect_self and full.detect_self
    for hands, cmd in COMMANDS[::2]:
        a = full.evaluate(situations[0], hands, cmd, all_rules=True)
        b = some.evaluate(situations[0], hands, cmd, all_rules=True)
        assert set(b.outcomes) == {'none', 'arm_spheres'}
        assert {r: b.outcomes[r] for r in b.outcomes} == {r: a.outcomes[r] for r in b.outcomes}
    with pytest.raises(ValueError, match='stop_rules'):
        Evaluator(load_config(), all_rules=('none', 'elbows'))
