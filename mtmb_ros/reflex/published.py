"""The published reflex: its folder in the source tree, and the model file reflex_node serves by default."""

import os

#: results/published/reflex/ of the source tree (absent from an installed share/ copy).
FOLDER = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))),
                      'results', 'published', 'reflex')
#: The served model: bench/reflex_curves.py's of the mixed training set (dense grids and MTMB-MAP-Elites
#: archives) at its largest budget (doc/reflex.md).
MODEL = 'reflex-both.joblib'


def model_path() -> str:
    """Return the published model file's path, '' when the tree has none."""
    path = os.path.join(FOLDER, MODEL)
    return path if os.path.isfile(path) else ''
