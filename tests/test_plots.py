"""The figures live in drake_hand.viz.plots; the computation modules import no matplotlib;
viz draws results and never solves (no viz module imports a solver)."""

import ast
import pkgutil
import subprocess
import sys
from pathlib import Path

import drake_hand.optimization

import drake_hand.physics
import drake_hand.studies
import drake_hand.viz

COMPUTATION_PACKAGES = (drake_hand.physics, drake_hand.studies, drake_hand.optimization)


def _modules() -> list[str]:
    names = []
    for package in COMPUTATION_PACKAGES:
        names.append(package.__name__)
        names += [info.name for info in pkgutil.walk_packages(package.__path__, package.__name__ + ".")]
    return names


def test_computation_modules_import_no_matplotlib():
    modules = _modules()
    assert {"drake_hand.physics.equilibrium", "drake_hand.studies.regions", "drake_hand.optimization.design"} <= set(
        modules)  # the walk found the packages' modules, so the check below is not vacuous
    # A fresh interpreter: this test process may already hold matplotlib from other tests.
    code = ("import importlib, sys\n"
            f"for name in {modules!r}:\n"
            "    importlib.import_module(name)\n"
            "print(sorted(m for m in sys.modules if m == 'matplotlib' or m.startswith('matplotlib.')))\n")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == "[]"


def test_plots_module_does_import_matplotlib():
    """The same probe on drake_hand.viz.plots sees matplotlib: the probe can tell."""
    code = "import sys\nimport drake_hand.viz.plots\nprint('matplotlib' in sys.modules)\n"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == "True"


# What draws must not solve: viz may read the model, its geometry and results, and build the scene
# it draws, but not import a solver, a study (studies run solvers) or an optimization program.
SOLVER_MODULES = (
    "drake_hand.physics.equilibrium", "drake_hand.physics.quasistatic", "drake_hand.physics.hand_quasistatic",
    "drake_hand.physics.closed_form", "drake_hand.physics.statics", "drake_hand.physics.coulomb",
    "drake_hand.physics.grasp_quality", "drake_hand.studies", "drake_hand.optimization", "drake_hand.report",
    "optimization",
)
# From the simulation modules viz takes the scene builders only, never the runs.
SCENE_BUILDERS = {"drake_hand.physics.simulation": {"build_scene", "shape_radius_m", "SimulationSettings"},
                  "drake_hand.physics.hand_simulation": set()}


def _imports(path: Path) -> list[tuple[str, str | None]]:
    """(module, name) of every import statement of a file, also those inside functions."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            found += [(alias.name, None) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            module = node.module or ""
            if node.level:  # relative: resolve against drake_hand.viz
                module = ".".join(["drake_hand", "viz"][: 3 - node.level] + ([module] if module else []))
            found += [(module, alias.name) for alias in node.names]
    return found


def _viz_files() -> list[Path]:
    return sorted(Path(drake_hand.viz.__file__).parent.glob("*.py"))


def test_no_viz_module_imports_a_solver():
    files = _viz_files()
    assert {"plots.py", "recording.py", "hand_recording.py", "diagram.py", "meshcat_scene.py",
            "fem_recording.py"} <= {f.name for f in files}
    offending = []
    for path in files:
        for module, name in _imports(path):
            if any(module == solver or module.startswith(solver + ".") for solver in SOLVER_MODULES):
                offending.append(f"{path.name}: {module}")
            elif module in SCENE_BUILDERS and name not in SCENE_BUILDERS[module]:
                offending.append(f"{path.name}: {module}.{name}")
            elif module == "drake_hand.physics" and name in {"equilibrium", "quasistatic", "simulation"}:
                offending.append(f"{path.name}: drake_hand.physics.{name}")
    assert offending == []


def test_the_import_check_sees_a_solver_import(tmp_path):
    """The reader finds imports inside functions and relative ones: the check above can fail."""
    probe = tmp_path / "probe.py"
    probe.write_text("def f():\n    from drake_hand.physics.equilibrium import solve_equilibrium\n"
                     "    from drake_hand.physics.simulation import simulate\n")
    assert _imports(probe) == [("drake_hand.physics.equilibrium", "solve_equilibrium"),
                               ("drake_hand.physics.simulation", "simulate")]
