"""The doubly periodic Taylor-Green vortex at zero Reynolds number (march only).

N x N particles on the box of period 1 (dx = 1/N): no walls, no dummies, no wall method. The
march starts from the exact mode; at zero Re it is an exact Stokes solution with uniform
pressure, so the scene isolates the **interior** viscous operator and the explicit step: the
mode decays at the rate 8 pi^2 lambda_V (1 + O(dx^2)) (``moments.decay_rate_prediction``).
The periodic PPE is singular (constants): its source is compatible and the gauge is zero mean
(``isph.walls.periodic``).
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..lattice import periodic_lattice
from .base import COMMON_KEYS, SceneKind
from .exact import TaylorGreen


def particles(scene, kernel=None):
    if scene.mode != "march":
        raise InputError(
            "mode: the taylor-green scene decays to rest, it has no steady state "
            "to solve; valid: march (with t_end)"
        )
    return periodic_lattice(scene.n)


def wall_velocity(scene, ps) -> np.ndarray:
    return np.zeros((0, 2))


def body_force(scene, x_fluid):
    if scene.body_force is None:
        return None
    return np.broadcast_to(np.asarray(scene.body_force, dtype=float), (len(x_fluid), 2)).copy()


def initial(scene, x_fluid):
    return TaylorGreen.mode(x_fluid)


def exact(scene):
    return TaylorGreen(t=0.0 if scene.t_end is None else scene.t_end)


def models(scene) -> dict:
    return {
        "walls": "skipped (doubly periodic box of period 1, N x N particles, dx = 1/N)",
        "dummies": "skipped (no walls)",
        "lid": "skipped (no lid)",
        "gauge": "zero mean: the periodic PPE is singular with the constants as null "
        "space; its source is made compatible (mean removed) before a pinned "
        "LU solve",
        "wall method": "skipped (no walls: the wall_method key is not used)",
        "body force": "none"
        if scene.body_force is None
        else f"({scene.body_force[0]:g}, {scene.body_force[1]:g}) nu U / L^2",
    }


TAYLOR_GREEN = SceneKind(
    name="taylor-green",
    isolates="the interior viscous operator and the explicit step: no walls, the decay rate "
    "of one Fourier mode",
    particles=particles,
    wall_velocity=wall_velocity,
    models=models,
    body_force=body_force,
    exact=exact,
    initial=initial,
    uses=COMMON_KEYS | {"body_force"},
)
