"""Object shapes: the --object parser's table, inertias against closed-form formulas written here, the mesh
refusals, the pose record, the converters and the shipped meshes."""

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from pydrake.geometry import Box as DrakeBox
from pydrake.geometry import Capsule as DrakeCapsule
from pydrake.geometry import Convex
from pydrake.geometry import Cylinder as DrakeCylinder
from pydrake.geometry import Sphere as DrakeSphere
from pydrake.math import RigidTransform, RollPitchYaw

from drake_hand.errors import InputError
from drake_hand.physics.geometry import shapes
from drake_hand.physics.geometry.objects import Cylinder as PlanarCylinder
from drake_hand.physics.geometry.objects import GraspCylinder

ROOT = Path(__file__).resolve().parent.parent

# -- the parser -----------------------------------------------------------------------------------------


@pytest.mark.parametrize("text, kind, sizes", [
    ("cylinder,0.06", "cylinder", {"radius_m": 0.03, "length_m": 0.15}),
    ("cylinder,0.06,0.1", "cylinder", {"radius_m": 0.03, "length_m": 0.1}),
    ("Sphere, 0.05", "sphere", {"radius_m": 0.025}),
    ("box,0.04,0.06,0.1", "box", {"size_m": [0.04, 0.06, 0.1]}),
    ("capsule,0.04,0.08", "capsule", {"radius_m": 0.02, "length_m": 0.08}),
    ("mesh,package://drake_hand/objects/mug.obj", "mesh", {"scale": 1.0}),
])
def test_parse_object_reads_each_kind(text, kind, sizes):
    dut = shapes.parse_object(text)
    assert dut.kind == kind
    for key, value in sizes.items():
        assert dut.as_dict()[key] == pytest.approx(value, rel=1e-15)
    # Its JSON record gives the same shape back.
    assert shapes.shape_from_dict(dut.as_dict()) == dut


@pytest.mark.parametrize("text, words", [
    ("cone,0.1", "unknown shape"),
    ("", "unknown shape"),
    ("sphere", "takes 1 value"),
    ("sphere,0.06,0.1", "takes 1 value"),
    ("box,0.1,0.1", "takes 3 values"),
    ("capsule,0.04", "takes 2 values"),
    ("cylinder,0.06,", "takes 1 or 2 values"),
    ("sphere,60", "60 mm is 0.06"),
    ("box,0.04,60,0.1", "60 mm is 0.06"),
    ("sphere,nan", "finite number > 0"),
    ("sphere,inf", "finite number > 0"),
    ("sphere,-0.06", "finite number > 0"),
    ("capsule,0.04,0", "finite number > 0"),
    ("sphere,six", "must be a number"),
    ("mesh,/no/such/mesh.obj", "cannot read the mesh"),
    ("mesh,package://drake_hand/objects/mug.obj,0", "scale must be a finite number > 0"),
    ("mesh,package://drake_hand/objects/mug.obj,1000", "SCALE 0.001"),
    ("mesh,package://other/mug.obj", "cannot read the mesh"),
])
def test_parse_object_refuses_with_one_line(text, words):
    with pytest.raises(InputError) as error:
        shapes.parse_object(text)
    assert words in str(error.value)
    assert "\n" not in str(error.value)


# -- inertias: closed-form formulas (about the centre, solid, uniform) ----------------------------------


def rotational_inertia(dut: shapes.Shape, mass: float) -> np.ndarray:
    M = dut.spatial_inertia(mass)
    assert M.get_mass() == pytest.approx(mass, rel=1e-14)
    return M.CalcRotationalInertia().CopyToFullMatrix3()


def test_inertias_match_the_textbook_formulas():
    m, R, L = 0.3, 0.03, 0.1
    # Sphere 2/5 m R^2; cylinder (axis z) m R^2 / 2 and m (3 R^2 + L^2) / 12; box m (b^2 + c^2) / 12.
    np.testing.assert_allclose(rotational_inertia(shapes.Sphere(R), m), 0.4 * m * R * R * np.eye(3), rtol=1e-12)
    np.testing.assert_allclose(rotational_inertia(shapes.Cylinder(R, L), m),
                               np.diag([m * (3 * R * R + L * L) / 12] * 2 + [m * R * R / 2]), rtol=1e-12)
    a, b, c = 0.04, 0.06, 0.1
    np.testing.assert_allclose(rotational_inertia(shapes.Box((a, b, c)), m),
                               m / 12 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b]), rtol=1e-12)
    # Capsule: the cylinder plus two hemispheres (mass 2/3 pi R^3 rho each, centroid 3R/8 from the flat
    # face, own moment 83/320 m R^2 across): I_x = m_c (L^2/12 + R^2/4) + 2 m_h (2R^2/5 + L^2/4 + 3LR/8).
    volume = math.pi * R * R * L + 4 / 3 * math.pi * R**3
    m_c, m_h = m * math.pi * R * R * L / volume, m * 2 / 3 * math.pi * R**3 / volume
    I_x = m_c * (L * L / 12 + R * R / 4) + 2 * m_h * (0.4 * R * R + L * L / 4 + 3 * L * R / 8)
    I_z = m_c * R * R / 2 + 2 * m_h * 0.4 * R * R
    np.testing.assert_allclose(rotational_inertia(shapes.Capsule(R, L), m), np.diag([I_x, I_x, I_z]), rtol=1e-12)


def write_obj(path: Path, vertices, faces) -> Path:
    lines = [f"v {float(x)!r} {float(y)!r} {float(z)!r}" for x, y, z in vertices]
    lines += ["f " + " ".join(str(i + 1) for i in face) for face in faces]
    path.write_text("\n".join(lines) + "\n")
    return path


def box_mesh(size, offset=(0.0, 0.0, 0.0)):
    """The 8 corners and 6 quads (counter-clockwise from outside) of a box."""
    hx, hy, hz = (0.5 * v for v in size)
    vertices = [(sx * hx + offset[0], sy * hy + offset[1], sz * hz + offset[2])
                for sz in (-1, 1) for sy in (-1, 1) for sx in (-1, 1)]
    faces = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]
    return vertices, faces


def test_mesh_inertia_is_the_box_formula_about_the_origin(tmp_path):
    """A box mesh off the origin: the box's central inertia shifted by the parallel-axis theorem."""
    size, offset, m = (0.04, 0.06, 0.1), np.array([0.01, -0.02, 0.03]), 0.5
    dut = shapes.ConvexMesh(str(write_obj(tmp_path / "box.obj", *box_mesh(size, offset))))
    a, b, c = size
    central = m / 12 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])
    expected = central + m * (offset @ offset * np.eye(3) - np.outer(offset, offset))
    np.testing.assert_allclose(rotational_inertia(dut, m), expected, rtol=1e-10)
    np.testing.assert_allclose(dut.spatial_inertia(m).get_com(), offset, atol=1e-15)
    assert dut.volume_m3 == pytest.approx(a * b * c, rel=1e-12)
    # The farthest corner: the one on the side of the offset in every axis.
    assert dut.bounding_radius_m == pytest.approx(np.linalg.norm(np.abs(offset) + 0.5 * np.array(size)), rel=1e-14)


# -- mesh refusals --------------------------------------------------------------------------------------


def test_mesh_refusals(tmp_path):
    vertices, faces = box_mesh((0.04, 0.04, 0.04))
    cases = {
        # The top face's centre pushed 1 cm into the box: four triangles around a dent.
        "dented": (vertices + [(0.0, 0.0, 0.01)], [f for f in faces if f != (4, 5, 7, 6)]
                   + [(4, 5, 8), (5, 7, 8), (7, 6, 8), (6, 4, 8)]),
        "open": (vertices, faces[1:]),
        "flipped": (vertices, [tuple(reversed(faces[0]))] + faces[1:]),
        "flat": ([(0, 0, 0), (0.01, 0, 0), (0, 0.01, 0)], [(0, 1, 2), (0, 2, 1)]),
    }
    expected = {"dented": "not convex", "open": "not closed", "flipped": "not convex", "flat": "degenerate"}
    for name, (v, f) in cases.items():
        path = write_obj(tmp_path / f"{name}.obj", v, f)
        with pytest.raises(InputError, match=expected[name]) as error:
            shapes.ConvexMesh(str(path))
        assert "\n" not in str(error.value)
    garbage = tmp_path / "garbage.obj"
    garbage.write_text("v 0 0 zero\nf 1 2 3\n")
    with pytest.raises(InputError, match="not a readable OBJ"):
        shapes.ConvexMesh(str(garbage))
    no_faces = tmp_path / "points.obj"
    no_faces.write_text("v 0 0 0\nv 1 0 0\n")
    with pytest.raises(InputError, match="no faces"):
        shapes.ConvexMesh(str(no_faces))
    with pytest.raises(InputError, match="cannot read"):
        shapes.ConvexMesh(str(tmp_path))  # a folder
    # The same box, closed and convex, loads (and as a mm mesh with its scale).
    good = write_obj(tmp_path / "box_mm.obj", *box_mesh((40.0, 40.0, 40.0)))
    assert shapes.ConvexMesh(str(good), 0.001).volume_m3 == pytest.approx(0.04**3, rel=1e-12)


# -- the object record ----------------------------------------------------------------------------------


def test_grasp_object_record_and_moves():
    X = RigidTransform(RollPitchYaw(0.3, -0.2, 0.5), [0.01, 0.02, 0.05])
    dut = shapes.GraspObject(shapes.Box((0.04, 0.06, 0.1)), X, 0.25)
    record = dut.as_dict()
    assert record["shape"] == {"kind": "box", "size_m": [0.04, 0.06, 0.1]}
    assert record["mass_kg"] == 0.25
    np.testing.assert_allclose(record["position_m"], [0.01, 0.02, 0.05], rtol=0, atol=0)
    w, x, y, z = record["quaternion_wxyz"]
    # The rotation of the unit quaternion (w, x, y, z), written out.
    from_quaternion = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                                [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                                [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    np.testing.assert_allclose(record["rotation_matrix"], from_quaternion, atol=1e-15)
    np.testing.assert_allclose(record["rotation_matrix"], X.rotation().matrix(), atol=0)
    moved = dut.moved(RigidTransform([0.0, 0.0, 0.1]))
    assert moved.shape is dut.shape and moved.mass_kg == 0.25
    np.testing.assert_allclose(moved.p_WO, [0, 0, 0.1])
    np.testing.assert_allclose(dut.p_WO, [0.01, 0.02, 0.05])   # the original is unchanged
    for bad, words in ((0.0, "mass"), (math.nan, "mass")):
        with pytest.raises(InputError, match=words):
            shapes.GraspObject(dut.shape, X, bad)
    with pytest.raises(InputError, match="pose"):
        shapes.GraspObject(dut.shape, "here", 0.1)


def test_converters_keep_axis_centre_and_sizes():
    cylinder = GraspCylinder(0.06, (0.01, 0.02, 0.04), axis=(0.0, 1.0, 0.2), length_m=0.12, mass_kg=0.3)
    dut = shapes.from_grasp_cylinder(cylinder)
    assert (dut.shape.radius_m, dut.shape.length_m, dut.mass_kg) == (0.03, 0.12, 0.3)
    np.testing.assert_allclose(dut.R_WO[:, 2], np.array([0.0, 1.0, 0.2]) / math.hypot(1.0, 0.2), atol=1e-15)
    np.testing.assert_allclose(dut.p_WO, [0.01, 0.02, 0.04])
    planar = shapes.from_planar_cylinder(PlanarCylinder(0.05, (0.07, 0.044)))
    np.testing.assert_allclose(planar.R_WO, np.eye(3))
    np.testing.assert_allclose(planar.p_WO, [0.07, 0.044, 0.0])
    assert planar.shape.radius_m == 0.025
    from drake_hand.physics.simulation.sap import CYLINDER_LENGTH_m
    assert planar.shape.length_m == CYLINDER_LENGTH_m   # the planar simulation's cylinder


def test_drake_shapes_and_bounding_radii():
    """Drake's shape of each kind with the same sizes; bounding radius = farthest corner or pole."""
    R, L = 0.03, 0.1
    cases = [(shapes.Cylinder(R, L), DrakeCylinder, math.hypot(R, L / 2)), (shapes.Sphere(R), DrakeSphere, R),
             (shapes.Box((0.04, 0.06, 0.1)), DrakeBox, 0.5 * math.sqrt(0.04**2 + 0.06**2 + 0.1**2)),
             (shapes.Capsule(R, L), DrakeCapsule, R + L / 2)]
    for dut, drake_type, radius in cases:
        assert isinstance(dut.drake_shape(), drake_type)
        assert dut.bounding_radius_m == pytest.approx(radius, rel=1e-15)
    assert shapes.Cylinder(R, L).drake_shape().length() == L
    assert isinstance(shapes.ConvexMesh("package://drake_hand/objects/bottle.obj").drake_shape(), Convex)


# -- the shipped meshes ---------------------------------------------------------------------------------


def test_shipped_meshes_are_up_to_date_and_load():
    done = subprocess.run([sys.executable, str(ROOT / "tools" / "make_object_meshes.py"), "--check"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and "up to date" in done.stdout, done.stdout + done.stderr
    table = yaml.safe_load((ROOT / "models" / "objects" / "objects.yaml").read_text())
    assert set(table) >= {"bottle", "mug"}
    for entry in table.values():
        dut = shapes.ConvexMesh(entry["mesh"])
        extent = dut.vertices_m.max(axis=0) - dut.vertices_m.min(axis=0)
        np.testing.assert_allclose(extent, entry["size_m"], atol=1e-9)
        # The origin at the centre of the bounding box; the axis along z (round in x, y).
        np.testing.assert_allclose(dut.vertices_m.max(axis=0) + dut.vertices_m.min(axis=0), 0.0, atol=1e-9)
        assert 0 < entry["mass_kg"] < 1.0
    bottle = shapes.ConvexMesh("package://drake_hand/objects/bottle.obj")
    # The hull holds the 500 ml of water its mass assumes.
    assert bottle.volume_m3 > 500e-6


def test_shipped_object_by_name():
    dut = shapes.shipped_object("mug", RigidTransform([0.0, 0.0, 0.05]))
    table = yaml.safe_load((ROOT / "models" / "objects" / "objects.yaml").read_text())
    assert dut.kind == "mesh" and dut.mass_kg == table["mug"]["mass_kg"]
    with pytest.raises(InputError, match="bottle, mug"):
        shapes.shipped_object("teapot", RigidTransform())
