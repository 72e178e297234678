"""The outcome store: simulated dense-grid situations kept with the repository, so no machine simulates them twice.

A grid situation (every contact of the right-hand and both-hands grids, :func:`evaluation.test_grid`) costs
about five core-minutes, and a working folder does not outlive its machine. The store keeps each record as one
line of a gzipped JSON-lines file per configuration key, situation seed and grid sizes::

    <root>/c<key>/s<seed>-g<G>-b<B>.jsonl.gz

with the saved lists written as strings of '0' and '1' (377 outcomes in a few hundred bytes). Files are written
sorted by situation and with a zero gzip time stamp, so the same records give the same bytes (no churn in git).

A training experiment's folder is kept the same way, as gzipped copies of the files it resumes from (its
evaluation log, its situations and features) under ``<root>/c<key>/train/<folder name>/``: a folder restored
from them replays its log and runs nothing.
"""

import gzip
import json
import os
import shutil
from typing import Dict, Iterable, Sequence

from mtmb_ros.reflex.data import GridRecord, outcomes

BITS = ('right', 'both')


def path(root: str, key: str, seed: int, grid: int, both_grid: int) -> str:
    """Return the store file of situation seed ``seed`` on these grids, under configuration ``key``."""
    return os.path.join(root, f'c{key}', f's{int(seed)}-g{int(grid)}-b{int(both_grid)}.jsonl.gz')


def encode(rec: GridRecord) -> str:
    """Return one record as a JSON line (its saved lists as '0'/'1' strings)."""
    out: Dict[str, object] = dict(rec)
    for h in BITS:
        out[h] = ''.join('1' if v else '0' for v in outcomes(rec, h))
    return json.dumps(out, sort_keys=True)


def decode(line: str) -> GridRecord:
    """Return the record of one JSON line of a store file (its saved lists as booleans)."""
    rec = json.loads(line)
    for h in BITS:
        if not isinstance(rec.get(h), str) or set(rec[h]) - {'0', '1'}:
            raise ValueError(f"store record {rec.get('seed')}/{rec.get('situation')}: '{h}' is not a 0/1 string")
        rec[h] = [c == '1' for c in rec[h]]
    return rec


def read(root: str, key: str, seed: int, grid: int, both_grid: int) -> Dict[int, GridRecord]:
    """Return the stored records of seed ``seed`` by situation (none when the file does not exist)."""
    p = path(root, key, seed, grid, both_grid)
    if not os.path.exists(p):
        return {}
    with gzip.open(p, 'rt') as f:
        recs = [decode(line) for line in f if line.strip()]
    for r in recs:
        if (r['seed'], r['grid'], r['both_grid']) != (seed, grid, both_grid) or len(r['right']) != grid * grid or \
                len(r['both']) != both_grid ** 4:
            raise ValueError(f"{p}: record of situation {r.get('situation')} is not of seed {seed} on grids "
                             f"{grid} x {grid} and {both_grid}^4")
    return {int(r['situation']): r for r in recs}


def write(root: str, key: str, recs: Iterable[GridRecord]) -> int:
    """Add ``recs`` (test_grid records, any seeds) to the store, merged with what it holds; return the files written."""
    by_file: Dict[str, Dict[int, GridRecord]] = {}
    for r in recs:
        p = path(root, key, r['seed'], r['grid'], r['both_grid'])
        if p not in by_file:
            by_file[p] = read(root, key, r['seed'], r['grid'], r['both_grid'])
        by_file[p][int(r['situation'])] = r
    for p, held in by_file.items():
        os.makedirs(os.path.dirname(p), exist_ok=True)
        tmp = p + '.tmp'
        with open(tmp, 'wb') as raw, gzip.GzipFile(fileobj=raw, mode='wb', mtime=0, filename='') as f:
            for i in sorted(held):
                f.write((encode(held[i]) + '\n').encode())
        os.replace(tmp, p)
    return len(by_file)


def _gzip_copy(src: str, dst: str) -> None:
    tmp = dst + '.tmp'
    with open(src, 'rb') as i, open(tmp, 'wb') as raw:
        with gzip.GzipFile(fileobj=raw, mode='wb', mtime=0, filename='') as o:
            shutil.copyfileobj(i, o)
    os.replace(tmp, dst)


def folder_path(root: str, key: str, name: str) -> str:
    """Return where the store keeps the files of training folder ``name`` under configuration ``key``."""
    return os.path.join(root, f'c{key}', 'train', name)


def save_folder(root: str, key: str, folder: str, files: Sequence[str]) -> None:
    """Keep gzipped copies of ``files`` of a finished training folder (all must exist)."""
    missing = [f for f in files if not os.path.exists(os.path.join(folder, f))]
    if missing:
        raise FileNotFoundError(f'{folder}: no {", ".join(missing)} to store')
    dst = folder_path(root, key, os.path.basename(os.path.normpath(folder)))
    os.makedirs(dst, exist_ok=True)
    for f in files:
        _gzip_copy(os.path.join(folder, f), os.path.join(dst, f + '.gz'))


def restore_folder(root: str, key: str, folder: str, files: Sequence[str]) -> bool:
    """Write the stored ``files`` into ``folder`` unless it has one of them already; return whether it did."""
    src = folder_path(root, key, os.path.basename(os.path.normpath(folder)))
    if not all(os.path.exists(os.path.join(src, f + '.gz')) for f in files) or any(
            os.path.exists(os.path.join(folder, f)) for f in files):
        return False
    os.makedirs(folder, exist_ok=True)
    for f in files:
        tmp = os.path.join(folder, f + '.tmp')
        with gzip.open(os.path.join(src, f + '.gz'), 'rb') as i, open(tmp, 'wb') as o:
            shutil.copyfileobj(i, o)
        os.replace(tmp, os.path.join(folder, f))
    return True
