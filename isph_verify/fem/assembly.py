"""Taylor-Hood element integrals on straight triangles, vectorised over the elements.

On a triangle with the affine map x = A xi + p0 (A = [p1 - p0, p2 - p0]) every integrand
here is a polynomial in the reference coordinates times constants of A, so each element
matrix is a fixed combination of a few reference-triangle matrices:

    int grad phi_i . grad phi_j  = |det A| sum_ab G_ab R_ab[i, j],   G = A^-1 A^-T
    int psi_q d(phi_j)/dx_k      = |det A| sum_a (A^-1)_ak C_a[q, j]
    int phi_i d(phi_j)/dx_k      = |det A| sum_a (A^-1)_ak E_a[i, j]

with R_ab = int_ref d_a phi_i d_b phi_j, C_a = int_ref psi_q d_a phi_j (P1 psi) and
E_a = int_ref phi_i d_a phi_j, computed once from skfem's reference elements with exact
quadrature (degree 2, 2 and 3). This is what ``skfem.asm`` evaluates point by point
(``Basis(..., intorder=2)`` for the first two); the local numbering is skfem's, so the
element matrices scatter through ``basis.element_dofs``. One ``(n_el, 4) @ (4, 36)``
product replaces skfem's per-quadrature-point einsums (~10x faster at n = 256).
"""

from __future__ import annotations

from functools import cache

import numpy as np
import scipy.sparse as sp


@cache
def _reference() -> dict:
    """R (4, 6, 6), C (2, 3, 6) and E (2, 6, 6) of the module docstring (a = 0, 1 = xi, eta)."""
    from skfem import ElementTriP1, ElementTriP2
    from skfem.quadrature import get_quadrature
    from skfem.refdom import RefTri

    p2, p1 = ElementTriP2(), ElementTriP1()
    out = {}
    for order in (2, 3):
        x, w = get_quadrature(RefTri, order)
        phi = np.array([p2.lbasis(x, i)[0] for i in range(6)])  # (6, q)
        dphi = np.array([p2.lbasis(x, i)[1] for i in range(6)])  # (6, 2, q)
        psi = np.array([p1.lbasis(x, i)[0] for i in range(3)])  # (3, q)
        if order == 2:
            out["R"] = np.einsum("iaq,jbq,q->abij", dphi, dphi, w).reshape(4, 6, 6)
            out["C"] = np.einsum("iq,jaq,q->aij", psi, dphi, w)
        else:
            out["E"] = np.einsum("iq,jaq,q->aij", phi, dphi, w)
    return out


def geometry(mesh) -> tuple[np.ndarray, np.ndarray]:
    """|det A| (n_el,) and A^-1 (n_el, 2, 2) of every triangle of ``mesh``."""
    p0, p1, p2 = (mesh.p[:, mesh.t[k]] for k in range(3))
    a = np.stack((p1 - p0, p2 - p0), axis=-1).transpose(1, 0, 2)  # (n_el, 2, 2): [x, xi]
    det = a[:, 0, 0] * a[:, 1, 1] - a[:, 0, 1] * a[:, 1, 0]
    inv = np.empty_like(a)
    inv[:, 0, 0], inv[:, 1, 1] = a[:, 1, 1] / det, a[:, 0, 0] / det
    inv[:, 0, 1], inv[:, 1, 0] = -a[:, 0, 1] / det, -a[:, 1, 0] / det
    return np.abs(det), inv


def _scatter(local: np.ndarray, rows: np.ndarray, cols: np.ndarray, shape) -> sp.csr_matrix:
    """Sum element matrices local (n_el, r, c) at dofs rows (r, n_el) x cols (c, n_el)."""
    idx = np.int32 if max(shape) < 2**31 else np.int64
    n_r, n_c = local.shape[1:]
    r = np.repeat(rows.T.astype(idx), n_c, axis=1)  # entry (e, i, j) -> rows[i, e]
    c = np.tile(cols.T.astype(idx), (1, n_r))  # -> cols[j, e]
    return sp.csr_matrix((local.ravel(), (r.ravel(), c.ravel())), shape=shape)


def p2_laplacian(mesh, dofs: np.ndarray, n_dofs: int) -> sp.csr_matrix:
    """int grad phi_i . grad phi_j over P2 (``dofs``: the (6, n_el) element dofs)."""
    det, inv = geometry(mesh)
    g = (inv[:, :, None, :] * inv[:, None, :, :]).sum(axis=3).reshape(-1, 4) * det[:, None]
    local = (g @ _reference()["R"].reshape(4, 36)).reshape(-1, 6, 6)
    return _scatter(local, dofs, dofs, (n_dofs, n_dofs))


def p1_p2_derivatives(mesh, pdofs, dofs, n_p: int, n_dofs: int) -> list[sp.csr_matrix]:
    """[int psi_q d(phi_j)/dx, int psi_q d(phi_j)/dy]: P1 rows ``pdofs``, P2 columns ``dofs``."""
    det, inv = geometry(mesh)
    c = _reference()["C"].reshape(2, 18)
    return [
        _scatter(((inv[:, :, k] * det[:, None]) @ c).reshape(-1, 3, 6), pdofs, dofs, (n_p, n_dofs))
        for k in (0, 1)
    ]


def lumped_p1_mass(mesh) -> np.ndarray:
    """Row sums of the P1 mass matrix: a third of the area of every triangle at each vertex."""
    det, _ = geometry(mesh)
    return np.bincount(mesh.t.ravel(), np.tile(det / 6.0, 3), minlength=mesh.p.shape[1])


def p1_mass(mesh) -> sp.csr_matrix:
    """Consistent P1 mass matrix (area / 12 x [[2, 1, 1], [1, 2, 1], [1, 1, 2]])."""
    det, _ = geometry(mesh)
    local = (det / 24.0)[:, None, None] * (np.ones((3, 3)) + np.eye(3))
    n = mesh.p.shape[1]
    return _scatter(local, mesh.t, mesh.t, (n, n))


def p1_gradient_load(mesh, p: np.ndarray, k: int) -> np.ndarray:
    """int d(p_h)/dx_k psi_q for P1 p_h (dofs ``p``) and P1 test functions psi_q."""
    det, inv = geometry(mesh)
    # grad p = A^-T grad_ref p, grad_ref p = (p1 - p0, p2 - p0); int psi_q = area / 3
    pe = p[mesh.t]
    grad_k = inv[:, 0, k] * (pe[1] - pe[0]) + inv[:, 1, k] * (pe[2] - pe[0])
    return np.bincount(mesh.t.ravel(), np.tile(grad_k * det / 6.0, 3), minlength=len(p))


def p2_vorticity_load(mesh, dofs, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """int (dv_h/dx - du_h/dy) phi_i for P2 u_h, v_h (dofs ``u``, ``v``) and P2 phi_i."""
    det, inv = geometry(mesh)
    e = _reference()["E"]  # (2, 6, 6)
    ue, ve = u[dofs].T, v[dofs].T  # (n_el, 6)
    # d(f)/dx_k at the reference level: sum_a (A^-1)_ak E_a f
    ev0, ev1, eu0, eu1 = ve @ e[0].T, ve @ e[1].T, ue @ e[0].T, ue @ e[1].T
    local = det[:, None] * (
        inv[:, 0, 0, None] * ev0
        + inv[:, 1, 0, None] * ev1
        - inv[:, 0, 1, None] * eu0
        - inv[:, 1, 1, None] * eu1
    )
    return np.bincount(dofs.T.ravel(), local.ravel(), minlength=len(u))


def shape_functions(nbfun: int, xi: np.ndarray, eta: np.ndarray):
    """Values (nbfun, N) and reference gradients (nbfun, 2, N) of skfem's P1 (nbfun = 3) or
    P2 (6: vertices, then the edge midpoints of edges 01, 12, 02) basis at (xi, eta)."""
    l0 = 1.0 - xi - eta
    one, zero = np.ones_like(xi), np.zeros_like(xi)
    if nbfun == 3:
        return np.array([l0, xi, eta]), np.array([[-one, -one], [one, zero], [zero, one]])
    vals = [l0 * (2 * l0 - 1), xi * (2 * xi - 1), eta * (2 * eta - 1)]
    vals += [4 * xi * l0, 4 * xi * eta, 4 * eta * l0]
    c = 1.0 - 4 * l0
    grads = [[c, c], [4 * xi - 1, zero], [zero, 4 * eta - 1]]
    grads += [[4 * (l0 - xi), -4 * xi], [4 * eta, 4 * xi], [-4 * eta, 4 * (l0 - eta)]]
    return np.array(vals), np.array(grads)
