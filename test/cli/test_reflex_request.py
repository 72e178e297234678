"""``mtmb reflex request``: a sampled situation's select_contact request, printed and sent to a reflex_node."""

import shlex

import numpy as np
import pytest
from ros_session import mtmb_inproc, run_mtmb, start_node_process, stop_process_group, wait_for_node

from mtmb_interfaces.srv import SelectContact

from mtmb_ros import msg_yaml
from mtmb_ros.cli.main import build_parser
from mtmb_ros.config import load_config
from mtmb_ros.experiment.situations import sample_situation
from mtmb_ros.reflex import features as feat, model, published
from mtmb_ros.scenario.episode import Evaluator

pytestmark = pytest.mark.ros
NS = '/reflex_request'
SEED, INDEX = 3, 0


@pytest.fixture(scope='module')
def situation_features():
    """Return the features of situation INDEX of SEED at its fault time, computed here without the command."""
    return feat.situation_features(sample_situation(INDEX, SEED, Evaluator(load_config())))


def test_the_printed_request_is_the_situation_at_its_fault_time(situation_features, capsys):
    code, out = mtmb_inproc('reflex', 'request', '--situation-seed', SEED, '--index', INDEX)
    assert code == 0
    request = msg_yaml.yaml_to_msg(SelectContact.Request, out)    # the YAML `mtmb service call` takes
    assert len(request.posture_q) == 32 and len(request.base_pose) == 7
    x = feat.talos_features(request.posture_q, request.base_pose, request.wall_distance, request.wall_angle)
    assert np.array_equal(x, situation_features)      # bit for bit: floats print in full
    assert f'situation {INDEX} of seed {SEED} at its fault time (4 s)' in capsys.readouterr().err


def test_bad_input_is_one_error_line(capsys):
    code, _ = mtmb_inproc('reflex', 'request', '--situation-seed', SEED, '--index', -1)
    err = capsys.readouterr().err
    assert code == 1 and err == 'mtmb: error: --index must be >= 0, got -1\n'
    code, _ = mtmb_inproc('reflex', 'request', '--situation-seed', SEED, '--index', 0, '--config', '/no/file.yaml')
    err = capsys.readouterr().err
    assert code == 1 and err.startswith('mtmb: error: config: ') and err.count('\n') == 1


@pytest.fixture(scope='module')
def reflex_node():
    if not published.model_path():
        pytest.skip('no published model in this tree')
    proc = start_node_process('mtmb_ros.nodes.reflex_node', NS)      # serves the published model
    try:
        wait_for_node(f'{NS}/reflex_node', timeout=60.0, proc=proc)
        yield proc
    finally:
        stop_process_group(proc)


def test_send_answers_with_the_published_models_pick_and_its_render_commands(reflex_node, situation_features):
    r = run_mtmb('reflex', 'request', '--situation-seed', SEED, '--index', INDEX, '--send',
                 '--service', f'{NS}/select_contact', '--timeout', 120, timeout=240)
    assert r.returncode == 0, r.stderr
    expected = model.load_model(published.model_path()).select(situation_features)
    lines = r.stdout.splitlines()
    renders = [line for line in lines if line.startswith('mtmb render ')]
    response = msg_yaml.yaml_to_msg(SelectContact.Response, '\n'.join(
        line for line in lines if not line.startswith(('mtmb render ', '#'))))
    assert response.success
    assert list(response.right_command) == pytest.approx(expected.right.command)
    assert list(response.both_command) == pytest.approx(expected.both.command)
    assert response.right_probability == pytest.approx(expected.right.probability)
    # each printed render command is the episode of one returned contact in this situation
    assert len(renders) == 2
    for line, hands, command in zip(renders, ('right', 'both'), (response.right_command, response.both_command)):
        args = build_parser().parse_args(shlex.split(line)[1:])
        assert (args.command, args.situation_seed, args.situation, args.hands) == ('render', SEED, INDEX, hands)
        assert args.values == list(command) and args.out_dir
