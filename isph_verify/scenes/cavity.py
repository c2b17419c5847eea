"""The lid-driven cavity of the paper: the unit square, no-slip walls, a lid moving along x.

The lid is the top wall row and the dummies above it; its profile is ``uniform`` (U, the
paper's: singular corners) or ``regularised`` U 16 x^2 (1 - x)^2 (no corner singularity, so it
shows the scheme's own order apart from the corners). Whether the two top corner columns move
with a uniform lid is the ``corner`` convention.
"""

from __future__ import annotations

import numpy as np

from ..kernels import get_kernel
from ..lattice import cavity_lattice, dummy_layers
from .base import COMMON_KEYS, WALL_KEYS, SceneKind


def lid_profile(x: np.ndarray, profile: str) -> np.ndarray:
    """Lid velocity over U at abscissae ``x``: 1 (uniform) or 16 x^2 (1 - x)^2 (regularised)."""
    x = np.asarray(x, dtype=float)
    return np.ones_like(x) if profile == "uniform" else 16.0 * x**2 * (1.0 - x) ** 2


def particles(scene, kernel=None):
    k = get_kernel(kernel or scene.kernel)
    return cavity_lattice(scene.n, dummy_layers(k.support * scene.h_over_dx), corner=scene.corner)


def wall_velocity(scene, ps) -> np.ndarray:
    nF = len(ps.fluid)
    u_b = np.zeros((ps.n - nF, 2))
    on_lid = ps.lid[nF:]
    # every boundary particle takes the lid speed at its wall particle's abscissa
    x_wall = ps.x[ps.wall_of[nF:], 0]
    u_b[on_lid, 0] = scene.lid_speed * lid_profile(x_wall[on_lid], scene.lid_profile)
    return u_b


def models(scene) -> dict:
    return {
        "walls": "four no-slip walls on the boundary of the unit square",
        "dummies": "as many dummy layers as the kernel support needs",
        "lid": f"{scene.lid_profile} lid along x at y = 1 (corner columns: {scene.corner})",
        "gauge": "pressure defined up to a constant (dP/dn closure on every wall)",
        "wall method": "used (closes the PPE rows at the walls)",
        "body force": "none",
    }


CAVITY = SceneKind(
    name="cavity",
    isolates="everything at once: corner singularities, wall velocity and pressure closures, "
    "interior operators (the paper's case)",
    particles=particles,
    wall_velocity=wall_velocity,
    models=models,
    uses=COMMON_KEYS | WALL_KEYS | {"lid_speed", "corner", "lid_profile"},
)
