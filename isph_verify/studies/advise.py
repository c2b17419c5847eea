"""The advisor: "what should I run?" for a target error, from the trade study's fitted laws.

For every family with a law for the metric (``trade.fit_laws``: e = C dx^p, t = t0 + a N^b,
m = m0 + c N^b), the smallest N whose law error meets the target is
N = ceil((C / E)^(1 / p) - 1), or more when the largest measured run that missed the target
says so (the law's order from that run: ``_anchored_n``). If a measured run of that family
at N' <= N already met the target, the advice is that run (``basis`` = "measured": its own
error, time and memory); otherwise the law's prediction at N (``basis`` = "predicted", with
the N range and the error
band from the order's standard error, one sigma). A family is feasible when N <= ``N_MAX`` =
4000, its predicted peak memory (the memory law, and never less than the plan's operator
estimate on top of the fitted baseline, since the law is fitted where the interpreter
dominates) fits ``--max-memory-gb`` and this machine
(``resources.available_memory_gb``) and its time fits ``--budget-s``. The advice is the
feasible one with the smallest expected time; the runner-up is the cheapest of another
family. When no family meets the target within the budget, the advice is the most accurate
configuration within it (``reachable`` false), with a plain statement of why.
"""

from __future__ import annotations

import math

from ..errors import InputError
from . import trade

BASIS = ("measured", "predicted")


def _config(law: dict, n: int) -> dict:
    from ..scene import make_scene

    keys = {**law["keys"], "n": int(n), "mode": "steady"}
    return {k: v for k, v in make_scene(**keys).keys().items() if v is not None}


def _option(law: dict, target: float | None, n_fixed: int | None = None) -> dict:
    """The cheapest N of one family meeting ``target`` (or at ``n_fixed``): its advice."""
    if n_fixed is None:
        n_real = trade.n_for_error(law, target)
        n = math.inf if not math.isfinite(n_real) else max(3, math.ceil(n_real))
        n = max(n, _anchored_n(law, target))
    else:
        n = n_fixed
    meas = [m for m in _finite_measured(law) if target is not None and m["error"] <= target]
    best = min(meas, key=lambda m: m["n"]) if meas else None
    if best is not None and (not math.isfinite(n) or best["n"] <= n):
        return {
            "family": law["family"],
            "n": best["n"],
            "basis": "measured",
            "expected": {
                "error": best["error"],
                "time_s": best["time_s"],
                "peak_rss_gb": best["peak_rss_gb"],
            },
            "uncertainty": None,
        }
    if not math.isfinite(n) or n > trade.N_MAX:  # beyond what a scene accepts
        return {
            "family": law["family"],
            "n": n,
            "basis": "predicted",
            "expected": {"error": math.nan, "time_s": math.inf, "peak_rss_gb": math.inf},
            "uncertainty": None,
        }
    at = {m["n"]: m for m in law["measured"]}
    pred = trade.predict(law, n)
    anchored = _anchored_error(law, n)
    if math.isfinite(anchored) and anchored > pred["error"]:  # the measurement is worse
        pred["error"] = anchored
    # the memory law is fitted where the interpreter dominates (flat); beyond the measured
    # range never predict less than the plan's operator memory on top of that baseline
    pred["peak_rss_gb"] = max(pred["peak_rss_gb"], _plan_memory(law, n))
    if n in at:  # run at exactly this N, but it missed the target: still the measurement
        m = at[n]
        return {
            "family": law["family"],
            "n": n,
            "basis": "measured",
            "expected": {
                "error": m["error"],
                "time_s": m["time_s"],
                "peak_rss_gb": m["peak_rss_gb"],
            },
            "uncertainty": None,
        }
    se = law["error_order_stderr"]
    unc = {"order": law["error_order"], "order_stderr": se}
    if target is not None and math.isfinite(se) and se > 0:
        lo = {**law, "error_order": law["error_order"] + se}
        hi = {**law, "error_order": max(law["error_order"] - se, 1e-3)}
        unc["n_range"] = [trade.n_for_error(lo, target), trade.n_for_error(hi, target)]
    if math.isfinite(se):
        dx = 1.0 / (n + 1.0)
        unc["error_range"] = [pred["error"] * dx**se, pred["error"] * dx**-se]
    unc["time_fit_residual"] = law.get("time_fit_residual")
    return {
        "family": law["family"],
        "n": n,
        "basis": "predicted",
        "expected": pred,
        "uncertainty": unc,
    }


def _finite_measured(law: dict) -> list[dict]:
    """The law's measured runs with a finite error (a null error is "not measurable")."""
    return [m for m in law["measured"] if m["error"] is not None and math.isfinite(m["error"])]


def _largest_missed(law: dict, target: float | None):
    """The measured point of largest N whose error missed ``target`` (None if none)."""
    missed = [m for m in _finite_measured(law) if target is not None and m["error"] > target]
    return max(missed, key=lambda m: m["n"]) if missed else None


def _anchored_n(law: dict, target: float | None) -> float:
    """The N at which the law's order, started from the largest measured run that missed the
    target, meets it: N = (N_m + 1) (e_m / E)^(1/p) - 1. Where the fitted constant puts the
    law below a measurement (the largest N are usually the law's worst fit), this is the
    larger, honest N; 0 without such a run."""
    m = _largest_missed(law, target)
    p = law.get("error_order")
    if m is None or p is None or not math.isfinite(p) or p <= 0:
        return 0
    return math.ceil((m["n"] + 1.0) * (m["error"] / target) ** (1.0 / p) - 1.0)


def _anchored_error(law: dict, n: int) -> float:
    """The error at ``n`` by the law's order from the largest measured run below ``n``."""
    p = law.get("error_order")
    below = [m for m in _finite_measured(law) if m["n"] < n]
    if not below or p is None or not math.isfinite(p):
        return math.nan
    m = max(below, key=lambda m: m["n"])
    return m["error"] * ((m["n"] + 1.0) / (n + 1.0)) ** p


def _plan_memory(law: dict, n: int) -> float:
    from ..isph.plan import estimate
    from ..scene import make_scene

    base = law.get("memory_offset")
    base = base if isinstance(base, float) and math.isfinite(base) else 0.0
    return base + estimate(make_scene(**_config(law, n)))["memory_gb"]


def _largest_n(law: dict, budget_s: float, mem_gb: float) -> int | None:
    """The largest N <= N_MAX whose predicted time and memory fit (bisection on the laws)."""

    def fits(n):
        p = trade.predict(law, n)
        mem = max(p["peak_rss_gb"], _plan_memory(law, n))
        return p["time_s"] <= budget_s and mem <= mem_gb

    if not fits(3):
        return None
    lo, hi = 3, trade.N_MAX
    if fits(hi):
        return hi
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (mid, hi) if fits(mid) else (lo, mid)
    return lo


def advise(
    record: dict,
    target: float,
    metric: str = "centreline_u",
    mask: float = 0.0,
    budget_s: float | None = None,
    max_memory_gb: float | None = None,
    scene: str = "cavity",
    lid_profile: str = "uniform",
    available_gb: float | None = None,
) -> dict:
    """The advice for ``target`` (module docstring).

    Parameters
    ----------
    record : a trade record (``trade.run_trade`` / ``isph-verify trade``).
    target : the error wanted (> 0).
    metric : a metric base or full name (``verify.metrics``); ``mask`` adds ``@R``.
    budget_s : wall-time budget of the solve, s (None: none).
    max_memory_gb : memory limit, GB (None: this machine's available memory).
    scene : the scene the advice is for (its families only: "cavity", "channel", ...).
    lid_profile : the cavity's lid ("uniform" or "regularised"; ignored by other scenes).
    available_gb : the machine's memory, GB (None: what this process may allocate now,
        ``resources.available_memory_gb``; the report passes the physical memory, which does
        not change from run to run, so the same trade record gives the same advice).

    Returns
    -------
    dict
        ``target``, ``metric``, ``config`` (scene keys for ``run``), ``expected`` {error,
        time_s, peak_rss_gb}, ``basis``, ``reachable``, ``statement``, ``uncertainty``,
        ``family``, ``alternatives`` (runner-up of another family first).
    """
    from ..resources import available_memory_gb
    from ..verify.metrics import canonical_name, parse_metric

    if not (isinstance(target, (int, float)) and math.isfinite(target) and target > 0):
        raise InputError("--target-error: must be a number > 0")
    base, r, region = parse_metric(metric)
    if mask and r == 0.0:
        r = float(mask)
    base, r, region = parse_metric(canonical_name(base, r, region))
    name = canonical_name(base, r, region)
    scenes = sorted({law["keys"].get("scene", "cavity") for law in record.get("laws", [])})
    if scene not in scenes:
        raise InputError(
            f"--scene: no family of {str(scene)[:80]!r} in the trade record; valid: "
            + ", ".join(scenes)
        )
    laws = [
        law
        for law in record.get("laws", [])
        if law["metric"] == name
        and law["keys"].get("scene", "cavity") == scene
        and (scene != "cavity" or law["keys"].get("lid_profile", "uniform") == lid_profile)
    ]
    if not laws:
        have = sorted({law["metric"] for law in record.get("laws", [])})
        raise InputError(
            f"--metric: no law for {name!r} in the trade record; valid: {', '.join(have)[:200]}"
        )
    avail = available_memory_gb() if available_gb is None else float(available_gb)
    mem = (
        min(max_memory_gb, avail)
        if max_memory_gb is not None and avail is not None
        else (max_memory_gb if max_memory_gb is not None else (avail if avail else math.inf))
    )
    budget = math.inf if budget_s is None else float(budget_s)
    opts = [_option(law, target) for law in laws]

    def feasible(o):
        e = o["expected"]
        return (
            o["n"] <= trade.N_MAX
            and e["time_s"] <= budget
            and e["peak_rss_gb"] <= mem
            and math.isfinite(e["time_s"])
        )

    ok = sorted(
        (o for o in opts if feasible(o)), key=lambda o: (o["expected"]["time_s"], o["family"])
    )
    if ok:
        best, reachable = ok[0], True
        statement = (
            f"{best['family']} at N = {best['n']} meets {target:g} in {name} "
            f"({best['basis']}: error {best['expected']['error']:.3g}, "
            f"{best['expected']['time_s']:.3g} s, "
            f"{best['expected']['peak_rss_gb']:.3g} GB)"
        )
        rest = ok[1:]
    else:
        # the most accurate within the budget and memory, at the largest N that fits
        within = []
        for law in laws:
            n = _largest_n(law, budget, mem)
            if n is not None:
                within.append(_option(law, None, n_fixed=n))
        within.sort(key=lambda o: (_nan_inf(o["expected"]["error"]), o["family"]))
        need = min(opts, key=lambda o: (o["n"], o["family"]))
        why = (
            f"the smallest N any family needs is {need['n']:g} ({need['family']})"
            if math.isfinite(need["n"])
            else "no family's error decreases"
        )
        limits = [f"N <= {trade.N_MAX}"]
        if budget_s is not None:
            limits.append(f"{budget_s:g} s")
        limits.append(f"{mem:.3g} GB")
        if not within:
            raise InputError(
                f"--budget-s/--max-memory-gb: no configuration fits ({', '.join(limits[1:])})"
            )
        best, reachable, rest = within[0], False, within[1:]
        statement = (
            f"target {target:g} in {name} is out of reach within "
            f"{', '.join(limits)}: {why}; the most accurate within them is "
            f"{best['family']} at N = {best['n']} (error {best['expected']['error']:.3g})"
        )
    law = next(law for law in laws if law["family"] == best["family"])
    others = [o for o in rest if o["family"] != best["family"]]
    alternatives = [
        {
            "family": o["family"],
            "config": _config(_law(laws, o), o["n"]),
            "expected": o["expected"],
            "basis": o["basis"],
        }
        for o in others[:3]
    ]
    return {
        "target": float(target),
        "metric": name,
        "config": _config(law, best["n"]),
        "expected": best["expected"],
        "basis": best["basis"],
        "reachable": reachable,
        "statement": statement,
        "family": best["family"],
        "uncertainty": best["uncertainty"],
        "law": {
            k: law[k]
            for k in (
                "error_order",
                "error_order_stderr",
                "error_constant",
                "n_range",
                "time_exponent",
                "time_constant",
                "time_offset",
                "memory_exponent",
                "memory_constant",
                "memory_offset",
                "fit_residual",
            )
        },
        "memory_limit_gb": mem,
        "budget_s": budget_s,
        "alternatives": alternatives,
    }


def _law(laws, o):
    return next(law for law in laws if law["family"] == o["family"])


def _nan_inf(x):
    return math.inf if not math.isfinite(x) else x


def to_toml(config: dict) -> str:
    """A scene's keys as a TOML scene file (``isph-verify run FILE``): flat values only."""
    lines = ["[scene]"]
    for k, v in config.items():
        if isinstance(v, bool):
            text = "true" if v else "false"
        elif isinstance(v, (int, float)):
            text = repr(v)
        elif isinstance(v, str):
            text = '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
        elif isinstance(v, (list, tuple)):
            text = "[" + ", ".join(repr(float(x)) for x in v) + "]"
        else:
            raise InputError(f"config: {k} has a value TOML cannot hold ({type(v).__name__})")
        lines.append(f"{k} = {text}")
    return "\n".join(lines) + "\n"
