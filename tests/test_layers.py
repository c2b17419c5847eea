"""Layers one way, and commands that import only what they use.

particles/kernels -> operators -> scenes + discretisation -> solvers (SPH, FEM, references)
-> verification -> studies -> report -> CLI. A module may import its own layer and the ones
below; every import counts, the lazy ones inside functions too (they run as well).
"""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "isph_verify"

# the first matching prefix decides (more specific prefixes first)
LAYERS = [
    ("isph_verify.solver_cli", 7),
    ("isph_verify.cli_options", 7),
    ("isph_verify.report.cli", 7),
    ("isph_verify.fem.cli", 7),
    ("isph_verify.verify.taylor_cli", 7),
    ("isph_verify.studies.cli", 7),
    ("isph_verify.compare_cli", 7),
    ("isph_verify.cli", 7),
    ("isph_verify.__main__", 7),
    ("isph_verify.studies.trade_cli", 7),
    ("isph_verify.studies.trade", 5),
    ("isph_verify.studies.advise", 5),
    ("isph_verify.studies.atlas_cli", 7),
    ("isph_verify.bench", 7),
    ("isph_verify.report.sections.disorder", 6),
    ("isph_verify.report", 6),
    ("isph_verify.studies.disorder", 5),
    ("isph_verify.studies", 5),
    ("isph_verify.benchmarking", 5),
    ("isph_verify.benchcases", 5),
    ("isph_verify.fem.benchcases", 5),
    ("isph_verify.external", 0),
    ("isph_verify.verify", 4),
    ("isph_verify.isph.discretisation", 2),
    ("isph_verify.isph.walls", 2),
    ("isph_verify.isph.wall_velocity", 2),
    ("isph_verify.isph.sampling", 2),
    ("isph_verify.isph.lattice_solvers", 2),
    ("isph_verify.isph.cosine_embedding", 2),  # a lattice solver, beside lattice_solvers
    ("isph_verify.isph.incompatibility", 3),
    ("isph_verify.isph.spline", 2),
    ("isph_verify.isph", 3),
    ("isph_verify.fem", 3),
    ("isph_verify.references", 3),
    ("isph_verify.scene", 2),
    ("isph_verify.scenes", 2),
    ("isph_verify.operators", 1),
    ("isph_verify.operator_sets", 1),
    ("isph_verify.operators_corrected", 1),
    ("isph_verify.moments", 1),
    ("isph_verify.disorder", 1),
    ("isph_verify.errors", 0),
    ("isph_verify.registry", 0),
    ("isph_verify.kernels", 0),
    ("isph_verify.lattice", 0),
    ("isph_verify.scenes.exact", 2),
    ("isph_verify.provenance", 0),
    ("isph_verify.fields", 0),
    ("isph_verify.reference_data", 0),
    ("isph_verify.resources", 0),
    ("isph_verify.threads", 0),
    ("isph_verify.vtk", 0),
    ("isph_verify.progress", 0),
]
TOP = ("isph_verify", "isph_verify.api")  # the public API sits above everything


def layer(module: str) -> int:
    for prefix, k in LAYERS:
        if module == prefix or module.startswith(prefix + "."):
            return k
    raise AssertionError(f"{module}: no layer assigned (add it to LAYERS)")


def module_name(path: Path) -> str:
    rel = path.relative_to(PACKAGE.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imports(path: Path, name: str, source: str | None = None):
    pkg = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    for node in ast.walk(ast.parse(path.read_text() if source is None else source)):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("isph_verify"):
                    yield a.name, node.lineno
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg.split(".")
                base = base[: len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.startswith("isph_verify"):
                if node.module is None or target in ("isph_verify",):
                    for a in node.names:  # from . import operators -> the submodule
                        yield f"{target}.{a.name}", node.lineno
                else:
                    yield target, node.lineno


def test_no_module_imports_from_a_layer_above_it():
    upward = []
    for path in sorted(PACKAGE.rglob("*.py")):
        name = module_name(path)
        if name in TOP:
            continue
        own = layer(name)
        for target, line in imports(path, name):
            if target in TOP:
                upward.append(f"{name}:{line} imports the public API {target}")
            elif layer(target) > own:
                upward.append(
                    f"{name}:{line} (layer {own}) imports {target} (layer {layer(target)})"
                )
    assert upward == []


def test_the_layer_test_sees_an_upward_import():
    """The checker itself: a module of layer 0 importing the report is caught, relative and
    absolute, at module level and inside a function."""
    src = "from .report import build\ndef f():\n    import isph_verify.verify.norms\n"
    found = list(imports(PACKAGE / "errors.py", "isph_verify.errors", src))
    assert [layer(t) for t, _ in found] == [6, 4]


FORBIDDEN_ON_RUN = (
    "matplotlib",
    "sympy",
    "skfem",
    "jinja2",
    "dask",
    "distributed",
    "meshio",
    "pyamg",
    "isph_verify.report",
    "isph_verify.verify",
    "isph_verify.fem",
    "isph_verify.studies",
    "scipy.interpolate",
    "scipy.optimize",
)


def test_run_imports_nothing_it_does_not_use(tmp_path):
    """`isph-verify run` on the cavity loads no plotting, symbolic, FEM, report or
    verification module (the startup cost of a small run is numpy + scipy)."""
    code = (
        "import sys\nfrom isph_verify.cli import main\n"
        f"assert main(['run', '--n', '6', '--out', {str(tmp_path / 'r.json')!r}]) == 0\n"
        "print('\\n'.join(sorted(sys.modules)))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=PACKAGE.parent, check=True
    ).stdout.split()
    loaded = [m for m in out if m.startswith(FORBIDDEN_ON_RUN)]
    assert loaded == []
    # a steady run never marches: the march, its banded products and the stability guard
    # stay unloaded (about 25 ms of a 0.6 s run --n 100)
    march = ("isph_verify.isph.march", "isph_verify.isph.banded", "isph_verify.isph.stability")
    assert [m for m in out if m in march] == []


@pytest.mark.parametrize("command", ["plan", "taylor"])
def test_small_commands_skip_the_heavy_stack(command):
    code = (
        "import sys\nfrom isph_verify.cli import main\n"
        f"main([{command!r}])\nprint('\\n'.join(sorted(sys.modules)))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=PACKAGE.parent, check=True
    ).stdout.split()
    assert [m for m in out if m.startswith(("matplotlib", "sympy", "skfem", "jinja2"))] == []


def test_solver_packages_depend_on_nothing_above_them():
    """Every module of the solver and reference packages, command-line modules included,
    imports no verification, study or report module (their commands live above them)."""
    below = ("isph_verify/isph", "isph_verify/fem", "isph_verify/references", "isph_verify/scenes")
    above = ("isph_verify.verify", "isph_verify.studies", "isph_verify.report")
    found = []
    for folder in below:
        for path in sorted((PACKAGE.parent / folder).rglob("*.py")):
            name = module_name(path)
            found += [
                f"{name}:{line} imports {t}"
                for t, line in imports(path, name)
                if t.startswith(above)
            ]
    assert found == []
