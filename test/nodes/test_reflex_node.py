"""reflex_node over ROS: select_contact answers from a small analytic model, refuses bad input, stays up."""

import math
import os
import time

import numpy as np
import pytest
from ros_session import run_mtmb, start_node_process, stop_process_group, wait_for_node

from mtmb_interfaces.msg import ContactTargets
from mtmb_interfaces.srv import SelectContact

from mtmb_ros.reflex import candidates as cand
from mtmb_ros.reflex import data, features as feat, model, published, training
from mtmb_ros.studies.reflex import evaluation

pytestmark = pytest.mark.ros
NS = '/reflex'


@pytest.fixture(scope='module')
def model_file(tmp_path_factory):
    """Train a small reflex on 3 analytic situations (30 evaluations per task); return its file, a situation."""
    root = tmp_path_factory.mktemp('reflex-node')
    fam = evaluation.Family('analytic')
    r = evaluation.train_chunk((fam, str(root / 'train'), 7, 3, 30 * 2 * 3, str(root / '.situations')))
    seed, names, feats = evaluation.read_features(r['folder'])
    from mtmb_ros.experiment import results as res
    ts = data.from_log_rows(res.read_log(str(root / 'train' / res.LOG)), lambda k: feats.get(k[1]), seed, names,
                            fam.f_max, 'analytic')
    sc = fam.cfg.scenario
    m = training.train(ts, {'right': cand.grid('right', sc, 11), 'both': cand.grid('both', sc, 4)}, estimator='hgb')
    path = str(root / 'reflex.joblib')
    m.save(path)
    return path, ts.features[0]


@pytest.fixture(scope='module')
def reflex_node(model_file):
    proc = start_node_process('mtmb_ros.nodes.reflex_node', NS, '-p', f'model:={model_file[0]}')
    try:
        wait_for_node(f'{NS}/reflex_node', timeout=60.0, proc=proc)
        yield proc
    finally:
        stop_process_group(proc)


def call(ros_client, request, name=f'{NS}/select_contact', timeout=20.0):
    node, ex = ros_client
    cli = node.create_client(SelectContact, name)
    try:
        end = time.monotonic() + 120     # discovery of a new node's service is slow on a loaded machine
        while not cli.service_is_ready():
            assert time.monotonic() < end, f'{name} not available'
            ex.spin_once(timeout_sec=0.05)
        fut = cli.call_async(request)
        end = time.monotonic() + timeout
        while not fut.done():
            assert time.monotonic() < end, 'no answer'
            ex.spin_once(timeout_sec=0.005)
        return fut.result()
    finally:
        node.destroy_client(cli)


def test_select_contact_answers_in_milliseconds(reflex_node, model_file, ros_client):
    path, x = model_file
    m = model.load_model(path)
    expected = m.select(x)
    resp = call(ros_client, SelectContact.Request(features=list(x), feature_names=list(feat.ANALYTIC_NAMES)))
    assert resp.success, resp.message
    assert list(resp.right_command) == pytest.approx(expected.right.command)
    assert list(resp.both_command) == pytest.approx(expected.both.command)
    assert resp.right_probability == pytest.approx(expected.right.probability)
    assert resp.both_probability == pytest.approx(expected.both.probability)
    best = ContactTargets.HANDS_BOTH if expected.best.hands == 'both' else ContactTargets.HANDS_RIGHT
    assert resp.best_hands == best and resp.compute_time > 0
    # Round trips on one client (what a robot's reflex would do). The bound holds on a loaded machine (a 2-core
    # one with both cores busy at normal priority gave a 345 ms median at nice 19, for about 2 ms of CPU); the
    # default OpenMP team, whose threads spin there, cost over 100 s per call.
    node, ex = ros_client
    cli = node.create_client(SelectContact, f'{NS}/select_contact')
    while not cli.service_is_ready():
        ex.spin_once(timeout_sec=0.05)
    times = []
    for _ in range(30):
        t0 = time.perf_counter()
        fut = cli.call_async(SelectContact.Request(features=list(x)))
        while not fut.done():
            ex.spin_once(timeout_sec=0.001)
        times.append(time.perf_counter() - t0)
        assert fut.result().success
    node.destroy_client(cli)
    assert np.median(times) < 2.0, times


def test_bad_requests_get_a_reason_and_the_node_stays_up(reflex_node, model_file, ros_client):
    _, x = model_file
    cases = [
        (SelectContact.Request(), 'empty situation'),
        (SelectContact.Request(features=[math.nan] + list(x[1:])), 'NaN or infinite values (margin_x)'),
        (SelectContact.Request(features=list(x[:2])), 'expects 6 features'),
        (SelectContact.Request(features=list(x), feature_names=['a'] * 6), 'feature names differ'),
        (SelectContact.Request(posture_q=[0.0] * 32, base_pose=[0, 0, 1, 1, 0, 0, 0], wall_distance=0.7),
         'expects 6 features'),
        (SelectContact.Request(posture_q=[0.0] * 32, base_pose=[0, 0, 1]), 'base pose has 7 values'),
    ]
    for req, message in cases:
        resp = call(ros_client, req)
        assert not resp.success and resp.message.startswith('bad situation: ') and message in resp.message, \
            (message, resp.message)
    assert reflex_node.poll() is None
    assert call(ros_client, SelectContact.Request(features=list(x))).success


def test_model_parameter_refuses_an_unusable_file(reflex_node, model_file, tmp_path):
    r = run_mtmb('param', 'set', f'{NS}/reflex_node', 'model', str(tmp_path / 'missing.joblib'), timeout=60)
    assert r.returncode == 1 and 'Setting parameter failed: model file' in r.stderr, (r.stdout, r.stderr)
    assert 'does not exist' in r.stderr
    r = run_mtmb('param', 'get', f'{NS}/reflex_node', 'model', timeout=60, check=0)
    assert model_file[0] in r.stdout


def test_mtmb_service_call(reflex_node, model_file):
    _, x = model_file
    values = ', '.join(repr(float(v)) for v in x)
    r = run_mtmb('service', 'call', f'{NS}/select_contact', 'mtmb_interfaces/srv/SelectContact',
                 f'{{features: [{values}]}}', timeout=60, check=0)
    assert 'success=True' in r.stdout and 'right_command=[' in r.stdout, r.stdout


def test_a_node_without_a_usable_model_answers_why(model_file, ros_client):
    _, x = model_file
    proc = start_node_process('mtmb_ros.nodes.reflex_node', '/reflex_none', '-p', 'model:=/nonexistent.joblib')
    try:
        wait_for_node('/reflex_none/reflex_node', timeout=60.0, proc=proc)
        resp = call(ros_client, SelectContact.Request(features=list(x)), name='/reflex_none/select_contact')
        assert not resp.success and "no model: model file '/nonexistent.joblib' does not exist" in resp.message
        assert proc.poll() is None
    finally:
        stop_process_group(proc)


@pytest.mark.skipif(not published.model_path(), reason='no published reflex model in this tree yet')
def test_a_node_given_no_model_serves_the_published_one_on_a_held_out_situation(ros_client):
    from mtmb_ros.studies.reflex import store
    path = published.model_path()
    m = model.load_model(path)
    key = evaluation.Family('talos', os.path.join(published.FOLDER, '..', '..', '..', 'config', 'reflex.yaml')).key()
    x = np.asarray(store.read(os.path.join(published.FOLDER, 'store'), key, 1010, 21, 4)[0]['features'])
    expected = m.select(x)
    proc = start_node_process('mtmb_ros.nodes.reflex_node', '/reflex_default')
    try:
        wait_for_node('/reflex_default/reflex_node', timeout=60.0, proc=proc)
        resp = call(ros_client, SelectContact.Request(features=list(x), feature_names=list(m.feature_names)),
                    name='/reflex_default/select_contact', timeout=60.0)
        assert resp.success, resp.message
        assert list(resp.right_command) == pytest.approx(expected.right.command)
        assert list(resp.both_command) == pytest.approx(expected.both.command)
        assert len(m.candidates['right']) == 441          # D-Reflex's 21 x 21 grid, as in its figures
    finally:
        stop_process_group(proc)
