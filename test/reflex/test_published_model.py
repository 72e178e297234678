"""The published reflex's model file: the default of reflex_node's ``model``, when the source tree has it."""

import os

from mtmb_ros.reflex import published


def test_the_published_folder_is_the_source_trees():
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    assert published.FOLDER == os.path.join(root, 'results', 'published', 'reflex')


def test_the_model_path_is_the_file_when_it_exists_and_empty_otherwise(tmp_path, monkeypatch):
    monkeypatch.setattr(published, 'FOLDER', str(tmp_path))
    assert published.model_path() == ''
    (tmp_path / published.MODEL).write_bytes(b'x')
    assert published.model_path() == str(tmp_path / published.MODEL)
