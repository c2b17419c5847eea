"""What a scene kind provides (see ``isph_verify.scenes``)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np


def no_body_force(scene, x_fluid: np.ndarray):
    """Scenes without a body force return None (the predictor then adds nothing)."""
    return


def no_exact_solution(scene):
    return None


def from_rest(scene, x_fluid: np.ndarray):
    """Scenes that start from rest return None (the march starts at u = 0)."""
    return


# scene keys every scene reads, and those of scenes with walls (their ``uses``)
COMMON_KEYS = frozenset(
    {
        "n",
        "h_over_dx",
        "kernel",
        "mode",
        "courant",
        "t_end",
        "steady_tol",
        "eta_over_h",
        "pressure_gauge",
        "snapshots",
        "operators",
    }
)
WALL_KEYS = frozenset({"wall_method", "fictitious_distance", "shepard", "solver", "wall_velocity"})


@dataclass(frozen=True)
class SceneKind:
    """A scene kind.

    Attributes
    ----------
    name : str
        The ``scene`` key.
    isolates : str
        One sentence: what this scene isolates (shown by ``plan`` and the report).
    particles : callable
        ``particles(scene, kernel) -> lattice.ParticleSet`` (fluid, wall, dummy; frozen).
    wall_velocity : callable
        ``wall_velocity(scene, ps) -> (nB, 2)``: the prescribed velocity each wall particle
        moves with, given for every boundary particle (wall and dummy, in particle order after
        the fluid); a dummy carries its wall particle's value (the closure of
        ``isph_verify.isph.wall_velocity`` then decides what the dummy actually uses).
    body_force : callable
        ``body_force(scene, x_fluid) -> (nF, 2)`` or None, in units nu U / L^2.
    exact : callable
        ``exact(scene)`` -> an object with ``evaluate(points) -> (u, v, p)``, or None.
    models : callable
        ``models(scene) -> dict`` of what the scene models and what it skips, by topic
        (walls, dummies, lid, gauge, wall method).
    uses : frozenset
        Scene keys that change this scene's result (the others are reported as unused).
    initial : callable
        ``initial(scene, x_fluid) -> (nF, 2)`` or None (from rest): the march's u at t = 0.
    """

    name: str
    isolates: str
    particles: Callable
    wall_velocity: Callable
    models: Callable
    body_force: Callable = no_body_force
    exact: Callable = no_exact_solution
    uses: frozenset = field(default_factory=frozenset)
    initial: Callable = from_rest


def walls_at_rest(scene, ps) -> np.ndarray:
    """Every wall and dummy particle at rest (scenes without a lid)."""
    return np.zeros((ps.n - len(ps.fluid), 2))


def scene_force(scene, default: tuple) -> tuple:
    """The scene's ``body_force`` key, or the scene kind's own ``default`` (gx, gy)."""
    return default if scene.body_force is None else tuple(scene.body_force)


def uniform_force(force, x_fluid: np.ndarray) -> np.ndarray:
    """A uniform body force (gx, gy) at every fluid particle, (nF, 2)."""
    return np.broadcast_to(np.asarray(force, dtype=float), (len(x_fluid), 2)).copy()
