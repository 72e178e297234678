"""The optimizer's experiment life without ROS: the marker that lets a restarted node resume its experiment."""

import pytest

from mtmb_ros.experiment.lifecycle import ActiveMarker, Phase


def test_the_marker_names_the_folder_until_cleared(tmp_path):
    m = ActiveMarker(str(tmp_path), '/opt/optimizer_node')
    assert m.path == str(tmp_path / '.active.opt.optimizer_node.json')
    assert m.read() is None
    m.mark(str(tmp_path / 'run'), 'run')
    assert m.read() == str(tmp_path / 'run')
    m.clear()
    m.clear()           # idempotent
    assert m.read() is None


def test_two_nodes_sharing_a_root_have_their_own_markers(tmp_path):
    a, b = ActiveMarker(str(tmp_path), '/optimizer_node'), ActiveMarker(str(tmp_path), '/b/optimizer_node')
    a.mark('/x', 'x')
    assert b.read() is None and a.read() == '/x'


@pytest.mark.parametrize('text', ['{', '[]', '{"results_dir": 5}', '{"results_dir": ""}', '{}'])
def test_an_unreadable_marker_is_an_error_naming_the_file(tmp_path, text):
    m = ActiveMarker(str(tmp_path), '/optimizer_node')
    with open(m.path, 'w') as f:
        f.write(text)
    with pytest.raises(ValueError, match=r'\.active\.optimizer_node\.json'):
        m.read()


def test_busy_phases_refuse_a_start():
    assert {p for p in Phase if p.busy} == {Phase.PREPARING, Phase.RUNNING, Phase.STOPPING}
