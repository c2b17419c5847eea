"""The frozen discretisation of a scene: particles, one neighbour list, density and operators.

Built once per scene (``build(scene)``); the scene names the particle set (its ``scene`` kind),
the kernel, the operator set, and the wall-velocity closure, and the discretisation keeps them,
so nothing downstream is passed any of them again. Units: lengths in L, velocities in U, time in
L^2/nu and pressure in rho nu U / L (at zero Reynolds number the velocity does not depend on nu,
and these units make runs at any Re comparable). Hence the viscous operator is built with
nu = 1 and dt = C dx^2.

Particles are ordered fluid, wall, dummy (see ``lattice.cavity_lattice``), so the PPE
equation set of Methods 1 and 3 (fluid and wall particles) is the contiguous block [0, nE).

Disordered sets (scene ``arrangement`` = jittered | relaxed, ``jitter`` > 0): the fluid
particles of the scene's set (``kind == FLUID``, whatever the scene) are displaced by
``disorder.jitter`` and, for ``relaxed``, moved by the particle shifting of Lind et al.
(J. Comput. Phys. 2012, ``disorder.relax``) and frozen; walls and dummies stay on the lattice.
``jitter = 0`` is the lattice itself (the same arrays, bit for bit). The set's disorder
measure (``disorder.disorder_measure`` over the fluid) is kept in ``Discretisation.disorder``
and ``on_lattice`` tells the lattice-only fast paths (transforms, lattice sampling) to decline.

Boundary velocities are affine in the fluid velocities, u_B = u_b + Q u_F (the wall-velocity
closure, ``wall_velocity.py``; Q = None for ``copy``), so the effective fluid blocks are
V_FF + V_FB Q and D_EF + D_EB Q, formed once.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from .. import operators as op
from ..kernels import Kernel, get_kernel
from ..lattice import ParticleSet
from ..operator_sets import OPERATOR_SETS


@dataclass
class Discretisation:
    ps: ParticleSet
    h: float
    eta: float
    dt: float  # in units of L^2 / nu
    rho: np.ndarray
    nF: int
    nW: int
    V: sp.csr_matrix  # [17] with nu = 1, fluid rows x all columns
    Gx: sp.csr_matrix  # [14], fluid rows x all columns
    Gy: sp.csr_matrix
    Gy_wall: sp.csr_matrix  # [14] y-component on wall rows (dP/dy on the walls, Figure 7)
    Dx: sp.csr_matrix  # [15], fluid + wall rows x all columns
    Dy: sp.csr_matrix
    L: sp.csr_matrix  # [16], fluid + wall rows x all columns
    u_b: np.ndarray  # (nB, 2) prescribed part of the wall and dummy velocities (assignable)
    nnz: int  # pairs in the neighbour list
    kernel: Kernel | None = None
    scene: object = None  # the Scene it was built from
    g: np.ndarray | None = None  # (nF, 2) body force of [1]/[6] (None: no body force)
    Q: sp.csr_matrix | None = None  # (nB x nF) fluid part of the boundary velocities
    on_lattice: bool = True  # every particle at its lattice position (lattice fast paths)
    disorder: dict | None = None  # disorder measure of the set (``disorder_measure``)

    @property
    def n(self) -> int:
        return self.ps.n

    @property
    def nE(self) -> int:
        return self.nF + self.nW

    def _blocks(self, name: str) -> tuple:
        """Fluid and boundary column blocks of V, Dx or Dy, split once per matrix and only
        when asked (the Schur path never needs V's fluid block)."""
        cache = self.__dict__.setdefault("_split", {"plans": {}})
        if name not in cache:
            cache[name] = split_columns(getattr(self, name), self.nF, cache["plans"])
        return cache[name]

    @cached_property
    def VFF(self) -> sp.csr_matrix:
        """The viscous block acting on the fluid velocities (closure included)."""
        return self._fluid_block("V")

    @cached_property
    def DxF(self) -> sp.csr_matrix:
        """[15] x-part on fluid + wall rows acting on the fluid u (closure included)."""
        return self._fluid_block("Dx")

    @cached_property
    def DyF(self) -> sp.csr_matrix:
        return self._fluid_block("Dy")

    def _boundary_block(self, name: str) -> sp.csr_matrix:
        """The boundary column block of V, Dx or Dy alone: the fluid block (a copy of nearly
        all of the matrix, 0.1 GB each at N = 1000) is formed only when asked for."""
        cache = self.__dict__.setdefault("_split", {"plans": {}})
        if name in cache:
            return cache[name][1]
        key = ("boundary", name)
        if key not in cache:
            cache[key] = boundary_columns(getattr(self, name), self.nF, cache["plans"])
        return cache[key]

    def fluid_product(self, name: str, x: np.ndarray, rows: int | None = None) -> np.ndarray:
        """``M_F @ x`` (first ``rows`` rows) for V, Dx or Dy without their fluid blocks.

        Without a closure (Q = None) the product is the full matrix on (x, 0): each row's
        columns are sorted and the boundary columns come after the fluid ones (particles
        are ordered fluid, wall, dummy), so ``csr_matvec`` forms the fluid block's sum
        first and only adds +-0 to it: the same values as ``M_F @ x`` (bit for bit, up to
        the sign of a zero). With a closure (or unsorted rows) it is ``M_F @ x`` itself."""
        M = getattr(self, name)
        stop = M.shape[0] if rows is None else rows
        if self.Q is not None or not M.has_sorted_indices:
            F = self._fluid_block(name)
            return (F if stop == F.shape[0] else F[:stop]) @ x
        padded = np.zeros((M.shape[1],) + x.shape[1:])
        padded[: self.nF] = x
        return row_block(M, 0, stop) @ padded

    def _fluid_block(self, name):
        if self.Q is None:
            return self._blocks(name)[0]
        F, B = self._blocks(name)
        return (F + B @ self.Q).tocsr()

    def predictor(self, u_f: np.ndarray) -> np.ndarray:
        """Equations [6]-[7]: u* = u + dt (nu lap u + g) on fluid particles (walls keep u_b)."""
        return u_f + self.dt * (self.VFF @ u_f + self.forcing)

    @property
    def v_wall(self) -> np.ndarray:
        """Contribution of the prescribed wall/dummy velocities to (nu lap u) on fluid rows."""
        return self._boundary_block("V") @ self.u_b

    @property
    def forcing(self) -> np.ndarray:
        """Everything in the predictor that does not depend on u_F: walls and body force."""
        return self.v_wall if self.g is None else self.v_wall + self.g

    def divergence(self, u_f: np.ndarray, rows: int) -> np.ndarray:
        """Equation [15] at the first ``rows`` particles, walls and dummies at u_b + Q u_F."""
        out = self.DxF[:rows] @ u_f[:, 0] + self.DyF[:rows] @ u_f[:, 1]
        return out + self.div_wall[:rows]

    @property
    def div_wall(self) -> np.ndarray:
        """Contribution of the prescribed wall/dummy velocities to [15] on equation rows."""
        Bx, By = self._boundary_block("Dx"), self._boundary_block("Dy")
        return Bx @ self.u_b[:, 0] + By @ self.u_b[:, 1]

    def boundary_velocity(self, u_f: np.ndarray) -> np.ndarray:
        """(nB, 2) velocities of the wall and dummy particles for fluid velocities ``u_f``."""
        return self.u_b if self.Q is None else self.u_b + self.Q @ u_f


def build(scene) -> Discretisation:
    """Particles, neighbour list, density [13] and operators [14]-[17] of ``scene``, once.

    Parameters
    ----------
    scene : isph_verify.scene.Scene
        The case (its ``scene`` kind gives the particles and boundary data; ``kernel``,
        ``h_over_dx``, ``eta_over_h``, ``operators``, ``wall_velocity`` and ``courant`` the
        discretisation).

    Returns
    -------
    Discretisation
    """
    from ..scenes import SCENES
    from .wall_velocity import WALL_VELOCITIES

    kind = SCENES.get(scene.scene)
    k = get_kernel(scene.kernel)
    ops = OPERATOR_SETS.get(scene.operators)
    ps = kind.particles(scene, k)
    h = scene.h_over_dx * ps.dx
    eta = scene.eta_over_h * h
    on_lattice = scene.on_lattice
    if not on_lattice:
        ps = disordered(ps, scene, k, h)
    nl = op.neighbour_list(ps.x, k, h, period=ps.period)
    rho = op.summation_density(nl, ps.mass)
    # The outermost dummies have a support cut by the end of the lattice; they mirror their
    # wall particle's density (a wall particle's support is always complete).
    dm = ps.dummy
    rho[dm] = rho[ps.wall_of[dm]]
    nF, nW = len(ps.fluid), len(ps.wall)
    nE = nF + nW
    # row blocks are views of the full matrices (fluid, fluid + wall, wall rows: contiguous)
    if ops.ppe_laplacian is op.ppe_laplacian and ops.viscous_laplacian is op.viscous_laplacian:
        L, V = op.ppe_and_viscous(nl, ps.mass, rho, 1.0, eta)  # shared pair factors, once
    else:
        L, V = (
            ops.ppe_laplacian(nl, ps.mass, rho, eta),
            ops.viscous_laplacian(nl, ps.mass, rho, 1.0, eta),
        )
    V, L = row_block(V, 0, nF), row_block(L, 0, nE)
    if ops.pressure_gradient is op.pressure_gradient and ops.velocity_divergence is (
        op.velocity_divergence
    ):
        Gx, Gy, Dx, Dy = op.gradient_and_divergence(nl, ps.mass, rho)  # [15] = diag(rho) [14]
    else:
        Gx, Gy = ops.pressure_gradient(nl, ps.mass, rho)
        Dx, Dy = ops.velocity_divergence(nl, ps.mass, rho)
    Gy_wall = row_block(Gy, nF, nE)
    Gx, Gy = row_block(Gx, 0, nF), row_block(Gy, 0, nF)
    Dx, Dy = row_block(Dx, 0, nE), row_block(Dy, 0, nE)
    u_b, Q = WALL_VELOCITIES.get(scene.wall_velocity)(ps, kind.wall_velocity(scene, ps))
    g = kind.body_force(scene, ps.x[:nF])
    return Discretisation(
        ps=ps,
        h=h,
        eta=eta,
        dt=scene.courant * ps.dx**2,
        rho=rho,
        nF=nF,
        nW=nW,
        V=V.tocsr(),
        Gx=Gx.tocsr(),
        Gy=Gy.tocsr(),
        Gy_wall=Gy_wall.tocsr(),
        Dx=Dx.tocsr(),
        Dy=Dy.tocsr(),
        L=L.tocsr(),
        u_b=u_b,
        nnz=nl.nnz,
        kernel=k,
        scene=scene,
        g=None if g is None else np.asarray(g, dtype=float),
        Q=Q,
        on_lattice=on_lattice,
        disorder=_measure(ps, scene, k, h, nl),
    )


RELAX_ITERATIONS = 50  # shifting passes of a "relaxed" set (disorder.relax: settled by then)


def row_block(M: sp.csr_matrix, start: int, stop: int) -> sp.csr_matrix:
    """Rows [start, stop) of a CSR matrix as a view of its data and indices (no copy: a row
    slice of scipy copies them, 1.5 s over the blocks at N = 1000). The block shares the
    arrays of ``M``: the operators are never modified in place."""
    M = M.tocsr()
    if start == 0 and stop == M.shape[0]:
        return M
    i0, i1 = int(M.indptr[start]), int(M.indptr[stop])
    indptr = M.indptr[start : stop + 1]
    if i0:
        indptr = indptr - i0
    return sp.csr_matrix(
        (M.data[i0:i1], M.indices[i0:i1], indptr), shape=(stop - start, M.shape[1]), copy=False
    )


def split_columns(M: sp.csr_matrix, k: int, plans: dict | None = None) -> tuple:
    """``(M[:, :k], M[:, k:])`` of a CSR matrix: the same matrices as scipy's column slices
    (entries in the same order), from one mask over the stored entries. Only the few rows
    beside the walls have boundary columns, so the boundary block is gathered from its
    positions and the fluid block is ``M`` itself when there are none.

    ``plans`` (a dict, filled here) keeps the split of each sparsity pattern met: a matrix
    on the same index arrays (Dx and Dy) reuses it, and its blocks share the index arrays."""
    M = M.tocsr()
    n_rows, n_cols = M.shape
    plan = _split_plan(M, k, plans)
    if "F" not in plan:
        keep, before = plan["keep"], plan["before"]
        plan["F"] = (M.indices, M.indptr) if keep is None else (M.indices[keep], M.indptr - before)
    B = sp.csr_matrix((M.data[plan["boundary"]], *plan["B"]), shape=(n_rows, n_cols - k))
    data = M.data if plan["keep"] is None else M.data[plan["keep"]]
    F = sp.csr_matrix((data, *plan["F"]), shape=(n_rows, k))
    return F, B


def _split_plan(M: sp.csr_matrix, k: int, plans: dict | None) -> dict:
    """The column split of M's sparsity pattern at k (``split_columns``), from ``plans`` if
    that pattern was met (the fluid block's index arrays are formed once, when first asked
    for: the boundary block alone does not need them)."""
    n_rows, n_cols = M.shape
    key = (k, M.shape) + tuple(
        (a.__array_interface__["data"][0], len(a)) for a in (M.indices, M.indptr)
    )
    plan = None if plans is None else plans.get(key)
    if plan is None:
        boundary = np.flatnonzero(M.indices >= k)
        rows = np.searchsorted(M.indptr, boundary, side="right") - 1
        counts = np.bincount(rows, minlength=n_rows)
        before = np.zeros(n_rows + 1, dtype=M.indptr.dtype)
        np.cumsum(counts, out=before[1:])
        keep = None
        if len(boundary):
            keep = np.ones(len(M.indices), dtype=bool)
            keep[boundary] = False
        plan = {
            "source": (M.indices, M.indptr),  # held: the key's addresses stay theirs
            "boundary": boundary,
            "keep": keep,
            "before": before,
            "B": (M.indices[boundary] - k, before),
        }
        if plans is not None:
            plans[key] = plan
    return plan


def boundary_columns(M: sp.csr_matrix, k: int, plans: dict | None = None) -> sp.csr_matrix:
    """``M[:, k:]`` alone, as ``split_columns(M, k, plans)[1]`` (the same plan and matrix)."""
    M = M.tocsr()
    plan = _split_plan(M, k, plans)
    return sp.csr_matrix((M.data[plan["boundary"]], *plan["B"]), shape=(M.shape[0], M.shape[1] - k))


def disordered(ps: ParticleSet, scene, kernel: Kernel, h: float) -> ParticleSet:
    """The scene's particle set with its fluid particles jittered (and relaxed), frozen.

    Parameters
    ----------
    ps : ParticleSet
        The scene's lattice set (not modified).
    scene : Scene
        ``arrangement`` (jittered | relaxed), ``jitter`` (fraction of dx) and ``seed``.
    kernel : Kernel
    h : float
        Smoothing length (the shifting of a relaxed set uses the scene's kernel and h).

    Returns
    -------
    ParticleSet
        A copy with new fluid positions; kinds, lattice indices, masses, wall data unchanged.
    """
    from dataclasses import replace

    from .. import disorder
    from ..lattice import FLUID

    fluid = ps.kind == FLUID
    x = disorder.jitter(ps.x, fluid, ps.dx, scene.jitter, scene.seed)
    period = np.asarray(ps.period or (0.0, 0.0), dtype=float)
    periodic = bool(np.any(period > 0))
    if periodic:
        wrap = period > 0  # periodic coordinates back into [0, L) (the tree's box)
        x[:, wrap] = np.mod(x[:, wrap], period[wrap])
    if scene.arrangement == "relaxed":
        # keep the fluid inside the cell of its outermost lattice row: the box of the fluid
        # lattice widened by one spacing, less half a spacing (``relax``'s margin)
        lo, hi = ps.x[fluid].min(axis=0) - ps.dx, ps.x[fluid].max(axis=0) + ps.dx
        x = disorder.relax(
            x,
            fluid,
            kernel,
            h,
            ps.dx,
            iterations=RELAX_ITERATIONS,
            bounds=((lo[0], hi[0]), (lo[1], hi[1])),
            margin=0.5,
            period=tuple(period) if periodic else None,  # minimum images, wrapped
        )
    return replace(ps, x=x)


def _measure(ps: ParticleSet, scene, kernel: Kernel, h: float, nl) -> dict:
    """``disorder.disorder_measure`` over the fluid, with the arrangement it describes."""
    from .. import disorder
    from ..lattice import FLUID

    m = disorder.disorder_measure(ps.x, kernel, h, ps.dx, where=ps.kind == FLUID, nl=nl)
    return {
        "arrangement": scene.arrangement if scene.jitter > 0 else "lattice",
        "jitter": float(scene.jitter),
        "seed": int(scene.seed),
        **m,
    }
