"""The figures live in drake_hand.viz.plots; the computation modules import no matplotlib."""

import pkgutil
import subprocess
import sys

import drake_hand.optimization

import drake_hand.physics
import drake_hand.studies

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
