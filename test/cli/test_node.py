"""``mtmb node list`` against a real fixture node (a real ``mtmb`` process, as a user runs it)."""

from ros_session import DISCOVERY, run_mtmb


def test_node_list(module_fixture_node):
    r = run_mtmb('node', 'list', '--spin-time', DISCOVERY, check=0)
    out = r.stdout
    assert f'{module_fixture_node}/fixture' in out.splitlines()
    assert not any(line.rsplit('/', 1)[-1].startswith('_') for line in out.splitlines())  # hidden nodes


def test_node_list_all_and_count(module_fixture_node):
    lines = run_mtmb('node', 'list', '-a', '-c', '--spin-time', DISCOVERY, check=0).stdout.splitlines()
    assert f'{module_fixture_node}/fixture' in lines
    assert any(line.rsplit('/', 1)[-1].startswith('_mtmb_cli_') for line in lines)   # its own hidden node
    assert lines[-1] == str(len(lines) - 1)
