"""Profiles: which jobs a report runs. ``quick`` (the default, < 2 min cold), ``full`` (the
paper's resolutions and beyond, < 15 min) and the hidden ``test`` (tiny, for the test suite).

Every profile has the same job *kinds*, so every section has something to show; only sizes
differ. Table 1 needs the paper's 100 x 100 reference for ratios, so quick keeps it (a
100 x 100 steady solve takes well under a second).
"""

from __future__ import annotations

from ..errors import InputError, quote
from .jobs import Job

PAPER_SIZES = [10, 17, 25, 35, 50, 70, 100]
METHODS = (1, 2, 3, 4)
H_VALUES = (1.0, 1.2)

_SETTINGS = {
    "test": dict(
        table_sizes=[10, 17, 25],
        table_ref=25,
        methods=(1, 2, 4),
        h_values=(1.0,),
        run_n=20,
        march_n=12,
        fem_n=16,
        stability=[(8, 1.0)],
        edge_n=10,
        beyond=None,
        mms=dict(operator_sizes=[10, 20], solver_sizes=[10, 20], methods=[1], fem_sizes=[4, 8]),
        norms=dict(sizes=[8, 16, 32], reg_sizes=[8, 16, 32], methods=[1, 2], fem_n=16),
        lightning_poles={"uniform": [8, 16], "regularised": [4, 8]},
        fem_gci=[8, 16, 32],
    ),
    "quick": dict(
        table_sizes=PAPER_SIZES,
        table_ref=100,
        methods=METHODS,
        h_values=H_VALUES,
        run_n=50,
        march_n=25,
        fem_n=50,
        stability=[(10, 1.0), (10, 1.2), (20, 1.0), (20, 1.2)],
        edge_n=20,
        beyond=None,
        mms=dict(
            operator_sizes=[10, 20, 40],
            solver_sizes=[10, 20, 40],
            methods=[1, 2, 3],
            fem_sizes=[4, 8, 16],
        ),
        norms=dict(sizes=[10, 20, 40], reg_sizes=[10, 20, 40, 80], methods=[1, 2], fem_n=64),
        lightning_poles={"uniform": [8, 16, 24, 32, 40], "regularised": [4, 8, 12, 16, 20]},
        fem_gci=[16, 32, 64],
    ),
    "full": dict(
        table_sizes=PAPER_SIZES,
        table_ref=100,
        methods=METHODS,
        h_values=H_VALUES,
        run_n=100,
        march_n=50,
        fem_n=128,
        stability=[(10, 1.0), (10, 1.2), (20, 1.0), (20, 1.2), (40, 1.0), (40, 1.2)],
        edge_n=20,
        beyond=dict(sizes=[25, 35, 50, 70, 100, 140, 200], ref=400),
        mms=dict(
            operator_sizes=[20, 40, 80, 160],
            solver_sizes=[10, 20, 40, 80],
            methods=[1, 2, 3],
            fem_sizes=[8, 16, 32],
        ),
        norms=dict(
            sizes=[10, 20, 40, 80], reg_sizes=[10, 20, 40, 80, 160], methods=[1, 2, 3], fem_n=128
        ),
        lightning_poles={
            "uniform": [4, 8, 12, 16, 20, 24, 28, 32, 40],
            "regularised": [4, 8, 12, 16, 20, 24],
        },
        fem_gci=[32, 64, 128],
    ),
}
PROFILES = ("quick", "full")  # shown in --help; "test" is accepted but hidden
FEM_FINE = "fem/stokes_n256.json"  # shipped result files (reference/), re-read every time
FIGURES_5_8 = "figures_5_8.json"
MARCH_SNAPSHOTS = [0.002, 0.005, 0.01, 0.02, 0.05]


def profile_jobs(name: str, sections=None) -> list[Job]:
    """The jobs of profile ``name``; with ``sections`` (registered ids) only the jobs those
    sections read (their ``READS`` producers) and ask for (their ``jobs``)."""
    if name not in _SETTINGS:
        raise InputError(f"--profile: unknown profile {quote(name)}; valid: {', '.join(PROFILES)}")
    s = _SETTINGS[name]
    jobs = [
        Job(
            "taylor",
            {"kernel": "cubic", "h_over_dx": 1.0, "table": True},
            "Taylor factors, all kernels",
        ),
        Job(
            "taylor",
            {"kernel": "cubic", "h_over_dx": 1.2, "table": False},
            "Taylor factor, h = 1.2 dx",
        ),
    ]
    for h in s["h_values"]:
        for m in s["methods"]:
            jobs.append(
                Job(
                    "converge",
                    {
                        "h_over_dx": h,
                        "wall_method": m,
                        "sizes": s["table_sizes"],
                        "reference_n": s["table_ref"],
                    },
                    f"Table 1, method {m}, h = {h:g} dx",
                )
            )
    if s["beyond"]:
        for h in s["h_values"]:
            jobs.append(
                Job(
                    "converge",
                    {
                        "h_over_dx": h,
                        "wall_method": 1,
                        "sizes": s["beyond"]["sizes"],
                        "reference_n": s["beyond"]["ref"],
                    },
                    f"self-convergence to {s['beyond']['ref']}, h = {h:g} dx",
                )
            )
    for h in s["h_values"]:
        for m in s["methods"]:
            jobs.append(
                Job(
                    "run",
                    {"n": s["run_n"], "h_over_dx": h, "wall_method": m, "mode": "steady"},
                    f"steady {s['run_n']}, method {m}, h = {h:g}",
                )
            )
    n = s["march_n"]
    jobs += [
        Job(
            "run",
            {"n": n, "h_over_dx": 1.0, "wall_method": 1, "mode": "steady"},
            f"steady {n} (march check)",
        ),
        Job(
            "run",
            {
                "n": n,
                "h_over_dx": 1.0,
                "wall_method": 1,
                "mode": "march",
                "steady_tol": 1e-7,
                "snapshots": MARCH_SNAPSHOTS,
            },
            f"march {n}",
        ),
        Job("reference", {"n": s["fem_n"], "grid": s["run_n"] + 2}, f"FEM reference {s['fem_n']}"),
        Job("shipped", {"path": FEM_FINE}, "cached fine FEM reference"),
        Job("shipped", {"path": FIGURES_5_8}, "Figures 5-8 data (verification layer)"),
        Job("mms", {"solution": "trig-cavity", **s["mms"]}, "MMS orders"),
        Job(
            "norms",
            {**s["norms"], "radii": [0.0, 0.05, 0.1, 0.2], "self_radius": 0.1, "lightning": True},
            "SPH against FEM and lightning: norms, masks, orders",
        ),
        *[
            Job("lightning", {"lid": lid, "convergence": poles}, f"lightning reference, {lid} lid")
            for lid, poles in s["lightning_poles"].items()
        ],
        Job("fem_convergence", {"sizes": s["fem_gci"]}, "FEM reference convergence (GCI)"),
        Job(
            "stability", {"cases": s["stability"], "steps": 300, "rtol": 0.005}, "time-step limits"
        ),
        Job("edges", {"n": s["edge_n"]}, "edges of the parameter range"),
    ]
    from .sections import check_sections, section_jobs, section_reads

    if sections is None:
        return jobs + section_jobs(name)
    sections = check_sections(sections)
    reads = section_reads(sections)
    return [j for j in jobs if j.producer in reads] + section_jobs(name, sections)


def settings(name: str) -> dict:
    profile_jobs(name)  # validates the name
    return dict(_SETTINGS[name])
