"""The hydrostatic tank: the closed unit box at rest under the body force g = (0, -1).

Exact u = 0 and p = g (1 - y) + const, so dP/dn = rho g . n is not zero on the walls: the scene
isolates the **pressure** wall closure. Methods 1-3 of the paper impose a zero normal pressure
gradient in some form and pay for it with spurious velocities and a pressure error; Adami, Hu &
Adams (J. Comput. Phys. 231, 2012; ``--wall-method 4``) build the body force into the wall
pressures.
"""

from __future__ import annotations


from ..kernels import get_kernel
from ..lattice import cavity_lattice, dummy_layers
from .base import COMMON_KEYS, WALL_KEYS, SceneKind, scene_force, uniform_force, walls_at_rest
from .exact import Hydrostatic

DEFAULT_FORCE = (0.0, -1.0)


def force(scene) -> tuple:
    return scene_force(scene, DEFAULT_FORCE)


def particles(scene, kernel=None):
    k = get_kernel(kernel or scene.kernel)
    ps = cavity_lattice(scene.n, dummy_layers(k.support * scene.h_over_dx))
    ps.lid[:] = False  # a closed box: every wall at rest
    return ps


def body_force(scene, x_fluid):
    return uniform_force(force(scene), x_fluid)


def exact(scene):
    return Hydrostatic(*force(scene))


def models(scene) -> dict:
    gx, gy = force(scene)
    return {
        "walls": "four no-slip walls at rest on the boundary of the unit square",
        "dummies": "as many dummy layers as the kernel support needs",
        "lid": "skipped (every wall at rest)",
        "gauge": "pressure defined up to a constant (compared zero-mean on the fluid)",
        "wall method": "used: the scene tests it (dP/dn = rho g . n on the walls)",
        "body force": f"({gx:g}, {gy:g}) nu U / L^2",
    }


HYDROSTATIC = SceneKind(
    name="hydrostatic",
    isolates="the pressure wall closure: at rest, dP/dn = rho g . n on the walls is not zero",
    particles=particles,
    wall_velocity=walls_at_rest,
    models=models,
    body_force=body_force,
    exact=exact,
    uses=COMMON_KEYS | WALL_KEYS | {"body_force"},
)
