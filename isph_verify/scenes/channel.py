"""Plane Poiseuille flow: Stokes flow between no-slip walls y = 0 and y = 1, periodic in x.

Driven by the body force g = (12, 0) nu U / L^2 (the ``body_force`` key overrides it); exact
u = 6 y (1 - y) (mean 1), v = 0, p uniform. The predicted velocity is a function of y only and
divergence free on the lattice, so P stays uniform and every pressure method gives the same
velocity: the scene isolates the **velocity** wall closure (``wall_velocity``). The scheme
converges to 6 y (1 - y) / lambda_V (``moments.taylor_factors``).
"""

from __future__ import annotations


from ..kernels import get_kernel
from ..lattice import channel_lattice, dummy_layers
from .base import COMMON_KEYS, WALL_KEYS, SceneKind, scene_force, uniform_force, walls_at_rest
from .exact import Poiseuille

DEFAULT_FORCE = (12.0, 0.0)


def force(scene) -> tuple:
    return scene_force(scene, DEFAULT_FORCE)


def particles(scene, kernel=None):
    k = get_kernel(kernel or scene.kernel)
    return channel_lattice(scene.n, dummy_layers(k.support * scene.h_over_dx))


def body_force(scene, x_fluid):
    return uniform_force(force(scene), x_fluid)


def exact(scene):
    return Poiseuille(*force(scene))


def models(scene) -> dict:
    gx, gy = force(scene)
    return {
        "walls": "two no-slip walls y = 0 and y = 1; periodic in x (period 1, N + 1 columns)",
        "dummies": "as many dummy rows beyond each wall as the kernel support needs",
        "lid": "skipped (no lid)",
        "gauge": "pressure defined up to a constant (uniform at the exact solution)",
        "wall method": "used, but irrelevant at the exact solution (P uniform)",
        "body force": f"({gx:g}, {gy:g}) nu U / L^2",
    }


CHANNEL = SceneKind(
    name="channel",
    isolates="the velocity wall closure: P stays uniform, so every pressure method gives "
    "the same velocity",
    particles=particles,
    wall_velocity=walls_at_rest,
    models=models,
    body_force=body_force,
    exact=exact,
    uses=COMMON_KEYS | WALL_KEYS | {"body_force"},
)
