"""Homogeneous transforms written once, on nested lists of entries, for any math library.

A transform is a nested list of entries (``rows x 4``; a point is ``4 x 1``): Python
floats, NumPy arrays of any broadcastable batch shape, or CasADi symbols. Only ``*``,
``+`` and unary ``-`` touch the entries, and :func:`mul` skips the literal 0.0 and 1.0
entries, so the same code yields a NumPy batch and a lean CasADi graph. A :class:`Math`
namespace carries what differs between libraries: ``cos``, ``sin``, how a nested list
becomes the library's matrix (``matrix``) and how two matrices multiply (``mul``).

Three namespaces are given: :data:`NUMPY` and :data:`CASADI` keep nested lists (entries
of NumPy arrays or CasADi symbols); :data:`MATRIX` turns each transform into a (4, 4)
NumPy array and multiplies with ``@`` (one configuration, no batch).

Example:
    >>> import numpy as np
    >>> link = dh_link(0.0, 0.5, np.pi / 2, 0.1, MATRIX)
    >>> link.round(6)[:3]
    array([[ 0. , -1. ,  0. ,  0.5],
           [ 1. ,  0. ,  0. ,  0. ],
           [ 0. ,  0. ,  1. ,  0.1]])
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

#: A transform as rows of entries (floats, NumPy arrays or CasADi symbols).
Entries = list[list[Any]]


def mul(A: Sequence[Sequence[Any]], B: Sequence[Sequence[Any]]) -> Entries:
    """The product A · B of two nested lists, skipping literal 0.0 and 1.0 entries.

    A literal is a float (NumPy's float64 included) equal to 0.0 or 1.0: a term with a
    literal 0.0 factor is left out, a literal 1.0 factor is not multiplied by.

    Args:
        A: ``r x k`` entries.
        B: ``k x c`` entries.

    Returns:
        ``r x c`` entries; each is the sum over k in increasing order of the terms left
        (a literal 0.0 when there is none).
    """
    columns = []  # per column of B: (k, b, b is a literal 1.0) for b not a literal 0.0
    for j in range(len(B[0])):
        column = []
        for k, b_row in enumerate(B):
            b = b_row[j]
            if isinstance(b, float):
                if b == 0.0:
                    continue
                column.append((k, b, b == 1.0))
            else:
                column.append((k, b, False))
        columns.append(column)
    out = []
    for row in A:
        new_row = []
        for column in columns:
            total: Any = 0.0
            for k, b, b_is_one in column:
                a = row[k]
                if isinstance(a, float):
                    if a == 0.0:
                        continue
                    term = b if a == 1.0 else a if b_is_one else a * b
                else:
                    term = a if b_is_one else a * b
                total = term if isinstance(total, float) and total == 0.0 else total + term
            new_row.append(total)
        out.append(new_row)
    return out


def constant(matrix: np.ndarray) -> Entries:
    """A numeric matrix as nested Python floats (so that its 0.0 and 1.0 are skipped)."""
    return [[float(v) for v in row] for row in np.asarray(matrix, dtype=float)]


def to_array(entries: Sequence[Sequence[Any]]) -> np.ndarray:
    """Shape (4, 4): numeric entries (3 or 4 rows of 4) as a homogeneous matrix."""
    out = np.eye(4)
    for i, row in enumerate(entries[:3]):
        out[i] = [float(v) for v in row]
    return out


def rot_x(c: Any, s: Any) -> Entries:
    """Rotation about x by the angle of cosine ``c`` and sine ``s``."""
    return [[1.0, 0.0, 0.0, 0.0], [0.0, c, -s, 0.0], [0.0, s, c, 0.0], [0.0, 0.0, 0.0, 1.0]]


def rot_y(c: Any, s: Any) -> Entries:
    """Rotation about y by the angle of cosine ``c`` and sine ``s``."""
    return [[c, 0.0, s, 0.0], [0.0, 1.0, 0.0, 0.0], [-s, 0.0, c, 0.0], [0.0, 0.0, 0.0, 1.0]]


def rot_z(c: Any, s: Any) -> Entries:
    """Rotation about z by the angle of cosine ``c`` and sine ``s``."""
    return [[c, -s, 0.0, 0.0], [s, c, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]


def translation(x: Any, y: Any, z: Any) -> Entries:
    """Translation by (x, y, z), m."""
    return [[1.0, 0.0, 0.0, x], [0.0, 1.0, 0.0, y], [0.0, 0.0, 1.0, z], [0.0, 0.0, 0.0, 1.0]]


@dataclass(frozen=True)
class Math:
    """What a math library gives the chain: trigonometry and the matrix product.

    Attributes:
        name: ``"numpy"``, ``"casadi"`` or ``"matrix"``.
        cos: element-wise cosine.
        sin: element-wise sine.
        matrix: a nested list of entries to the library's transform.
        mul: the product of two of the library's transforms.
    """

    name: str
    cos: Callable[[Any], Any]
    sin: Callable[[Any], Any]
    matrix: Callable[[Entries], Any]
    mul: Callable[[Any, Any], Any]


def _same(entries: Entries) -> Entries:
    return entries


#: Nested lists of NumPy arrays (any batch shape), multiplied by :func:`mul`.
NUMPY = Math("numpy", np.cos, np.sin, _same, mul)


def _casadi_cos(value: Any) -> Any:
    import casadi  # on use: importing CasADi costs every command some 0.015 s otherwise

    return casadi.cos(value)


def _casadi_sin(value: Any) -> Any:
    import casadi

    return casadi.sin(value)


#: Nested lists of CasADi symbols, multiplied by :func:`mul`.
CASADI = Math("casadi", _casadi_cos, _casadi_sin, _same, mul)
#: (4, 4) NumPy arrays of one configuration, multiplied by ``@``.
MATRIX = Math("matrix", np.cos, np.sin, to_array, np.matmul)


def error_transform(e: Any, math: Math) -> Any:
    """Trans(dx, dy, dz) · Rz(rz) · Ry(ry) · Rx(rx) for ``e = (dx, dy, dz, rx, ry, rz)`` (m, rad)."""
    cos, sin = math.cos, math.sin
    out = mul(translation(e[0], e[1], e[2]), rot_z(cos(e[5]), sin(e[5])))
    out = mul(out, rot_y(cos(e[4]), sin(e[4])))
    return math.matrix(mul(out, rot_x(cos(e[3]), sin(e[3]))))


def dh_factors(
    cos_alpha: Any, sin_alpha: Any, a: Any, cos_theta: Any, sin_theta: Any, d: Any
) -> list[Entries]:
    """The four factors of a modified D-H link: Rx(α), Dx(a), Rz(θ), Dz(d), as nested lists."""
    return [
        rot_x(cos_alpha, sin_alpha),
        translation(a, 0.0, 0.0),
        rot_z(cos_theta, sin_theta),
        translation(0.0, 0.0, d),
    ]


def dh_link(alpha: Any, a: Any, theta: Any, d: Any, math: Math) -> Any:
    """Rx(alpha) · Dx(a) · Rz(theta) · Dz(d), the modified D-H link (rad, m), composed."""
    factors = dh_factors(math.cos(alpha), math.sin(alpha), a, math.cos(theta), math.sin(theta), d)
    out = factors[0]
    for factor in factors[1:]:
        out = mul(out, factor)
    return math.matrix(out)
