"""One scene in, one result record out: build once, march or solve the steady state, sample.

The result record is the JSON contract of ``isph-verify run``: ``scene``, ``centreline``
(``x05`` = {y, u, v, p} and ``y05`` = {x, u, v, p} at 101 points,
``fields.centreline_record``), ``bottom_wall`` = {x, dpdy},
``steps``, ``t_end``, ``timings``, ``versions``, ``git_revision``; per-particle fields go to an
NPZ beside it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..provenance import provenance
from ..scene import Scene
from . import sampling
from ..fields import centreline_points, centreline_record
from .discretisation import Discretisation, build
from .steady import solve_steady
from .walls import system_for


@dataclass
class Solution:
    scene: Scene
    d: Discretisation
    u: np.ndarray  # (nF, 2) fluid velocities, units U
    p: np.ndarray  # (n,) pressures of all particles, units rho nu U / L
    steps: int
    t_end: float | None
    info: dict
    timings: dict
    history: list

    def fields_fw(self):
        """u, v, p on the fluid + wall lattice (walls at their prescribed velocities)."""
        d = self.d
        uw = np.vstack([self.u, d.u_b[: d.nW]])
        return uw[:, 0], uw[:, 1], self.p[: d.nE]

    def record(self) -> dict:
        """The ``isph-verify run`` JSON record of this solution (``result_record``)."""
        return result_record(self)

    def evaluate(self, points):
        """u, v, p at arbitrary points in the cavity (cubic interpolation on the lattice)."""
        u, v, p = self.fields_fw()
        values = np.column_stack([u, v, p])
        if self.d.on_lattice:
            vals = sampling.sample(self.d.ps, values, points)
        else:
            # the scattered interpolant of these fields, built once (its triangulations and
            # gradient estimates are cached per tile and per line band)
            if self.__dict__.get("_interpolant") is None:
                sampling.check_finite(values)
                self.__dict__["_interpolant"] = sampling.scattered_interpolant(self.d.ps, values)
            vals = self.__dict__["_interpolant"](np.asarray(points, dtype=float))
        return vals[:, 0], vals[:, 1], vals[:, 2]


def discretise(scene: Scene):
    """Build the frozen discretisation and its pressure system once: ``(d, system, timings)``."""
    timings = {}
    t0 = time.perf_counter()
    d = build(scene)
    timings["build_s"] = time.perf_counter() - t0
    t1 = time.perf_counter()
    system = system_for(d)
    timings["pressure_system_s"] = time.perf_counter() - t1
    return d, system, timings


def solve(scene: Scene, discretisation=None) -> Solution:
    """Solve one scene: march or steady state, on a discretisation built once.

    Parameters
    ----------
    scene : Scene
    discretisation : tuple, optional
        ``(d, system, timings)`` from ``discretise(scene)``, possibly with ``d.u_b`` or ``d.g``
        changed (manufactured solutions): the one pipeline every study goes through.

    Returns
    -------
    Solution
    """
    d, system, build_t = discretise(scene) if discretisation is None else discretisation
    t0 = time.perf_counter()  # after the build: its phases are counted once, in build_t
    timings = dict(build_t)
    info: dict = {
        "particles": d.n,
        "fluid": d.nF,
        "wall": d.nW,
        "dummy": d.n - d.nE,
        "dummy_layers": d.ps.n_dummy,
        "pairs": d.nnz,
        "gauge_particle": system.gauge,
        "wall_method": system.method.key,
        "wall_velocity": scene.wall_velocity,
        "operators": scene.operators,
        "disorder": d.disorder,
    }
    history = []
    if scene.mode == "march":
        from .march import march  # lazy: a steady run never marches (25 ms of its imports)
        from .stability import check_time_step, predicted_max_courant

        t2 = time.perf_counter()
        info["stability"] = check_time_step(d, scene.courant, system)
        timings["stability_s"] = time.perf_counter() - t2
        t_end = np.inf if scene.t_end is None else scene.t_end
        from ..scenes import SCENES

        u0 = SCENES.get(scene.scene).initial(scene, d.ps.x[: d.nF])
        m = march(
            d,
            system,
            t_end=t_end,
            steady_tol=scene.steady_tol,
            snapshots=scene.snapshots,
            u0=u0,
            stable_courant=lambda: predicted_max_courant(d, system),
        )
        u, p, steps, t_reached = m.u, m.p, m.steps, m.t_end
        info.update(converged=m.converged, final_rate=m.rate)
        if m.ppe_incompatibility is not None:
            info["ppe_incompatibility"] = m.ppe_incompatibility
        timings.update(m.timings)
        history = m.history
    else:
        s = solve_steady(d, system, scene.solver)
        u, p, steps, t_reached = s.u, s.p, 0, None
        info.update(residual=s.residual, iterations=s.iterations, linear_solver=s.solver)
        if s.ppe_incompatibility is not None:
            info["ppe_incompatibility"] = s.ppe_incompatibility
        timings.update(s.timings)
    if scene.pressure_gauge == "mean":
        p = p - p[: d.nF].mean()
    timings["total_s"] = sum(build_t.values()) + time.perf_counter() - t0
    return Solution(
        scene=scene,
        d=d,
        u=u,
        p=p,
        steps=steps,
        t_end=t_reached,
        info=info,
        timings=timings,
        history=history,
    )


def bottom_wall_dpdy(sol: Solution, m: int = 101) -> dict:
    """dP/dy on the bottom wall y = 0 (Figure 7): the SPH gradient [14] at the bottom wall
    particles (complete supports: wall particles see the dummies), linearly interpolated
    along the wall to ``m`` points."""
    d = sol.d
    ps = d.ps
    wall_ij = ps.ij[d.nF : d.nE]
    bottom = np.flatnonzero(wall_ij[:, 1] == 0)
    dpdy = d.rho[d.nF + bottom] * (d.Gy_wall[bottom] @ sol.p)
    xw = ps.x[d.nF + bottom, 0]
    order = np.argsort(xw)
    xw, gw = xw[order], dpdy[order]
    xs = np.linspace(0.0, 1.0, m)
    return {"x": xs, "dpdy": np.interp(xs, xw, gw), "x_particles": xw, "dpdy_particles": gw}


def result_record(sol: Solution, provenance_record: dict | None = None) -> dict:
    """The ``isph-verify run`` JSON record of ``sol``; ``provenance_record``: ``provenance()``
    if already formed (``run`` forms it in a worker thread during the solve)."""
    rec = {
        "scene": sol.scene.as_dict(),
        "solver": "isph",
        "centreline": centreline_record(sol.evaluate),
        "bottom_wall": (
            None
            if sol.d.nW == 0
            # no walls (doubly periodic)
            else dict(bottom_wall_dpdy(sol).items())
        ),
        "steps": sol.steps,
        "t_end": sol.t_end,
        "t_end_physical": None if sol.t_end is None else sol.t_end / sol.scene.nu,
        "info": sol.info,
        "timings": sol.timings,
    }
    if sol.scene.scene != "cavity":  # scenes with an exact solution (isph/scene_errors.py)
        from .scene_errors import exact_errors

        rec.update(exact_errors(sol))
    if sol.history:
        px, _ = centreline_points()
        rec["history"] = []
        for t, u in sol.history:
            uw = np.vstack([u, sol.d.u_b[: sol.d.nW]])
            vals = sampling.sample(sol.d.ps, uw, px, scattered=not sol.d.on_lattice)
            rec["history"].append({"t": t, "y": px[:, 1], "u": vals[:, 0], "v": vals[:, 1]})
    rec.update(provenance() if provenance_record is None else provenance_record)
    return rec


def static_fields(d: Discretisation) -> dict:
    """The NPZ arrays known before the solve, the first members of ``particle_fields``."""
    return {"x": d.ps.x, "kind": d.ps.kind, "ij": d.ps.ij}


def particle_fields(sol: Solution) -> dict:
    d = sol.d
    u = np.vstack([sol.u, d.u_b])
    return {
        **static_fields(d),
        "u": u[:, 0],
        "v": u[:, 1],
        "p": sol.p,
        "rho": d.rho,
    }
