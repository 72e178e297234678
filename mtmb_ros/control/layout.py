"""Named blocks of QP rows and columns, and the preallocated arrays that the tasks fill through views."""

from typing import Dict, Protocol, Sequence

import numpy as np


class Block(Protocol):
    """A task or a constraint: it fills its own blocks of the QP arrays at every control step."""

    def update(self, q: np.ndarray, v: np.ndarray) -> None:
        """Fill the blocks for the step's configuration ``q`` and velocity ``v`` (Pinocchio's)."""


class Blocks:
    """Consecutive named index ranges, in the order they are added: ``blocks['feet']`` is a slice.

    A block added with ``parts`` is split evenly into named sub-blocks, ``blocks['feet/left_sole']``.
    """

    def __init__(self) -> None:
        self._slices: Dict[str, slice] = {}
        self.size = 0

    def add(self, name: str, n: int, parts: Sequence[str] = ()) -> slice:
        """Append block ``name`` of ``n`` indices (``n`` may be 0); return its slice."""
        s = slice(self.size, self.size + n)
        self._slices[name] = s
        for k, part in enumerate(parts):
            m = n // len(parts)
            self._slices[f'{name}/{part}'] = slice(s.start + k * m, s.start + (k + 1) * m)
        self.size += n
        return s

    def __getitem__(self, name: str) -> slice:
        return self._slices[name]

    def count(self, name: str) -> int:
        """Return the number of indices in block ``name``."""
        s = self._slices[name]
        return s.stop - s.start

    def span(self, first: str, last: str) -> slice:
        """Return the slice from block ``first`` to the end of block ``last``."""
        return slice(self._slices[first].start, self._slices[last].stop)

    def __len__(self) -> int:
        return self.size


class QPArrays:
    """The preallocated problem ``min 1/2 x'Px + g'x, lb <= Ax <= ub`` and what the tasks share.

    ``rows`` and ``cols`` name the blocks of A's rows and of x; ``task_rows`` the rows of the weighted task
    Jacobians ``task_J`` (over dv) and references ``task_r``. With ``lifted`` (the residuals are variables)
    those are views of A's task rows and of their lower bounds: the tasks write the constraint rows directly.
    ``JcT`` is the contact Jacobian transposed (nv x contact forces), which the dynamics rows read.
    """

    def __init__(self, rows: Blocks, cols: Blocks, task_rows: Blocks, nv: int, lifted: bool) -> None:
        self.rows, self.cols, self.task_rows = rows, cols, task_rows
        nx, m = len(cols), len(rows)
        self.P = np.zeros((nx, nx))
        self.g = np.zeros(nx)
        self.A = np.zeros((m, nx))
        self.lb = np.zeros(m)
        self.ub = np.zeros(m)
        forces = cols.span('foot_forces', 'hand_forces')
        self.JcT = np.zeros((nv, forces.stop - forces.start))
        if lifted:
            self.task_J = self.A[rows['tasks'], cols['dv']]
            self.task_r = self.lb[rows['tasks']]
        else:
            self.task_J = np.zeros((len(task_rows), nv))
            self.task_r = np.zeros(len(task_rows))

    def contact_columns(self, cols: slice) -> np.ndarray:
        """Return the columns of ``JcT`` (a view) for the forces at ``cols`` (columns of x)."""
        f0 = self.cols['foot_forces'].start
        return self.JcT[:, cols.start - f0:cols.stop - f0]
