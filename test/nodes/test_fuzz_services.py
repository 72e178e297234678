"""Property-based requests to every service of every node (hypothesis, fixed seed, bounded).

Each generated request must get an answer within a deadline, the node must stay alive, a refusal must name
the problem (never the last-resort ``internal error``), and nothing may be written outside the optimizer's
results root. The optimizer runs on the analytic family with no workers (``workers: [/nobody]``), so a valid
start only opens its folder; it is stopped at once. The Talos worker gets malformed situations (refused before
any physics), or the one situation it has prepared with commands that are invalid or episodes of a few steps.
Together at least 1,000 requests (counted, and checked by the last test).
"""

import json
import math
import os
import time

from hypothesis import given, HealthCheck, settings, strategies as st
import pytest
from ros_session import start_node_process, stop_process_group, wait_for_node

from mtmb_interfaces.msg import ContactTargets, ExperimentStatus, Fault, Situation
from mtmb_interfaces.srv import GetStatus, ResetScenario, RunEpisode, StartExperiment, StopExperiment

COUNT = {}
HOUSEKEEPING = 'housekeeping'   # the test's own polls between requests: not counted among the requests tried
CHARS = st.characters(codec='utf-8', exclude_characters='\x00')     # what a ROS string can carry


def text(**kw):
    return st.text(alphabet=CHARS, **kw)


SETTINGS = dict(deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture,
                                       HealthCheck.data_too_large])
ANSWER_TIMEOUT = 20.0     # s; a loaded 2-core machine, and a Talos worker that may be preparing a situation


class Caller:
    """Persistent service clients of the test node (created and matched once per service)."""

    def __init__(self, ros_client):
        self.node, self.ex = ros_client
        self.clients = {}

    def client(self, srv_type, name):
        if name not in self.clients:
            cli = self.node.create_client(srv_type, name)
            end = time.monotonic() + 60
            while not cli.service_is_ready():
                assert time.monotonic() < end, f'{name} not available'
                self.ex.spin_once(timeout_sec=0.05)
            settle = time.monotonic() + 0.5      # let the response writer match too
            while time.monotonic() < settle:
                self.ex.spin_once(timeout_sec=0.05)
            self.clients[name] = cli
        return self.clients[name]

    def call(self, srv_type, name, request, kind):
        fut = self.client(srv_type, name).call_async(request)
        end = time.monotonic() + ANSWER_TIMEOUT
        while not fut.done():
            assert time.monotonic() < end, f'{name}: no answer in {ANSWER_TIMEOUT} s to {request}'
            self.ex.spin_once(timeout_sec=0.01)
        COUNT[kind] = COUNT.get(kind, 0) + 1
        return fut.result()

    def close(self):
        for cli in self.clients.values():
            self.node.destroy_client(cli)


@pytest.fixture(scope='module')
def places(tmp_path_factory):
    """Make the results root, a folder outside it, and the things a request may point at."""
    root = str(tmp_path_factory.mktemp('fuzz-root'))
    outside = str(tmp_path_factory.mktemp('fuzz-outside'))
    os.symlink(outside, os.path.join(root, 'link-out'))
    os.makedirs(os.path.join(root, 'foreign'))
    with open(os.path.join(root, 'a-file'), 'w') as f:
        f.write('not a folder\n')
    cfg = os.path.join(str(tmp_path_factory.mktemp('fuzz-cfg')), 'optimizer.yaml')
    with open(cfg, 'w') as f:
        json.dump({'experiment': {'family': 'analytic', 'results_root': root}}, f)
    return {'root': root, 'outside': outside, 'config': cfg}


@pytest.fixture(scope='module')
def nodes(places, composed_worker):
    """Start the optimizer (/fz) and an analytic worker (/fz_a); the composed Talos worker is conftest's (/w0)."""
    procs = {
        'optimizer': start_node_process('mtmb_ros.nodes.optimizer_node', '/fz', '-p', f'config:={places["config"]}',
                                        '-p', "workers:=['/nobody']", '-p', f'results_root:={places["root"]}'),
        'analytic': start_node_process('mtmb_ros.nodes.analytic_worker', '/fz_a'),
        'worker': composed_worker[1]}
    try:
        wait_for_node('/fz/optimizer_node', timeout=60, proc=procs['optimizer'])
        wait_for_node('/fz_a/analytic_worker', timeout=60, proc=procs['analytic'])
        yield procs
    finally:
        for k in ('optimizer', 'analytic'):
            stop_process_group(procs[k])


@pytest.fixture(scope='module')
def caller(ros_client, nodes):
    c = Caller(ros_client)
    yield c
    c.close()


def outside_snapshot(places):
    """Return what exists outside the root where a request could have written.

    That is the outside folder's tree, and results files in the system folders named by the strategies.
    """
    tree = sorted(os.path.relpath(os.path.join(d, f), places['outside'])
                  for d, dirs, files in os.walk(places['outside']) for f in dirs + files)
    marks = sorted(p for base in ('/', '/etc', '/root', '/tmp', os.path.dirname(places['root']))
                   for name in ('identity.json', 'config.yaml', 'evaluations.jsonl', 'situations.json')
                   for p in [os.path.join(base, name)] if os.path.exists(p))
    return tree, marks


def assert_alive(nodes):
    for name, proc in nodes.items():
        assert proc.poll() is None, f'the {name} process died'


# -- strategies --------------------------------------------------------------------------------------------
JUNK = st.one_of(st.none(), st.booleans(), st.integers(-2 ** 70, 2 ** 70), st.floats(allow_nan=True),
                 text(max_size=12), st.lists(st.integers(-3, 3), max_size=3),
                 st.dictionaries(text(max_size=5), st.integers(), max_size=2))


def path_strategy(places):
    root, out = places['root'], places['outside']
    return st.one_of(
        st.sampled_from(['', '/', '..', '../..', '../../etc', '/etc', '/root', '/dev/null', '/tmp', out,
                         os.path.join(out, 'sub'), os.path.join(root, 'link-out', 'x'), os.path.join(root, 'foreign'),
                         os.path.join(root, 'a-file'), os.path.join(root, 'a-file', 'x'), root,
                         os.path.join(root, '..', 'escape'), os.path.join(root, 'ok', 'deeper'), 'results',
                         'relative/inside']),
        st.builds(lambda t: os.path.join(root, t), text(min_size=1, max_size=10)),
        text(max_size=20))


def experiment_section(places):
    values = {
        'algorithm': st.one_of(st.sampled_from(['mtmb', 'random', 'grid', 'taskwise', 'cmaes']), JUNK),
        'budget': st.one_of(st.integers(1, 60), JUNK),
        'situations': st.one_of(st.integers(1, 4), st.just(1000000), JUNK),
        'seed': st.one_of(st.integers(0, 5), JUNK),
        'situation_seed': st.one_of(st.integers(0, 5), JUNK),
        'hands': st.one_of(st.sampled_from([['right'], ['both'], ['right', 'both'], ['left'], []]), JUNK),
        'family': st.one_of(st.just('analytic'), st.just('pendulum'), JUNK),     # never talos: no physics here
        'results_root': st.one_of(path_strategy(places), JUNK),
        'checkpoint_every': st.one_of(st.integers(1, 5), JUNK),
        'worker_retries': st.one_of(st.integers(0, 3), JUNK),
        'episode_timeout': st.one_of(st.floats(0.1, 100), JUNK),
        'nonsense': JUNK,
    }
    return st.fixed_dictionaries({}, optional=values)


def config_yaml(places):
    sections = st.fixed_dictionaries({}, optional={
        'experiment': st.one_of(experiment_section(places), JUNK),
        'algorithms': st.one_of(st.fixed_dictionaries({}, optional={
            'grid': st.one_of(st.fixed_dictionaries({}, optional={'mode': JUNK, 'counts': JUNK}), JUNK),
            'mtmb': st.one_of(st.fixed_dictionaries({}, optional={'init_elites': JUNK}), JUNK),
            'taskwise': st.one_of(st.fixed_dictionaries({}, optional={'init_elites': JUNK}), JUNK),
            'cmaes': JUNK}), JUNK),
        'variation': st.one_of(st.fixed_dictionaries({}, optional={'operator': JUNK, 'sbx_eta': JUNK}), JUNK),
        'simulation': st.one_of(st.fixed_dictionaries({}, optional={'friction': JUNK, 'timestep': JUNK}), JUNK),
        'launch': JUNK, 'compare': JUNK, 'bogus': JUNK})

    def dump(d):
        return json.dumps(d, default=str).replace('NaN', '.nan').replace('Infinity', '.inf')
    return st.one_of(
        st.just(''), sections.map(dump), text(max_size=40),
        st.sampled_from(['experiment: 5', 'experiment: [1, 2]', 'experiment: [1, 2', '- 1', '{a: }}', '"',
                         '[' * 3000, 'a: ' * 2000 + '1', '{experiment: {budget: 1e999}}', 'experiment: !!python/none',
                         '&a [*a]', '? [1, 2]\n: 3', 'experiment: {budget: 0x10}']),
        st.integers(1, 200).map(lambda n: '{x: ' * n + '1' + '}' * n))


def start_request(places):
    return st.builds(
        lambda a, b, s, seed, y, d: StartExperiment.Request(algorithm=a, budget=b, situations=s, seed=seed,
                                                            config_yaml=y, results_dir=d),
        st.one_of(st.sampled_from(['', 'mtmb', 'random', 'grid', 'taskwise', 'cmaes']), text(max_size=12)),
        st.one_of(st.just(0), st.integers(1, 60), st.integers(0, 2 ** 64 - 1)),
        st.one_of(st.just(0), st.integers(1, 4), st.integers(0, 2 ** 32 - 1)),
        st.one_of(st.just(0), st.integers(0, 2 ** 64 - 1)),
        config_yaml(places), path_strategy(places))


FLOATS = st.floats(allow_nan=True, allow_infinity=True, width=64)
BAD_FLOATS = st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308])


def point(m, xyz):
    m.x, m.y, m.z = xyz
    return m


def base_situation():
    """Situation 2 of seed 0 (the one test_worker saves), as a message; built once."""
    from mtmb_ros.config import load_config
    from mtmb_ros.experiment.situations import sample_situation
    from mtmb_ros.nodes import convert
    from mtmb_ros.scenario.episode import Evaluator
    if 'base' not in COUNT:
        COUNT['base'] = convert.situation_to_msg(sample_situation(2, 0, Evaluator(load_config())))
    return COUNT['base']


def malformed_situation(draw):
    """Return a copy of the base situation with at least one field that no sim node may accept."""
    import copy
    m = copy.deepcopy(base_situation())
    kind = draw(st.sampled_from(['offset', 'wall', 'fault_kind', 'fault_joint', 'fault_time', 'many']))
    if kind in ('offset', 'many'):
        point(m.right_hand_offset if draw(st.booleans()) else m.left_hand_offset,
              (draw(BAD_FLOATS), draw(FLOATS), draw(FLOATS)))
    if kind in ('wall', 'many'):
        m.wall.distance = draw(st.one_of(BAD_FLOATS, st.floats(-10, 0.02)))
        m.wall.angle = draw(FLOATS)
    if kind in ('fault_kind', 'many'):
        m.faults = [Fault(joint='leg_right_4_joint', kind=draw(st.one_of(st.just(0), st.integers(4, 255))))]
    if kind in ('fault_joint', 'many'):
        m.faults = list(m.faults) + [Fault(joint=draw(text(max_size=30)), kind=Fault.PASSIVE)]
    if kind in ('fault_time', 'many'):
        m.fault_time = draw(st.one_of(st.floats(10.0, 1e300), st.just(math.inf)))
    return m


@st.composite
def run_episode_request(draw):
    good = draw(st.booleans())
    situation = base_situation() if good else malformed_situation(draw)
    hands = draw(st.one_of(st.sampled_from([ContactTargets.HANDS_RIGHT, ContactTargets.HANDS_BOTH]),
                           st.integers(0, 255)))
    command = draw(st.one_of(st.lists(FLOATS, max_size=6), st.lists(st.floats(-0.7, 1.7), min_size=2, max_size=4)))
    # Never 0 (the full 10 s): at most a few control steps of physics when everything else is valid.
    max_time = draw(st.sampled_from([4.004, 4.01, math.nan, math.inf, -1.0, 1e5, 3.0, 4.0]))
    return RunEpisode.Request(situation=situation, hands=hands, command=command, max_time=max_time), not good


@st.composite
def reset_request(draw):
    good = draw(st.integers(0, 4)) == 0
    situation = base_situation() if good else malformed_situation(draw)
    return ResetScenario.Request(situation=situation, hands=draw(st.integers(0, 255))), not good


@st.composite
def analytic_request(draw):
    m = Situation(id=draw(st.integers(0, 2 ** 32 - 1)), seed=draw(st.integers(0, 2 ** 64 - 1)))
    return RunEpisode.Request(situation=m, hands=draw(st.integers(0, 255)),
                              command=draw(st.lists(FLOATS, max_size=6)), max_time=draw(FLOATS))


# -- the properties ----------------------------------------------------------------------------------------
def wait_not_busy(caller):
    end = time.monotonic() + 60
    while True:
        st_ = caller.call(GetStatus, '/fz/get_status', GetStatus.Request(), HOUSEKEEPING).status
        if st_.state not in (ExperimentStatus.STATE_RUNNING, ExperimentStatus.STATE_STOPPING):
            return st_
        assert time.monotonic() < end, f'the optimizer stays {st_.state}: {st_.message}'
        time.sleep(0.05)


def settle(caller):
    """Stop whatever experiment the optimizer still holds, and wait until it is free."""
    st_ = caller.call(GetStatus, '/fz/get_status', GetStatus.Request(), HOUSEKEEPING).status
    if st_.state in (ExperimentStatus.STATE_RUNNING, ExperimentStatus.STATE_STOPPING):
        caller.call(StopExperiment, '/fz/stop_experiment', StopExperiment.Request(), HOUSEKEEPING)
        wait_not_busy(caller)


def test_start_experiment_requests(caller, nodes, places):
    before = outside_snapshot(places)
    started = []

    @settings(max_examples=420, **SETTINGS)
    @given(start_request(places))
    def check(req):
        # Examples are independent: one that failed midway (Hypothesis then replays it to shrink) may have left
        # an experiment running, and every later start would be refused for that instead of its own reason.
        settle(caller)
        r = caller.call(StartExperiment, '/fz/start_experiment', req, 'start_experiment')
        assert r.message, 'an answer without a message'
        assert not r.message.startswith('internal error'), r.message
        if r.success:
            started.append(r.results_dir)
            assert os.path.realpath(r.results_dir).startswith(os.path.realpath(places['root']) + os.sep)
            s = caller.call(StopExperiment, '/fz/stop_experiment', StopExperiment.Request(), 'stop_experiment')
            assert s.success, s.message
            wait_not_busy(caller)
        else:
            assert 'an experiment is' not in r.message, r.message    # each start was stopped
        assert_alive(nodes)
        assert outside_snapshot(places) == before
    check()
    assert started, 'no generated request was valid: the strategy tests refusals only'
    # A folder the project wrote resumes; one started above is enough.
    r = caller.call(StartExperiment, '/fz/start_experiment', StartExperiment.Request(results_dir=started[0]),
                    'start_experiment')
    assert r.success and 'resuming' in r.message, r.message
    caller.call(StopExperiment, '/fz/stop_experiment', StopExperiment.Request(), 'stop_experiment')
    wait_not_busy(caller)


def test_stop_and_status_requests_at_any_time(caller, nodes):
    for _ in range(25):
        s = caller.call(StopExperiment, '/fz/stop_experiment', StopExperiment.Request(), 'stop_experiment')
        assert not s.success and 'no experiment is running' in s.message
        caller.call(GetStatus, '/fz/get_status', GetStatus.Request(), 'get_status')
    assert_alive(nodes)


@settings(max_examples=200, **SETTINGS)
@given(req=analytic_request())
def test_analytic_worker_run_episode_requests(caller, nodes, req):
    r = caller.call(RunEpisode, '/fz_a/run_episode', req, 'analytic run_episode')
    assert r.success or (r.message and not r.message.startswith('internal error')), r.message
    assert_alive(nodes)


@settings(max_examples=250, **SETTINGS)
@given(case=run_episode_request())
def test_sim_node_run_episode_requests(caller, nodes, case):
    req, malformed = case
    r = caller.call(RunEpisode, '/w0/run_episode', req, 'sim run_episode')
    if malformed:
        assert not r.success, 'a malformed situation was accepted'
    assert r.success or (r.message and not r.message.startswith('internal error')), r.message
    assert_alive(nodes)


@settings(max_examples=120, **SETTINGS)
@given(case=reset_request())
def test_sim_node_reset_scenario_requests(caller, nodes, case):
    req, malformed = case
    r = caller.call(ResetScenario, '/w0/reset_scenario', req, 'sim reset_scenario')
    if malformed:
        assert not r.success, 'a malformed situation was accepted'
    assert r.success or (r.message and not r.message.startswith('internal error')), r.message
    assert_alive(nodes)


def parameter_value(draw):
    from rcl_interfaces.msg import ParameterType, ParameterValue
    kind = draw(st.sampled_from(['bool', 'int', 'double', 'string', 'ints', 'doubles', 'strings', 'unset']))
    v = ParameterValue()
    if kind == 'bool':
        v.type, v.bool_value = ParameterType.PARAMETER_BOOL, draw(st.booleans())
    elif kind == 'int':
        v.type, v.integer_value = ParameterType.PARAMETER_INTEGER, draw(st.integers(-2 ** 63, 2 ** 63 - 1))
    elif kind == 'double':
        v.type, v.double_value = ParameterType.PARAMETER_DOUBLE, draw(FLOATS)
    elif kind == 'string':
        v.type, v.string_value = ParameterType.PARAMETER_STRING, draw(text(max_size=30))
    elif kind == 'ints':
        v.type, v.integer_array_value = ParameterType.PARAMETER_INTEGER_ARRAY, draw(st.lists(st.integers(-9, 9)))
    elif kind == 'doubles':
        v.type, v.double_array_value = ParameterType.PARAMETER_DOUBLE_ARRAY, draw(st.lists(FLOATS, max_size=3))
    elif kind == 'strings':
        v.type, v.string_array_value = ParameterType.PARAMETER_STRING_ARRAY, draw(st.lists(text(max_size=8),
                                                                                           max_size=3))
    return v


@st.composite
def set_parameters_request(draw):
    from rcl_interfaces.msg import Parameter
    from rcl_interfaces.srv import SetParameters
    names = st.one_of(st.sampled_from(['step_timeout', 'ready_timeout', 'monitor_every', 'config', 'workers',
                                       'progress_period', 'results_root', 'allow_results_outside_root',
                                       'use_sim_time', 'delay', 'lookahead', 'hand_weight', 'viewer_rate']),
                      text(max_size=20))
    target = draw(st.sampled_from(['/fz/optimizer_node', '/w0/sim_node', '/w0/wbc_node', '/fz_a/analytic_worker']))
    params = [Parameter(name=draw(names), value=parameter_value(draw)) for _ in range(draw(st.integers(1, 3)))]
    return target, SetParameters.Request(parameters=params)


@settings(max_examples=80, **SETTINGS)
@given(case=set_parameters_request())
def test_set_parameters_requests(caller, nodes, case):
    from rcl_interfaces.srv import SetParameters
    target, req = case
    r = caller.call(SetParameters, f'{target}/set_parameters', req, 'set_parameters')
    assert len(r.results) == len(req.parameters)
    assert_alive(nodes)


def test_zz_the_talos_worker_still_runs_an_episode(caller, nodes, ros_client):
    # After all of that (the fuzzed parameters set back), a short real episode still runs to its result.
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from mtmb_interfaces.msg import EpisodeResult
    from mtmb_ros.nodes.episode_client import EpisodeClient
    node, ex = ros_client
    reset = [Parameter(name=k, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=v))
             for k, v in (('step_timeout', 2.0), ('ready_timeout', 60.0))]
    r = caller.call(SetParameters, '/w0/sim_node/set_parameters', SetParameters.Request(parameters=reset),
                    'set_parameters')
    assert all(x.successful for x in r.results)
    client = EpisodeClient(node, '/w0')
    client.wait_ready(ex)
    result = client.run(ex, base_situation(), ContactTargets.HANDS_RIGHT, (0.3, 1.0), max_time=4.1, timeout=120)
    assert result.status != EpisodeResult.STATUS_WORKER_TIMEOUT and result.fitness >= 4.0
    assert_alive(nodes)


def test_zz_at_least_a_thousand_requests(nodes):
    counts = {k: v for k, v in COUNT.items() if k not in ('base', HOUSEKEEPING)}
    total = sum(counts.values())
    print(json.dumps({'fuzz': 'services', 'requests': total, 'per_service': counts}))
    assert total >= 1000, counts
    assert_alive(nodes)
