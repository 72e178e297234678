"""The bench mains stay thin: no function of bench/*.py over 60 lines (what they measure is in mtmb_ros.studies).

Read with ``ast`` (nothing is imported): a function's length is from its ``def`` line to its last line, nested
functions included in their parent's.
"""

import ast
import os

from bench_scripts import ROOT

MAX_LINES = 60
#: Functions still over the limit, each to be thinned (one listed here that fits fails the test: drop it).
OVER_THE_LIMIT = {('bench/control_step.py', 'main')}


def long_functions(source, limit=MAX_LINES):
    """Return [(name, line, length)] of the functions of ``source`` (nested ones too) longer than ``limit``."""
    return [(n.name, n.lineno, n.end_lineno - n.lineno + 1) for n in ast.walk(ast.parse(source))
            if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)) and n.end_lineno - n.lineno + 1 > limit]


def bench_functions():
    """Return {(path relative to the repository, function name): length} of the functions over the limit."""
    over = {}
    folder = os.path.join(ROOT, 'bench')
    for f in sorted(os.listdir(folder)):
        if f.endswith('.py'):
            with open(os.path.join(folder, f), encoding='utf-8') as src:
                for name, _line, length in long_functions(src.read()):
                    over[(f'bench/{f}', name)] = length
    return over


def test_the_length_counts_a_function_with_its_nested_ones():
    body = '\n'.join(f'    x{i} = {i}' for i in range(58))
    short = f'def f():\n{body}\n    return x0\n'                 # 60 lines: def, 58 assignments, return
    assert long_functions(short) == []
    nested = f'def g():\n    def h():\n        pass\n{body}\n    return h\n'
    assert long_functions(nested) == [('g', 1, 62)]
    method = f'class C:\n    def m(self):\n{body}\n        y = 1\n        return y\n'.replace('\n    x', '\n        x')
    assert long_functions(method) == [('m', 2, 61)]


def test_no_bench_function_is_over_the_limit():
    over = {k: n for k, n in bench_functions().items() if k not in OVER_THE_LIMIT}
    assert not over, f'bench functions over {MAX_LINES} lines (move their logic into mtmb_ros/studies/): {over}'


def test_the_exemptions_are_still_needed():
    fits = sorted(OVER_THE_LIMIT - set(bench_functions()))
    assert not fits, f'{fits} fit in {MAX_LINES} lines now: remove them from OVER_THE_LIMIT'
