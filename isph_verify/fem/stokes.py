"""Taylor-Hood P2/P1 finite elements for the zero-Reynolds (Stokes) lid-driven cavity.

    -lap u + grad p = 0,  div u = 0  on [0, 1]^2,   u = (U(x), 0) on y = 1,  u = 0 elsewhere,

with nu = 1 (the velocity does not depend on nu; p is in units of rho nu U / L), p zero-mean.

Why these choices
-----------------
* The two velocity components share one scalar P2 space and, because every wall is a
  Dirichlet wall for both, the same interior dofs. So the vector Laplacian is
  blockdiag(L, L) for ONE scalar P2 Laplacian L: assembled once (``assembly``, exact
  closed-form element integrals; skfem numbers the dofs), preconditioned by one operator,
  reused for u, v and for the stream function. This is Taylor-Hood exactly as skfem's
  ``ElementVector(ElementTriP2())`` x ``ElementTriP1()``, only stored block-wise.
  The interior dofs are numbered row by row on their tensor grid (``tensor_dofs``), and the
  assembled rounding noise of the exact zeros of right triangles is dropped
  (``_drop_rounding_zeros``: 45 % of the entries, the products with K twice as fast).
* Saddle point  K = [[L, 0, Bx^T], [0, L, By^T], [Bx, By, 0]],  B = -(q, div .), symmetric
  and indefinite. The constant pressure spans its null space; the right-hand side is
  consistent because u . n = 0 on every wall.
* ``solver="direct"``: SuperLU on K with one pressure dof pinned (a sparse gauge; a
  zero-mean constraint row would be dense), then the pressure is shifted to zero mean.
* ``solver="minres"``: MINRES with the block-diagonal SPD preconditioner
  blockdiag(A^-1, A^-1, diag(M_p)^-1): A is the P1 Laplacian of the once refined mesh, a
  matrix spectrally equivalent to L on the same nodes, inverted exactly by fast
  diagonalisation (``velocity_preconditioner``), and the lumped P1 pressure mass matrix
  is spectrally equivalent to the Schur complement B L^-1 B^T for inf-sup stable pairs,
  so the iteration count is bounded independently of h (60-68 for n = 16 ... 256). The
  singular but consistent system is solved without a pin: the preconditioner projects the
  constant out of the pressure, so the iterates stay in the complement of the null space
  (see ``_solve_minres``); the pressure is shifted to zero mean afterwards.
  MINRES is ``scipy.sparse.linalg.minres``, stopped on the true residual (tested every
  second iterate). A Krylov solve that misses its
  tolerance raises ``SolverError``; it never returns a silently wrong field. Until
  issue 18 the velocity blocks were one Ruge-Stuben V-cycle on A (``amg="p1_refined"``,
  still available): 66 iterations at n = 256 (60 now) at ~3x the cost per iteration. Both
  meet the same true-residual tolerance; measured against a solve to 3e-12 at n = 256,
  the algebraic error in u, v is 4.5e-8 now and 4.0e-8 before (max norm, largest at the
  dofs next to the bottom corners, where the fields are ~1e-5).
* Lid corners: the velocity jumps from (1, 0) to 0 at (0, 1) and (1, 1), so the nodal
  interpolation of the boundary data must decide where the corner node belongs:
  ``corner="static"`` (to the no-slip walls, default) or ``corner="lid"``. The
  ``lid="regularised"`` profile U = 16 x^2 (1 - x)^2 vanishes at the corners and removes the
  singularity (and with it the question).
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from skfem import Basis, BilinearForm, ElementTriP1, ElementTriP2, asm
from skfem.helpers import dot, grad

from ..errors import InputError, NumericalError, check_choice, check_finite_number, check_int
from ..resources import one_blas_thread
from ..scene import CORNERS as SCENE_CORNERS
from ..scene import LID_PROFILES
from . import assembly
from .fast_diagonalisation import TensorLaplacianInverse, refined_line
from .spaces import Space, lagrange_spaces
from .mesh import GRADING_RANGE, cavity_mesh, graded_coordinates, locate

CORNERS = SCENE_CORNERS  # the scene's choice lists, defined once (isph_verify.scene)
LIDS = LID_PROFILES
SOLVERS = ("direct", "minres")
AMGS = ("fast_diagonalisation", "p1_refined", "ruge_stuben", "smoothed_aggregation")
TOL_RANGE = (1e-14, 1e-2)
N_RANGE = (2, 2048)
DIRECT_MAX_N = 128


class SolverError(NumericalError):
    """The Krylov solve missed its tolerance: a numerical failure (exit status 3)."""


@dataclass(frozen=True)
class FemSetup:
    """Every parameter that defines a reference solution (the FEM's own options; the case
    itself is the cavity of ``isph_verify.scene.Scene`` with its lid profile and corners)."""

    n: int
    corner: str = "static"
    lid: str = "uniform"
    solver: str = "minres"
    grading: float = 0.0
    tol: float = 1e-8
    maxiter: int = 1000
    amg: str = "fast_diagonalisation"
    domain: tuple = ((0.0, 1.0), (0.0, 1.0))
    lid_velocity: tuple = (1.0, 0.0)
    nu: float = 1.0
    elements: str = "Taylor-Hood P2/P1 (scikit-fem ElementTriP2 per component, ElementTriP1)"
    pressure_gauge: str = "zero mean"

    def as_dict(self) -> dict:
        return asdict(self)


def fem_setup(
    n,
    corner="static",
    lid="uniform",
    solver="minres",
    grading=0.0,
    tol=1e-8,
    maxiter=1000,
    amg="fast_diagonalisation",
) -> FemSetup:
    """Validate the parameters (InputError naming the parameter and its valid range)."""
    return FemSetup(
        n=check_int("--n", n, *N_RANGE),
        corner=check_choice("--corner", corner, CORNERS),
        lid=check_choice("--lid", lid, LIDS),
        solver=check_choice("--solver", solver, SOLVERS),
        grading=check_finite_number("--grading", grading, *GRADING_RANGE),
        tol=check_finite_number("--tol", tol, *TOL_RANGE),
        maxiter=check_int("--maxiter", maxiter, 1, 100000),
        amg=check_choice("--amg", amg, AMGS),
    )


def lid_profile(x: np.ndarray, lid: str) -> np.ndarray:
    """Tangential lid velocity U(x): 1, or the smooth 16 x^2 (1 - x)^2 (zero at the corners)."""
    return np.ones_like(x) if lid == "uniform" else 16.0 * x**2 * (1.0 - x) ** 2


@BilinearForm
def _laplace(u, v, w):
    return dot(grad(u), grad(v))


@dataclass
class StokesSolution:
    """A solved cavity: P2 velocity dofs ``u``, ``v`` and P1 pressure dofs ``p`` on ``mesh``.

    ``evaluate(points)`` samples the finite-element fields anywhere in the closed square;
    the stream function and derived scalars live in :mod:`isph_verify.fem.post`.
    """

    scene: FemSetup
    mesh: object
    basis: Space  # scalar P2 (both velocity components, stream function)
    pbasis: Space  # P1 pressure
    u: np.ndarray
    v: np.ndarray
    p: np.ndarray
    iterations: int | None
    residual: float
    timings: dict
    interior: np.ndarray  # P2 dofs off the boundary (all walls are Dirichlet walls)
    laplacian: sp.csr_matrix  # scalar P2 Laplacian on the interior dofs
    pressure_mass: np.ndarray  # lumped P1 mass (row sums of the consistent one)
    _cache: dict = field(default_factory=dict, repr=False)

    @property
    def dofs(self) -> int:
        """Number of unknowns of the discrete Stokes problem (both velocities + pressure)."""
        return int(2 * self.basis.N + self.pbasis.N)

    def locate(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(2, N) coordinates of ``points`` (shape (N, 2)) and the triangle holding each."""
        pts = np.asarray(points, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 2:
            raise InputError(f"points: expected an array of shape (N, 2), got {pts.shape}")
        slack = 1e-12
        if pts.size and (
            not np.isfinite(pts).all() or pts.min() < -slack or pts.max() > 1.0 + slack
        ):
            raise InputError("points: coordinates must lie in the cavity [0, 1]^2")
        pts = np.clip(pts, 0.0, 1.0).T.copy()
        xs, ys = graded_coordinates(self.scene.n, self.scene.grading)
        return pts, locate(xs, ys, pts)

    def _local(self, basis: Space, points, derivative: int | None = None):
        """Element dofs (nbfun, N) of the triangle holding each point and the basis values
        (or d/dx_k, k = derivative) there (closed-form shape functions, see ``assembly``)."""
        pts, cells = self.locate(points)
        if "geometry" not in self._cache:
            self._cache["geometry"] = assembly.geometry(self.mesh)
        inv = self._cache["geometry"][1][cells]  # (N, 2, 2): d xi_a / d x_k
        d = pts - self.mesh.p[:, self.mesh.t[0, cells]]
        xi = inv[:, 0, 0] * d[0] + inv[:, 0, 1] * d[1]
        eta = inv[:, 1, 0] * d[0] + inv[:, 1, 1] * d[1]
        vals, grads = assembly.shape_functions(basis.Nbfun, xi, eta)
        if derivative is not None:
            vals = grads[:, 0] * inv[:, 0, derivative] + grads[:, 1] * inv[:, 1, derivative]
        return basis.element_dofs[:, cells], vals

    def probes(self, basis: Space, points, derivative: int | None = None) -> sp.csr_matrix:
        """Sparse matrix mapping dofs of ``basis`` to values (or d/dx_k, k = derivative) at points.

        skfem's ``Basis.probes`` does the same with its generic element finder; ours uses the
        tensor structure (see ``mesh.locate``) and also gives first derivatives.
        """
        dofs, vals = self._local(basis, points, derivative)
        npts = dofs.shape[1]
        rows = np.tile(np.arange(npts), basis.Nbfun)
        return sp.csr_matrix((vals.ravel(), (rows, dofs.ravel())), shape=(npts, basis.N))

    def interpolate(self, basis: Space, points, *fields: np.ndarray) -> list[np.ndarray]:
        """Each of ``fields`` (dof vectors of ``basis``) at ``points``: ``probes`` without
        building the matrix (the post-processing's searches evaluate single points)."""
        dofs, vals = self._local(basis, points)
        return [np.einsum("kn,kn->n", vals, f[dofs]) for f in fields]

    def evaluate(self, points) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """u, v, p at ``points`` (array of shape (N, 2) inside [0, 1]^2)."""
        u, v = self.interpolate(self.basis, points, self.u, self.v)
        (p,) = self.interpolate(self.pbasis, points, self.p)
        return u, v, p


def boundary_velocity(basis, corner: str, lid: str, bdofs=None) -> tuple[np.ndarray, np.ndarray]:
    """Boundary P2 dofs (default: an skfem ``Basis``'s ``get_dofs()``) and the lid value of u
    there (v = 0 on every wall)."""
    bdofs = basis.get_dofs().flatten() if bdofs is None else bdofs
    x, y = basis.doflocs[:, bdofs]
    top = y == 1.0  # exact: the mesh keeps y = 1 and midpoints of it
    ub = np.where(top, lid_profile(x, lid), 0.0)
    if corner == "static":
        ub[top & ((x == 0.0) | (x == 1.0))] = 0.0
    return bdofs, ub


def tensor_dofs(basis, n: int, grading: float) -> np.ndarray:
    """P2 dof numbers on the (2n + 1) x (2n + 1) tensor grid of vertices and midpoints, [j, i].

    Every cell contributes its four edges' midpoints and its centre (the midpoint of its one
    diagonal), so the P2 dofs are exactly this grid (checked here); ordering the unknowns by
    it lets ``fast_diagonalisation`` work on them in place, without a permutation.
    """
    xf, yf = (refined_line(c) for c in graded_coordinates(n, grading))
    x, y = basis.doflocs
    i = np.searchsorted(0.5 * (xf[1:] + xf[:-1]), x)
    j = np.searchsorted(0.5 * (yf[1:] + yf[:-1]), y)
    grid = np.full((len(yf), len(xf)), -1, dtype=np.int64)
    grid[j, i] = np.arange(basis.N)
    if (grid < 0).any() or max(np.abs(xf[i] - x).max(), np.abs(yf[j] - y).max()) > 1e-12:
        raise AssertionError("the P2 dofs are no longer the refined tensor grid")
    return grid


def _drop_rounding_zeros(m: sp.csr_matrix, rel: float = 1e-12) -> sp.csr_matrix:
    """Remove entries below ``rel`` x their row's largest one.

    On axis-aligned right triangles (every cell of ``cavity_mesh``, graded or not) the
    couplings across a hypotenuse cancel exactly (cot 90 deg = 0): about 45 % of the P2
    Laplacian and of the divergence blocks are such exact zeros, assembled as rounding
    noise of ~1e-17 x the row. Dropping them makes the matrices more exact and each
    product with K half as costly; a genuine entry is at least ~1e-3 x its row (cell
    aspect ratios stay below ~40 for grading <= 0.95).
    """
    m = m.tocsr()
    size = np.abs(m.data)
    counts = np.diff(m.indptr)
    full = counts > 0
    big = np.zeros(m.shape[0])
    big[full] = np.maximum.reduceat(size, m.indptr[:-1][full])
    m.data[size <= rel * np.repeat(big, counts)] = 0.0
    m.eliminate_zeros()
    return m


def assemble(mesh):
    """skfem P2 and P1 bases, the scalar P2 Laplacian, the two P1 x P2 divergence blocks
    -(q, d/dx_k .) and the lumped P1 mass, in skfem's numbering: for callers that build
    their own systems (``verify.mms``). ``solve_stokes`` itself needs no skfem ``Basis``
    (``spaces``) and assembles K on its interior dofs directly (``saddle_point``); the
    integrals are the same exact closed forms (``assembly``)."""
    basis = Basis(mesh, ElementTriP2(), intorder=2)
    pbasis = basis.with_element(ElementTriP1())
    dofs, n_p = basis.element_dofs, mesh.p.shape[1]
    lap = _drop_rounding_zeros(assembly.p2_laplacian(mesh, dofs, basis.N))
    bx, by = (
        -_drop_rounding_zeros(d)
        for d in assembly.p1_p2_derivatives(mesh, mesh.t, dofs, n_p, basis.N)
    )
    return basis, pbasis, lap, bx, by, assembly.lumped_p1_mass(mesh)


def saddle_point(mesh, basis: Space, interior: np.ndarray, bdofs: np.ndarray, ub: np.ndarray):
    """K (see the module docstring), its right-hand side and L, on the ``interior`` dofs.

    The matrices are assembled numbered interior first (in the order of ``interior``), then
    boundary (the order of ``bdofs``), so every block is a contiguous slice; u = ub on the
    boundary dofs and v = 0 there are lifted into the right-hand side.
    """
    ni, n_p = len(interior), mesh.p.shape[1]
    pos = np.empty(basis.N, dtype=np.int64)
    pos[interior], pos[bdofs] = np.arange(ni), ni + np.arange(len(bdofs))
    dofs = pos[basis.element_dofs]
    lap = _drop_rounding_zeros(assembly.p2_laplacian(mesh, dofs, basis.N))
    bx, by = (
        -_drop_rounding_zeros(d)
        for d in assembly.p1_p2_derivatives(mesh, mesh.t, dofs, n_p, basis.N)
    )
    lii, bxi, byi = lap[:ni, :ni], bx[:, :ni], by[:, :ni]
    rhs = np.concatenate((-(lap[:ni, ni:] @ ub), np.zeros(ni), -(bx[:, ni:] @ ub)))
    # hstack / vstack of CSR blocks are index concatenations (bmat goes through COO: 3x slower)
    zero = sp.csr_matrix((ni, ni))
    kmat = sp.vstack(
        [
            sp.hstack([lii, zero, bxi.T.tocsr()], format="csr"),
            sp.hstack([zero, lii, byi.T.tocsr()], format="csr"),
            sp.hstack([bxi, byi, sp.csr_matrix((n_p, n_p))], format="csr"),
        ],
        format="csr",
    )
    return kmat, rhs, lii


def solve_stokes(
    n: int,
    corner: str = "static",
    lid: str = "uniform",
    solver: str = "minres",
    grading: float = 0.0,
    tol: float = 1e-8,
    maxiter: int = 1000,
    amg: str = "fast_diagonalisation",
) -> StokesSolution:
    """Solve the Stokes cavity on an n x n (optionally graded) mesh; see the module docstring.

    ``tol`` bounds MINRES's true relative residual ||b - K x|| / ||b||; ``maxiter`` caps its
    iterations. Raises InputError for bad parameters and SolverError when MINRES fails.
    """
    scene = fem_setup(n, corner, lid, solver, grading, tol, maxiter, amg)
    if scene.solver == "direct" and scene.n > DIRECT_MAX_N:
        raise InputError(
            f"--n: {scene.n} is out of range [2, {DIRECT_MAX_N}] for --solver "
            f"direct (SuperLU fill: 1.6 s at n = 64, minutes at 128); use "
            f"--solver minres"
        )
    timings = {}
    t0 = time.perf_counter()
    mesh = cavity_mesh(scene.n, scene.grading)
    timings["mesh_s"] = time.perf_counter() - t0

    t = time.perf_counter()
    basis, pbasis = lagrange_spaces(mesh)
    mp = assembly.lumped_p1_mass(mesh)
    grid = tensor_dofs(basis, scene.n, scene.grading)
    interior = grid[1:-1, 1:-1].ravel()  # row-major on the tensor grid (fast_diagonalisation)
    ring = np.concatenate((grid[0], grid[-1], grid[1:-1, 0], grid[1:-1, -1]))
    bdofs, ub = boundary_velocity(basis, scene.corner, scene.lid, ring)
    kmat, rhs, lii = saddle_point(mesh, basis, interior, bdofs, ub)
    timings["assemble_s"] = time.perf_counter() - t

    t = time.perf_counter()
    ni = len(interior)
    cache = {}
    if scene.solver == "direct":
        x, iterations = _solve_direct(kmat, rhs, 2 * ni), None
    else:
        prec = velocity_preconditioner(scene, lii, mesh, interior)
        with one_blas_thread():
            x, iterations = _solve_minres(kmat, rhs, prec, mp, ni, scene)
        cache["velocity_preconditioner"] = prec
    residual = float(np.linalg.norm(rhs - kmat @ x) / np.linalg.norm(rhs))
    timings["solve_s"] = time.perf_counter() - t

    u = np.zeros(basis.N)
    v = np.zeros(basis.N)
    u[bdofs], u[interior], v[interior] = ub, x[:ni], x[ni : 2 * ni]
    p = x[2 * ni :] - mp @ x[2 * ni :] / mp.sum()  # integral of p / area = 0
    timings["total_s"] = time.perf_counter() - t0
    return StokesSolution(
        scene, mesh, basis, pbasis, u, v, p, iterations, residual, timings, interior, lii, mp, cache
    )


def velocity_preconditioner(scene: FemSetup, lii: sp.csr_matrix, mesh, interior: np.ndarray):
    """R (shape (m, interior dofs)) -> an SPD approximation of L^-1 applied to each row.

    The velocity blocks of the MINRES preconditioner and the stream-function CG use it.
    ``"fast_diagonalisation"`` (default): the exact inverse of the P1 Laplacian of the once
    refined mesh (``fast_diagonalisation``); its nodes are the P2 dofs and the two stiffness
    matrices are spectrally equivalent with h-independent constants, so the MINRES counts
    stay flat (60 at n = 256). Both velocity components in one call (two DSTs on a uniform
    mesh) cost ~1/4 of two V-cycles of ``"p1_refined"`` (Ruge-Stuben AMG on the same P1
    matrix, 66 iterations at n = 256, the default before issue 18) and need no set-up.
    ``"ruge_stuben"`` / ``"smoothed_aggregation"``: pyamg on the P2 matrix itself.
    """
    if scene.amg == "fast_diagonalisation":
        xf, yf = (refined_line(c) for c in graded_coordinates(scene.n, scene.grading))
        return TensorLaplacianInverse(xf, yf).solve
    cycle = velocity_amg(lii, scene.amg, mesh, interior).aspreconditioner(cycle="V")
    return lambda r: np.stack([cycle @ row for row in np.atleast_2d(r)])


def velocity_amg(lii: sp.csr_matrix, kind: str, mesh, interior: np.ndarray):
    """pyamg hierarchy whose V-cycle stands in for L^-1 (the ``amg`` options but the default).

    ``"p1_refined"``: classical Ruge-Stuben AMG on the P1 Laplacian of the once
    refined mesh. Its nodes are exactly the P2 dofs (skfem numbers the new midpoint nodes
    like the P2 facet dofs; checked below) and the P1 matrix has 5-point rows (on right
    isosceles triangles the diagonal couplings vanish) instead of up to 19 and is an
    M-matrix, so its hierarchy is lighter (operator complexity 2.2 vs 2.4) and one forward
    + one backward Gauss-Seidel sweep (a symmetric V-cycle, as MINRES needs) suffices.
    ``"ruge_stuben"`` / ``"smoothed_aggregation"``: pyamg directly on the P2 matrix.
    """
    import pyamg

    sweeps = {
        "presmoother": ("gauss_seidel", {"sweep": "forward"}),
        "postsmoother": ("gauss_seidel", {"sweep": "backward"}),
    }
    if kind == "p1_refined":
        fine = mesh.refined()
        mid = mesh.p[:, mesh.facets].mean(axis=1)
        if not np.allclose(fine.p[:, mesh.p.shape[1] :], mid, rtol=0.0, atol=1e-14):
            raise AssertionError("skfem's refined-mesh numbering no longer matches P2 dofs")
        l1 = asm(_laplace, Basis(fine, ElementTriP1(), intorder=2)).tocsr()
        return pyamg.ruge_stuben_solver(l1[interior][:, interior].tocsr(), max_coarse=500, **sweeps)
    if kind == "ruge_stuben":
        return pyamg.ruge_stuben_solver(lii, max_coarse=500)
    return pyamg.smoothed_aggregation_solver(lii, max_coarse=500)


def _solve_direct(kmat: sp.csr_matrix, rhs: np.ndarray, pin: int) -> np.ndarray:
    """SuperLU with pressure dof ``pin`` (the first one, at the smooth corner (0, 0)) fixed to 0."""
    keep = np.ones(kmat.shape[0], dtype=bool)
    keep[pin] = False
    kk = kmat[keep][:, keep].tocsc()
    x = np.zeros(kmat.shape[0])
    x[keep] = spla.splu(kk, permc_spec="COLAMD").solve(rhs[keep])
    return x


def _solve_minres(kmat, rhs, prec, mp, ni, scene: FemSetup):
    """Block-preconditioned MINRES (``prec``: see ``velocity_preconditioner``);
    returns (x, iterations)."""
    inv_mp = 1.0 / mp
    area = mp.sum()

    def apply(r):
        # diag(M_p)^-1, then remove the M_p-weighted mean: P_p = M_p^-1 - 1 1^T / |Omega| is
        # symmetric positive semi-definite with null space M_p 1, so every Krylov iterate
        # keeps a zero-mean pressure and MINRES never sees the singular direction (left in,
        # rounding lets it grow and MINRES stops early on its ill-conditioning test).
        z = np.empty_like(r)
        z[: 2 * ni] = prec(r[: 2 * ni].reshape(2, ni)).ravel()
        zp = z[2 * ni :]
        np.multiply(inv_mp, r[2 * ni :], out=zp)
        zp -= (mp @ zp) / area
        return z

    n_tot = kmat.shape[0]
    M = spla.LinearOperator((n_tot, n_tot), matvec=apply, dtype=np.float64)
    b = rhs.copy()
    b[2 * ni :] -= b[2 * ni :].mean()  # orthogonal to the null vector (0, 0, 1)
    bnorm = np.linalg.norm(b)
    state = {"it": 0, "res": np.inf, "x": None}

    def check(xk):
        # Stop on the TRUE relative residual ||b - K x|| / ||b||: SciPy's own test is a
        # backward error on the preconditioned residual, which here stops ~1e3 x too early.
        # The extra K product is spent every second iteration (at most one iteration more).
        state["it"] += 1
        if state["it"] % 2:
            return
        state["res"] = np.linalg.norm(b - kmat @ xk) / bnorm
        if state["res"] <= scene.tol:
            state["x"] = xk.copy()
            raise _Converged

    try:
        x, _ = spla.minres(
            kmat, b, rtol=np.finfo(float).eps, maxiter=scene.maxiter, M=M, callback=check
        )
        res = np.linalg.norm(b - kmat @ x) / bnorm
    except _Converged:
        x, res = state["x"], state["res"]
    its = state["it"]
    if not np.isfinite(res) or res > scene.tol:
        raise SolverError(
            f"--tol: MINRES did not reach relative residual {scene.tol:g} in "
            f"{its} iterations (--maxiter {scene.maxiter}): residual "
            f"{res:.3e}; use a looser --tol in [{TOL_RANGE[0]:g}, "
            f"{TOL_RANGE[1]:g}], a larger --maxiter, or --solver direct"
        )
    return x, its


class _Converged(Exception):
    """Raised from the MINRES callback once the true residual meets the tolerance."""
