"""Message <-> dict / YAML conversion (mtmb_ros.msg_yaml: the CLI's and the bags')."""

from geometry_msgs.msg import PoseWithCovariance
import numpy as np
import pytest
from sensor_msgs.msg import Image, JointState
from std_msgs.msg import ByteMultiArray, String
from std_srvs.srv import SetBool

from mtmb_interfaces.msg import Fault, Situation
from mtmb_ros import msg_yaml
from mtmb_ros.msg_yaml import ConversionError


def test_nested_messages_and_sequences_of_messages():
    s = msg_yaml.yaml_to_msg(Situation, '{id: 3, wall: {distance: 1, pose: {position: {x: 2}}}, '
                                        'faults: [{joint: a, kind: 2}, {joint: b}]}')
    assert s.id == 3 and s.wall.distance == 1.0 and s.wall.pose.position.x == 2.0
    assert s.faults == [Fault(joint='a', kind=Fault.LOCKED), Fault(joint='b')]
    d = msg_yaml.msg_to_dict(s)
    assert d['faults'][0] == {'joint': 'a', 'kind': 2}
    assert d['wall']['pose']['orientation'] == {'x': 0.0, 'y': 0.0, 'z': 0.0, 'w': 1.0}
    assert list(d) == list(Situation.get_fields_and_field_types())


def test_numpy_fixed_arrays_and_array_module_sequences():
    p = msg_yaml.dict_to_msg(PoseWithCovariance, {'covariance': list(range(36))})
    assert isinstance(p.covariance, np.ndarray) and p.covariance[35] == 35.0
    d = msg_yaml.msg_to_dict(p)
    assert d['covariance'][35] == 35.0 and type(d['covariance'][35]) is float
    j = msg_yaml.yaml_to_msg(JointState, '{name: [a, b], position: [1, 2.5]}')
    assert list(j.position) == [1.0, 2.5]
    assert msg_yaml.msg_to_dict(j)['position'] == [1.0, 2.5]


def test_bytes_and_uint8_arrays():
    b = msg_yaml.dict_to_msg(ByteMultiArray, {'data': [0, 7, 255]})
    assert b.data == [b'\x00', b'\x07', b'\xff']
    assert msg_yaml.msg_to_dict(b)['data'] == [0, 7, 255]
    img = msg_yaml.dict_to_msg(Image, {'data': [1, 2, 3], 'height': 1})
    assert msg_yaml.msg_to_dict(img)['data'] == [1, 2, 3]


def test_yaml_output_is_plain_block_yaml():
    text = msg_yaml.msg_to_yaml(String(data='hi there'))
    assert text == 'data: hi there\n'
    assert msg_yaml.yaml_to_msg(String, text) == String(data='hi there')


def test_empty_yaml_gives_defaults_and_service_requests_convert():
    assert msg_yaml.yaml_to_msg(String, '') == String()
    assert msg_yaml.yaml_to_msg(SetBool.Request, '{data: true}').data is True
    assert msg_yaml.yaml_to_msg(SetBool.Request, 'data: false').data is False


@pytest.mark.parametrize('text, message', [
    ('{data: true', 'malformed YAML'),
    ('{nope: 1}', "unknown field 'nope'"),
    ('[1, 2]', 'expects a mapping'),
    ('{data: 3}', 'expects true/false'),
])
def test_bad_requests_raise_one_line_errors(text, message):
    with pytest.raises(ConversionError) as info:
        msg_yaml.yaml_to_msg(SetBool.Request, text)
    assert message in str(info.value) and '\n' not in str(info.value)


@pytest.mark.parametrize('data, message', [
    ({'faults': [{'kind': 300}]}, "'faults[0].kind' is out of range for uint8"),
    ({'id': -1}, 'out of range for uint32'),
    ({'id': 'x'}, 'expects an integer'),
    ({'fault_time': 'soon'}, 'expects a number'),
    ({'faults': {'joint': 'a'}}, 'expects a list'),
    ({'wall': 3}, "'wall' expects a mapping"),
])
def test_bad_values_name_the_field(data, message):
    with pytest.raises(ConversionError, match=message.replace('[', r'\[').replace(']', r'\]')):
        msg_yaml.dict_to_msg(Situation, data)


def test_fixed_array_size_is_checked():
    with pytest.raises(ConversionError, match='exactly 36'):
        msg_yaml.dict_to_msg(PoseWithCovariance, {'covariance': [1.0]})


@pytest.mark.parametrize('name, message', [
    ('std_msgs/msg/Nope', 'unknown interface'),
    ('nope_msgs/msg/String', 'unknown interface package'),
    ('String', 'invalid type name'),
    ('std_msgs/xyz/String', 'invalid type name'),
])
def test_bad_type_names(name, message):
    with pytest.raises(ConversionError, match=message):
        msg_yaml.get_interface(name)


def test_type_lookup():
    assert msg_yaml.get_interface('std_msgs/msg/String') is String
    assert msg_yaml.get_interface('std_msgs/String') is String
    assert msg_yaml.get_interface('std_srvs/srv/SetBool') is SetBool
    assert msg_yaml.type_name_of(SetBool) == 'std_srvs/srv/SetBool'
    assert msg_yaml.type_name_of(Situation()) == 'mtmb_interfaces/msg/Situation'
