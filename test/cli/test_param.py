"""``mtmb param list|get|set`` against a real fixture node; the YAML value -> parameter type conversion."""

import pytest
from rcl_interfaces.msg import ParameterType
from ros_session import mtmb_inproc
import yaml

from mtmb_ros.cli.param import parameter_value_from_text
from mtmb_ros.cli.ros_tools import CliError


def test_param_get_set_list(module_fixture_node):
    node = f'{module_fixture_node}/fixture'
    assert mtmb_inproc('param', 'get', node, 'rate') == (0, 'Double value is: 20.0\n')
    assert mtmb_inproc('param', 'set', node, 'greeting', 'bonjour') == (0, 'Set parameter successful\n')
    assert mtmb_inproc('param', 'get', node, 'greeting') == (0, 'String value is: bonjour\n')
    code, out = mtmb_inproc('topic', 'echo', '--once', f'{module_fixture_node}/chatter')
    assert yaml.safe_load(out.split('---')[0])['data'].startswith('bonjour ')
    code, out = mtmb_inproc('param', 'list', node)
    assert code == 0 and {'  rate', '  greeting', '  exit_after', '  use_sim_time'} <= set(out.splitlines())
    assert mtmb_inproc('param', 'set', node, 'greeting', 'hello') == (0, 'Set parameter successful\n')


def test_param_set_gives_a_value_the_parameters_type_when_nothing_is_lost(module_fixture_node):
    node = f'{module_fixture_node}/fixture'
    try:
        assert mtmb_inproc('param', 'set', node, 'rate', '5') == (0, 'Set parameter successful\n')
        assert mtmb_inproc('param', 'get', node, 'rate') == (0, 'Double value is: 5.0\n')
        assert mtmb_inproc('param', 'set', node, 'greeting', '5') == (0, 'Set parameter successful\n')
        assert mtmb_inproc('param', 'get', node, 'greeting') == (0, 'String value is: 5\n')
    finally:
        assert mtmb_inproc('param', 'set', node, 'rate', '20.0') == (0, 'Set parameter successful\n')
        assert mtmb_inproc('param', 'set', node, 'greeting', 'hello') == (0, 'Set parameter successful\n')


def test_param_errors(module_fixture_node, capsys):
    node = f'{module_fixture_node}/fixture'
    code, _ = mtmb_inproc('param', 'get', node, 'nope')
    assert code == 1 and "parameter 'nope' is not set" in capsys.readouterr().err
    code, _ = mtmb_inproc('param', 'set', node, 'rate', 'fast')     # a string for a double parameter
    assert code == 1
    assert capsys.readouterr().err == "mtmb: error: parameter 'rate' is a double: 'fast' is a string\n"
    code, _ = mtmb_inproc('param', 'set', node, 'rate', '[1, 2]')
    assert code == 1
    assert capsys.readouterr().err == "mtmb: error: parameter 'rate' is a double: '[1, 2]' is an integer array\n"
    assert mtmb_inproc('param', 'get', node, 'rate') == (0, 'Double value is: 20.0\n')
    code, _ = mtmb_inproc('param', 'get', '/nobody', 'rate', '--timeout', '0.3')
    assert code == 1 and "node '/nobody' not found" in capsys.readouterr().err


@pytest.mark.parametrize('text,expected,kind,value', [
    ('5', 0, ParameterType.PARAMETER_INTEGER, 5),
    ('5', ParameterType.PARAMETER_DOUBLE, ParameterType.PARAMETER_DOUBLE, 5.0),
    ('5', ParameterType.PARAMETER_INTEGER, ParameterType.PARAMETER_INTEGER, 5),
    ('1.5', 0, ParameterType.PARAMETER_DOUBLE, 1.5),
    ('true', 0, ParameterType.PARAMETER_BOOL, True),
    ('true', ParameterType.PARAMETER_STRING, ParameterType.PARAMETER_STRING, 'true'),
    ('hello', 0, ParameterType.PARAMETER_STRING, 'hello'),
    ('[1, 2]', ParameterType.PARAMETER_DOUBLE_ARRAY, ParameterType.PARAMETER_DOUBLE_ARRAY, [1.0, 2.0]),
    ('[1, 2.5]', 0, ParameterType.PARAMETER_DOUBLE_ARRAY, [1.0, 2.5]),
    ('[a, 3]', ParameterType.PARAMETER_STRING_ARRAY, ParameterType.PARAMETER_STRING_ARRAY, ['a', '3']),
])
def test_parameter_value_from_text(text, expected, kind, value):
    from rclpy.parameter import parameter_value_to_python
    pv = parameter_value_from_text(text, expected, 'p')
    assert pv.type == kind
    got = parameter_value_to_python(pv)
    assert (list(got) if isinstance(value, list) else got) == value


@pytest.mark.parametrize('text,expected,message', [
    ('5.5', ParameterType.PARAMETER_INTEGER, "parameter 'p' is an integer: '5.5' is a double"),
    ('1', ParameterType.PARAMETER_BOOL, "parameter 'p' is a boolean: '1' is an integer"),
    ('x', ParameterType.PARAMETER_DOUBLE, "parameter 'p' is a double: 'x' is a string"),
    ('[1, x]', ParameterType.PARAMETER_DOUBLE_ARRAY, 'lists must be non-empty and of one type'),
    ('[]', 0, 'lists must be non-empty and of one type'),
])
def test_parameter_value_of_the_wrong_kind_is_refused(text, expected, message):
    with pytest.raises(CliError, match=message.replace('[', r'\[')):
        parameter_value_from_text(text, expected, 'p')
