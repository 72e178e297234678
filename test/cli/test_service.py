"""``mtmb service list|type|call`` against a real fixture node (in-process calls of ``mtmb``, and real runs)."""

from ros_session import DISCOVERY, mtmb_inproc, run_mtmb


def test_service_list_and_call(module_fixture_node):
    ns = module_fixture_node
    out = run_mtmb('service', 'list', '-t', '--spin-time', DISCOVERY, check=0).stdout
    assert f'{ns}/set_flag [std_srvs/srv/SetBool]' in out.splitlines()
    assert not any('/_' in line for line in out.splitlines())  # hidden services are not listed
    assert f'{ns}/fixture/list_parameters [rcl_interfaces/srv/ListParameters]' in out.splitlines()
    own = run_mtmb('service', 'list', '-t', '--no-parameter-services', '--wait-for', f'{ns}/fixture',
                   '--spin-time', DISCOVERY, check=0).stdout.splitlines()
    assert f'{ns}/set_flag [std_srvs/srv/SetBool]' in own
    assert not any('rcl_interfaces' in line or 'type_description' in line for line in own), own
    code, out = mtmb_inproc('service', 'call', f'{ns}/set_flag', 'std_srvs/srv/SetBool', '{data: true}')
    assert code == 0
    assert 'requester: making request: std_srvs.srv.SetBool_Request(data=True)' in out
    assert "response:\nstd_srvs.srv.SetBool_Response(success=True, message='flag=True')" in out


def test_service_type(module_fixture_node, capsys):
    assert mtmb_inproc('service', 'type', f'{module_fixture_node}/run_episode') == \
        (0, 'mtmb_interfaces/srv/RunEpisode\n')
    code, _ = mtmb_inproc('service', 'type', '/no_such_service', '--timeout', '0.3')
    assert code == 1 and "unknown service '/no_such_service'" in capsys.readouterr().err


def test_service_call_with_project_interface(module_fixture_node):
    code, out = mtmb_inproc('service', 'call', f'{module_fixture_node}/run_episode',
                            'mtmb_interfaces/srv/RunEpisode', '{situation: {id: 9}, hands: 1, command: [1, 2.5]}')
    assert code == 0
    assert "message='fitness=3.5'" in out and 'episode=1009' in out


def test_service_call_bad_input_gives_one_error_line(module_fixture_node, capsys):
    ns = module_fixture_node
    cases = [
        (('service', 'call', f'{ns}/set_flag', 'std_srvs/srv/SetBool', '{data: true'), 'malformed YAML'),
        (('service', 'call', f'{ns}/set_flag', 'std_srvs/srv/SetBool', '{dat: true}'), "unknown field 'dat'"),
        (('service', 'call', f'{ns}/set_flag', 'std_srvs/srv/Trigger'), 'has type std_srvs/srv/SetBool'),
        (('service', 'call', f'{ns}/set_flag', 'std_srvs/srv/Nope'), 'unknown interface'),
        (('service', 'call', f'{ns}/set_flag', 'std_msgs/msg/String'), 'not a service type'),
        (('service', 'call', '/no_such_service', 'std_srvs/srv/SetBool', '--timeout', '0.5'), 'not available'),
    ]
    for args, message in cases:
        capsys.readouterr()
        code, _out = mtmb_inproc(*args)
        err = capsys.readouterr().err
        assert code == 1, args
        assert err.startswith('mtmb: error: ') and message in err and err.count('\n') == 1, (args, err)


def test_service_call_bad_yaml_real_process(module_fixture_node):
    r = run_mtmb('service', 'call', f'{module_fixture_node}/set_flag', 'std_srvs/srv/SetBool', '{data: [')
    assert r.returncode == 1
    assert r.stderr.startswith('mtmb: error: malformed YAML') and r.stderr.count('\n') == 1
    assert 'Traceback' not in r.stderr + r.stdout
    r = run_mtmb('service', 'call', '/nowhere', 'std_srvs/srv/SetBool', '{data: true}', '--timeout', '0.3')
    assert r.returncode == 1 and "service '/nowhere' is not available" in r.stderr
    assert 'Traceback' not in r.stderr
