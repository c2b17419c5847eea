"""The whole-process `run` shortcuts of issue 18 (second pass) against what they replace.

* ``Discretisation.fluid_product`` (the full rows of V, Dx, Dy on (x, 0) in place of their
  fluid column blocks) gives the fluid blocks' products bit for bit (np.array_equal: equal
  up to the sign of a zero), and ``boundary_columns`` the split's boundary block;
* the sine transforms on two threads (``scipy.fft.set_workers``, as ``run`` does) give the
  steady solution bit for bit;
* the NPZ compressed in memory (``npz_bytes``) reads back as the arrays;
* ``run`` (the provenance and the NPZ's first members formed in a worker thread during the
  solve, ``npz_bytes_streamed``) writes the record and arrays of a solve done in one go, and a
  failing solve does not leave the worker waiting.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.fft import set_workers

from isph_verify.isph.discretisation import boundary_columns, split_columns
from isph_verify.isph.solve import discretise
from isph_verify.isph.steady import SaddleOperator, solve_steady
from isph_verify.cli import main
from isph_verify.isph import solve as solve_mod
from isph_verify.provenance import (
    _json_bytes,
    npz_bytes,
    npz_bytes_streamed,
    read_json,
    write_json_npz,
)
from isph_verify.scene import Scene, with_overrides


def _disc(**keys):
    return discretise(with_overrides(Scene(), **keys))


@pytest.mark.parametrize(
    "keys",
    [
        {"n": 20},
        {"n": 20, "h_over_dx": 1.5},
        {"n": 20, "wall_method": 2},
        {"n": 20, "wall_velocity": "mirror"},
        {"n": 16, "arrangement": "jittered", "jitter": 0.2},
    ],
)
def test_fluid_product_is_the_fluid_blocks_product(keys):
    d, system, _ = _disc(**keys)
    rng = np.random.default_rng(4)
    x = rng.standard_normal(d.nF)
    for name, F in (("V", d.VFF), ("Dx", d.DxF), ("Dy", d.DyF)):
        assert np.array_equal(d.fluid_product(name, x), F @ x), name
        rows = min(F.shape[0], d.nF + 3)
        assert np.array_equal(d.fluid_product(name, x, rows), F[:rows] @ x), name
    # the Schur operator's divergence (fluid_product without a closure) against D_F u
    op = SaddleOperator(d, system)
    uv = rng.standard_normal(2 * d.nF)
    n_eq = op.n_eq
    ref = d.DxF[:n_eq] @ uv[: d.nF] + d.DyF[:n_eq] @ uv[d.nF :]
    assert np.array_equal(op.div(uv), ref)


def test_boundary_columns_is_the_splits_boundary_block():
    d, _, _ = _disc(n=12)
    for name in ("V", "Dx"):
        M = getattr(d, name)
        plans: dict = {}
        B = boundary_columns(M, d.nF, plans)
        F, B2 = split_columns(M, d.nF, plans)  # reuses the plan, forms the fluid block
        assert len(plans) == 1
        for f in ("data", "indices", "indptr"):
            assert np.array_equal(getattr(B, f), getattr(B2, f)), f
        assert F.shape == (M.shape[0], d.nF) and F.nnz + B.nnz == M.nnz


@pytest.mark.parametrize("keys", [{"n": 63}, {"n": 60}, {"n": 50, "h_over_dx": 1.2}])
def test_two_transform_threads_give_the_same_bits(keys):
    # n = 63: the direct DST-I of 64 points; n = 60 (61 prime) and h = 1.2 dx: the
    # capacitance embedding; both through the pressure Schur complement
    d, system, _ = _disc(**keys)
    with set_workers(1):
        one = solve_steady(d, system, "krylov")
    with set_workers(2):
        two = solve_steady(d, system, "krylov")
    assert one.solver == "krylov-schur" and one.iterations == two.iterations
    assert np.array_equal(one.u, two.u) and np.array_equal(one.p, two.p)


def test_npz_compressed_in_memory_reads_back(tmp_path):
    rng = np.random.default_rng(0)
    arrays = {"u": rng.standard_normal(1000), "kind": np.arange(1000) % 3, "ij": np.ones((5, 2))}
    out, npz = write_json_npz(tmp_path / "r.json", {"a": 1}, arrays, compressed=npz_bytes(arrays))
    with np.load(npz) as z:
        assert z.files == list(arrays)
        for k, v in arrays.items():
            assert z[k].dtype == v.dtype and np.array_equal(z[k], v), k
    assert out.read_text().strip().startswith("{")


def test_npz_streamed_is_the_npz_of_all_members(tmp_path):
    from concurrent.futures import Future

    rng = np.random.default_rng(1)
    first = {"x": rng.standard_normal((50, 2)), "kind": np.arange(50) % 3}
    rest = {"u": rng.standard_normal(50), "rho": np.full(50, 1.0)}
    fut: Future = Future()
    fut.set_result(rest)
    _, npz = write_json_npz(tmp_path / "r.json", {}, {}, compressed=npz_bytes_streamed(first, fut))
    with np.load(npz) as z:
        assert z.files == ["x", "kind", "u", "rho"]
        for k, v in {**first, **rest}.items():
            assert z[k].dtype == v.dtype and np.array_equal(z[k], v), k
    failed: Future = Future()
    failed.set_exception(ValueError("no fields"))
    with pytest.raises(ValueError, match="no fields"):
        npz_bytes_streamed(first, failed)


@pytest.mark.parametrize("keys", [["--n", "41"], ["--n", "20", "--mode", "march"]])
def test_run_writes_the_record_and_arrays_of_one_solve(tmp_path, keys, capsys):
    assert main(["run", *keys, "--out", str(tmp_path / "r.json")]) == 0
    args = dict(zip(keys[::2], keys[1::2]))
    scene = with_overrides(Scene(), n=int(args["--n"]), mode=args.get("--mode", "steady"))
    sol = solve_mod.solve(scene)
    ref = solve_mod.result_record(sol)
    rec = read_json(tmp_path / "r.json")
    assert rec.pop("fields_npz") == "r.npz"
    ref = json.loads(_json_bytes(ref))  # as written: plain JSON types
    for r in (rec, ref):  # wall times
        r.pop("timings")
        r["info"].get("stability", {}).pop("seconds", None)
    assert rec == ref
    fields = solve_mod.particle_fields(sol)
    with np.load(tmp_path / "r.npz") as z:
        assert z.files == list(fields)
        for k, v in fields.items():
            assert np.array_equal(z[k], v), k


def test_run_with_a_failing_solve_raises_and_returns(tmp_path, monkeypatch):
    def boom(scene, discretisation=None):
        raise RuntimeError("solver failed")

    monkeypatch.setattr(solve_mod, "solve", boom)
    with pytest.raises(RuntimeError, match="solver failed"):
        main(["run", "--n", "10", "--out", str(tmp_path / "r.json")])
    assert not (tmp_path / "r.json").exists() and not (tmp_path / "r.npz").exists()


@pytest.mark.parametrize("hr, eta_over_h", [(1.0, 0.1), (1.5, 0.0), (1.2, 0.1)])
def test_pair_ratio_per_offset_is_the_per_pair_ratio(hr, eta_over_h):
    from dataclasses import replace

    from isph_verify import operators as op
    from isph_verify.kernels import get_kernel
    from isph_verify.lattice import cavity_lattice, dummy_layers

    k = get_kernel("cubic")
    ps = cavity_lattice(14, dummy_layers(k.support * hr))
    h = hr * ps.dx
    nl = op.neighbour_list(ps.x, k, h)
    assert nl.offset is not None
    rho = op.summation_density(nl, ps.mass)
    fast = op._PairFactors(nl, rho, eta_over_h * h).ratio
    per_pair = replace(nl, offset=None, pair_r=nl.r)  # the per-pair path, the same distances
    pairs = op._PairFactors(per_pair, rho, eta_over_h * h).ratio
    assert fast.dtype == pairs.dtype and fast.tobytes() == pairs.tobytes()
