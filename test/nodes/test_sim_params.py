"""The sim node's parameter checks (no node started): timeouts are positive seconds, the viewer rate >= 0 Hz."""

import pytest

from mtmb_ros.nodes.sim_node import _check_param


@pytest.mark.parametrize('name,value,ok', [
    ('step_timeout', 2.0, True), ('step_timeout', 1, True), ('step_timeout', 0.0, False),
    ('step_timeout', -1.0, False), ('step_timeout', float('nan'), False), ('step_timeout', True, False),
    ('ready_timeout', 1e9, False), ('ready_timeout', 'x', False), ('monitor_every', 0, True),
    ('monitor_every', -1, False), ('monitor_every', 2.5, False), ('use_sim_time', False, True),
    ('viewer_rate', 0.0, True), ('viewer_rate', 30, True), ('viewer_rate', 25.5, True), ('viewer_rate', -1.0, False),
    ('viewer_rate', float('nan'), False), ('viewer_rate', float('inf'), False), ('viewer_rate', True, False),
    ('viewer_rate', '30', False),
])
def test_parameter_checks(name, value, ok):
    why = _check_param(name, value)
    assert (why is None) == ok, why
    if not ok:
        assert name in why
