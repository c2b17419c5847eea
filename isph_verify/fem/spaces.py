"""The P2 and P1 Lagrange spaces of the cavity mesh: dof numbering and dof locations.

skfem's ``Basis`` also tabulates every basis function and its gradient at the quadrature
points of every element (0.24 s for P2 at n = 256, most of its set-up); the solver needs
none of that, since ``assembly`` integrates from reference-element matrices and the point
values come from closed-form shape functions. So the spaces keep skfem's dof numbering
(``skfem.assembly.Dofs``: vertices, then one dof per facet for P2) and its dof locations
(the affine image of the element's reference dof locations), and nothing else.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Space:
    """A Lagrange space on ``mesh``: ``element_dofs`` (Nbfun, elements) in skfem's local
    order and ``doflocs`` (2, N), as on an skfem ``Basis`` of the same element."""

    element_dofs: np.ndarray
    doflocs: np.ndarray

    @property
    def N(self) -> int:  # noqa: N802 (skfem's name)
        return int(self.doflocs.shape[1])

    @property
    def Nbfun(self) -> int:  # noqa: N802
        return int(self.element_dofs.shape[0])


def lagrange_spaces(mesh) -> tuple[Space, Space]:
    """(P2, P1) on ``mesh`` with skfem's numbering of ElementTriP2 / ElementTriP1."""
    from skfem import ElementTriP1, ElementTriP2
    from skfem.assembly import Dofs

    out = []
    for elem in (ElementTriP2(), ElementTriP1()):
        dofs = Dofs(mesh, elem).element_dofs
        p0, p1, p2 = (mesh.p[:, mesh.t[k]] for k in range(3))
        locs = np.zeros((2, int(dofs.max()) + 1))
        for k, (xi, eta) in enumerate(elem.doflocs):
            # skfem's MappingAffine.F order: A (xi, eta) + p0
            locs[:, dofs[k]] = ((p1 - p0) * xi + (p2 - p0) * eta) + p0
        out.append(Space(dofs, locs))
    return out[0], out[1]
