"""Metrics of issue 13 (verify/metrics.py): known RMS of synthetic fields, mask and region
geometry, the pressure gauge and Taylor factor, NaN handling and names."""

import numpy as np
import pytest

from isph_verify.errors import InputError
from isph_verify.verify import metrics as M

pytestmark = pytest.mark.verification


class Analytic:
    """A smooth synthetic 'reference' (not a Stokes flow; the metrics do not care)."""

    def evaluate(self, pts):
        x, y = pts[:, 0], pts[:, 1]
        return np.sin(np.pi * x) * y**2, np.cos(x) * y, np.exp(x + y)


def lattice(n):
    dx = 1.0 / (n + 1)
    g = np.arange(1, n + 1) * dx
    X, Y = np.meshgrid(g, g)
    return np.column_stack([X.ravel(), Y.ravel()]), dx


def test_regions_partition_every_particle_once():
    rng = np.random.default_rng(3)
    x = rng.uniform(0, 1, (5000, 2))
    for r in (0.0, 0.05, 0.1, 0.3):
        reg = M.regions(x, 0.02, r)
        total = sum(m.astype(int) for m in reg.values())
        assert np.all(total == 1)


def test_mask_geometry():
    pts = np.array([[0.03, 0.99], [0.5, 0.5], [0.93, 0.93], [0.5, 0.01], [0.0, 0.9]])
    reg = M.regions(pts, h=0.01, radius=0.0)  # default corner radius 0.1
    assert reg["corner"].tolist() == [True, False, True, False, False]
    assert reg["wall"].tolist() == [False, False, False, True, True]
    assert reg["interior"].tolist() == [False, True, False, False, False]
    # R = 0.05: (0.93, 0.93) is sqrt(2) 0.07 = 0.099 from (1, 1): outside the disc
    assert M.kept(pts, 0.01, 0.05, None).tolist() == [False, True, True, True, True]


def test_field_metrics_by_region_give_the_known_rms():
    """u = u_ref + c_k in region k (regions computed here from the geometry): the RMS of
    each region is c_k, and the masked RMS the particle-count-weighted mean square."""
    x, dx = lattice(40)
    h = 1.2 * dx
    ref = Analytic()
    ur, vr, _ = ref.evaluate(x)
    dc = np.hypot(x[:, None, 0] - [0, 1], x[:, None, 1] - 1.0).min(axis=1)
    corner = dc < 0.1
    wall = ~corner & (np.minimum(x, 1 - x).min(axis=1) < 2 * h)
    inner = ~corner & ~wall
    c = np.where(corner, 0.3, np.where(wall, 0.02, 0.001))
    parts = {"x": x, "u": ur + c, "v": vr - c, "h": h}
    got = M.evaluate_metrics(
        [
            "field_u@0.1:interior",
            "field_u@0.1:wall",
            "field_u@0.1:corner",
            "field_v@0.1",
            "field_u",
        ],
        parts,
        None,
        ref,
    )
    assert got["field_u@0.1:interior"] == pytest.approx(0.001, rel=1e-12)
    assert got["field_u@0.1:wall"] == pytest.approx(0.02, rel=1e-12)
    assert got["field_u@0.1:corner"] == pytest.approx(0.3, rel=1e-12)
    n1, n2, n3 = inner.sum(), wall.sum(), corner.sum()
    masked = np.sqrt((n1 * 0.001**2 + n2 * 0.02**2) / (n1 + n2))
    assert got["field_v@0.1"] == pytest.approx(masked, rel=1e-12)
    full = np.sqrt((n1 * 0.001**2 + n2 * 0.02**2 + n3 * 0.09) / (n1 + n2 + n3))
    assert got["field_u"] == pytest.approx(full, rel=1e-12)


def test_shared_distances_of_another_point_set_are_ignored():
    # evaluate_metrics shares one Distances between its metrics; one of a different x
    # (a stale object in a caller's dict) must not decide the masks
    x, dx = lattice(30)
    ref = Analytic()
    ur, vr, _ = ref.evaluate(x)
    parts = {"x": x, "u": ur + 0.01 * x[:, 0], "v": vr, "h": 1.2 * dx}
    names = ["field_u@0.1", "field_u@0.1:wall", "field_u"]
    want = M.evaluate_metrics(names, parts, None, ref)
    stale = {**parts, "_distances": M.Distances(np.full_like(x, 0.5))}
    fn = M.METRICS["field_u"]
    assert fn(stale, None, ref, None, 0.1, "wall") == want["field_u@0.1:wall"]
    assert fn(stale, None, ref, None, 0.1, None) == want["field_u@0.1"]
    assert want["field_u@0.1:wall"] > 1e-4  # the 0.01 x perturbation is seen in the band


def test_pressure_gauge_and_taylor_factor():
    """p = f (p_ref + 7): field_p (divided by f, gauged) is 0 and field_p_raw is |f - 1| times
    the RMS of the gauged p_ref over the particles >= 0.1 from the corners."""
    x, dx = lattice(30)
    ref = Analytic()
    ur, vr, pr = ref.evaluate(x)
    f = 0.98
    parts = {"x": x, "u": ur, "v": vr, "p": f * (pr + 7.0), "h": dx}
    got = M.evaluate_metrics(["field_p", "field_p_raw@0.2"], parts, None, ref, taylor=f)
    assert got["field_p@0.1"] < 1e-12
    keep = np.hypot(x[:, None, 0] - [0, 1], x[:, None, 1] - 1.0).min(axis=1) >= 0.2
    q = pr[keep] - pr[keep].mean()
    assert got["field_p_raw@0.2"] == pytest.approx(0.02 * np.sqrt(np.mean(q**2)), rel=1e-10)


def test_pressure_factor_is_the_runs_taylor_factor():
    """norms.py's module docstring: lambda rho_s / gamma = 0.99256 at h = dx, eta = 0.1 h."""
    assert M.pressure_factor("cubic", 1.0, 0.1) == pytest.approx(0.99256, abs=1e-5)


def test_centreline_metrics():
    ref = Analytic()
    s = np.linspace(0, 1, 101)
    px = np.column_stack([np.full(101, 0.5), s])
    py = np.column_stack([s, np.full(101, 0.5)])
    ux, vx, _ = ref.evaluate(px)
    uy, vy, pyv = ref.evaluate(py)
    cl = {
        "x05": {"y": s, "u": ux + 0.01, "v": vx},
        "y05": {"x": s, "u": uy - 0.003, "v": vy + 0.02, "p": pyv},
    }
    got = M.evaluate_metrics(
        ["centreline_u", "centreline_v", "centreline_u_y05"], {"x": px, "u": ux, "v": vx}, cl, ref
    )
    assert got == pytest.approx(
        {"centreline_u": 0.01, "centreline_v": 0.02, "centreline_u_y05": 0.003}, rel=1e-12
    )


def test_non_finite_input_gives_nan_that_fails_every_check():
    x, dx = lattice(20)
    ref = Analytic()
    ur, vr, _pr = ref.evaluate(x)
    u = ur.copy()
    u[-1] = np.nan  # the particle next to (1, 1): inside the corner disc
    got = M.evaluate_metrics(
        ["field_u@0.1:interior", "field_v"], {"x": x, "u": u, "v": vr, "h": dx}, None, ref
    )
    assert np.isnan(got["field_u@0.1:interior"])
    assert not M.passes(got["field_u@0.1:interior"], 1e9)
    assert got["field_v"] == 0.0 and M.passes(got["field_v"], 0.0)


def test_names():
    assert M.parse_metric("field_u@0.1:interior") == ("field_u", 0.1, "interior")
    assert M.parse_metric("field_p") == ("field_p", 0.1, None)
    assert M.parse_metric("field_p_raw@0.2:wall") == ("field_p_raw", 0.2, "wall")
    for bad in (
        "field_w",
        "field_u@x",
        "field_u@0.7",
        "centreline_u:wall",
        "field_p:corner",
        "field_u:middle",
    ):
        with pytest.raises(InputError) as exc:
            M.parse_metric(bad)
        assert "\n" not in str(exc.value)
    with pytest.raises(InputError, match="centreline_u, centreline_v"):
        M.parse_metric("velocity")
    names = M.default_metrics(0.05)
    assert "field_u@0.05:corner" in names and "field_p@0.1:wall" in names
    assert len(set(names)) == len(names)
