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
    (n^2): measured (whole process, interpreter included; ``bench``) 0.13, 0.31 and 1.05 GB
    at n = 128, 256 and 512; the model stays above them (0.21, 0.40, 1.15 GB)."""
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


def write_vtu(path: Path, sol) -> Path:
    """Vertex fields on the triangles for ParaView (atomic: temp file, then rename).

    Written directly as VTK XML with raw appended binary data (no meshio: importing it and
    zlib-compressing through it took 0.5 s of the 5 s reference at n = 256; the file is
    uncompressed, 10 MB there). Read back by meshio and ParaView like meshio's own.
    """
    nv = sol.mesh.p.shape[1]
    psi = post.stream_function(sol)
    z = np.zeros(nv)
    tri = np.ascontiguousarray(sol.mesh.t.T, dtype="<i8")
    arrays = [
        ("Points", "Float64", 3, np.column_stack((sol.mesh.p.T, z))),
        ("connectivity", "Int64", 1, tri),
        ("offsets", "Int64", 1, 3 * np.arange(1, len(tri) + 1)),
        ("types", "UInt8", 1, np.full(len(tri), 5)),  # VTK_TRIANGLE
        ("velocity", "Float64", 3, np.column_stack((sol.u[:nv], sol.v[:nv], z))),
        ("p", "Float64", 1, sol.p),
        ("psi", "Float64", 1, psi[:nv]),
    ]
    dtypes = {"Float64": "<f8", "Int64": "<i8", "UInt8": "u1"}
    tags, blobs, offset = {}, [], 0
    for name, kind, comps, a in arrays:
        data = np.ascontiguousarray(a, dtype=dtypes[kind]).tobytes()
        blob = np.uint64(len(data)).astype("<u8").tobytes() + data
        attr = "" if name == "Points" else f' Name="{name}"'
        attr += f' NumberOfComponents="{comps}"' if comps > 1 else ""  # scalars: the default
        tags[name] = f'<DataArray type="{kind}"{attr} format="appended" offset="{offset}"/>'

        blobs.append(blob)
        offset += len(blob)
    head = (
        '<?xml version="1.0"?>\n'
        '<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" '
        'header_type="UInt64">\n<UnstructuredGrid>\n'
        f'<Piece NumberOfPoints="{nv}" NumberOfCells="{len(tri)}">\n'
        f"<Points>{tags['Points']}</Points>\n"
        f"<Cells>{tags['connectivity']}{tags['offsets']}{tags['types']}</Cells>\n"
        f"<PointData>{tags['velocity']}{tags['p']}{tags['psi']}</PointData>\n"
        '</Piece>\n</UnstructuredGrid>\n<AppendedData encoding="raw">\n_'
    )
    fd, tmp = tempfile.mkstemp(
        dir=path.parent if str(path.parent) else ".", prefix=f".{path.name}.", suffix=".vtu"
    )
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(head.encode())
            for blob in blobs:
                fh.write(blob)
            fh.write(b"\n</AppendedData>\n</VTKFile>\n")
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path
