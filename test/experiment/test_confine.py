"""Results confinement (no ROS): paths resolve inside the results root, or are refused with a message."""

import os

import pytest

from mtmb_ros.experiment import confine


@pytest.fixture
def root(tmp_path):
    r = tmp_path / 'results'
    r.mkdir()
    (tmp_path / 'outside').mkdir()
    return r


def test_inside_paths_resolve(root):
    assert confine.confine('a/b', str(root), 'x', cwd=str(root)) == str(root / 'a' / 'b')
    assert confine.confine(str(root / 'a'), str(root), 'x') == str(root / 'a')
    assert confine.confine(str(root / 'a' / '..' / 'b'), str(root), 'x') == str(root / 'b')


@pytest.mark.parametrize('path', ['..', '../outside', '/', '/etc', '/root', '../../etc', '/dev/null'])
def test_paths_out_of_the_root_are_refused(root, path):
    with pytest.raises(ValueError, match='outside the results root'):
        confine.confine(path, str(root), 'results_dir', cwd=str(root))


def test_a_symlink_that_leads_out_is_refused(root, tmp_path):
    os.symlink(str(tmp_path / 'outside'), str(root / 'link'))
    with pytest.raises(ValueError, match='outside the results root'):
        confine.results_folder(str(root / 'link' / 'exp'), str(root))


def test_the_opt_in_allows_outside(root, tmp_path):
    path = str(tmp_path / 'outside' / 'exp')
    assert confine.results_folder(path, str(root), allow_outside=True) == (path, False)


@pytest.mark.parametrize('value', ['', '  ', None, 5, ['a'], 'a\0b'])
def test_non_paths_are_refused(root, value):
    with pytest.raises(ValueError, match='results_dir'):
        confine.results_folder(value, str(root))


def test_resume_only_a_folder_of_this_project(root):
    (root / 'other').mkdir()
    with pytest.raises(ValueError, match='not an experiment folder'):
        confine.results_folder(str(root / 'other'), str(root))
    (root / 'ours').mkdir()
    (root / 'ours' / 'identity.json').write_text('{}')
    assert confine.results_folder(str(root / 'ours'), str(root)) == (str(root / 'ours'), True)
    (root / 'file').write_text('x')
    with pytest.raises(ValueError, match='not a folder'):
        confine.results_folder(str(root / 'file'), str(root))
    with pytest.raises(ValueError, match='parent'):
        confine.results_folder(str(root / 'file' / 'exp'), str(root))
    with pytest.raises(ValueError, match='results root itself'):
        confine.results_folder(str(root), str(root))
