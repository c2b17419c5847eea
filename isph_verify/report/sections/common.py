"""Helpers shared by the sections: missing-input notices and paper constants."""

from __future__ import annotations

from ..blocks import Check

PSI_MIN_STOKES = -0.10007  # primary-vortex stream function of the Stokes cavity
PSI_MIN_TOL = 1e-5


def missing_text(results, producer: str, **params) -> str:
    """Why a producer's result is not available (its code is missing, or it failed); of a
    producer with several jobs, the first one without a result."""
    matching = [e for e in results.entries if e.job.matches(producer, **params)]
    if not matching:
        return f"no `{producer}` job in this profile"
    e = next((e for e in matching if not e.ok), matching[0])
    if e.status == "missing":
        return f"Waiting on a producer: {e.message}."
    if e.status == "failed":
        return f"The `{producer}` producer failed: {e.message}"
    return ""


def waiting_check(checks, name, section, tolerance, results, producer, **params) -> None:
    e = results.entry(producer, **params)
    status = "error" if e is not None and e.status == "failed" else "waiting"
    checks.append(
        Check(name, section, "n/a", tolerance, status, missing_text(results, producer, **params))
    )


def sig_digits_agree(value: float, paper: float, digits: int) -> tuple[bool, float]:
    """Agreement to ``digits`` significant digits: |value - paper| <= half a unit of the
    last digit (relative to paper's magnitude)."""
    from math import floor, log10

    unit = 10.0 ** (floor(log10(abs(paper))) - digits + 1)
    # a NaN or non-number value compares False: never an agreement
    ok = (
        isinstance(value, (int, float))
        and not isinstance(value, bool)
        and bool(abs(value - paper) <= 0.5 * unit)
    )
    return ok, 0.5 * unit


def references(results) -> list[tuple[str, dict]]:
    """The FEM references available, finest first: the cached fine one, this run's."""
    out = []
    from ..profiles import FEM_FINE

    fine = results.get("shipped", path=FEM_FINE)
    if fine is not None:
        n = fine.get("scene", {}).get("n")
        out.append((f"FEM {n} x {n} (cached, reference/fem)", fine))
    ref = results.get("reference")
    if ref is not None:
        n = ref.get("scene", {}).get("n")
        out.append((f"FEM {n} x {n} (computed)", ref))
    return out


def best_reference(results) -> tuple[str | None, dict | None]:
    refs = references(results)
    return refs[0] if refs else (None, None)
