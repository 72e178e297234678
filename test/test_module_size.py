"""No module of ``mtmb_ros`` over 350 lines: one concept per module, small enough to read whole."""

import os

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MAX_LINES = 350
#: Modules still over the limit, each to be split (a module listed here that fits fails the test: drop it).
OVER_THE_LIMIT: set = set()


def line_counts():
    """Return {path relative to the repository: line count} of every module of the package."""
    counts = {}
    for folder, dirs, files in os.walk(os.path.join(ROOT, 'mtmb_ros')):
        dirs[:] = [d for d in dirs if d != '__pycache__']
        for f in files:
            if f.endswith('.py'):
                path = os.path.join(folder, f)
                with open(path, encoding='utf-8') as src:
                    counts[os.path.relpath(path, ROOT)] = sum(1 for _ in src)
    return counts


def test_no_module_is_over_the_limit():
    counts = line_counts()
    over = {p: n for p, n in counts.items() if n > MAX_LINES and p not in OVER_THE_LIMIT}
    assert not over, f'modules over {MAX_LINES} lines: {over}'


def test_the_exemptions_are_still_needed():
    counts = line_counts()
    fits = sorted(p for p in OVER_THE_LIMIT if counts.get(p, 0) <= MAX_LINES)
    assert not fits, f'{fits} fit in {MAX_LINES} lines now: remove them from OVER_THE_LIMIT'
