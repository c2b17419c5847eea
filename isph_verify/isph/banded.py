"""Sparse products of the frozen lattice's constant blocks as diagonals (DIA) plus a rest.

On the lattice (h = dx, fluid particles numbered row by row) a stencil operator's fluid block
has a few constant index offsets, so it is stored as diagonals: ``dia_matvec`` streams them
with no column indices (measured 1.6x a CSR product at 100 x 100). A row goes to the
diagonals only if all its entries lie in the block (interior rows); the rows that also read
walls stay CSR. Each row is thus summed by one kernel, in the order of the CSR product
``M @ x`` (the diagonals applied in the direction in which the CSR rows run; their padding
adds exact zeros): the product is bit for bit the CSR product. Off the lattice (many
offsets) or when the rows do not all run one way, everything stays CSR.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

try:  # y += A x into a given array, no allocation: scipy's compiled kernels (private API)
    from scipy.sparse._sparsetools import csr_matvec, dia_matvec
except ImportError:  # a scipy without them: the public products (one allocation each)
    csr_matvec = dia_matvec = None

# diagonals are worth it while the padded storage stays close to the entries it replaces
MAX_FILL = 1.5


class BandedMatrix:
    """``M @ x`` as diagonals (``band``, rows that lie in the block) plus a CSR ``rest``
    (the other rows); ``band=None``: all CSR."""

    def __init__(self, band: sp.dia_matrix | None, rest: sp.csr_matrix):
        self.band, self.rest = band, rest
        self.shape = rest.shape
        # the kernels' arguments, formed once: a march step calls this four times, and at
        # 100 x 100 forming them per call was 9 us of each call's 45 us
        self._rest = (
            (rest.shape[0], rest.shape[1], rest.indptr, rest.indices, rest.data)
            if rest.nnz
            else None
        )
        if band is not None:
            self.offsets = band.offsets.astype(rest.indices.dtype)
            self.diags = np.ascontiguousarray(band.data)
            # rows [r0, r1) of the first diagonal: assigned, so y needs no zeroing there
            m, n = band.shape
            k = int(self.offsets[0])
            self.r0 = max(0, -k)
            self.r1 = max(self.r0, min(m, n - k, self.diags.shape[1] - k))
            nd, L = self.diags.shape
            self._first = (
                self.diags[0, self.r0 + k : self.r1 + k],
                slice(self.r0 + k, self.r1 + k),
            )
            self._dia = (m, n, nd - 1, L, self.offsets[1:], self.diags[1:])

    def matvec(self, x: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """y = M x into ``out`` (contiguous float64, overwritten) or a new array."""
        x = np.ascontiguousarray(x, dtype=np.float64)
        if out is None:
            y = np.empty(self.shape[0])
        else:
            if not (out.flags.c_contiguous and out.dtype == np.float64):
                raise ValueError("banded: out must be a contiguous float64 array")
            y = out
        if dia_matvec is None or csr_matvec is None:
            return self._public_matvec(x, y)
        if self.band is None:
            y.fill(0.0)
        else:
            r0, r1 = self.r0, self.r1
            y[:r0] = 0.0
            y[r1:] = 0.0
            d0, xs = self._first
            np.multiply(d0, x[xs], out=y[r0:r1])
            dia_matvec(*self._dia, x, y)
        if self._rest is not None:
            csr_matvec(*self._rest, x, y)
        return y

    def _public_matvec(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """The same product by scipy's public ones: a row is either a band row or a rest row,
        so each sum is still formed by one kernel in the CSR order (the same values; tested
        against the private kernels)."""
        y.fill(0.0)
        if self.band is not None:  # the block's rows and columns: the first m and n
            m, n = self.band.shape
            y[:m] = self.band @ x[:n]
        if self.rest.nnz:
            y += self.rest @ x
        return y

    def __matmul__(self, x: np.ndarray) -> np.ndarray:
        return self.matvec(np.asarray(x, dtype=float))


def banded(M: sp.csr_matrix, rows: int, cols: int) -> BandedMatrix:
    """``M`` as a ``BandedMatrix`` whose diagonals hold the rows of ``M[:rows]`` that read
    only columns ``< cols``; all CSR when diagonals do not pay (off the lattice) or the rows
    do not all run in one direction (ascending or descending columns)."""
    M = sp.csr_matrix(M, dtype=np.float64, copy=True)
    M.eliminate_zeros()  # stored zeros add exact zeros: dropping them keeps every sum
    M.indices = M.indices.astype(M.indptr.dtype)
    if M.nnz == 0:
        return BandedMatrix(None, M)
    row = np.repeat(np.arange(M.shape[0]), np.diff(M.indptr))
    col = M.indices
    step = np.diff(col)[row[1:] == row[:-1]]
    if np.all(step > 0):
        descending = False
    elif np.all(step < 0):
        descending = True
    else:
        return BandedMatrix(None, M)
    outside = (row >= rows) | (col >= cols)
    pure = np.bincount(row[outside], minlength=M.shape[0]) == 0  # rows wholly in the block
    inside = pure[row]
    r_in, c_in = row[inside], col[inside]
    kk = c_in - r_in  # the diagonal of each entry; k: the diagonals present, ascending
    present = np.bincount(kk + rows, minlength=rows + cols) > 0
    k = np.flatnonzero(present) - rows
    work = np.clip(np.minimum(rows + k, cols) - np.maximum(0, k), 0, None).sum()
    if k.size == 0 or work > MAX_FILL * r_in.size:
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
    return BandedMatrix(band, rest)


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
