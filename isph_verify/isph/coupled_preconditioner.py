"""Transform preconditioners of the coupled steady GMRES off the lattice (``steady.solve_coupled``).

On a disordered set no transform diagonalises V_FF or the pressure Schur complement, so the
block lower-triangular preconditioner [[V_hat, 0], [D, S_hat]] of ``solve_coupled`` only needs
operators that are spectrally close to them and cheap to invert. Both are built here from the
*mean interior stencil* of the disordered operators: every fluid particle keeps its lattice
index ``ij`` (``disorder.jitter`` displaces particles, never renumbers them), so each
operator's entries can be averaged by lattice offset over interior rows. The mean of rows
that each sum to zero (V, L, the difference gradients) sums to zero: the constant and the
smooth modes, which decide the Krylov convergence, keep the right symbol (a single row's
stencil does not: it is a random draw of the jitter).

* ``viscous_inverse_dst2``: V_hat^-1 by the 2-D DST-II of the N x N fluid grid (the odd
  reflection half a spacing beyond the first fluid row, instead of DST-I's at the wall row),
  for N whose DST-I is slow (N + 1 with a large prime factor, e.g. N = 400: 401) but whose
  DST-II is fast (N itself 13-smooth). A preconditioner only; it replaces the capacitance
  embedding (``lattice_solvers.EmbeddedDirichletInverse``) there, half its cost per
  application. Measured at 400 x 400, jitter 0.2: 73 coupled GMRES iterations against 74.
* ``spectral_schur``: S_hat^-1 on the fluid and wall pressures by the 2-D DCT-II of their
  (N + 2) x (N + 2) grid with the symbol of the lattice Schur complement of the same mean stencils,

      s(theta) = dg(theta) / v(theta) + dt (dg(theta) - l(theta)),   dg = -(sD_x sG_x + sD_y sG_y),

  the Fourier symbol of D V^-1 G - dt (L - D G) (the PPE block and the projection part of
  the Schur complement, see ``steady``). Averaging the entries by offset is T. F. Chan's
  optimal circulant (SIAM J. Sci. Stat. Comput. 9, 1988: the Frobenius-nearest circulant of
  a Toeplitz matrix averages its diagonals), here with the sine and cosine transforms of the
  velocity's and the pressure's closures; the block-triangular use of S_hat follows Elman,
  Silvester & Wathen, *Finite Elements and Fast Iterative Solvers* (2nd ed., OUP 2014),
  ch. 9, with the scale ``SCHUR_SCALE``. Other rows (Method 2's coupling rows) keep the
  diagonal S_hat. Measured at 400 x 400, jitter 0.2 (with the DST-II V_hat): 54 iterations
  against 73 with the diagonal (53 with GMRES(30), ``steady.RESTART_SPECTRAL``).
* ``ppe_transpose_preconditioner``: the DCT-II inverse of the mean PPE stencil, for the left
  null vector of the PPE (``incompatibility``), in place of the algebraic multigrid.

Measured against the previous preconditioner (embedded DST-I V_hat of the centre row,
diagonal S_hat, GMRES(50)), jitter 0.2 unless said, coupled GMRES iterations (previous):
N = 50: 54 (66), 60: 52 (67), 80: 48 (73), 100: 53-55 (71-73), 120: 45 (70), 400: 53 (74);
N = 60 jitter 0.1: 47 (53), 0.4: 80 (110), 0.5: 115 (187); relaxed 50 (53); Method 3 52 (67);
h = 1.2 dx 49 (57), 1.5 dx 47 (53); corrected operators 51 (56); Method 2 (diagonal S_hat,
only V_hat changes) 78 (72). The fields stay within the regression rule of the direct solve,
but GMRES stops on the preconditioned residual, whose weights the new S_hat changes: the
largest difference measured was 4.3e-10 (N = 60, jitter 0.5; 4.2e-10 at N = 100, jitter
0.4), against 1.2e-10 before; 2e-11 - 1e-10 at jitter <= 0.3.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.fft import dctn, dstn, idctn, idstn

from ..threads import fft_workers
from .lattice_solvers import _largest_prime_factor

SMOOTH = 13  # pocketfft's fast radices; a larger prime factor costs 4-6x (lattice_solvers)
# The pressure grid has N + 2 points a side (402 at N = 400 = 2 3 67): its DCT-II measured
# 2x a 13-smooth length, a few per cent of an iteration; 1002 = 2 3 167 2.6x, and lengths
# with a large prime (802 = 2 401, Bluestein) up to 20x: there the diagonal S_hat is kept
SCHUR_SMOOTH = 100
MAX_ROWS = 8192
# S_hat = SCHUR_SCALE x the symbol. The eigenvalues of the preconditioned system are those of
# V_hat^-1 V (spread about 1 off the lattice) and of S_hat^-1 S (the inf-sup range below 1
# for the symbol itself); halving S_hat moves the second cluster onto the first. Measured
# at 400 x 400, jitter 0.2: 60, 54, 62 iterations for the scales 1, 0.5, 0.35; at N = 60 and
# 100 (seeds 1, 3) 50-59 for 1 and 53-55 for 0.5, fields 4e-11 from the direct solve
SCHUR_SCALE = 0.5  # interior rows averaged per stencil (a strided sample: the mean to ~1 %)


def fast_length(n: int, smooth: int = SMOOTH) -> bool:
    """True when a DST-II / DCT-II of length n is fast (no prime factor above ``smooth``)."""
    return n >= 2 and _largest_prime_factor(n) <= smooth


def mean_stencil(M: sp.csr_matrix, d) -> tuple[np.ndarray, np.ndarray]:
    """The interior stencil of the fluid rows of ``M`` averaged by lattice offset.

    Parameters
    ----------
    M : sparse matrix
        Its first ``d.nF`` rows are fluid rows (V, Gx, Gy, Dx, Dy, L all are).
    d : Discretisation

    Returns
    -------
    (offsets (k, 2) int, weights (k,)) over a strided sample of at most ``MAX_ROWS`` fluid
    rows at least the stencil's reach from the walls (only the sampled rows are read: the
    whole matrix would cost 0.05 s a matrix at N = 400). Cached on ``d`` by name.
    """
    N = d.ps.n_side
    ij = d.ps.ij
    fij = ij[: d.nF]
    # a strided sample of the central half of the fluid grid, far from the walls for any
    # stencil narrower than N / 4 (checked: rows nearer than the reach are dropped)
    rows = np.nonzero(np.all((fij > N // 4) & (fij <= N - N // 4), axis=1))[0]
    if rows.size == 0:
        rows = np.arange(d.nF)
    rows = rows[:: max(1, rows.size // MAX_ROWS)]
    sub = M[rows]
    counts = np.diff(sub.indptr)
    o = ij[sub.indices] - ij[np.repeat(rows, counts)]
    data = sub.data
    reach = int(np.abs(o).max())
    inside = np.all((fij[rows] > reach) & (fij[rows] <= N - reach), axis=1)
    if not inside.all():
        keep = np.repeat(inside, counts)
        rows, o, data = rows[inside], o[keep], data[keep]
    if rows.size == 0:
        raise ValueError("no interior rows: the grid is narrower than the stencil")
    side = 2 * reach + 1
    code = (o[:, 0] + reach) * side + (o[:, 1] + reach)
    w = np.bincount(code, weights=data, minlength=side * side) / rows.size
    k = np.nonzero(w)[0]
    return np.column_stack([k // side - reach, k % side - reach]), w[k]


def _symbol(stencil, theta: np.ndarray, parity: str) -> np.ndarray:
    """sum_o w_o f_i(o_i theta_i) f_j(o_j theta_j) on the grid [j, i] (fluid particles are
    row-major, i fastest), f = cos or sin by ``parity`` ('cc', 'sc': odd in i, 'cs': odd in
    j): F_j^T W F_i with W the stencil's weights on its offset grid [o_j, o_i]."""
    off, w = stencil
    r = int(np.abs(off).max())
    W = np.zeros((2 * r + 1, 2 * r + 1))
    np.add.at(W, (off[:, 1] + r, off[:, 0] + r), w)
    o = np.arange(-r, r + 1)[:, None] * theta[None, :]
    Fi = np.sin(o) if parity == "sc" else np.cos(o)
    Fj = np.sin(o) if parity == "cs" else np.cos(o)
    return Fj.T @ W @ Fi


def _cached_stencil(d, name: str):
    """``mean_stencil`` of operator ``name`` of ``d``, computed once per discretisation."""
    cache = d.__dict__.setdefault("_mean_stencils", {})
    if name not in cache:
        cache[name] = mean_stencil(getattr(d, name), d)
    return cache[name]


def viscous_inverse_dst2(d):
    """A solver of (..., N, N) fluid grids approximating V_FF^-1 off the lattice: the mean
    interior stencil of V inverted by the 2-D DST-II (a preconditioner, not an inverse)."""
    N = d.ps.n_side
    theta = np.arange(1, N + 1) * np.pi / N
    lam = _symbol(_cached_stencil(d, "V"), theta, "cc")

    def solve(f):
        w = fft_workers(f.size)
        Z = dstn(f, type=2, axes=(-2, -1), workers=w)
        Z /= lam  # in place; the inverse overwrites its input: no temporaries
        return idstn(Z, type=2, axes=(-2, -1), overwrite_x=True, workers=w)

    return solve


def pressure_grid_solver(d, n_eq: int, inv_symbol: np.ndarray):
    """r -> (the DCT-II multiplier ``inv_symbol``) r on the (N + 2) x (N + 2) grid of the
    fluid and wall pressures, the first ``n_eq`` entries of r; None when those unknowns are
    not that grid (Method 2, whose PPE rows are the fluid alone) or its DCT is slow
    (``SCHUR_SMOOTH``).

    The grid holds the walls: the wall rows are PPE rows whose dummies fold onto them (the
    half-sample even reflection of DCT-II, as in ``lattice_solvers.TransformSolver``).
    """
    N, nF = d.ps.n_side, d.nF
    M = N + 2
    if n_eq != M * M or inv_symbol.shape != (M, M) or not fast_length(M, SCHUR_SMOOTH):
        return None
    e = d.ps.ij[:n_eq]
    if e.min() != 0 or e.max() != M - 1:
        return None
    flat = e[:, 1] * M + e[:, 0]  # grid [j, i], as the fluid ordering
    if np.bincount(flat, minlength=M * M).max() != 1:  # each grid point once
        return None
    # the fluid particles fill the grid's interior block in order (j slow, i fast): a block
    # copy; the 4 N + 4 walls by index
    fluid_block = bool(np.array_equal(flat[:nF].reshape(N, N), _interior(M)))
    walls = flat[nF:]

    def solve(r, out):
        G = np.empty((M, M))
        if fluid_block:
            G[1:-1, 1:-1] = r[:nF].reshape(N, N)
            G.ravel()[walls] = r[nF:n_eq]
        else:
            G.ravel()[flat] = r[:n_eq]
        w = fft_workers(M * M)
        X = dctn(G, type=2, norm="ortho", overwrite_x=True, workers=w)
        X *= inv_symbol
        X = idctn(X, type=2, norm="ortho", overwrite_x=True, workers=w)
        if fluid_block:
            out[:nF] = X[1:-1, 1:-1].ravel()
            out[nF:n_eq] = X.ravel()[walls]
        else:
            out[:n_eq] = X.ravel()[flat]
        return out

    return solve


def pressure_angles(d) -> np.ndarray:
    """DCT-II angles k pi / (N + 2), k = 0 .. N + 1, of the fluid and wall pressure grid."""
    M = d.ps.n_side + 2
    return np.arange(M) * np.pi / M


def spectral_schur(d, n_eq: int, shat: np.ndarray):
    """S_hat^-1 of the coupled preconditioner: the lattice Schur symbol of the mean stencils
    by the DCT-II of the (N + 2) x (N + 2) grid of the fluid and wall pressures (the PPE rows
    of Methods 1 and 3, ``pressure_grid_solver``), ``shat`` (the diagonal S_hat) on any
    further rows.

    Measured and rejected: the DCT of the fluid block alone with the diagonal on the wall
    rows, 62 instead of 60 iterations at 400 x 400 but fields 1.7e-10 - 4.9e-10 from the
    direct solve at N = 60, 100 (2e-11 - 5e-11 with the walls in the grid): the decoupled
    wall rows leave a residual that costs accuracy.

    Parameters
    ----------
    d : Discretisation
    n_eq : int
        PPE rows; the grid is used only when they are the fluid and wall particles.
    shat : (nz,) array
        The diagonal approximation (``steady._schur_diagonal``) of every pressure row.

    Returns
    -------
    callable r -> S_hat^-1 r on (nz,) vectors, or None (the caller keeps the diagonal) when
    the rows are not that grid or the symbol is not positive.
    """
    if n_eq != (d.ps.n_side + 2) ** 2:
        return None
    theta = pressure_angles(d)
    v = _symbol(_cached_stencil(d, "V"), theta, "cc")
    lap = _symbol(_cached_stencil(d, "L"), theta, "cc")
    dg = -(
        _symbol(_cached_stencil(d, "Dx"), theta, "sc")
        * _symbol(_cached_stencil(d, "Gx"), theta, "sc")
        + _symbol(_cached_stencil(d, "Dy"), theta, "cs")
        * _symbol(_cached_stencil(d, "Gy"), theta, "cs")
    )
    with np.errstate(divide="ignore", invalid="ignore"):
        s = dg / v + d.dt * (dg - lap)
    s[0, 0] = 1.0  # the constant (0 / 0): S annihilates it, the gauge row fixes it
    if not np.all(np.isfinite(s)) or s.min() <= 0.0:
        return None
    grid = pressure_grid_solver(d, n_eq, 1.0 / (SCHUR_SCALE * s))
    if grid is None:
        return None
    inv_shat = 1.0 / shat

    def apply(r):
        return grid(r, r * inv_shat)

    return apply


def ppe_transpose_preconditioner(d, n_eq: int):
    """r -> an approximate solve with A^T, A = L T the pin-gauge PPE matrix of a disordered
    set: the DCT-II inverse of the mean interior stencil of L (transposed: offsets negated)
    on the fluid and wall pressure grid, the constant mode passed unchanged (the gauge row
    fixes it). For ``incompatibility.left_null_vector``; None when the grid does not apply.
    """
    theta = pressure_angles(d)
    off, w = _cached_stencil(d, "L")
    lam = _symbol((-off, w), theta, "cc")
    lam[0, 0] = 1.0  # L annihilates constants
    if np.any(lam[1:, :] >= 0.0) or np.any(lam[0, 1:] >= 0.0):
        return None  # not a negative definite Laplacian symbol off the constant
    grid = pressure_grid_solver(d, n_eq, 1.0 / lam)
    if grid is None:
        return None
    return lambda r: grid(r, np.empty(n_eq))


def _interior(M: int) -> np.ndarray:
    """Flat indices of the (M - 2) x (M - 2) interior block of an M x M grid."""
    idx = np.arange(M * M).reshape(M, M)
    return idx[1:-1, 1:-1]
