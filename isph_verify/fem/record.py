"""The FEM reference as a record: the ``reference`` file contract (JSON record + NPZ arrays),
and its VTU for ParaView. Library functions: the ``reference`` command and the report's
producer both call them."""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import numpy as np

from ..provenance import provenance
from . import post


def memory_estimate_gb(n: int) -> float:
    """Peak memory of a reference solve with n x n cells, growing with the number of dofs
    (n^2): measured (whole process, interpreter included) 0.13, 0.40 and 1.10 GB at
    n = 128, 256 and 512; the model is exact at 256 and 5 % above at 512."""
    return 0.15 + 0.25 * (n / 256.0) ** 2


def reference_record(sol, grid: int = 0) -> tuple[dict, dict]:
    """(JSON record, NPZ arrays) of a solved cavity: the ``reference`` file contract."""
    t = time.perf_counter()
    rec = {
        "scene": sol.scene.as_dict(),
        **post.summary(sol),
        "psi_argmin": sol._cache["psi_argmin"].tolist(),
        "dofs": sol.dofs,
        "iterations": sol.iterations,
        "residual": sol.residual,
    }
    psi = post.stream_function(sol)
    nv = sol.mesh.p.shape[1]  # skfem numbers the P2 vertex dofs first
    arrays = {
        "mesh_p": sol.mesh.p,
        "mesh_t": sol.mesh.t,
        "u": sol.u[:nv],
        "v": sol.v[:nv],
        "p": sol.p,
        "psi": psi[:nv],
        "dpdy": post.recovered_dpdy(sol),
        "p2_u": sol.u,
        "p2_v": sol.v,
        "p2_psi": psi,
        "p2_doflocs": sol.basis.doflocs,
        "p2_element_dofs": sol.basis.element_dofs,
    }
    if grid:
        arrays.update(post.regular_grid(sol, grid))
    timings = {k: v for k, v in sol.timings.items() if k != "total_s"}
    timings["solver_total_s"] = sol.timings["total_s"]
    timings["post_s"] = time.perf_counter() - t
    timings["total_s"] = sol.timings["total_s"] + timings["post_s"]
    rec["timings"] = timings
    rec.update(provenance())
    return rec, arrays


def write_vtu(path: Path, sol) -> Path | None:
    """Vertex fields on the triangles for ParaView (atomic: temp file, then rename)."""
    try:
        import meshio
    except ImportError:
        return None
    nv = sol.mesh.p.shape[1]
    psi = post.stream_function(sol)
    pts = np.column_stack((sol.mesh.p.T, np.zeros(nv)))
    mesh = meshio.Mesh(
        pts,
        [("triangle", sol.mesh.t.T)],
        point_data={
            "velocity": np.column_stack((sol.u[:nv], sol.v[:nv], np.zeros(nv))),
            "p": sol.p,
            "psi": psi[:nv],
        },
    )
    fd, tmp = tempfile.mkstemp(
        dir=path.parent if str(path.parent) else ".", prefix=f".{path.name}.", suffix=".vtu"
    )
    os.close(fd)
    try:
        meshio.write(tmp, mesh, file_format="vtu")
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path
