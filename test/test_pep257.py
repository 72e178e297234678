"""Docstring style of the whole package (ament_pep257)."""

import os

from ament_pep257.main import main
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PATHS = [os.path.join(ROOT, p) for p in ('mtmb_ros', 'test', 'tools', 'bench', 'setup.py') if
         os.path.exists(os.path.join(ROOT, p))]


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257():
    # D213 (summary on the second line) and D403 (a command name such as 'mtmb' as first word) are not used here.
    rc = main(argv=['--add-ignore', 'D213', 'D403', '--'] + PATHS)
    assert rc == 0, 'Found code style errors / warnings'
