"""A CasADi function of ``(q, x)`` mapped over many poses, evaluated into NumPy buffers.

Calling a mapped :class:`casadi.Function` on NumPy arrays converts them to ``DM`` and its
result back through a Python list of every element: on the real UR10's 2773 rows the
complete model's Jacobian (3 × 133,104) spent as long in that conversion as in the
evaluation. :class:`Mapped` binds the poses, the parameters and the result's nonzeros to
NumPy arrays once (:meth:`casadi.Function.buffer`) and scatters the nonzeros into a dense
array: the same evaluation, the same numbers to the bit, without the copies.

Building ``function.map(N)`` costs half an evaluation at many rows (the complete
z1 model's Jacobian: 35 ms at 3000 rows, 0.26 s at 12,000), and a fit asks a model for
its positions and Jacobians at the same N rows many times, each call through a new
:class:`Mapped`. The mapped function and its scatter index depend on the function and N
only (the poses are an input), so they are built once per function and row count and
kept for the last :data:`MAP_CACHE_SIZE` of them (:func:`mapped_function`).

Example:
    >>> import casadi as ca
    >>> q, x = ca.SX.sym("q", 2), ca.SX.sym("x", 1)
    >>> f = ca.Function("f", [q, x], [ca.vertcat(x * q[0], q[1])])
    >>> Mapped(f, np.array([[1.0, 2.0], [3.0, 4.0]]))(np.array([10.0])).tolist()
    [[10.0, 30.0], [2.0, 4.0]]
"""

from __future__ import annotations

from collections import OrderedDict
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    import casadi as ca

#: Mapped functions kept (function, row count): a fit's model at its training rows, its
#: held-out rows and every row, for the few models of a calibration's last steps.
MAP_CACHE_SIZE = 32

_MAPS: OrderedDict[tuple[int, int], tuple[ca.Function, ca.Function, np.ndarray]] = OrderedDict()


def mapped_function(function: ca.Function, rows: int) -> tuple[ca.Function, np.ndarray]:
    """``(function.map(rows), its nonzeros' row-major indices in the dense output)``, cached.

    Keyed by the function object (the cache holds it, so its id stays its own) and
    ``rows``; the least recently used of more than :data:`MAP_CACHE_SIZE` is dropped.
    """
    key = (id(function), rows)
    hit = _MAPS.get(key)
    if hit is not None and hit[0] is function:
        _MAPS.move_to_end(key)
        return hit[1], hit[2]
    mapped = function.map(rows)
    # the map's output is N copies of the function's side by side: its nonzeros, the
    # function's (few) nonzeros block after block
    block = function.sparsity_out(0)
    height, width = block.size1(), block.size2()
    columns, entries = np.divmod(np.asarray(block.find(), dtype=np.int64), height)
    placed = np.add.outer(np.arange(rows) * width, columns)  # (N, nnz) columns
    index = (entries * (width * rows) + placed).ravel()  # row-major, as DM.full() lays it
    index.setflags(write=False)
    _MAPS[key] = (function, mapped, index)
    if len(_MAPS) > MAP_CACHE_SIZE:
        _MAPS.popitem(last=False)
    return mapped, index


class Mapped:
    """``function(q_i, x)`` for every row q_i of ``q``, side by side (``function.map(N)``).

    Args:
        function: a CasADi function of a pose column (d,) and the parameters (n,), both
            dense, with one output.
        q: shape (N, d), the poses; kept, so they must not change.
    """

    def __init__(self, function: ca.Function, q: np.ndarray):
        mapped, self._index = mapped_function(function, q.shape[0])
        buffer: Any
        buffer, self._evaluate = mapped.buffer()  # its stubs want a size the binding refuses
        self._buffer = buffer
        self._q = np.ascontiguousarray(q, dtype=np.float64)  # (N, d) is (d, N) column-major
        self._x = np.zeros((q.shape[0], function.nnz_in(1)))
        self._nonzeros = np.zeros(mapped.nnz_out(0))
        self._buffer.set_arg(0, self._q.data)
        self._buffer.set_arg(1, self._x.data)
        self._buffer.set_res(0, self._nonzeros.data)
        block = function.sparsity_out(0)
        self.shape: tuple[int, int] = (block.size1(), block.size2() * q.shape[0])

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """The mapped output at parameters ``x`` (n,): a new dense array of :attr:`shape`."""
        self._x[:] = np.asarray(x, dtype=np.float64)
        self._evaluate()
        if self._buffer.ret() != 0:
            raise ArithmeticError(f"CasADi evaluation failed (return code {self._buffer.ret()})")
        dense = np.zeros(self.shape[0] * self.shape[1])
        dense[self._index] = self._nonzeros
        return dense.reshape(self.shape)
