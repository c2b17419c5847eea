"""Error metrics of an SPH cavity solution against a reference, defined once and named as users
pass them to ``--metric`` (issue 13; used by ``compare``, later by ``trade`` and ``advise``).

Names
-----
``BASE[@R][:REGION]``, e.g. ``centreline_u``, ``field_u@0.1``, ``field_u@0.1:interior``.

``centreline_u``
    RMS of u - u_ref over the points of ``centreline["x05"]`` (x = 0.5; the solution's own
    sampling, normally the 101 points y = 0, 0.01, ..., 1, walls included).
``centreline_v``
    The same for v on ``centreline["y05"]`` (y = 0.5).
``centreline_u_y05``
    u on ``centreline["y05"]`` (the paper's Table 1 takes u and v on y = 0.5).
``field_u``, ``field_v``
    RMS of u - u_ref (v - v_ref) over the fluid particles, the reference evaluated at the
    particles; corner discs of radius R about the lid corners (0, 1), (1, 1) removed
    (``@R``, default R = 0: nothing removed).
``field_p``
    RMS of p_SPH / f - p_ref with f = lambda rho_s / gamma the Taylor pressure factor
    (``pressure_factor``), i.e. the SPH pressure times lambda_G / lambda_V where
    lambda_V = lambda is the Laplacian (viscous) factor and lambda_G = gamma / rho_s the factor
    of the pressure-gradient term (1 / rho) grad P, gamma the gradient factor, rho_s the
    particle density in units of the nominal density (summation density: the lattice value
    ``TaylorFactors.density_ratio``). The scheme's momentum balance lambda_V lap u =
    lambda_G grad P makes P converge to (lambda_V / lambda_G) p (norms.py), so this removes
    the Taylor floor. Both pressures are gauged to zero mean over the kept particles.
``field_p_raw``
    The same without the factor.

The pressure metrics always remove corner discs of radius at least ``P_MIN_RADIUS`` = 0.1:
near the moving-lid corners p ~ 1 / r is not square-integrable, so an unmasked pressure RMS
grows without bound under refinement. ``field_p@0.05`` therefore means R = 0.1; the canonical
name (``canonical_name``) always states the radius actually used.

Regions (field metrics) partition the fluid particles; every particle is in exactly one:

``corner``
    within R_c of (0, 1) or (1, 1), R_c = R, or ``DEFAULT_CORNER_RADIUS`` = 0.1 when R = 0
    (0.1 is the pressure mask and the middle of the mask radii 0.05 .. 0.2 studied by
    ``norms.mask_order_study``; the corner error is localised within it);
``wall``
    not corner, and closer than 2h to a wall (the band where the kernel support is cut by the
    wall and the wall closures act);
``interior``
    the rest.

Points exactly at a radius or at 2h (to 1e-9 relative: lattices put points there) count as
outside the disc or band. Without a region, ``field_*@R`` is interior + wall (+ corner when
R = 0). The pressure metrics take no ``corner`` region (it is the masked set).

Non-finite input
----------------
If any input a metric reads (positions, values, the reference's values) is NaN or infinite,
the metric is NaN (``null`` in JSON): never 0 and never silently dropped. An empty region is
NaN too. NaN compares false, so every check ``value <= target`` fails (``passes``).
"""

from __future__ import annotations

import re
from functools import cached_property

import numpy as np

from ..errors import InputError
from ..registry import Registry

from .norms import CORNERS  # noqa: E402 - the lid corners, defined once

DEFAULT_CORNER_RADIUS = 0.1
P_MIN_RADIUS = 0.1
REGIONS = ("interior", "wall", "corner")
WALL_BAND_OVER_H = 2.0
EDGE = 1.0 - 1e-9  # lattice points exactly at a radius or at 2h (to rounding) count as outside


# --------------------------------------------------------------------------------------------
# geometry


def corner_distance(x: np.ndarray) -> np.ndarray:
    """Distance of each point (n, 2) to the nearer lid corner."""
    d = np.hypot(x[:, None, 0] - CORNERS[None, :, 0], x[:, None, 1] - CORNERS[None, :, 1])
    return d.min(axis=1)


def wall_distance(x: np.ndarray) -> np.ndarray:
    """Distance of each point (n, 2) to the nearest wall of the unit square."""
    return np.minimum(x, 1.0 - x).min(axis=1)


class Distances:
    """``corner_distance`` and ``wall_distance`` of one point set, each computed on first use
    (``evaluate_metrics`` shares one between its metrics: at N = 1000 the 30 metrics of the
    trade study computed the corner distance of 10^6 particles 38 times, 2.2 s)."""

    def __init__(self, x: np.ndarray):
        self.x = x

    @cached_property
    def corner(self) -> np.ndarray:
        return corner_distance(self.x)

    @cached_property
    def wall(self) -> np.ndarray:
        return wall_distance(self.x)


def _distances(x: np.ndarray, dist: Distances | None) -> Distances:
    return dist if dist is not None and dist.x is x else Distances(x)


def regions(
    x: np.ndarray, h: float, radius: float = 0.0, dist: Distances | None = None
) -> dict[str, np.ndarray]:
    """Boolean masks of the three regions (module docstring); they partition the points.

    Parameters
    ----------
    x : (n, 2) positions in the unit cavity.
    h : smoothing length (the wall band is 2 h wide).
    radius : corner mask radius R; R = 0 uses ``DEFAULT_CORNER_RADIUS`` for the corner region.
    dist : the distances of ``x`` if already at hand (``Distances``; any other set's are
        ignored).

    Returns
    -------
    dict
        ``{"interior", "wall", "corner"}`` -> (n,) bool.
    """
    dist = _distances(x, dist)
    rc = radius if radius > 0 else DEFAULT_CORNER_RADIUS
    corner = dist.corner < rc * EDGE
    wall = ~corner & (dist.wall < WALL_BAND_OVER_H * h * EDGE)
    return {"interior": ~corner & ~wall, "wall": wall, "corner": corner}


def kept(
    x: np.ndarray, h: float, radius: float, region: str | None, dist: Distances | None = None
) -> np.ndarray:
    """The particles a field metric averages over (module docstring)."""
    dist = _distances(x, dist)
    if region is None:
        return dist.corner >= radius * EDGE if radius > 0 else np.ones(len(x), bool)
    return regions(x, h, radius, dist)[region]


# --------------------------------------------------------------------------------------------
# names


_NAME = re.compile(r"^(?P<base>[a-z0-9_]+)(@(?P<r>[^:]+))?(:(?P<region>[a-z]+))?$")


def _rms(e: np.ndarray) -> float:
    if e.size == 0 or not np.all(np.isfinite(e)):
        return float("nan")
    return float(np.sqrt(np.mean(e * e)))


def _centreline(line: str, comp: str):
    def metric(particles, centreline, reference, pressure_factor, radius=0.0, region=None):
        rec = centreline[line]
        s = np.asarray(rec["y" if line == "x05" else "x"], dtype=np.float64)
        half = np.full_like(s, 0.5)
        pts = np.column_stack([half, s] if line == "x05" else [s, half])
        vals = np.asarray(rec[comp], dtype=np.float64)
        if not (np.all(np.isfinite(s)) and np.all(np.isfinite(vals))):
            return float("nan")  # a NaN outside the mask must not vanish with the mask
        keep = corner_distance(pts) >= radius * EDGE if radius > 0 else np.ones(len(s), bool)
        ref = dict(zip("uvp", reference.evaluate(pts[keep])))
        return _rms(vals[keep] - np.asarray(ref[comp], float))

    metric.__doc__ = f"RMS of {comp} - {comp}_ref on centreline {line} (module docstring)."
    return metric


def _field(comp: str, corrected: bool = False):
    def metric(particles, centreline, reference, pressure_factor, radius=0.0, region=None):
        x = np.asarray(particles["x"], dtype=np.float64)
        if x.ndim != 2 or x.shape[1] != 2 or not np.all(np.isfinite(x)):
            return float("nan")
        if comp == "p" and "p" not in particles:
            raise InputError("field_p: the particle data have no pressure")
        h = float(particles.get("h", 0.0))
        if region == "wall" and not h > 0:
            raise InputError("particles: region 'wall' needs the smoothing length h > 0")
        vals = np.asarray(particles[comp], dtype=np.float64)
        if vals.shape != (len(x),) or not np.all(np.isfinite(vals)):
            return float("nan")  # a NaN outside the mask or region must not vanish with it
        dist = particles.get("_distances")  # shared by evaluate_metrics (for this x only)
        if comp != "p":
            sel = kept(x, h, radius, region, dist)
            ref = reference.evaluate(x[sel])["uv".index(comp)]
            return _rms(vals[sel] - np.asarray(ref, float))
        # pressure: gauge both to zero mean over the masked set, then average over the region
        if corrected:
            if pressure_factor is None:
                raise InputError("field_p: needs the Taylor pressure factor (kernel, h/dx, eta)")
            vals = vals / float(pressure_factor)
        dist = _distances(x, dist)
        masked = dist.corner >= radius * EDGE
        sel = kept(x, h, radius, region, dist)[masked]
        ref = np.asarray(reference.evaluate(x[masked])[2], float)
        a = vals[masked]
        if not np.all(np.isfinite(ref)) or a.size == 0:
            return float("nan")
        return _rms(((a - a.mean()) - (ref - ref.mean()))[sel])

    what = {"u": "u", "v": "v", "p": "p / pressure_factor" if corrected else "raw p"}[comp]
    metric.__doc__ = f"RMS of {what} minus the reference over the fluid particles."
    return metric


# the metric registry: name -> metric(particles, centreline, reference, pressure_factor,
# radius, region) -> float; adding one is a function and one line
METRICS: Registry = Registry("metric")
for _name, _fn in {
    "centreline_u": _centreline("x05", "u"),
    "centreline_v": _centreline("y05", "v"),
    "centreline_u_y05": _centreline("y05", "u"),
    "field_u": _field("u"),
    "field_v": _field("v"),
    "field_p": _field("p", corrected=True),
    "field_p_raw": _field("p"),
}.items():
    METRICS.register(_name, _fn)
FIELD = ("field_u", "field_v", "field_p", "field_p_raw")
PRESSURE = ("field_p", "field_p_raw")


def parse_metric(name: str) -> tuple[str, float, str | None]:
    """Split a metric name ``BASE[@R][:REGION]`` into (base, radius, region).

    Parameters
    ----------
    name : e.g. ``"field_u@0.1:interior"``.

    Returns
    -------
    (base, radius, region)
        radius is the one actually used (>= 0.1 for the pressure metrics); region is None or
        one of ``REGIONS``.

    Raises
    ------
    InputError
        Unknown base or region, a radius outside [0, 0.5], a region on a centreline metric,
        or the ``corner`` region on a pressure metric; the message lists the valid choices.
    """
    m = _NAME.match(str(name).strip())
    valid = ", ".join(METRICS)
    if m is None or m["base"] not in METRICS:
        raise InputError(
            f"metric: unknown name {str(name)[:80]!r}; valid: {valid} "
            f"(field metrics take @R and :{'|'.join(REGIONS)})"
        )
    base, r, region = m["base"], m["r"], m["region"]
    try:
        radius = 0.0 if r is None else float(r)
    except ValueError:
        radius = float("nan")
    if not 0.0 <= radius <= 0.5:
        raise InputError(f"metric {str(name)[:80]!r}: mask radius must be a number in [0, 0.5]")
    if region is not None:
        if base not in FIELD:
            raise InputError(
                f"metric {name!r}: only field metrics take a region ({', '.join(FIELD)})"
            )
        allowed = REGIONS[:2] if base in PRESSURE else REGIONS
        if region not in allowed:
            raise InputError(
                f"metric {name!r}: unknown region {region!r}; valid: {', '.join(allowed)}"
            )
    if base in PRESSURE:
        radius = max(radius, P_MIN_RADIUS)
    return base, radius, region


def canonical_name(base: str, radius: float, region: str | None) -> str:
    """``BASE[@R][:REGION]`` with the radius actually used (omitted when 0)."""
    return base + (f"@{radius:g}" if radius > 0 else "") + (f":{region}" if region else "")


def default_metrics(radius: float = 0.0, pressure: bool = True) -> list[str]:
    """The metric set ``compare`` reports for a corner mask R: the centreline metrics, every
    field metric with and by region (pressure metrics only with ``pressure``)."""
    out = ["centreline_u", "centreline_v", "centreline_u_y05"]
    for base in FIELD:
        if base in PRESSURE and not pressure:
            continue
        r = max(radius, P_MIN_RADIUS) if base in PRESSURE else radius
        regs = REGIONS[:2] if base in PRESSURE else REGIONS
        out += [canonical_name(base, r, None)] + [canonical_name(base, r, g) for g in regs]
    return out


def pressure_factor(
    kernel: str = "cubic",
    h_over_dx: float = 1.0,
    eta_over_h: float = 0.1,
    density_ratio: float | None = None,
) -> float:
    """The Taylor pressure factor lambda rho_s / gamma (= lambda_V / lambda_G, module docstring).

    Parameters
    ----------
    kernel, h_over_dx, eta_over_h : the run's kernel, smoothing length over spacing and PPE
        regularisation eta / h (``taylor.taylor_factors``).
    density_ratio : rho_s in units of the nominal density; default the lattice summation
        density ``TaylorFactors.density_ratio`` (what ``norms.taylor_pressure_factor`` reads
        from an I-SPH run: the median fluid density).

    Returns
    -------
    float
    """
    from .taylor import taylor_factors

    tf = taylor_factors(kernel, h_over_dx, eta_over_h)
    rho = tf.density_ratio if density_ratio is None else float(density_ratio)
    return tf.laplacian_factor * rho / tf.gradient_factor


def evaluate_metrics(
    names, particles: dict, centreline: dict | None, reference, taylor=None
) -> dict[str, float]:
    """Every named metric of one solution.

    Parameters
    ----------
    names : metric names (``parse_metric``); all are parsed before any is computed.
    particles : ``{"x": (n, 2), "u", "v", "p" (optional), "h"}`` of the fluid particles in
        the unit cavity (h, the smoothing length, is needed for the ``wall`` region).
    centreline : ``{"x05": {"y", "u", "v"}, "y05": {"x", "u", "v", "p"}}`` (the run JSON
        layout), or None when no centreline metric is asked for.
    reference : object with ``evaluate(points) -> (u, v, p)``.
    taylor : the pressure factor f (a number), or a dict of ``pressure_factor`` arguments,
        or None (then ``field_p`` is refused).

    Returns
    -------
    dict
        canonical name -> value (NaN where an input is not finite).
    """
    parsed = [parse_metric(n) for n in names]
    if any(b.startswith("centreline") for b, _, _ in parsed) and centreline is None:
        raise InputError("centreline: the centreline metrics need a centreline record")
    f = pressure_factor(**taylor) if isinstance(taylor, dict) else taylor
    if "x" in particles:  # one float64 x and its distances for every field metric
        x = np.asarray(particles["x"], dtype=np.float64)
        particles = {**particles, "x": x, "_distances": Distances(x)}
    return {
        canonical_name(b, r, g): METRICS[b](particles, centreline, reference, f, r, g)
        for b, r, g in parsed
    }


def passes(value: float, target: float) -> bool:
    """True only if ``value`` is finite and <= ``target`` (NaN never passes)."""
    return bool(np.isfinite(value) and value <= target)
