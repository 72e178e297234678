"""The results folder of one experiment, and its append-only evaluation log.

Layout (see README "Results"):
  config.yaml          the merged configuration, with the experiment section as run
  situations.json      the situations' parameters (their fault-time states are recomputed from them)
  evaluations.jsonl    one JSON line per evaluation, in the order the results came back (the source of truth)
  archives.json        the archive of every task (rewritten every checkpoint_every evaluations and at the end)
  summary.json         metrics, statuses, the progress curve (rewritten with archives.json)
  plots/               progress.png and one archive_situation_<i>.png per situation
Every rewritten file is written to a temporary name and renamed, so a kill never leaves half a file. The log
is flushed after every line; a kill in the middle of a line leaves a partial last line, which :func:`read_log`
drops (that evaluation is run again on resume).
"""

import fcntl
import json
import os
from typing import Any, Callable, List, Mapping, Optional, TypeVar

import yaml

from .log_row import LogJson, LogRow

LOG = 'evaluations.jsonl'
IDENTITY = 'identity.json'
T = TypeVar('T')


def write_json(path: str, obj: Any, indent: Optional[int] = None) -> None:
    """Write ``obj`` as JSON to ``path`` atomically.

    Compact unless ``indent``: ``json.dumps`` without an indent runs the C encoder (``json.dump`` never does,
    it streams through the pure-Python one), 2.2x faster on an archives.json of 5875 elites.
    """
    tmp = f'{path}.tmp'
    text = json.dumps(obj, indent=indent)
    with open(tmp, 'w') as f:
        f.write(text + '\n')
    os.replace(tmp, path)


def read_json(path: str) -> Any:
    with open(path) as f:
        return json.load(f)


def write_yaml(path: str, obj: Any) -> None:
    tmp = f'{path}.tmp'
    with open(tmp, 'w') as f:
        yaml.safe_dump(obj, f, sort_keys=False)
    os.replace(tmp, path)


def read_log(path: str) -> List[LogJson]:
    """Return the complete lines of an evaluation log as JSON objects (for reports); cut a torn last line off."""
    return _complete(path, json.loads)


def read_rows(path: str) -> List[LogRow]:
    """Return the complete lines of an evaluation log as :class:`LogRow` (a resume); cut a torn last line off.

    ``ValueError`` if a complete line is not a log row.
    """
    return _complete(path, LogRow.from_json)


def _complete(path: str, parse: Callable[[str], T]) -> List[T]:
    """Return ``parse(line)`` of each complete line of a log; cut what follows the last one off the file."""
    if not os.path.exists(path):
        return []
    rows, good = [], 0
    with open(path, 'rb') as f:
        data = f.read()
    for line in data.splitlines(keepends=True):
        if not line.endswith(b'\n'):
            break
        try:
            rows.append(parse(line.decode()))
        except (json.JSONDecodeError, UnicodeDecodeError):
            break
        good += len(line)
    if good != len(data):
        with open(path, 'r+b') as f:
            f.truncate(good)
    return rows


class FolderBusy(ValueError):
    """The experiment folder's log is held by another writer (another process, or an open experiment)."""


class EvalLog:
    """Append-only JSON-lines log, flushed after every line, with one writer at a time.

    Two writers of one log interleave their lines and the folder no longer replays (an orphaned worker of a
    killed benchmark and its restart did that). The log is opened under an exclusive ``flock``, which the
    kernel drops when the holder dies, so a killed run never blocks its resume.
    """

    def __init__(self, path: str) -> None:
        self.path = path
        self.f = open(path, 'a')
        try:
            fcntl.flock(self.f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self.f.close()
            raise FolderBusy(f'{os.path.dirname(os.path.abspath(path))} is being written by another experiment '
                             f'(its {os.path.basename(path)} is locked); stop that one first') from None
        except OSError:
            pass            # a file system without locks (ENOLCK, some network mounts): writing goes on unguarded

    def append(self, row: LogRow) -> None:
        self.f.write(row.to_json() + '\n')
        self.f.flush()

    def close(self) -> None:
        if not self.f.closed:
            os.fsync(self.f.fileno())
            self.f.close()


def create_folder(folder: str, files: Mapping[str, Any]) -> None:
    """Create the experiment folder ``folder`` with ``files`` (name -> JSON object, or YAML for ``.yaml``).

    The files are written into a temporary folder beside it, which is then renamed: the folder appears whole
    or not at all, so a kill at any moment never leaves a folder without its identity. ``FileExistsError`` if
    ``folder`` exists meanwhile.
    """
    parent = os.path.dirname(folder)
    os.makedirs(parent, exist_ok=True)
    tmp = os.path.join(parent, f'.{os.path.basename(folder)}.creating-{os.getpid()}')
    os.makedirs(os.path.join(tmp, 'plots'), exist_ok=True)
    try:
        for name, obj in files.items():
            (write_yaml if name.endswith('.yaml') else write_json)(os.path.join(tmp, name), obj)
        if os.path.lexists(folder):
            raise FileExistsError(f'{folder} exists')
        os.rename(tmp, folder)
    except BaseException:
        import shutil
        shutil.rmtree(tmp, ignore_errors=True)
        raise
