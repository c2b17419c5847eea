"""The plan's estimates that the study engine schedules by (``isph.plan``)."""

import pytest

from isph_verify.isph.plan import estimate
from isph_verify.isph.solve import solve
from isph_verify.report.profiles import profile_jobs
from isph_verify.scene import make_scene
from isph_verify.studies.cases import get_producer


@pytest.mark.parametrize(
    "keys",
    [
        {"n": 19},  # the auto rule's edges (auto_solver): LU up to 19 on the lattice ...
        {"n": 20},
        {"n": 20, "h_over_dx": 1.2},
        {"n": 20, "arrangement": "jittered", "jitter": 0.0},  # (a lattice set)
        {"n": 40, "arrangement": "jittered", "jitter": 0.2},  # ... and up to 40 off it
        {"scene": "channel", "n": 20},
        {"n": 30},
        {"n": 45},
        {"n": 45, "solver": "direct"},
        {"n": 45, "h_over_dx": 1.2},
        {"n": 45, "arrangement": "jittered", "jitter": 0.2},
        {"scene": "channel", "n": 45},
        {"scene": "channel", "n": 45, "h_over_dx": 1.2, "solver": "direct"},
        {"scene": "hydrostatic", "n": 45},
    ],
)
def test_plan_predicts_the_steady_path(keys):
    """The plan's ``solver_path`` is the family of the solver the steady solve takes."""
    scene = make_scene(**keys)
    taken = solve(scene).info["linear_solver"]
    assert estimate(scene)["solver_path"] == ("direct" if taken == "direct" else "krylov")


def test_direct_estimate_grows_faster_than_the_unknowns():
    """Sparse LU fill: doubling N (4x the unknowns) costs more than 4x in time and memory,
    and more per particle than the Krylov path's linear estimate."""
    a, b = (estimate(make_scene(n=n, solver="direct")) for n in (100, 200))
    assert b["solve_s"] / a["solve_s"] > 4.0
    k = estimate(make_scene(n=200))
    assert b["solve_s"] > k["solve_s"] and b["memory_gb"] > k["memory_gb"]


def test_every_report_producer_estimates_its_cost():
    """No producer of the full report falls back to the engine's 1 s default: the largest
    cases must be known to start first (issue 12, cost-aware scheduling)."""
    producers = {j.producer for j in profile_jobs("full")}
    assert sorted(p for p in producers if get_producer(p).estimate is None) == []
