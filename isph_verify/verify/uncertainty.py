"""Numerical uncertainty from grid refinement, beside the three-grid Celik GCI (convergence.py).

1. ``least_squares_gci``: the least-squares procedure of Eca & Hoekstra (2014), "A procedure
   for the estimation of the numerical uncertainty of CFD calculations based on grid
   refinement studies", J. Comput. Phys. 262, 104-130 (their Section 2.4, 3 and Appendices
   A, B). For n_g >= 4 values phi_i on grids of typical size h_i:

   * four error estimators, each fitted by least squares without and with the weights
     w_i = (1/h_i) / sum_j (1/h_j) (their eqs 8-17):
     delta_RE = alpha h^p (phi0, alpha, p free), delta_1 = alpha h, delta_2 = alpha h^2,
     delta_12 = alpha_1 h + alpha_2 h^2;
   * standard deviation of a fit (Appendix B), nw_i = 1 (unweighted) or n_g w_i (weighted):
     sigma = sqrt(sum nw_i (phi_i - phi_fit_i)^2 / (n_g - n_parameters));
   * choice: the delta_RE fits with p <= 0 are discarded; if a remaining one has
     0.5 <= p <= 2 the error is delta_RE (the smaller sigma of those); if p > 2, the best
     of the four delta_1, delta_2 fits; if p < 0.5 or no fit has p > 0 ("anomalous"), the
     best of the six delta_1, delta_2, delta_12 fits (smallest sigma in every case);
   * data range parameter Delta_phi = (max phi - min phi) / (n_g - 1)        (eq 19);
   * safety factor F_s = 1.25 if 0.5 <= p < 2.1 and sigma < Delta_phi, else 3;
   * error estimate eps_phi(phi_i) = |phi_fit(h_i) - phi0| of the chosen fit, and
     U_phi(phi_i) = F_s eps + sigma + |phi_i - phi_fit_i|               if sigma < Delta_phi,
     U_phi(phi_i) = 3 (sigma / Delta_phi) (eps + sigma + |phi_i - phi_fit_i|) otherwise
     (eqs 20, 21). For monotone data without scatter this is the GCI with F_s = 1.25.

   The paper's examples are shown as figures only: it prints no table of phi_i values, so the
   tests check the procedure on its stated limits (exact data reduce it to the GCI, the
   branch rules) instead of on published numbers.

   The 3-parameter delta_RE fit is a one-dimensional minimisation: for fixed p the fit is
   linear in (phi0, alpha); the profile S(p) is scanned on p in [-8, 8] (step 0.01) and the
   best point refined by bounded Brent (``scipy.optimize.minimize_scalar``).

2. ``order_band``: for an error sequence e_i against an independent reference (e -> 0, so
   phi0 = 0 is known), the observed order with a 95 % band. The model is e = C h^p with
   multiplicative scatter: log e = log C + p log h + noise, fitted by ordinary least squares;
   the band is p +- t_{0.975, n-2} se(p), with se(p) the standard error of the slope (the
   classical regression interval, e.g. Montgomery & Runger, Applied Statistics and
   Probability for Engineers, ch. 11). Chosen over a bootstrap over levels because with the
   3 to 6 levels of a convergence study a bootstrap has too few distinct resamples (many
   with a single h, where no slope exists), while the t interval is exact under its model
   and honestly wide for few levels (t = 12.7 for three levels).

   ``asymptotic`` (the data are in the asymptotic range) is True when all of: at least 3
   levels; p > 0; the band half-width <= ``ASYMPTOTIC_HALF_WIDTH`` = 0.25 (the order is then
   known well enough to tell p from p +- 0.5, e.g. first from second order); and, with 4 or
   more levels, no significant drift of the order. The local order is d log e / d log h; the
   pairwise orders are its secant estimates, and they drift with h exactly when a quadratic
   term c (log h)^2 is present. So the drift test fits log e = a + p log h + c (log h)^2 and
   calls the drift significant when |c| > t_{0.975, n-3} se(c) (and |c| > 1e-9, the rounding
   floor of exact data). Testing each pairwise order against the band instead would fail
   noisy but asymptotic data: a pairwise order between levels a factor 1.25 apart amplifies
   the scatter ~4x more than the fit over all levels. Exact power-law data give a band of
   width ~0 and True; data still approaching their asymptote (e = h + 30 h^2, say) drift
   and give False; with 3 levels the t factor 12.7 makes the band wide unless the data are
   a near-exact power law.
"""

from __future__ import annotations

import numpy as np
from scipy import stats
from scipy.optimize import minimize_scalar

from ..errors import InputError
from .convergence import pairwise_orders

P_SCAN = (-8.0, 8.0, 0.01)
ASYMPTOTIC_HALF_WIDTH = 0.25
REFERENCE = (
    "Eca & Hoekstra 2014, J. Comput. Phys. 262, 104-130 (least-squares "
    "uncertainty procedure, Appendix A)"
)


def _as_levels(h, phi, what: str, low: int) -> tuple[np.ndarray, np.ndarray]:
    h, phi = np.asarray(h, dtype=np.float64), np.asarray(phi, dtype=np.float64)
    if h.ndim != 1 or h.shape != phi.shape:
        raise InputError(f"{what}: h and values must be 1-D arrays of equal length")
    if len(h) < low:
        raise InputError(f"{what}: needs at least {low} levels, got {len(h)}")
    if not (np.all(np.isfinite(h)) and np.all(h > 0)):
        raise InputError(f"{what}: h must be finite and > 0")
    if len(np.unique(h)) != len(h):
        raise InputError(f"{what}: two levels have the same h")
    return h, phi


def _linear_fit(basis: np.ndarray, phi: np.ndarray, nw: np.ndarray):
    """Weighted linear least squares: coefficients and fitted values."""
    sw = np.sqrt(nw)
    coef = np.linalg.lstsq(basis * sw[:, None], phi * sw, rcond=None)[0]
    return coef, basis @ coef


def _sigma(phi, fit, nw, n_par) -> float:
    return float(np.sqrt(np.sum(nw * (phi - fit) ** 2) / (len(phi) - n_par)))


def _s2_scan(h, phi, nw, grid) -> np.ndarray:
    """The weighted residual sum of squares of phi ~ phi0 + alpha h^p at every p of ``grid``
    at once (the two-parameter least squares in closed form: weighted means and the
    covariance of h^p with phi), instead of one ``lstsq`` per p (1600 of them per fit).
    Only its argmin is used, to bracket the minimum that ``s2`` itself then refines."""
    wsum = nw.sum()
    x = h[None, :] ** grid[:, None]  # (p, level)
    x = x - (x @ nw / wsum)[:, None]
    dphi = phi - (nw @ phi) / wsum
    sxx = (x * x) @ nw
    sxy = x @ (nw * dphi)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = float(nw @ (dphi * dphi)) - sxy * sxy / sxx
    return np.where(np.isfinite(out), out, np.inf)


def _fit_re(h, phi, nw) -> dict:
    """delta_RE = alpha h^p by least squares (phi0, alpha, p free; module docstring)."""

    def s2(p):
        b = np.column_stack([np.ones_like(h), h**p])
        return float(np.sum(nw * (phi - _linear_fit(b, phi, nw)[1]) ** 2))

    lo, hi, step = P_SCAN
    grid = np.arange(lo, hi + step / 2, step)
    grid = grid[np.abs(grid) > step / 2]  # p = 0 makes h^p collinear with the constant
    # the scan in closed form, then the near-minimal p (within its rounding, 1e-9 of the
    # total sum of squares) judged by s2 itself: the same bracket as one lstsq per p
    scan = _s2_scan(h, phi, nw, grid)
    total = float(np.sum(nw * (phi - (nw @ phi) / nw.sum()) ** 2))
    near = np.flatnonzero(scan <= scan.min() + 1e-9 * total + 1e-300)
    near = np.sort(near[np.argsort(scan[near], kind="stable")[:64]])
    k = int(near[np.argmin([s2(grid[i]) for i in near])])
    a, b = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
    if a < 0 < b:
        a, b = (a, -step / 2) if grid[k] < 0 else (step / 2, b)
    res = minimize_scalar(s2, bounds=(a, b), method="bounded", options={"xatol": 1e-10})
    s2_k = s2(grid[k])
    p = float(res.x) if res.fun <= s2_k else float(grid[k])
    (phi0, alpha), fit = _linear_fit(np.column_stack([np.ones_like(h), h**p]), phi, nw)
    return {
        "estimator": "RE",
        "phi0": float(phi0),
        "alpha": [float(alpha)],
        "p": p,
        "fit": fit,
        "sigma": _sigma(phi, fit, nw, 3),
    }


_FIXED = {"1": (1,), "2": (2,), "12": (1, 2)}


def _fit_fixed(kind: str, h, phi, nw) -> dict:
    powers = _FIXED[kind]
    basis = np.column_stack([np.ones_like(h)] + [h**q for q in powers])
    coef, fit = _linear_fit(basis, phi, nw)
    return {
        "estimator": kind,
        "phi0": float(coef[0]),
        "alpha": [float(c) for c in coef[1:]],
        "p": None,
        "fit": fit,
        "sigma": _sigma(phi, fit, nw, 1 + len(powers)),
    }


def least_squares_gci(h, phi) -> dict:
    """The least-squares numerical uncertainty of Eca & Hoekstra (2014), module docstring.

    Parameters
    ----------
    h : typical grid sizes (any order), at least 4 distinct values > 0.
    phi : the quantity on each grid (finite).

    Returns
    -------
    dict
        ``h``, ``phi`` (sorted fine to coarse), ``fits`` (every fit tried: estimator,
        weighted, phi0, alpha, p, sigma), ``selected`` (the chosen fit), ``behaviour``
        ("monotone" or "anomalous"), ``p`` (observed order of the best delta_RE fit with p > 0,
        None if anomalous), ``phi0``, ``delta_phi``, ``safety_factor``, ``error`` (eps_phi per
        grid), ``uncertainty`` (U_phi per grid), ``u_fine`` (U of the finest grid),
        ``phi_fit`` per grid, ``reference``.
    """
    h, phi = _as_levels(h, phi, "least_squares_gci", 4)
    if not np.all(np.isfinite(phi)):
        raise InputError("least_squares_gci: a value is not finite")
    order = np.argsort(h)
    h, phi = h[order], phi[order]
    ng = len(h)
    w = (1.0 / h) / np.sum(1.0 / h)  # eq 16
    weights = {False: np.ones(ng), True: ng * w}
    re = [{**_fit_re(h, phi, nw), "weighted": wt} for wt, nw in weights.items()]
    fits = list(re)
    positive = [f for f in re if f["p"] > 0]
    best_re = min(positive, key=lambda f: f["sigma"]) if positive else None
    in_range = [f for f in positive if 0.5 <= f["p"] <= 2.0]
    if in_range:
        cands = in_range
    else:
        kinds = ("1", "2") if best_re is not None and best_re["p"] > 2.0 else ("1", "2", "12")
        cands = [
            {**_fit_fixed(k, h, phi, nw), "weighted": wt}
            for k in kinds
            for wt, nw in weights.items()
        ]
        fits += cands
    sel = min(cands, key=lambda f: f["sigma"])
    p = None if best_re is None else best_re["p"]
    dphi = float((phi.max() - phi.min()) / (ng - 1))
    sigma = sel["sigma"]
    good = sigma < dphi
    fs = 1.25 if (p is not None and 0.5 <= p < 2.1 and good) else 3.0
    eps = np.abs(sel["fit"] - sel["phi0"])
    scatter = np.abs(phi - sel["fit"])
    if dphi == 0.0:  # no grid dependence at all: nothing to extrapolate
        u = np.zeros(ng)
    elif good:
        u = fs * eps + sigma + scatter  # eq 20
    else:
        u = 3.0 * sigma / dphi * (eps + sigma + scatter)  # eq 21

    def public(f):
        return {k: v for k, v in f.items() if k != "fit"}

    return {
        "h": h.tolist(),
        "phi": phi.tolist(),
        "fits": [public(f) for f in fits],
        "selected": public(sel),
        "behaviour": "monotone" if best_re else "anomalous",
        "p": p,
        "phi0": sel["phi0"],
        "delta_phi": dphi,
        "sigma": sigma,
        "safety_factor": fs,
        "error": eps.tolist(),
        "uncertainty": u.tolist(),
        "u_fine": float(u[0]),
        "phi_fit": sel["fit"].tolist(),
        "reference": REFERENCE,
    }


def order_band(h, err, confidence: float = 0.95) -> dict:
    """Observed order of an error sequence (e -> 0) with its confidence band and the
    asymptotic-range verdict (module docstring).

    Parameters
    ----------
    h : grid sizes (e.g. particle spacings), at least 2 distinct values > 0.
    err : errors against the reference on each grid.
    confidence : two-sided confidence of the band (default 0.95).

    Returns
    -------
    dict
        ``order``, ``band`` [lo, hi], ``stderr``, ``constant`` (C in e = C h^p),
        ``pairwise`` orders (fine to coarse pairs, h ascending), ``levels``, ``residual``
        (max |log e - fit|), ``asymptotic`` (bool) and ``reason`` (why not, or None).
        Any non-finite or non-positive error gives order NaN, band [NaN, NaN] and
        asymptotic False with the reason: never a silent fit on the rest.
    """
    h, e = _as_levels(h, err, "order_band", 2)
    order = np.argsort(h)
    h, e = h[order], e[order]
    n = len(h)
    nan = float("nan")
    out = {"levels": n, "h": h.tolist(), "errors": e.tolist(), "confidence": confidence}
    if not (np.all(np.isfinite(e)) and np.all(e > 0)):
        return {
            **out,
            "order": nan,
            "band": [nan, nan],
            "stderr": nan,
            "constant": nan,
            "pairwise": [],
            "residual": nan,
            "asymptotic": False,
            "reason": "an error is not finite or not > 0",
        }
    lh, le = np.log(h), np.log(e)
    fit = stats.linregress(lh, le)
    p = float(fit.slope)
    pair = pairwise_orders(h, e)
    resid = float(np.max(np.abs(le - (fit.intercept + p * lh))))
    if n > 2:
        half = float(stats.t.ppf(0.5 + confidence / 2, n - 2) * fit.stderr)
        se = float(fit.stderr)
    else:
        half, se = nan, nan
    band = [p - half, p + half]
    drift = _drift(lh, le, confidence) if n >= 4 else None
    reason = None
    if n < 3:
        reason = "two levels: no residual, no band"
    elif p <= 0:
        reason = "the error does not decrease"
    elif not half <= ASYMPTOTIC_HALF_WIDTH:
        reason = f"band half-width {half:.3g} > {ASYMPTOTIC_HALF_WIDTH}"
    elif drift is not None and drift["significant"]:
        reason = "the pairwise orders drift (significant (log h)^2 term)"
    return {
        **out,
        "order": p,
        "band": band,
        "stderr": se,
        "constant": float(np.exp(fit.intercept)),
        "pairwise": pair,
        "residual": resid,
        "drift": drift,
        "asymptotic": reason is None,
        "reason": reason,
    }


def _drift(lh, le, confidence) -> dict:
    """The (log h)^2 coefficient c of log e, its standard error and significance."""
    n = len(lh)
    basis = np.column_stack([np.ones(n), lh, lh**2])
    coef = np.linalg.lstsq(basis, le, rcond=None)[0]
    r = le - basis @ coef
    s2 = float(r @ r) / (n - 3)
    cov = s2 * np.linalg.inv(basis.T @ basis)
    c, se = float(coef[2]), float(np.sqrt(cov[2, 2]))
    t = float(stats.t.ppf(0.5 + confidence / 2, n - 3))
    return {"c": c, "stderr": se, "significant": bool(abs(c) > t * se and abs(c) > 1e-9)}


def orders_with_uncertainty(dx, errors) -> dict:
    """Orders with bands for a convergence study, for ``converge`` and ``compare``.

    Parameters
    ----------
    dx : spacings of the levels.
    errors : one error sequence (same length as dx), or a dict metric -> sequence.

    Returns
    -------
    dict
        ``order_band`` per metric (or for the one sequence), each with ``lsq_gci``: the
        Eca & Hoekstra uncertainty of the error values themselves (``least_squares_gci``,
        None with fewer than 4 levels or a non-finite error).
    """
    if not isinstance(errors, dict):
        return _one(dx, errors)
    return {name: _one(dx, e) for name, e in errors.items()}


def _one(dx, e) -> dict:
    rec = order_band(dx, e)
    ok = rec["levels"] >= 4 and np.all(np.isfinite(rec["errors"]))
    rec["lsq_gci"] = least_squares_gci(dx, e) if ok else None
    return rec
