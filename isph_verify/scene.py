"""A scene: the whole case as data, validated once, at construction, against the registries.

A ``Scene`` carries everything a run needs: the scene kind (``scene``: cavity, ...), the lid
profile, the particle set, the kernel and h/dx, the wall-pressure method and the wall-velocity
closure, the operator set, the mode and its time step, the solver. Every key has one validator
that names the parameter and its valid range, and ``Scene(...)`` runs them all in
``__post_init__``, so a bad scene built in Python raises the same one-line ``InputError`` as
the command line (``Scene(n=10, wall_method=7)`` is refused).

Read from TOML (stdlib ``tomllib``) or from CLI flags. Units: lengths in L (cavity side),
velocities in U (lid speed), time in L^2/nu, pressure in rho nu U / L.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path

from .errors import InputError, check_choice, check_finite_number, check_int
from .provenance import read_toml
from .kernels import KERNELS

H_OVER_DX_RANGE = (0.8, 2.5)
N_RANGE = (3, 4000)
MODES = ("steady", "march")
CORNERS = ("static", "lid")
LID_PROFILES = ("uniform", "regularised")
ARRANGEMENTS = ("lattice", "jittered", "relaxed")
JITTER_RANGE = (0.0, 0.5)
GAUGES = ("mean", "pin")
SOLVERS = ("auto", "direct", "krylov")


@dataclass(frozen=True)
class Scene:
    """One case, validated at construction (every field: see ``describe_keys()``)."""

    n: int = 50  # fluid particles per side
    h_over_dx: float = 1.0
    kernel: str = "cubic"
    wall_method: int = 1
    mode: str = "steady"  # "steady" (direct solve of the steady state) or "march"
    reynolds: float = 1e-3  # frozen particles model Re -> 0; only sets nu = U L / Re
    lid_speed: float = 1.0
    courant: float = 0.25  # C in dt = C dx^2 / nu
    t_end: float | None = None  # march end time in L^2/nu (None: until steady)
    steady_tol: float = 1e-6  # march stops when max|du|/dt < tol (units U nu / L^2)
    corner: str = "static"  # top-corner particles: "static" or moving with the "lid"
    eta_over_h: float = 0.1  # PPE/viscous regularisation eta = 0.1 h (Shao & Lo 2003)
    fictitious_distance: float = 1.0  # Method 2: d in units of dx
    shepard: bool = True  # Method 2: Shepard-normalised interpolation at the fictitious point
    pressure_gauge: str = (
        "mean"  # reported pressure: zero "mean" on fluid, or "pin" (P=0 at centre)
    )
    solver: str = "auto"  # steady: "direct" (sparse LU), "krylov" (GMRES), "auto"
    snapshots: tuple = ()  # march: times (L^2/nu) at which to keep centreline profiles
    out: str | None = None  # result JSON path (NPZ of particle fields beside it)
    scene: str = "cavity"  # the scene kind (isph_verify.scenes.SCENES)
    lid_profile: str = "uniform"  # "uniform" or "regularised" 16 x^2 (1 - x)^2
    wall_velocity: str = "copy"  # dummy velocities: "copy" their wall's, or "mirror"
    operators: str = "sph"  # operator set (isph_verify.operator_sets.OPERATOR_SETS)
    arrangement: str = "lattice"  # fluid particles: "lattice", "jittered" or "relaxed"
    jitter: float = 0.0  # disorder amplitude in dx (0 ... 0.5; 0 is the lattice itself)
    seed: int = 0  # random seed of a disordered set (same seed, same bits)
    body_force: tuple | None = None  # (gx, gy) in nu U / L^2; None: the scene's own

    def __post_init__(self):
        for f in fields(self):
            value = _VALIDATORS[f.name](getattr(self, f.name))
            object.__setattr__(self, f.name, value)
        if self.arrangement == "lattice" and self.jitter != 0.0:
            raise InputError(
                f"jitter: {self.jitter:g} needs arrangement = jittered or relaxed "
                "(the lattice has jitter 0)"
            )
        if self.mode == "march" and self.t_end is not None and self.t_end < self.dt:
            raise InputError(
                f"t_end: {self.t_end:g} L^2/nu is below one time step "
                f"dt = {self.dt:.6g}; valid: t_end >= {self.dt:.6g} (or none: "
                "until steady)"
            )

    @property
    def dx(self) -> float:
        return 1.0 / (self.n + 1)

    @property
    def on_lattice(self) -> bool:
        """The particles are the lattice itself: jitter 0, whatever the arrangement (a
        relaxed or jittered set of amplitude 0 is the lattice, bit for bit)."""
        return self.arrangement == "lattice" or self.jitter == 0.0

    @property
    def nu(self) -> float:
        return self.lid_speed / self.reynolds

    @property
    def dt(self) -> float:
        """Time step in L^2/nu units."""
        return self.courant * self.dx**2

    def as_dict(self) -> dict:
        d = asdict(self)
        d["snapshots"] = list(self.snapshots)
        d["body_force"] = None if self.body_force is None else list(self.body_force)
        d.update(
            dx=self.dx,
            nu=self.nu,
            dt=self.dt,
            dt_physical=self.dt / self.nu,
            units={"length": "L", "velocity": "U", "time": "L^2/nu", "pressure": "rho nu U / L"},
        )
        return d

    def keys(self) -> dict:
        """The scene keys exactly as ``run`` accepts them (TOML / flags), without outputs."""
        d = asdict(self)
        d.pop("out")
        d["snapshots"] = list(self.snapshots)
        d["body_force"] = None if self.body_force is None else list(self.body_force)
        return d


def _wall_methods():
    from .isph.walls import WALL_METHODS

    return WALL_METHODS


def _wall_velocities():
    from .isph.wall_velocity import WALL_VELOCITIES

    return WALL_VELOCITIES


def _scenes():
    from .scenes import SCENES

    return SCENES


def _operator_sets():
    from .operator_sets import OPERATOR_SETS

    return OPERATOR_SETS


def _as_int(v):
    """Integral floats and integer strings as int (so TOML 2.0 or "2" select method 2);
    anything else unchanged, for the registry to refuse with the valid list."""
    if isinstance(v, bool):
        return v
    try:
        f = float(v)
        return int(f) if f == int(f) else v
    except (TypeError, ValueError, OverflowError):
        return v


def _registered(name, registry, v):
    key = _as_int(v) if name == "wall_method" else v
    if isinstance(key, bool) or key not in registry:
        valid = ", ".join(map(str, registry))
        raise InputError(f"{name}: unknown value {str(v)[:80]!r}; valid: {valid}")
    return key


def _as_json_path(v):
    if not isinstance(v, str) or not v.endswith(".json") or v == ".json":
        raise InputError(f"out: expected a file name ending in .json, got {str(v)[:80]!r}")
    return v


def _as_bool(name, v):
    if isinstance(v, bool):
        return v
    if str(v).lower() in ("true", "1", "yes"):
        return True
    if str(v).lower() in ("false", "0", "no"):
        return False
    raise InputError(f"{name}: expected true or false, got {str(v)[:80]!r}")


def _body_force(v):
    if v is None:
        return None
    if not isinstance(v, (list, tuple)) or len(v) != 2:
        raise InputError(f"body_force: expected two numbers (gx, gy), got {str(v)[:80]!r}")
    return tuple(check_finite_number("body_force", g, -1e6, 1e6) for g in v)


def _snapshots(v):
    values = v if isinstance(v, (list, tuple)) else [v]
    return tuple(
        sorted(check_finite_number("snapshots", t, 0.0, 1e3, low_open=True) for t in values)
    )


_VALIDATORS = {
    "n": lambda v: check_int("n", v, *N_RANGE),
    "h_over_dx": lambda v: check_finite_number("h_over_dx", v, *H_OVER_DX_RANGE),
    "kernel": lambda v: check_choice("kernel", v, tuple(KERNELS)),
    "wall_method": lambda v: _registered("wall_method", _wall_methods(), v),
    "mode": lambda v: check_choice("mode", v, MODES),
    "reynolds": lambda v: check_finite_number("reynolds", v, 1e-12, 1.0),
    "lid_speed": lambda v: check_finite_number("lid_speed", v, 1e-6, 1e6),
    "courant": lambda v: check_finite_number("courant", v, 0.0, 10.0, low_open=True),
    "t_end": lambda v: (
        None if v is None else check_finite_number("t_end", v, 0.0, 1e3, low_open=True)
    ),
    "steady_tol": lambda v: check_finite_number("steady_tol", v, 1e-14, 1.0),
    "corner": lambda v: check_choice("corner", v, CORNERS),
    "eta_over_h": lambda v: check_finite_number("eta_over_h", v, 0.0, 1.0),
    "fictitious_distance": lambda v: check_finite_number(
        "fictitious_distance", v, 0.0, 10.0, low_open=True
    ),
    "shepard": lambda v: _as_bool("shepard", v),
    "pressure_gauge": lambda v: check_choice("pressure_gauge", v, GAUGES),
    "solver": lambda v: check_choice("solver", v, SOLVERS),
    "out": lambda v: None if v is None else _as_json_path(v),
    "snapshots": _snapshots,
    "scene": lambda v: _registered("scene", _scenes(), v),
    "lid_profile": lambda v: check_choice("lid_profile", v, LID_PROFILES),
    "wall_velocity": lambda v: _registered("wall_velocity", _wall_velocities(), v),
    "operators": lambda v: _registered("operators", _operator_sets(), v),
    "arrangement": lambda v: check_choice("arrangement", v, ARRANGEMENTS),
    "jitter": lambda v: check_finite_number("jitter", v, *JITTER_RANGE),
    "seed": lambda v: check_int("seed", v, 0, 2**63 - 1),
    "body_force": lambda v: _body_force(v),
}
KEYS = tuple(f.name for f in fields(Scene))


def make_scene(**params) -> Scene:
    """A validated scene from keywords (defaults for the rest).

    Parameters
    ----------
    **params
        Scene keys (``n``, ``h_over_dx``, ``kernel``, ``wall_method``, ``mode``, ...; the
        README lists them all). Unknown keys and out-of-range values raise ``InputError``.

    Returns
    -------
    Scene
    """
    for key in params:
        if key not in KEYS:
            raise InputError(
                f"scene: unknown key {str(key)[:80]!r}; valid keys: {', '.join(sorted(KEYS))}"
            )
    return Scene(**params)


def read_scene(path) -> Scene:
    """A scene from a TOML file: keys at top level or in a ``[scene]`` table.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    Scene
    """
    path = Path(path)
    data = read_toml(path, "scene file")
    if "scene" in data and isinstance(data["scene"], dict):
        extra = set(data) - {"scene"}
        if extra:
            raise InputError(f"scene file: unknown table or key {sorted(extra)[0][:80]!r}")
        data = data["scene"]
    for key, value in data.items():
        if isinstance(value, dict):
            raise InputError(f"scene file: {key[:80]!r} must be a value, not a table")
    return make_scene(**data)


def with_overrides(base: Scene, /, **params) -> Scene:
    """The scene with some keys replaced (validated like a new scene)."""
    for key in params:
        if key not in KEYS:
            raise InputError(
                f"scene: unknown key {str(key)[:80]!r}; valid keys: {', '.join(sorted(KEYS))}"
            )
    return replace(base, **params)
