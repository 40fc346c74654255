"""The figures live in drake_hand.viz.plots; the computation modules import no matplotlib;
viz draws results and never solves (no viz module imports a solver)."""

import ast
import pkgutil
import subprocess
import sys
from pathlib import Path

import drake_hand.optimization
import numpy as np
import pytest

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
    assert {"drake_hand.physics.statics.equilibrium", "drake_hand.studies.regions",
            "drake_hand.optimization.design"} <= set(modules)  # the walk found the modules: the check is not vacuous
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
    "drake_hand.physics.statics", "drake_hand.physics.quasistatic", "drake_hand.studies", "drake_hand.optimization",
    "drake_hand.report", "optimization",
)
# From the simulation modules viz takes the scene builders only, never the runs.
SCENE_BUILDERS = {"drake_hand.physics.simulation.sap": {"build_scene", "shape_radius_m", "SimulationSettings"},
                  "drake_hand.physics.simulation.hand": set()}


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
            elif (module, name) in {("drake_hand.physics", "statics"), ("drake_hand.physics", "quasistatic"),
                                    ("drake_hand.physics", "simulation"), ("drake_hand.physics.simulation", "sap"),
                                    ("drake_hand.physics.simulation", "hand")}:
                offending.append(f"{path.name}: {module}.{name}")
    assert offending == []


def test_the_import_check_sees_a_solver_import(tmp_path):
    """The reader finds imports inside functions and relative ones: the check above can fail."""
    probe = tmp_path / "probe.py"
    probe.write_text("def f():\n    from drake_hand.physics.statics.equilibrium import solve_equilibrium\n"
                     "    from drake_hand.physics.simulation.sap import simulate\n")
    assert _imports(probe) == [("drake_hand.physics.statics.equilibrium", "solve_equilibrium"),
                               ("drake_hand.physics.simulation.sap", "simulate")]


# -- shapes in pictures: sections, outlines, the figures that draw them ---------------------------------


def _box(angle_rad: float, center, size=(0.04, 0.03, 0.05)):
    from pydrake.math import RigidTransform, RollPitchYaw

    from drake_hand.physics.geometry import shapes

    return shapes.GraspObject(shapes.Box(size), RigidTransform(RollPitchYaw(0.0, 0.0, angle_rad), list(center)), 0.1)


def _same_points(a, b, tolerance):
    """Every point of a has one of b within tolerance and back (order-free)."""
    gaps = np.linalg.norm(np.asarray(a)[:, None, :] - np.asarray(b)[None, :, :], axis=2)
    return gaps.min(axis=1).max() < tolerance and gaps.min(axis=0).max() < tolerance


def test_sections_of_a_box_a_sphere_and_a_mesh():
    """A box turned about z is cut in its rectangle (corners c + R(theta) (+-X/2, +-Y/2), written here);
    a sphere 10 mm off the plane in the circle of radius sqrt(R^2 - 0.01^2); a mesh in a polygon whose
    vertices lie on its hull's faces (the file's planes, computed here) and no farther."""
    from drake_hand.physics.geometry import shapes
    from drake_hand.viz.outlines import section

    theta, center = 0.3, np.array([0.045, 0.045, 0.0])
    c, s = np.cos(theta), np.sin(theta)
    corners = [center[:2] + np.array([[c, -s], [s, c]]) @ [sx * 0.02, sy * 0.015] for sx in (-1, 1) for sy in (-1, 1)]
    assert _same_points(section(_box(theta, center)), corners, 1e-12)

    sphere = shapes.GraspObject(shapes.Sphere(0.025), [0.04, 0.05, 0.01], 0.1)
    polygon = section(sphere)
    radii = np.linalg.norm(polygon - [0.04, 0.05], axis=1)
    np.testing.assert_allclose(radii, np.sqrt(0.025 ** 2 - 0.01 ** 2), rtol=1e-12)
    assert section(shapes.GraspObject(shapes.Sphere(0.025), [0.04, 0.05, 0.03], 0.1)) is None  # misses the plane

    from pydrake.math import RigidTransform, RollPitchYaw

    mug = shapes.GraspObject(shapes.ConvexMesh("package://drake_hand/objects/mug.obj"),
                             RigidTransform(RollPitchYaw(np.pi / 2, 0.0, 0.0), [0.04, 0.07, 0.0]), 0.3)
    polygon = section(mug)
    # The mug's vertices from its file; its faces' planes through their first three vertices.
    lines = open("models/objects/mug.obj").read().splitlines()
    vertices = np.array([[float(v) for v in line.split()[1:4]] for line in lines if line.startswith("v ")])
    faces = [[int(item.split("/")[0]) - 1 for item in line.split()[1:]] for line in lines if line.startswith("f ")]
    normals = np.array([np.cross(vertices[f[1]] - vertices[f[0]], vertices[f[2]] - vertices[f[0]]) for f in faces])
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    offsets = np.array([-n @ vertices[f[0]] for n, f in zip(normals, faces)])
    p_O = (np.column_stack([polygon, np.zeros(len(polygon))]) - mug.p_WO) @ mug.R_WO  # R^T (p - p_WO)
    signed = p_O @ normals.T + offsets
    assert signed.max() < 1e-9 and np.abs(signed.max(axis=1)).max() < 1e-9  # inside, and on a face
    # Cut through the axis: as wide as the mug's widest ring (84 mm at the rim) and as tall (95 mm).
    extent = polygon.max(axis=0) - polygon.min(axis=0)
    np.testing.assert_allclose(extent, [vertices[:, 0].max() - vertices[:, 0].min(),
                                        vertices[:, 2].max() - vertices[:, 2].min()], atol=1e-9)


def _captured_figure(monkeypatch):
    """Replaces the plots' atomic writer by one that keeps the figure (and writes nothing)."""
    import drake_hand.viz.plots as plots

    kept = []
    monkeypatch.setattr(plots, "save_figure_atomic", lambda figure, path, dpi=None: kept.append(figure) or path)
    return kept


def test_finger_and_hand_figures_draw_boxes_and_spheres(finger, monkeypatch):
    """plot_finger_rest draws a box's section (its rectangle in mm) and a sphere's; plot_hand_grasp a box's
    outline in the top view (its rectangle) and the side view (along y: X by Z)."""
    from matplotlib.patches import Polygon

    from drake_hand.physics.geometry import shapes
    from drake_hand.physics.geometry.contact import Contact
    from drake_hand.physics.model.hand import load_hand
    from drake_hand.viz.plots import plot_finger_rest, plot_hand_grasp

    kept = _captured_figure(monkeypatch)
    box = _box(0.0, (0.045, 0.05, 0.0))
    sphere = shapes.GraspObject(shapes.Sphere(0.02), [0.02, 0.04, 0.0], 0.1)
    contact = Contact(link=7, object=0, normal_force_N=0.5, tangential_force_N=0.0, point_m=(0.03, 0.035))
    plot_finger_rest(finger, np.full(7, 0.1), [contact], [box, sphere], "unused.png", title="two shapes")
    polygons = [p.get_xy()[:-1] for p in kept[-1].axes[0].patches if isinstance(p, Polygon)]
    rectangle = [[x, y] for x in (25.0, 65.0) for y in (35.0, 65.0)]
    assert any(len(p) == 4 and _same_points(p, rectangle, 1e-9) for p in polygons)
    circles = [p for p in polygons if len(p) > 100]
    assert len(circles) == 1
    np.testing.assert_allclose(np.linalg.norm(circles[0] - [20.0, 40.0], axis=1), 20.0, rtol=1e-12)

    hand = load_hand()
    z0 = hand.palm_box_m[2][1]
    lifted = _box(0.0, (0.02, 0.0, z0 + 0.04), size=(0.03, 0.04, 0.08))
    plot_hand_grasp({"index": np.array([[0.0, 0.0, z0], [0.0, 0.01, z0]])}, lifted, [], hand.palm_box_m, "unused.png")
    side, top = kept[-1].axes[:2]
    (side_outline,) = [p.get_xy()[:-1] for p in side.patches if isinstance(p, Polygon)]
    (top_outline,) = [p.get_xy()[:-1] for p in top.patches if isinstance(p, Polygon)]
    assert _same_points(side_outline, [[x, z] for x in (0.005, 0.035) for z in (z0, z0 + 0.08)], 1e-12)
    assert _same_points(top_outline, [[x, y] for x in (0.005, 0.035) for y in (-0.02, 0.02)], 1e-12)


def test_placement_of_a_box_cli(finger, capsys, tmp_path):
    """placement --object: the box's centre moves over the grid at y = d + h + Y/2 (computed here), each
    cell closed on the box; the fixed friction ratio (cylinders only) is refused in one line."""
    import json

    from drake_hand.cli import main

    out = tmp_path / "p"
    code = main(["placement", "--object", "box,0.04,0.03,0.05", "--grid", "2", "--box", "0.02,0.05,0.035,0.04",
                 "--out", str(out), "--workers", "1", "--json"])
    assert code == 0, capsys.readouterr().err
    data = json.loads(capsys.readouterr().out)
    assert data["object"]["shape"]["kind"] == "box" and (out / "placement_box30mm.png").exists()
    lift = float(np.max(finger.contact_surface_offset_m)) + 0.015
    for cell in data["cells"]:
        assert cell["center_m"][1] == pytest.approx(lift + cell["height_m"], abs=1e-12)
    assert sorted({cell["center_m"][1] for cell in data["cells"]}) == pytest.approx([0.035, 0.04], abs=1e-12)
    assert any(cell["contacts"] for cell in data["cells"])  # the finger reaches the box
    code = main(["placement", "--object", "box,0.04,0.03,0.05", "--mu", "0.3", "--friction", "fixed",
                 "--out", str(tmp_path / "q")])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and "--friction cone" in err
    assert not (tmp_path / "q").exists()
