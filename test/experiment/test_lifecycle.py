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


def test_launches_on_two_domains_never_clear_or_resume_each_others_experiment(tmp_path):
    first, second = (ActiveMarker(str(tmp_path), '/optimizer_node', d) for d in (7, 8))
    assert first.path.endswith('.active.optimizer_node.d7.json')
    first.mark('/x', 'x')
    second.clear()                       # the second launch shuts down cleanly
    assert second.read() is None and first.read() == '/x'
    # The first one's node restarted after a kill (same name, same domain) finds its experiment.
    restarted = ActiveMarker(str(tmp_path), '/optimizer_node', 7)
    assert restarted.read() == '/x'


def test_a_node_clears_only_the_experiment_it_marked(tmp_path):
    m = ActiveMarker(str(tmp_path), '/optimizer_node', 7)
    m.mark('/x', 'x')
    other = ActiveMarker(str(tmp_path), '/optimizer_node', 7)
    other.clear()                        # holds nothing: leaves the marker
    assert m.read() == '/x'
    other.mark('/y', 'y')                # the same node, restarted, resumed another folder
    m.clear()                            # the old holder's experiment is no longer the one named
    assert m.read() == '/y'
    other.clear()
    assert other.read() is None
    m.mark('/z', 'z')
    ActiveMarker(str(tmp_path), '/optimizer_node', 7).clear(force=True)     # an unusable marker is removed
    assert m.read() is None


@pytest.mark.parametrize('text', ['{', '[]', '{"results_dir": 5}', '{"results_dir": ""}', '{}'])
def test_an_unreadable_marker_is_an_error_naming_the_file(tmp_path, text):
    m = ActiveMarker(str(tmp_path), '/optimizer_node')
    with open(m.path, 'w') as f:
        f.write(text)
    with pytest.raises(ValueError, match=r'\.active\.optimizer_node\.json'):
        m.read()


def test_busy_phases_refuse_a_start():
    assert {p for p in Phase if p.busy} == {Phase.PREPARING, Phase.RUNNING, Phase.STOPPING}
