"""Code style of the whole package (ament_flake8 with the settings of setup.cfg's [flake8] section)."""

import os

from ament_flake8.main import main_with_errors
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PATHS = [os.path.join(ROOT, p) for p in ('mtmb_ros', 'test', 'tools', 'bench', 'setup.py') if
         os.path.exists(os.path.join(ROOT, p))]


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8():
    rc, errors = main_with_errors(argv=['--config', os.path.join(ROOT, 'setup.cfg'), '--linelength', '120'] + PATHS)
    assert rc == 0, 'Found %d code style errors / warnings:\n' % len(errors) + '\n'.join(errors)
