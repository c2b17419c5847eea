"""Sparse products of the frozen lattice's constant blocks as diagonals (DIA) plus a rest.

On the lattice (h = dx, fluid particles numbered row by row) a stencil operator's fluid block
has a few constant index offsets, so it is stored as diagonals: ``dia_matvec`` streams them
with no column indices (measured 1.6x a CSR product at 100 x 100). The entries outside the
block (wall rows and columns) stay CSR. Both kernels accumulate ``y += A x`` (scipy's
sparsetools), and the two parts are applied in the order in which the CSR product visits a
row's entries, so every row is summed in the same order as ``M @ x``: the product is bit for
bit the CSR product (the diagonals' padding adds exact zeros). Off the lattice (many
offsets) or when a row's order cannot be reproduced, everything stays CSR.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse._sparsetools import csr_matvec, dia_matvec  # y += A x, no allocation

# diagonals are worth it while the padded storage stays close to the entries it replaces
MAX_FILL = 1.5


class BandedMatrix:
    """``M @ x`` of a CSR matrix as the diagonals of its block ``M[:rows, :cols]`` plus the
    CSR rest, summed in ``M``'s own order (see the module docstring)."""

    def __init__(self, band: sp.dia_matrix | None, rest: sp.csr_matrix, rest_first: bool = True):
        self.band, self.rest, self.rest_first = band, rest, rest_first
        self.shape = rest.shape
        if band is not None:
            self.offsets = band.offsets.astype(rest.indices.dtype)
            self.diags = np.ascontiguousarray(band.data)

    def matvec(self, x: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """y = M x into ``out`` (contiguous float64, overwritten) or a new array."""
        x = np.ascontiguousarray(x, dtype=np.float64)
        if out is None:
            y = np.zeros(self.shape[0])
        else:
            if not (out.flags.c_contiguous and out.dtype == np.float64):
                raise ValueError("banded: out must be a contiguous float64 array")
            y = out
            y.fill(0.0)
        if self.rest_first:
            self._rest(x, y)
            self._band(x, y)
        else:
            self._band(x, y)
            self._rest(x, y)
        return y

    def _band(self, x, y):
        if self.band is None:
            return
        m, n = self.band.shape
        dia_matvec(m, n, len(self.offsets), self.diags.shape[1], self.offsets, self.diags, x, y)

    def _rest(self, x, y):
        r = self.rest
        if r.nnz:
            csr_matvec(r.shape[0], r.shape[1], r.indptr, r.indices, r.data, x, y)

    def __matmul__(self, x: np.ndarray) -> np.ndarray:
        return self.matvec(np.asarray(x, dtype=float))


def banded(M: sp.csr_matrix, rows: int, cols: int) -> BandedMatrix:
    """``M`` as a ``BandedMatrix`` over its block ``[:rows, :cols]``; all CSR (no diagonals)
    when they do not pay (off the lattice) or cannot reproduce its summation order.

    The CSR product sums row i in the order of ``M.indices``; it is reproduced when every row
    of the block runs in one direction, the same for all rows (ascending: block then rest,
    whose columns are >= ``cols``; descending: rest then block), with the diagonals applied in
    that direction.
    """
    M = sp.csr_matrix(M, dtype=np.float64, copy=True)
    M.eliminate_zeros()  # stored zeros add exact zeros: dropping them keeps every sum
    if M.nnz == 0:
        return BandedMatrix(None, M)
    row = np.repeat(np.arange(M.shape[0]), np.diff(M.indptr))
    col = M.indices
    inside = (row < rows) & (col < cols)
    same_row = row[1:] == row[:-1]
    step = np.diff(col)[same_row]
    if np.all(step > 0):
        descending = False
    elif np.all(step < 0):
        descending = True
    else:
        return BandedMatrix(None, M)
    r_in, c_in = row[inside], col[inside]
    kk = c_in - r_in  # the diagonal of each entry; k: the diagonals present, ascending
    present = np.bincount(kk + rows, minlength=rows + cols) > 0
    k = np.flatnonzero(present) - rows
    work = np.clip(np.minimum(rows + k, cols) - np.maximum(0, k), 0, None).sum()
    if work > MAX_FILL * max(r_in.size, 1):
        return BandedMatrix(None, M)
    slot = np.cumsum(present) - 1  # diagonal -> its row in the DIA data
    if descending:  # applied from the last column to the first, as the CSR rows run
        slot, k = k.size - 1 - slot, k[::-1]
    data = np.zeros((k.size, cols))
    data[slot[kk + rows], c_in] = M.data[inside]
    band = sp.dia_matrix((data, k), shape=(rows, cols))
    keep = ~inside  # the rest keeps the CSR order within each row
    indptr = np.concatenate([[0], np.cumsum(np.bincount(row[keep], minlength=M.shape[0]))])
    rest = sp.csr_matrix((M.data[keep], col[keep], indptr.astype(M.indptr.dtype)), shape=M.shape)
    rest.has_sorted_indices = not descending
    return BandedMatrix(band, rest, descending)


class TwoBlocks:
    """``blockdiag(A, A) @ x`` as two products with the one ``BandedMatrix`` A (its
    diagonals are read from cache the second time; the same sums as the stacked product)."""

    def __init__(self, A: BandedMatrix):
        self.A = A
        m, n = A.shape
        self.shape = (2 * m, 2 * n)

    def matvec(self, x: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        m, n = self.A.shape
        y = np.empty(2 * m) if out is None else out
        self.A.matvec(x[:n], out=y[:m])
        self.A.matvec(x[n:], out=y[m:])
        return y

    def __matmul__(self, x: np.ndarray) -> np.ndarray:
        return self.matvec(np.asarray(x, dtype=float))
