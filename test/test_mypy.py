"""Type checking of the typed packages (mypy with setup.cfg's [mypy] settings: every function annotated)."""

import os

from mypy import api
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

#: The packages and modules whose public API is typed and checked.
PACKAGES = ('mtmb_ros.qd', 'mtmb_ros.robot', 'mtmb_ros.reflex', 'mtmb_ros.control', 'mtmb_ros.sim', 'mtmb_ros.viz',
            'mtmb_ros.nodes', 'mtmb_ros.experiment', 'mtmb_ros.scenario', 'mtmb_ros.bag', 'mtmb_ros.cli',
            'mtmb_ros.studies')
MODULES = ('mtmb_ros.config', 'mtmb_ros.experiment_config', 'mtmb_ros.statuses', 'mtmb_ros.msg_yaml',
           'mtmb_ros.params', 'mtmb_ros.ros_env', 'mtmb_ros.procs')


@pytest.mark.linter
@pytest.mark.mypy
def test_mypy():
    argv = ['--config-file', os.path.join(ROOT, 'setup.cfg'), '--no-incremental', '--no-error-summary']
    for p in PACKAGES:
        argv += ['-p', p]
    for m in MODULES:
        argv += ['-m', m]
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        out, err, status = api.run(argv)
    finally:
        os.chdir(cwd)
    assert status == 0 and not out.strip(), f'mypy found type errors:\n{out}{err}'
