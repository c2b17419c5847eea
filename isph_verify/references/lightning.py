"""Lightning Stokes solver for the zero-Reynolds lid-driven cavity: a mesh-free reference.

Method (Brubeck & Trefethen, "Lightning Stokes solver", SIAM J. Sci. Comput. 44, 2022):

* Goursat representation of the biharmonic stream function (Goursat 1898; see Langlois,
  "Slow viscous flow", 1964), with z = x + i y and analytic f, g:

      psi = Im(conj(z) f(z) + g(z)),      u = dpsi/dy, v = -dpsi/dx   (the project's sign),

  hence, from 2 dpsi/dz = psi_x - i psi_y = -v - i u,

      u - i v = conj(z) f'(z) + g'(z) - conj(f(z)),
      omega = v_x - u_y = -lap psi = -4 Im f'(z),      p - i omega = 4 f'(z)   (nu = rho = 1)

  (p_x = -omega_y, p_y = omega_x from lap u = grad p: Cauchy-Riemann for p - i omega). The
  field is an exact Stokes flow for any f, g; only the boundary conditions are approximated.
  ``check_stokes`` verifies these relations by finite differences of the returned fields.
* f and g are expanded in the same basis: a polynomial of degree ``degree`` built by
  Vandermonde with Arnoldi (Brubeck, Nakatsukasa & Trefethen, SIAM Rev. 63, 2021) on the
  boundary samples, plus simple poles d_j / (z - z_kj) exponentially clustered on the exterior
  bisector of each of the four corners w_k, at the tapered distances
  d_j = exp(-sigma (sqrt(n) - sqrt(j))), j = 1..n, sigma = 4 (Gopal & Trefethen, PNAS 116,
  2019, and SIAM J. Numer. Anal. 57, 2019): root-exponential convergence at the corner
  singularities (the lid discontinuity, the Moffatt eddies).
* Boundary conditions psi = 0 and (u, v) = (U(x), 0) on the lid, (0, 0) elsewhere, imposed
  at boundary samples clustered at the corners with the same tapering (about three samples
  per pole, down below the closest pole), by linear least squares (LAPACK gelsd). Rows are
  weighted by the distance to the nearest corner, as in Gopal & Trefethen's lightning
  Laplace code and Brubeck & Trefethen's cavity example: the uniform lid's velocity jumps at
  the top corners, where no smooth approximant can match it; the weight asks for accuracy
  in proportion to the distance from the corner.

The uniform lid is u = 1 on 0 < x < 1, y = 1 (the corner points themselves carry no weight,
as in the FEM's "static" convention; the continuous problem does not depend on it). The
regularised lid is U = 16 x^2 (1 - x)^2. The solution is mirror-symmetric about x = 1/2
(u, psi even; v, p odd); the samples are mirror-symmetric, and the symmetry error is
reported by ``summary``.

Null space: f -> f + c z (c real) changes neither psi nor (u, v), only p by 4 c (the
pressure constant); f -> f + gamma, g -> g + conj(gamma) z changes nothing. The rank-deficient
least-squares problem is solved in the minimum-norm sense and the gauge below fixes p.

Pressure gauge: zero mean over the unit square, as the FEM (``isph_verify.fem.stokes``):
mean(p) = 4 Re int_0^1 (f(1 + i y) - f(i y)) dy (Green: int int f' dx dy), computed by
Gauss-Legendre on panels graded towards the corners. By the mirror symmetry this equals the
gauge p(1/2, y) = 0.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError, NumericalError, check_choice, check_finite_number, check_int

from ..scene import LID_PROFILES as LIDS  # noqa: E402 - defined once

CORNERS = np.array([0.0, 1.0, 1.0 + 1.0j, 1.0j])  # counter-clockwise from (0, 0)
CENTRE = 0.5 + 0.5j
SIGMA = 4.0  # Gopal & Trefethen's taper constant
N_POLES_RANGE = (0, 200)
DEGREE_RANGE = (4, 200)
TOL_RANGE = (1e-14, 1e-1)
CHUNK = 2048  # points per block in field evaluation (memory ~ 13 MB)
# defaults: weighted boundary error ~4e-11 (uniform), ~1e-12 (regularised); see
# ``convergence_table``
DEFAULTS = {"uniform": {"n_poles": 40, "degree": 40}, "regularised": {"n_poles": 20, "degree": 30}}


class SolverError(NumericalError):
    """The least-squares fit missed its tolerance: a numerical failure (exit status 3)."""


def lid_profile(x: np.ndarray, lid: str) -> np.ndarray:
    """Tangential lid velocity U(x): 1, or 16 x^2 (1 - x)^2 (zero at the corners)."""
    return np.ones_like(x) if lid == "uniform" else 16.0 * x**2 * (1.0 - x) ** 2


def tapered_distances(n: int, count: int | None = None) -> np.ndarray:
    """exp(-sigma (sqrt(n) - sqrt(t))) at t = 1..n (poles) or ``count`` values of t in (0, n].

    Gopal & Trefethen (2019): the tapered exponential clustering that gives root-exponential
    convergence for corner singularities.
    """
    t = (
        np.arange(1, n + 1, dtype=np.float64)
        if count is None
        else np.linspace(0.0, n, count + 1)[1:]
    )
    return np.exp(-SIGMA * (np.sqrt(n) - np.sqrt(t)))


def boundary_samples(n_poles: int, degree: int) -> tuple[np.ndarray, np.ndarray]:
    """Boundary points (complex) and the index of their side (0 bottom, 1 right, 2 lid, 3 left).

    Per side: clustered samples at 3 n_poles + 1 tapered distances (down to exp(-sigma
    sqrt(n)), below the closest pole) from each end, kept up to 1/2, and max(2 degree, 40)
    equispaced interior points; the same for every side, so the set is mirror-symmetric.
    """
    d = tapered_distances(max(n_poles, 1), 3 * max(n_poles, 1) + 1)
    d = d[d < 0.5]
    m = max(2 * degree, 40)
    s = np.concatenate((d, (np.arange(m) + 0.5) / m, 1.0 - d))
    s = np.unique(s)
    pts, side = [], []
    for k in range(4):
        a, b = CORNERS[k], CORNERS[(k + 1) % 4]
        pts.append(a + s * (b - a))
        side.append(np.full(s.size, k))
    return np.concatenate(pts), np.concatenate(side)


@dataclass
class Basis:
    """Polynomial (Arnoldi) and pole columns shared by f and g."""

    degree: int
    poles: np.ndarray  # complex pole positions
    scale: np.ndarray  # Newman numerators d_j (the pole's distance to its corner)
    hess: np.ndarray  # (degree + 1, degree) Arnoldi Hessenberg matrix
    radius: float

    @classmethod
    def build(cls, z: np.ndarray, n_poles: int, degree: int) -> Basis:
        """Arnoldi on the samples ``z``: q_0 = 1, H[k+1, k] q_{k+1} = s q_k - sum H[j, k] q_j,
        s = (z - c) / R, orthonormal in the discrete inner product (1/M) sum over samples."""
        radius = float(np.max(np.abs(z - CENTRE)))
        s = (z - CENTRE) / radius
        m = z.size
        q = np.zeros((m, degree + 1), dtype=complex)
        q[:, 0] = 1.0
        hess = np.zeros((degree + 1, degree), dtype=complex)
        for k in range(degree):
            v = s * q[:, k]
            for _ in range(2):  # re-orthogonalise once (classical Gram-Schmidt twice)
                c = q[:, : k + 1].conj().T @ v / m
                hess[: k + 1, k] += c
                v = v - q[:, : k + 1] @ c
            hess[k + 1, k] = np.linalg.norm(v) / np.sqrt(m)
            q[:, k + 1] = v / hess[k + 1, k]
        dist = tapered_distances(n_poles) if n_poles else np.zeros(0)
        poles, scale = [], []
        for w in CORNERS:
            direction = (w - CENTRE) / abs(w - CENTRE)  # exterior bisector of the corner
            poles.append(w + dist * direction)
            scale.append(dist)
        return cls(degree, np.concatenate(poles), np.concatenate(scale), hess, radius)

    @property
    def size(self) -> int:
        return self.degree + 1 + self.poles.size

    def columns(self, z: np.ndarray, order: int = 0) -> np.ndarray:
        """(len(z), size) complex matrix of the basis functions' ``order``-th derivative."""
        return self.derivatives(z, order)[order]

    def derivatives(self, z: np.ndarray, order: int) -> list[np.ndarray]:
        """[columns(z, 0), ..., columns(z, order)], sharing one pass of the recurrence.

        Polynomial part: the Arnoldi recurrence differentiated term by term,
        H[k+1, k] q_{k+1}^(m) = s q_k^(m) + (m / R) q_k^(m-1) - sum_j H[j, k] q_j^(m).
        """
        z = np.asarray(z, dtype=complex).ravel()
        s = (z - CENTRE) / self.radius
        qs: list[np.ndarray] = []
        for m in range(order + 1):
            q = np.zeros((z.size, self.degree + 1), dtype=complex)
            q[:, 0] = 1.0 if m == 0 else 0.0
            for k in range(self.degree):
                v = s * q[:, k] - q[:, : k + 1] @ self.hess[: k + 1, k]
                if m:
                    v = v + (m / self.radius) * qs[m - 1][:, k]
                q[:, k + 1] = v / self.hess[k + 1, k]
            qs.append(q)
        inv = 1.0 / (z[:, None] - self.poles[None, :])
        out, rat = [], self.scale[None, :] * inv
        for m in range(order + 1):
            # d^m/dz^m [d / (z - p)] = (-1)^m m! d / (z - p)^(m + 1)
            out.append(np.hstack((qs[m], rat)))
            rat = -(m + 1) * rat * inv
        return out


def _system(basis: Basis, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Real matrices giving psi, u, v at ``z`` from the real unknowns [Re a, Im a, Re b, Im b]
    (f = sum a_j phi_j, g = sum b_j phi_j)."""
    phi, dphi = basis.derivatives(z, 1)
    zc = np.conj(z)[:, None]
    psi = np.hstack(((zc * phi).imag, (zc * phi).real, phi.imag, phi.real))
    # u - i v: f -> conj(z) f' - conj(f); a real coefficient and an imaginary one differ
    big_u = np.hstack((zc * dphi - np.conj(phi), 1j * (zc * dphi + np.conj(phi)), dphi, 1j * dphi))
    return psi, big_u.real, -big_u.imag


@dataclass
class LightningSolution:
    """Coefficients of f and g, with field evaluation on the closed unit square."""

    lid: str
    n_poles: int
    degree: int
    basis: Basis
    coef_f: np.ndarray  # complex coefficients of f
    coef_g: np.ndarray
    p_mean: float  # subtracted from 4 Re f' (zero-mean gauge)
    info: dict
    timings: dict
    _cache: dict = field(default_factory=dict, repr=False)

    def _z(self, points) -> np.ndarray:
        pts = np.asarray(points, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 2:
            raise InputError(f"points: expected an array of shape (N, 2), got {pts.shape}")
        slack = 1e-12
        if pts.size and (
            not np.isfinite(pts).all() or pts.min() < -slack or pts.max() > 1.0 + slack
        ):
            raise InputError("points: coordinates must lie in the cavity [0, 1]^2")
        return pts[:, 0] + 1j * pts[:, 1]

    def _blocks(self, points, fn):
        """Apply ``fn(z_block)`` (returning a tuple of arrays) to blocks of CHUNK points: the
        basis matrix of a block is CHUNK x (4 n_poles + degree + 1) complex numbers."""
        z = self._z(points)
        parts = [fn(z[i : i + CHUNK]) for i in range(0, max(z.size, 1), CHUNK)]
        return tuple(np.concatenate([p[k] for p in parts]) for k in range(len(parts[0])))

    def evaluate(self, points) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """u, v, p at ``points`` (shape (N, 2) in [0, 1]^2); p has zero mean over the square.

        At the four corner points themselves the values are not meaningful (the closest
        poles are 1e-11 away; the uniform lid's velocity is discontinuous there)."""

        def block(z):
            phi, dphi = self.basis.derivatives(z, 1)
            f, df = phi @ self.coef_f, dphi @ self.coef_f
            big_u = np.conj(z) * df + dphi @ self.coef_g - np.conj(f)
            return big_u.real, -big_u.imag, 4.0 * df.real - self.p_mean

        u, v, p = self._blocks(points, block)
        return u, v, p

    def psi(self, points) -> np.ndarray:
        """Stream function (u = dpsi/dy, v = -dpsi/dx; psi < 0 in the primary vortex)."""

        def block(z):
            phi = self.basis.columns(z, 0)
            return ((np.conj(z) * (phi @ self.coef_f) + phi @ self.coef_g).imag,)

        return self._blocks(points, block)[0]

    def velocity_gradient(self, points) -> tuple[np.ndarray, ...]:
        """u, v, u_x, u_y, v_x, v_y at ``points``: the analytic derivatives of the approximant.

        With W = u - i v = conj(z) f' + g' - conj(f), dW/dz = conj(z) f'' + g'' = A and
        dW/dconj(z) = f' - conj(f') = 2 i Im f', so W_x = A + 2 i Im f' and
        W_y = i A + 2 Im f' (u_x + v_y = Re W_x - Im W_y = 0 identically)."""

        def block(z):
            phi, dphi, d2phi = self.basis.derivatives(z, 2)
            f, df, d2f = phi @ self.coef_f, dphi @ self.coef_f, d2phi @ self.coef_f
            big_w = np.conj(z) * df + dphi @ self.coef_g - np.conj(f)
            a = np.conj(z) * d2f + d2phi @ self.coef_g
            w_x, w_y = a + 2j * df.imag, 1j * a + 2.0 * df.imag
            return big_w.real, -big_w.imag, w_x.real, w_y.real, -w_x.imag, -w_y.imag

        return self._blocks(points, block)

    def vorticity(self, points) -> np.ndarray:
        """omega = v_x - u_y = -4 Im f'."""
        return self._blocks(
            points, lambda z: (-4.0 * (self.basis.columns(z, 1) @ self.coef_f).imag,)
        )[0]

    def dpdy(self, points) -> np.ndarray:
        """dp/dy = Re(4 f'' i) = -4 Im f''."""
        return self._blocks(
            points, lambda z: (-4.0 * (self.basis.columns(z, 2) @ self.coef_f).imag,)
        )[0]


def _mean_pressure(basis: Basis, coef_f: np.ndarray) -> float:
    """(1/|Omega|) int p dA with p = 4 Re f': 4 Re int_0^1 (f(1 + i y) - f(i y)) dy.

    f has logarithmic corner singularities (p ~ 1/r at the lid corners): Gauss-Legendre
    (20 nodes) on 2 x 30 panels halving towards y = 0 and y = 1.
    """
    edges = np.concatenate(([0.0], 0.5 * 2.0 ** -np.arange(30)[::-1], [0.5]))
    edges = np.unique(np.concatenate((edges, 1.0 - edges)))
    x, w = np.polynomial.legendre.leggauss(20)
    a, b = edges[:-1, None], edges[1:, None]
    y = (0.5 * (b - a) * x + 0.5 * (a + b)).ravel()
    wy = (0.5 * (b - a) * w).ravel()
    col = basis.columns(np.concatenate((1.0 + 1j * y, 1j * y)), 0) @ coef_f
    diff = col[: y.size] - col[y.size :]
    return float(4.0 * np.sum(wy * diff).real)


def row_weights(z: np.ndarray, lid: str) -> np.ndarray:
    """Least-squares row weights: distance to the nearest lid corner for the uniform lid
    (its data jump there), capped at 1; 1 for the continuous regularised data."""
    if lid != "uniform":
        return np.ones(z.size)
    return np.minimum(np.min(np.abs(z[:, None] - CORNERS[None, 2:]), axis=1), 1.0)


def solve_lightning(
    lid: str = "uniform", n_poles=None, degree=None, tol: float = 1e-8
) -> LightningSolution:
    """Solve the Stokes cavity by the lightning method (module docstring).

    Parameters
    ----------
    lid : {"uniform", "regularised"}
        Lid profile: u = 1, or u = 16 x^2 (1 - x)^2.
    n_poles : int, optional
        Poles per corner in [0, 200] (default 40 uniform, 20 regularised).
    degree : int, optional
        Degree of the polynomial part in [4, 200] (default 40 uniform, 30 regularised).
    tol : float
        Required weighted maximum boundary error (distance-to-corner times the error of
        psi, u, v on the samples), in [1e-14, 0.1]; missing it raises ``SolverError``.

    Returns
    -------
    LightningSolution
        With ``evaluate``, ``psi``, ``vorticity``, ``dpdy`` and the solver record ``info``.
    """
    lid = check_choice("--lid", lid, LIDS)
    n_poles = check_int(
        "--n-poles", DEFAULTS[lid]["n_poles"] if n_poles is None else n_poles, *N_POLES_RANGE
    )
    degree = check_int(
        "--degree", DEFAULTS[lid]["degree"] if degree is None else degree, *DEGREE_RANGE
    )
    tol = check_finite_number("--tol", tol, *TOL_RANGE)
    t0 = time.perf_counter()
    z, side = boundary_samples(n_poles, degree)
    basis = Basis.build(z, n_poles, degree)
    a_psi, a_u, a_v = _system(basis, z)
    u_bc = np.where(side == 2, lid_profile(z.real, lid), 0.0)
    wt = row_weights(z, lid)
    mat = np.vstack((a_psi, a_u, a_v)) * np.tile(wt, 3)[:, None]
    rhs = np.concatenate((np.zeros(z.size), u_bc, np.zeros(z.size))) * np.tile(wt, 3)
    # equilibrate the columns (pole columns near a corner are large only there)
    cnorm = np.linalg.norm(mat, axis=0)
    cnorm[cnorm == 0.0] = 1.0
    t1 = time.perf_counter()
    sol, _, rank, sv = np.linalg.lstsq(mat / cnorm, rhs, rcond=None)
    c = sol / cnorm
    t2 = time.perf_counter()
    nb = basis.size
    coef_f = c[:nb] + 1j * c[nb : 2 * nb]
    coef_g = c[2 * nb : 3 * nb] + 1j * c[3 * nb :]
    resid = (mat @ c - rhs).reshape(3, -1)
    err_psi = np.abs(a_psi @ c)
    err_vel = np.hypot(a_u @ c - u_bc, a_v @ c)
    away = wt > 1e-2
    info = {
        "method": "lightning Stokes (Brubeck & Trefethen 2022): Goursat functions as "
        "rational functions with poles clustered at the corners, least squares",
        "n_poles_per_corner": n_poles,
        "poles": int(basis.poles.size),
        "polynomial_degree": degree,
        "unknowns": int(4 * nb),
        "boundary_points": int(z.size),
        "rows": int(mat.shape[0]),
        "rank": int(rank),
        "condition": float(sv[0] / sv[-1]),
        "max_weighted_error": float(np.abs(resid).max()),
        "rms_weighted_error": float(np.sqrt(np.mean(resid**2))),
        "max_psi_error": float(err_psi.max()),
        "max_velocity_error_beyond_0.01": float(err_vel[away].max()),
        "tol": tol,
    }
    if not info["max_weighted_error"] <= tol:
        raise SolverError(
            f"--tol: weighted boundary error {info['max_weighted_error']:.2e} "
            f"above {tol:g} with {n_poles} poles per corner; add poles"
        )
    p_mean = _mean_pressure(basis, coef_f)
    t3 = time.perf_counter()
    timings = {"assemble_s": t1 - t0, "lstsq_s": t2 - t1, "gauge_s": t3 - t2, "total_s": t3 - t0}
    return LightningSolution(lid, n_poles, degree, basis, coef_f, coef_g, p_mean, info, timings)


# ------------------------------------------------------------------------- post-processing


def check_stokes(sol: LightningSolution, points, h: float = 2e-3) -> dict:
    """Residuals of the Stokes equations by central differences of the returned fields.

    Max over ``points`` of |lap u - p_x|, |lap v - p_y| (nu = 1) and |u_x + v_y|, with the
    5-point Laplacian and 2-point derivatives of steps h and h/2, Richardson-extrapolated
    (truncation O(h^4)), next to the size of the terms (max |p_x|, |p_y|). Verifies the
    Goursat formulas and the sign of p.
    """
    pts = np.asarray(points, dtype=np.float64)

    def residuals(step):
        e = np.array([[step, 0.0]]), np.array([[0.0, step]])
        c = sol.evaluate(pts)
        xp, xm = sol.evaluate(pts + e[0]), sol.evaluate(pts - e[0])
        yp, ym = sol.evaluate(pts + e[1]), sol.evaluate(pts - e[1])
        lap = [(xp[k] + xm[k] + yp[k] + ym[k] - 4.0 * c[k]) / step**2 for k in (0, 1)]
        px, py = (xp[2] - xm[2]) / (2 * step), (yp[2] - ym[2]) / (2 * step)
        div = (xp[0] - xm[0]) / (2 * step) + (yp[1] - ym[1]) / (2 * step)
        return np.array([lap[0] - px, lap[1] - py, div]), max(np.abs(px).max(), np.abs(py).max())

    # Richardson: both stencils are O(h^2) with an even expansion, so (4 R(h/2) - R(h)) / 3
    # is O(h^4) (rounding ~ 1e-16 |u| / h^2 stays below 1e-9 at h = 1e-3)
    r1, scale = residuals(h)
    r2, _ = residuals(h / 2)
    r = np.abs((4.0 * r2 - r1) / 3.0).max(axis=1)
    return {
        "momentum_x": float(r[0]),
        "momentum_y": float(r[1]),
        "divergence": float(r[2]),
        "pressure_gradient_scale": float(scale),
        "step": h,
    }


def symmetry_error(sol: LightningSolution, count: int = 41) -> dict:
    """Max departure from the mirror symmetry about x = 1/2 on a count x count grid of the
    closed square without its four corners: u(1 - x, y) = u(x, y), v(1 - x, y) = -v(x, y),
    p(1 - x, y) = -p(x, y) (p relative to max |p| on the grid: p ~ 1/r at the lid corners)."""
    s = np.linspace(0.0, 1.0, count)
    X, Y = np.meshgrid(s, s)
    pts = np.column_stack((X.ravel(), Y.ravel()))
    pts = pts[~(np.isin(pts[:, 0], (0.0, 1.0)) & np.isin(pts[:, 1], (0.0, 1.0)))]
    mir = np.column_stack((1.0 - pts[:, 0], pts[:, 1]))
    a, b = sol.evaluate(pts), sol.evaluate(mir)
    return {
        "u": float(np.abs(a[0] - b[0]).max()),
        "v": float(np.abs(a[1] + b[1]).max()),
        "p_relative": float(np.abs(a[2] + b[2]).max() / np.abs(a[2]).max()),
    }


def _stagnation(sol: LightningSolution, start, scale: float) -> np.ndarray:
    """Zero of (u, v) / scale near ``start`` (a vortex centre: grad psi = (-v, u) = 0)."""
    from scipy.optimize import root

    def vel(q):
        u, v, _ = sol.evaluate(np.clip(q, 0.0, 1.0)[None, :])
        return np.array([u[0], v[0]]) / scale

    r = root(vel, np.asarray(start, float), method="hybr", options={"xtol": 1e-13})
    if not r.success:
        raise SolverError(f"vortex centre: no stagnation point found near {start}")
    return r.x


def primary_vortex(sol: LightningSolution) -> tuple[float, np.ndarray]:
    """psi_min and the vortex centre (the stagnation point, where psi is extremal)."""
    s = np.linspace(0.02, 0.98, 49)
    X, Y = np.meshgrid(s, s)
    pts = np.column_stack((X.ravel(), Y.ravel()))
    start = pts[int(np.argmin(sol.psi(pts)))]
    centre = _stagnation(sol, start, 1.0)
    return float(sol.psi(centre[None, :])[0]), centre


def _psi_minimum(sol: LightningSolution) -> float:
    """min psi: the grid minimum refined by ``_extremum``."""
    s = np.linspace(0.02, 0.98, 49)
    X, Y = np.meshgrid(s, s)
    pts = np.column_stack((X.ravel(), Y.ravel()))
    vals = sol.psi(pts)
    k = int(np.argmin(vals))
    return float(_extremum(sol, pts[k], float(vals[k]), 0.01)[0])


def _extremum(sol: LightningSolution, start, psi0: float, size: float):
    """Extremum of psi near ``start``: ``(psi, centre)``.

    The approximant's psi is analytic with exact derivatives, so its extremum is a zero of
    grad psi = (-v, u): Newton's method with the analytic Jacobian (``_newton_extremum``,
    MINPACK's hybrj through scipy.optimize.root), from the same start. If its result fails
    the tests there, the Nelder-Mead search on psi / |psi0| this function used before
    (``_nelder_mead_extremum``); measured: never taken in the lightning jobs of the quick
    report, the convergence tables of 4-60 poles per corner (both lids) or the 60-pole test.
    Replaced for time: Nelder-Mead took 100-260 psi evaluations per eddy and, for the
    regularised lid's second right eddy (|psi| ~ 5e-11), did not meet its own tolerance in
    1000 iterations (3872 evaluations, 3.3 s); Newton takes 15-35 evaluations. It is also
    closer: psi's rounding noise (std 3e-17 - 1e-16 near the eddies) is larger than its
    variation within 1e-6 of the centre, so Nelder-Mead stopped up to 1.2e-6 away (the left
    and right eddies' centres were not mirror images to 1e-6) and at a psi lower by the
    noise (<= 4e-16); Newton's centres have velocities at the rounding floor (<= 6e-16). As
    before, the centre is the approximant's extremum: near the wall the eddy's velocity
    (|psi| / r ~ 3e-8 for the second eddy) is comparable to the approximation's velocity
    error, and psi (its error vanishes on the walls) is the reported quantity."""
    r = _newton_extremum(sol, start, psi0, size)
    return r if r is not None else _nelder_mead_extremum(sol, start, psi0, size)


def _newton_extremum(sol: LightningSolution, start, psi0: float, size: float):
    """``(psi, centre)`` of the zero of the velocity near ``start`` by Newton (hybrj), or None
    if the Newton step left at its result exceeds 1e-6 ``size`` (the Nelder-Mead search's
    ``xatol``), the result left the ``2 size`` neighbourhood of ``start`` or is not an
    extremum of the sign of ``psi0`` (det of the Hessian of psi = det d(u, v)/d(x, y) > 0;
    psi_xx = -v_x > 0 at a minimum)."""
    from scipy.optimize import root

    start = np.asarray(start, float)

    def fun(q):
        u, v, ux, uy, vx, vy = sol.velocity_gradient(np.clip(q, 0.0, 1.0)[None, :])
        return np.array([u[0], v[0]]), np.array([[ux[0], uy[0]], [vx[0], vy[0]]])

    # hybrj's own test (xtol) may report "no progress" at the rounding floor of the velocity
    # (the second eddy: |u| ~ 1e-8, its rounding ~1e-16); the acceptance test is the size of
    # the Newton step left at the result, against the old search's tolerance 1e-6 size
    r = root(fun, start, jac=True, method="hybr", options={"xtol": 1e-13})
    q = np.clip(r.x, 0.0, 1.0)
    if not np.all(np.isfinite(q)) or np.abs(q - start).max() > 2 * size:
        return None
    vel, jac = fun(q)
    det = np.linalg.det(jac)
    if not det > 0.0 or np.sign(-jac[1, 0]) != -np.sign(psi0):
        return None
    if np.abs(np.linalg.solve(jac, vel)).max() > 1e-6 * size:
        return None
    return float(sol.psi(q[None, :])[0]), q


def _nelder_mead_extremum(sol: LightningSolution, start, psi0: float, size: float):
    """Extremum of psi near ``start`` (Nelder-Mead on psi / |psi0|, initial simplex ``size``):
    the fallback of ``_extremum``."""
    from scipy.optimize import minimize

    sgn = -np.sign(psi0) / abs(psi0)
    start = np.asarray(start, float)

    def f(q):
        return sgn * float(sol.psi(np.clip(q, 0.0, 1.0)[None, :])[0])

    simplex = np.array([start, start + [size, 0.0], start + [0.0, size]])
    r = minimize(
        f,
        start,
        method="Nelder-Mead",
        options={"initial_simplex": simplex, "xatol": 1e-6 * size, "fatol": 1e-11, "maxiter": 1000},
    )
    return float(f(r.x) / sgn), np.clip(r.x, 0.0, 1.0)


def eddy_starts(sol: LightningSolution) -> dict:
    """Starting points of the eddy searches: {"left" | "right": {"first" | "second":
    (point, psi there, search size)}}, the extrema of psi on each bottom corner's bisector
    sampled at 3000 radii r in [1e-4, 0.3] (the first eddy beyond r = 0.01, the second
    inside a quarter of its radius), the size 0.2 r."""
    t = np.geomspace(1e-4, 0.3, 3000)
    out = {}
    for name, corner, sgn in (("left", 0.0, 1.0), ("right", 1.0, -1.0)):
        pts = np.column_stack((corner + sgn * t, t))
        ps = sol.psi(pts)
        first = int(np.argmax(np.where(t > 0.01, ps, -np.inf)))
        second = int(np.argmin(np.where(t < t[first] / 4, ps, np.inf)))
        out[name] = {
            key: (pts[k], ps[k], 0.2 * t[k]) for key, k in (("first", first), ("second", second))
        }
    return out


def moffatt_eddies(sol: LightningSolution) -> dict:
    """The first two Moffatt eddies in each bottom corner: psi extremum and centre.

    Started from the extrema of psi on the corner bisector (r in [1e-4, 0.3]), refined by
    Newton's method on the velocity (see ``_extremum``). Moffatt (J. Fluid Mech. 18, 1964): in a
    90-degree corner the
    intensity ratio of successive eddies is about exp(pi p / q) ~ 3.5e4 and the size ratio
    exp(pi / q) ~ 16 (p + i q the first complex eigenvalue), so the second eddy sits at
    r ~ 0.003 with |psi| ~ 6e-11: it needs poles and samples within 1e-4 of the corner.
    """
    out = {}
    for name, starts in eddy_starts(sol).items():
        rec = {}
        for key, (pt, psi, size) in starts.items():
            val, c = _extremum(sol, pt, psi, size)
            rec[key] = {"psi": val, "centre": c.tolist()}
        ok = rec["first"]["psi"] > 0.0 and rec["second"]["psi"] < 0.0
        out[name] = {
            "resolved": bool(ok),
            "psi_max": rec["first"]["psi"],
            "centre": rec["first"]["centre"],
            "second_eddy": rec["second"],
            "intensity_ratio": rec["first"]["psi"] / abs(rec["second"]["psi"]),
        }
    return out


def centreline_extrema(sol: LightningSolution) -> dict:
    """min u on x = 0.5 and max / min v on y = 0.5 (bounded scalar search).

    Bracketed by the extreme sample of 201 equally spaced points on the line, all evaluated
    in one call (one point per call took 0.2 s of the 0.3 s)."""
    from scipy.optimize import minimize_scalar

    s = np.linspace(0.0, 1.0, 201)
    lines = {
        0: sol.evaluate(np.column_stack((np.full_like(s, 0.5), s))),
        1: sol.evaluate(np.column_stack((s, np.full_like(s, 0.5)))),
    }

    def extremum(axis, comp, sign):
        def f(q):
            pt = np.array([[0.5, q]]) if axis == 0 else np.array([[q, 0.5]])
            return sign * float(sol.evaluate(pt)[comp][0])

        k = int(np.argmin(sign * lines[axis][comp]))
        lo, hi = s[max(k - 1, 0)], s[min(k + 1, s.size - 1)]
        r = minimize_scalar(f, bounds=(lo, hi), method="bounded", options={"xatol": 1e-10})
        return {"value": sign * float(r.fun), ("y" if axis == 0 else "x"): float(r.x)}

    return {
        "u_min_x05": extremum(0, 0, 1.0),
        "v_max_y05": extremum(1, 1, -1.0),
        "v_min_y05": extremum(1, 1, 1.0),
    }


def bottom_wall(sol: LightningSolution, count: int = 101) -> dict:
    """dp/dy on y = 0 at ``count`` equally spaced x: -4 Im f'' (exact for the approximant)."""
    x = np.linspace(0.0, 1.0, count)
    pts = np.column_stack((x, np.zeros_like(x)))
    g = sol.dpdy(pts)
    # at the corner itself the closest poles (1e-11 away) swamp f''; the exact limit is 0:
    # near a no-slip 90-degree corner p - p0 = O(r^(Re lambda - 2)), Re lambda = 3.74
    # (Moffatt 1964), so dp/dy = O(r^0.74)
    g[(x == 0.0) | (x == 1.0)] = 0.0
    return {
        "x": x.tolist(),
        "dpdy": g.tolist(),
        "method": "dp/dy = -4 Im f''(z) of the Goursat function (analytic derivative); "
        "0 at the two corners (the Moffatt limit)",
        "accuracy": "spectral in the interior; the boundary error is in 'lightning'",
    }


def summary(sol: LightningSolution) -> dict:
    """The scalar and line results in the layout of the FEM reference record.

    Keys: psi_min, vortex_centre, psi_argmin, centreline (x05, y05 at 101 points with u, v,
    p), centreline_extrema, bottom_wall, moffatt, dofs, iterations (0: a direct least-squares
    solve), residual (max weighted boundary error), lightning (solver record, symmetry
    error, Stokes residuals), timings.
    """
    from ..fem.post import centreline_record

    t = time.perf_counter()
    psi_min, centre = primary_vortex(sol)
    rec = {
        "psi_min": psi_min,
        "vortex_centre": centre.tolist(),
        "psi_argmin": centre.tolist(),
        "centreline": centreline_record(sol.evaluate),
        "centreline_extrema": centreline_extrema(sol),
        "bottom_wall": bottom_wall(sol),
        "moffatt": moffatt_eddies(sol),
    }
    g = np.linspace(0.1, 0.9, 9)
    X, Y = np.meshgrid(g, g)
    info = dict(sol.info)
    info["symmetry_error"] = symmetry_error(sol)
    info["stokes_residual_fd"] = check_stokes(sol, np.column_stack((X.ravel(), Y.ravel())))
    info["pressure_gauge"] = "zero mean over the unit square"
    rec.update(
        {
            "dofs": info["unknowns"],
            "iterations": 0,
            "residual": info["max_weighted_error"],
            "lightning": info,
        }
    )
    timings = {k: v for k, v in sol.timings.items() if k != "total_s"}
    timings["solver_total_s"] = sol.timings["total_s"]
    timings["post_s"] = time.perf_counter() - t
    timings["total_s"] = sol.timings["total_s"] + timings["post_s"]
    rec["timings"] = timings
    return rec


def convergence_table(
    lid: str = "uniform", n_poles=(4, 8, 12, 16, 20, 24, 28, 32, 40), degree=None
) -> dict:
    """The solver's own convergence: boundary error and psi_min against poles per corner.

    Parameters
    ----------
    lid : {"uniform", "regularised"}
        Lid profile.
    n_poles : sequence of int
        Poles per corner, increasing; the last row is the comparison value.
    degree : int, optional
        Polynomial degree (default: the lid's default).

    Returns
    -------
    dict
        ``rows``: n_poles, unknowns, max_weighted_error, max_psi_error, psi_min,
        psi_min_change and vortex_y_change (against the last row), vortex_y, seconds;
        ``lid``, ``degree``; ``decades_per_sqrt_pole``: the slope of the least-squares line
        through log10(max_weighted_error) against sqrt(n_poles) (negative).
        Gopal & Trefethen (2019) predict root-exponential convergence, error ~
        exp(-C sqrt(N)) in the number of unknowns N.
    """
    lid = check_choice("--lid", lid, LIDS)
    rows = []
    for n in n_poles:
        t = time.perf_counter()
        sol = solve_lightning(lid, n_poles=n, degree=degree, tol=TOL_RANGE[1])
        try:
            psi_min, centre = primary_vortex(sol)
            vortex_y = float(centre[1])
        except SolverError:  # a coarse approximation may have no clean stagnation point:
            # psi_min from the extremum of psi itself, the centre left unknown
            psi_min, vortex_y = _psi_minimum(sol), None
        rows.append(
            {
                "n_poles": int(n),
                "unknowns": sol.info["unknowns"],
                "max_weighted_error": sol.info["max_weighted_error"],
                "max_psi_error": sol.info["max_psi_error"],
                "psi_min": psi_min,
                "vortex_y": vortex_y,
                "seconds": time.perf_counter() - t,
            }
        )
    for r in rows:
        r["psi_min_change"] = abs(r["psi_min"] - rows[-1]["psi_min"])
        r["vortex_y_change"] = (
            None
            if r["vortex_y"] is None or rows[-1]["vortex_y"] is None
            else abs(r["vortex_y"] - rows[-1]["vortex_y"])
        )
    # root-exponential fit log10(error) = a - b sqrt(n_poles) (rows with poles only)
    fit = [r for r in rows if r["n_poles"] > 0]
    slope = None
    if len(fit) >= 2:
        sq = np.sqrt([r["n_poles"] for r in fit])
        slope = float(np.polyfit(sq, np.log10([r["max_weighted_error"] for r in fit]), 1)[0])
    return {
        "lid": lid,
        "degree": DEFAULTS[lid]["degree"] if degree is None else degree,
        "rows": rows,
        "decades_per_sqrt_pole": slope,
    }


def scene(sol: LightningSolution) -> dict:
    """The parameters that define a lightning solution (the record's ``scene``)."""
    return {
        "method": "lightning",
        "lid": sol.lid,
        "n_poles": sol.n_poles,
        "degree": sol.degree,
        "tol": sol.info["tol"],
        "sigma": SIGMA,
        "corner": "static",
        "domain": [[0.0, 1.0], [0.0, 1.0]],
        "lid_velocity": [1.0, 0.0],
        "nu": 1.0,
        "pressure_gauge": "zero mean",
    }


def regular_grid(sol: LightningSolution, count: int = 201) -> dict:
    """u, v, p, psi on a count x count grid of [0, 1]^2 (arrays indexed [iy, ix]).

    At the four corner points the approximant is not usable (its closest poles are 1e-11
    away): u, v, psi take their wall value 0 (the static-corner convention of the FEM) and p
    the value half a grid spacing inside along the bisector (p is infinite, ~ 1/r, at the
    lid corners, and continuous at the bottom corners).
    """
    s = np.linspace(0.0, 1.0, count)
    X, Y = np.meshgrid(s, s)
    pts = np.column_stack((X.ravel(), Y.ravel()))
    corner = np.isin(pts[:, 0], (0.0, 1.0)) & np.isin(pts[:, 1], (0.0, 1.0))
    inner = pts.copy()
    inner[corner] += 0.5 * (s[1] - s[0]) * np.sign(0.5 - inner[corner])
    u, v, p = sol.evaluate(inner)
    psi = sol.psi(inner)
    u[corner], v[corner], psi[corner] = 0.0, 0.0, 0.0
    shape = (count, count)
    return {
        "grid_x": s,
        "grid_y": s,
        "grid_u": u.reshape(shape),
        "grid_v": v.reshape(shape),
        "grid_p": p.reshape(shape),
        "grid_psi": psi.reshape(shape),
    }


def reference_record(sol: LightningSolution, grid: int = 0) -> tuple[dict, dict]:
    """(JSON record, NPZ arrays) in the layout of ``isph_verify.fem.cli.reference_record``.

    The NPZ holds what rebuilds the solution (poles, Newman numerators, Arnoldi Hessenberg
    matrix, radius, complex coefficients of f and g, the boundary samples) and, when
    ``grid`` > 0, the regular-grid samples.
    """
    from ..provenance import provenance

    rec = {"scene": scene(sol), **summary(sol)}
    z, _ = boundary_samples(sol.n_poles, sol.degree)
    arrays = {
        "poles": sol.basis.poles,
        "pole_scale": sol.basis.scale,
        "arnoldi_hessenberg": sol.basis.hess,
        "arnoldi_radius": sol.basis.radius,
        "coef_f": sol.coef_f,
        "coef_g": sol.coef_g,
        "p_mean": sol.p_mean,
        "boundary_samples": z,
    }
    if grid:
        t = time.perf_counter()
        arrays.update(regular_grid(sol, grid))
        rec["timings"]["grid_s"] = time.perf_counter() - t
        rec["timings"]["total_s"] += rec["timings"]["grid_s"]
    rec.update(provenance())
    return rec, arrays
