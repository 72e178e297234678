"""README's MTMB-MAP-Elites example without ROS runs as printed and prints what the README says it prints."""

import os
import re
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SECTION = '## MTMB-MAP-Elites without ROS'


def readme_example() -> str:
    """Return the first ```python block of README's section without ROS, as printed."""
    text = open(os.path.join(ROOT, 'README.md')).read()
    section = text[text.index(SECTION):]
    section = section[:section.index('\n## ', len(SECTION))]
    blocks = re.findall(r'```python\n(.*?)```', section, re.S)
    assert blocks, f'no python block under {SECTION!r}'
    return blocks[0]


def test_the_readme_example_runs_as_printed(tmp_path):
    code = readme_example()
    assert 'rclpy' not in code and 'Experiment(' in code and 'archives.json' in code
    env = dict(os.environ, PYTHONPATH=ROOT, TMPDIR=str(tmp_path))
    # the block exactly as printed, then a check that it ran without ROS
    script = f"exec(compile({code!r}, 'README.md', 'exec'))\nimport sys\nprint('rclpy' in sys.modules)\n"
    proc = subprocess.run([sys.executable, '-c', script], cwd=str(tmp_path), env=env, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines.pop() == 'False', 'the example imported rclpy'
    text = open(os.path.join(ROOT, 'README.md')).read()
    first = re.search(r'It prints `([^`]*)`', text[text.index(SECTION):]).group(1)
    assert lines[0] == first
    # one line per task: situation, hand set, elites, the best elite's cell and fitness
    assert len(lines) == 1 + 10
    for line in lines[1:]:
        m = re.fullmatch(r'(\d) (right|both) (\d+) elites; best (\[.*\]) ([\d.]+)', line)
        assert m, line
        assert int(m.group(3)) > 0 and 0.0 <= float(m.group(5)) <= 10.0
    # the run wrote its results folder in the temporary directory (tempfile.mkdtemp)
    folders = [d for d in os.listdir(tmp_path) if os.path.isfile(os.path.join(tmp_path, d, 'summary.json'))]
    assert len(folders) == 1
