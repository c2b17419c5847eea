"""Post-processing of a Stokes cavity solution: stream function, vortex centres, line data.

All quantities are read off the finite-element interpolants (never off nodal values alone),
so they converge with the discretisation rather than with the node spacing.

* Stream function: u = dpsi/dy, v = -dpsi/dx, hence -lap psi = dv/dx - du/dy (the vorticity)
  with psi = 0 on the walls; one P2 Poisson solve with the velocity Laplacian already
  assembled (CG preconditioned like the velocity blocks). psi < 0 in the primary (clockwise) vortex.
* Vortex strength: the extremal P2 dof, then a Nelder-Mead search on the interpolant (a
  piecewise quadratic; its extremum is generally inside an element, off the dofs).
  Vortex centre: the stagnation point u_h = v_h = 0 next to it (see ``stagnation_point``).
* Centreline records use ``centreline_record(evaluate)`` so that any solver (FEM, SPH)
  that can evaluate u, v, p at points produces the same layout.
* Bottom-wall dp/dy: the P1 pressure has a piecewise constant gradient; its L2 projection
  onto continuous P1 is a second-order recovered gradient that can be sampled on y = 0.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..fields import LINE_POINTS, centreline_record
from . import assembly
from ..resources import one_blas_thread
from .stokes import SolverError, velocity_preconditioner

__all__ = ["centreline_record", "summary"]


def stream_function(sol) -> np.ndarray:
    """P2 dofs of psi (cached on the solution)."""
    if "psi" in sol._cache:
        return sol._cache["psi"]
    # vorticity (P1, discontinuous) x P2 test function: degree 3, integrated exactly
    load = assembly.p2_vorticity_load(sol.mesh, sol.basis.element_dofs, sol.u, sol.v)
    rhs = load[sol.interior]
    prec = sol._cache.get("velocity_preconditioner")
    if prec is None:  # the direct solver builds none
        prec = velocity_preconditioner(sol.scene, sol.laplacian, sol.mesh, sol.interior)
        sol._cache["velocity_preconditioner"] = prec
    ni = len(rhs)
    m = spla.LinearOperator((ni, ni), matvec=lambda r: prec(r.reshape(1, ni)).ravel())
    count = [0]

    def tick(_):
        count[0] += 1

    # 1e-10: the corner-singular vorticity load spans many decades and CG stagnates a
    # little below 1e-10 (relative residual) from rounding on the finest meshes; this is
    # far below the discretisation error of psi (> 1e-8 relative at n = 256).
    with one_blas_thread():
        x, info = spla.cg(sol.laplacian, rhs, rtol=1e-10, maxiter=500, M=m, callback=tick)
    res = np.linalg.norm(rhs - sol.laplacian @ x) / np.linalg.norm(rhs)
    if info != 0 or not res <= 1e-9:
        raise SolverError(
            f"stream function: CG stalled at relative residual {res:.2e} "
            f"after {count[0]} iterations"
        )
    sol._cache["psi_iterations"] = count[0]
    psi = np.zeros(sol.basis.N)
    psi[sol.interior] = x
    sol._cache["psi"] = psi
    return psi


def psi_at(sol, points) -> np.ndarray:
    """Stream function at points of shape (N, 2)."""
    return sol.interpolate(sol.basis, points, stream_function(sol))[0]


def _refine_extremum(sol, start, sign: float, box) -> tuple[float, np.ndarray]:
    """Extremum of sign * psi near ``start`` (Nelder-Mead on the interpolant, kept in ``box``)."""
    lo, hi = np.array(box[0], float), np.array(box[1], float)
    psi = stream_function(sol)

    def f(z):
        z = np.clip(z, lo, hi)
        return sign * float(sol.interpolate(sol.basis, z[None, :], psi)[0][0])

    h = 0.5 / sol.scene.n
    simplex = np.array([start, start + [h, 0.0], start + [0.0, h]])
    from scipy.optimize import minimize  # lazily: 0.2 s of every CLI start otherwise

    res = minimize(
        f,
        start,
        method="Nelder-Mead",
        options={"xatol": 1e-10, "fatol": 1e-16, "initial_simplex": simplex, "maxiter": 2000},
    )
    z = np.clip(res.x, lo, hi)
    return sign * f(z), z


def stagnation_point(sol, start) -> np.ndarray:
    """Zero of the P2 velocity (u_h, v_h) near ``start``: the centre of a vortex.

    psi_h is only continuous, and on the mirror-symmetric mesh its interpolant has an
    O(h^3) ridge along x = 1/2 (the one-sided slopes of psi_h there do not vanish), so its
    argmin sits a few 1e-4 off the axis at n = 64. The velocity vanishes at an elliptic
    stagnation point, a regular root of (u_h, v_h) that inherits the exact symmetry of v_h.
    """

    def vel(z):
        u, v, _ = sol.evaluate(np.clip(z, 0.0, 1.0)[None, :])
        return np.array([u[0], v[0]])

    start = np.asarray(start, float)
    from scipy.optimize import root

    r = root(vel, start, method="hybr", options={"xtol": 1e-12})
    # accept only a root near the start and off the walls (the walls are no-slip: u = 0)
    near = np.linalg.norm(r.x - start) <= 4.0 / sol.scene.n
    inside = bool(np.all(r.x > 1e-9) and np.all(r.x < 1.0 - 1e-9))
    return r.x if (r.success and near and inside) else start


def primary_vortex(sol) -> tuple[float, np.ndarray]:
    """psi_min (minimum of the psi_h interpolant) and the vortex centre [x, y].

    The centre is the velocity stagnation point (see ``stagnation_point``), started from
    the interpolant's argmin; psi_h at the two points differs by O(h^3) (3e-8 at n = 64).
    """
    psi = stream_function(sol)
    k = int(np.argmin(psi))
    psi_min, z = _refine_extremum(
        sol, sol.basis.doflocs[:, k].copy(), 1.0, ((0.0, 0.0), (1.0, 1.0))
    )
    sol._cache["psi_argmin"] = z
    return psi_min, stagnation_point(sol, z)


def moffatt_eddies(sol, size: float = 0.25) -> dict:
    """First Moffatt eddy in each bottom corner: psi > 0 (opposite to the primary vortex).

    Reported as resolved when psi changes sign in the corner box of side ``size``; the
    eddy's strength (~2e-6 of the lid flux scale) is then its psi maximum and centre.
    """
    psi = stream_function(sol)
    x, y = sol.basis.doflocs
    out = {}
    for name, in_box, box in (
        ("left", (x <= size) & (y <= size), ((0.0, 0.0), (size, size))),
        ("right", (x >= 1.0 - size) & (y <= size), ((1.0 - size, 0.0), (1.0, size))),
    ):
        idx = np.flatnonzero(in_box)
        k = idx[np.argmax(psi[idx])]
        if psi[k] <= 0.0:
            out[name] = {"resolved": False}
            continue
        val, z = _refine_extremum(sol, sol.basis.doflocs[:, k].copy(), -1.0, box)
        out[name] = {
            "resolved": True,
            "psi_max": val,
            "centre": stagnation_point(sol, z).tolist(),
            "positive_dofs": int((psi[idx] > 0).sum()),
        }
    return out


def line_points(fixed: float, axis: int, count: int = LINE_POINTS) -> np.ndarray:
    """``count`` equally spaced points from 0 to 1 along a line x = fixed (axis 0) or y = fixed."""
    s = np.linspace(0.0, 1.0, count)
    c = np.full_like(s, fixed)
    return np.column_stack((c, s) if axis == 0 else (s, c))


def centreline_extrema(sol) -> dict:
    """min u on x = 0.5 and max / min v on y = 0.5, located on the interpolant."""

    def extremum(fixed_axis, comp, sign):
        def f(s):
            pt = np.array([[0.5, s]]) if fixed_axis == 0 else np.array([[s, 0.5]])
            return sign * float(sol.evaluate(pt)[comp][0])

        s = np.linspace(0.0, 1.0, 4 * sol.scene.n + 1)
        pts = line_points(0.5, fixed_axis, len(s))
        vals = sign * sol.evaluate(pts)[comp]
        k = int(np.argmin(vals))
        lo, hi = s[max(k - 1, 0)], s[min(k + 1, len(s) - 1)]
        from scipy.optimize import minimize_scalar

        r = minimize_scalar(f, bounds=(lo, hi), method="bounded", options={"xatol": 1e-10})
        return {"value": sign * float(r.fun), ("y" if fixed_axis == 0 else "x"): float(r.x)}

    return {
        "u_min_x05": extremum(0, 0, 1.0),
        "v_max_y05": extremum(1, 1, -1.0),
        "v_min_y05": extremum(1, 1, 1.0),
    }


def recovered_dpdy(sol) -> np.ndarray:
    """P1 dofs of the L2 projection of dp_h/dy onto continuous P1 (cached)."""
    if "dpdy" in sol._cache:
        return sol._cache["dpdy"]
    mass = assembly.p1_mass(sol.mesh)
    load = assembly.p1_gradient_load(sol.mesh, sol.p, 1)
    # the P1 mass matrix is spectrally equivalent to its diagonal (condition number < 4 on
    # shape-regular meshes, the graded ones included), so Jacobi-CG needs ~20 iterations
    with one_blas_thread():
        g, info = spla.cg(mass, load, rtol=1e-12, maxiter=500, M=sp.diags(1.0 / mass.diagonal()))
    if info != 0:
        raise SolverError("bottom wall: CG on the P1 mass matrix did not converge")
    sol._cache["dpdy"] = g
    return g


def bottom_wall(sol, count: int = LINE_POINTS) -> dict:
    """dp/dy on y = 0 at ``count`` equally spaced x (recovered gradient, see module doc)."""
    pts = line_points(0.0, 1, count)
    (g,) = sol.interpolate(sol.pbasis, pts, recovered_dpdy(sol))
    return {
        "x": pts[:, 0].tolist(),
        "dpdy": g.tolist(),
        "method": "L2 projection of grad p_h (P0) onto continuous P1",
        "accuracy": "first order at the wall (observed 1.0-1.1 on x in [0.1, 0.9]): "
        "about 1 % at n = 256",
    }


def regular_grid(sol, count: int = 201) -> dict:
    """u, v, p, psi on a count x count grid of [0, 1]^2 (arrays indexed [iy, ix])."""
    s = np.linspace(0.0, 1.0, count)
    X, Y = np.meshgrid(s, s)
    pts = np.column_stack((X.ravel(), Y.ravel()))
    u, v, p = sol.evaluate(pts)
    psi = psi_at(sol, pts)
    shape = (count, count)
    return {
        "grid_x": s,
        "grid_y": s,
        "grid_u": u.reshape(shape),
        "grid_v": v.reshape(shape),
        "grid_p": p.reshape(shape),
        "grid_psi": psi.reshape(shape),
    }


def summary(sol) -> dict:
    """The scalar and line results of the reference JSON record (contract keys)."""
    psi_min, centre = primary_vortex(sol)
    return {
        "psi_min": psi_min,
        "vortex_centre": centre.tolist(),
        "centreline": centreline_record(sol.evaluate),
        "centreline_extrema": centreline_extrema(sol),
        "bottom_wall": bottom_wall(sol),
        "moffatt": moffatt_eddies(sol),
    }
