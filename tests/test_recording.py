"""Meshcat recordings and the system diagram, checked by decoding what the files embed."""

import base64
import json
import re
import shutil

import msgpack
import numpy as np
import pytest

from drake_hand.cli import main
from drake_hand.physics.geometry.objects import Cylinder
from drake_hand.physics.statics.equilibrium import solve_equilibrium
from drake_hand.studies.frames import closing_frames, tour_frames
from drake_hand.viz.diagram import write_diagram
from drake_hand.viz.frames import Arrow, Frame
from drake_hand.viz.recording import FORCE_SCALE_m_per_N, HEAD_LENGTH_m, record, start_meshcat


def commands(page: str) -> list[dict]:
    """The Meshcat commands StaticHtml embeds (base64 msgpack blobs)."""
    blobs = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", page)
    return [msgpack.unpackb(base64.b64decode(blob), raw=False) for blob in blobs]


def animation_of(page: str) -> dict:
    animations = [c for c in commands(page) if c.get("type") == "set_animation"]
    assert len(animations) == 1
    return {item["path"]: item["clip"] for item in animations[0]["animations"]}


def track(clip: dict, name: str) -> list[dict]:
    return next(t["keys"] for t in clip["tracks"] if t["name"] == name)


@pytest.fixture(scope="module")
def wrapped(finger):
    """A 60 mm cylinder 0.5 mm above the straight finger's palmar face at x = 30 mm, and the contacts
    the equilibrium solver (not the recording under test) finds when the finger closes on it."""
    cylinder = Cylinder(0.06, (0.03, float(finger.contact_surface_offset_m[0]) + 0.03 + 0.0005))
    links = solve_equilibrium(finger, [cylinder], 5.0).contact_links
    assert len(links) >= 2  # several arrows, so that slots cannot be confused
    return cylinder, links


@pytest.fixture(scope="module")
def closing(finger, wrapped):
    cylinder, _ = wrapped
    frames = closing_frames(finger, [cylinder], 5.0, frames=12)
    return frames, record(frames, [cylinder], title="closing test", legend=["one line"])


def test_closing_animation_has_every_link_and_arrow(finger, closing, wrapped):
    frames, page = closing
    clips = animation_of(page)
    link_paths = [p for p in clips if re.search(r"/link_\d$", p)]
    assert sorted(p.rsplit("/", 1)[1] for p in link_paths) == [f"link_{i}" for i in range(1, 8)]
    for path in link_paths:  # one key per frame, on each pose track
        assert len(track(clips[path], ".position")) == len(frames)
        assert len(track(clips[path], ".quaternion")) == len(frames)
    slots = max(len(frame.arrows) for frame in frames)
    assert slots == len(wrapped[1])  # one arrow per contact of the final equilibrium
    for slot in range(slots):
        assert len(track(clips[f"/forces/{slot}/press/shaft"], ".scale")) == len(frames)
        assert len(track(clips[f"/forces/{slot}"], ".position")) == len(frames)


def test_arrow_lengths_follow_the_forces(closing, wrapped):
    frames, page = closing
    clips = animation_of(page)
    for slot in range(len(wrapped[1])):
        shafts = [key["value"][2] for key in track(clips[f"/forces/{slot}/press/shaft"], ".scale")]
        heads = [key["value"][2] * HEAD_LENGTH_m for key in track(clips[f"/forces/{slot}/press/head"], ".scale")]
        tips = [key["value"][2] for key in track(clips[f"/forces/{slot}/press/head"], ".position")]
        for frame, shaft, head, tip in zip(frames, shafts, heads, tips):
            force = frame.arrows[slot].force_N if slot < len(frame.arrows) else 0.0
            length = max(abs(force) * FORCE_SCALE_m_per_N, 1e-6)
            # rel 1e-9: the page keeps float64 values; a wrong scale or a head counted twice is O(1) off.
            assert tip == pytest.approx(length, rel=1e-9)  # the head's apex at force x scale
            assert shaft + head == pytest.approx(length, rel=1e-9)
        # The arrow sits at the contact point.
        positions = track(clips[f"/forces/{slot}"], ".position")
        last = frames[-1].arrows[slot]
        np.testing.assert_allclose(positions[-1]["value"][:2], last.point_m, atol=1e-12)  # copied, not computed
    # The last frame's forces are the equilibrium's (which the tests of the solver prove).
    assert [a.label for a in frames[-1].arrows] == [f"link {link}" for link in wrapped[1]]


def test_overlay_title_and_cylinder(closing):
    _, page = closing
    assert "closing test" in page and "one line" in page and "mm per N" in page
    objects = [c for c in commands(page) if c.get("type") == "set_object"]
    assert any("cylinder_0" in c["path"] for c in objects)


def test_tour_has_eight_configurations(finger):
    frames, legend = tour_frames(finger, resolution=21)
    assert len(frames) == 16 and len(legend) == 8
    assert not any("no stable" in line for line in legend)
    # Each set is held: its two frames land on distinct animation frames, arrows and links alike.
    page = record(frames, [], title="tour")
    clips = animation_of(page)
    arrow_frames = [key["time"] for key in track(clips["/forces/0"], ".position")]
    link_frames = [key["time"] for key in track(clips[next(p for p in clips if p.endswith("/link_7"))],
                                                ".position")]
    assert arrow_frames == link_frames and len(set(arrow_frames)) == 16
    assert all(len(frame.arrows) == 3 for frame in frames)
    assert all(arrow.force_N > 0 for frame in frames for arrow in frame.arrows)  # stable configurations


def test_server_listens_on_localhost_only():
    meshcat = start_meshcat()
    assert meshcat.web_url().startswith("http://localhost:")
    port = meshcat.port()
    listening = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = open(table).read().splitlines()[1:]
        except FileNotFoundError:
            continue
        for line in lines:
            local, state = line.split()[1], line.split()[3]
            address, hex_port = local.split(":")
            if int(hex_port, 16) == port and state == "0A":  # LISTEN
                listening.append(address)
    loopback = {"0100007F", "00000000000000000000000001000000"}
    assert listening and set(listening) <= loopback, listening
    second = start_meshcat()  # a second run at the same time gets its own port
    assert second.port() != port


def test_diagram_svg_names_plant_and_tendon(tmp_path):
    result = write_diagram(tmp_path / "diagram.svg")
    if shutil.which("dot") is None:
        pytest.skip("graphviz is not installed (the setup command installs it)")
    svg = (tmp_path / "diagram.svg").read_text()
    assert "<svg" in svg and "plant" in svg and "tendon_source" in svg and "meshcat_visualizer" in svg
    assert result["dot"] is None


def test_diagram_without_graphviz_writes_dot(tmp_path, monkeypatch):
    monkeypatch.setattr(shutil, "which", lambda name: None)
    result = write_diagram(tmp_path / "diagram.svg")
    assert result["svg"] is None and "graphviz" in result["message"]
    assert "tendon_source" in (tmp_path / "diagram.dot").read_text()


def test_record_cli(capsys, tmp_path):
    out = tmp_path / "configuration.html"
    code = main(["record", "configuration", "--q", "0.2,0,0,0,0.74,0,0.74", "--contacts", "2,6,7",
                 "--out", str(out), "--json"])
    assert code == 0 and out.exists()
    clips = animation_of(out.read_text())
    assert "/forces/2/press/shaft" in clips
    for argv, message in ([["record", "closing", "--out", str(out)], "needs an object"],
                          [["record", "tour", "--out", str(tmp_path / "t.txt")], ".html"],
                          [["diagram", "--out", str(tmp_path / "d.png")], ".svg"]):
        assert main(argv) == 2
        assert message in capsys.readouterr().err


# -- shapes: every object is drawn as its shape, at its pose ------------------------------------------


def _obj_vertices(path) -> np.ndarray:
    """The vertices of an OBJ file, read here (not by the project's reader)."""
    return np.array([[float(v) for v in line.split()[1:4]] for line in open(path) if line.startswith("v ")])


def _object_commands(page: str, kind: str) -> list[dict]:
    return [c for c in commands(page) if c.get("type") == "set_object" and c["path"].endswith(f"/{kind}_0")]


@pytest.fixture(scope="module")
def shaped_objects():
    from pydrake.math import RigidTransform, RollPitchYaw

    from drake_hand.physics.geometry import shapes

    return {
        "sphere": shapes.GraspObject(shapes.Sphere(0.025), [0.045, 0.04, 0.0], 0.1),
        "box": shapes.GraspObject(shapes.Box((0.04, 0.03, 0.05)), RigidTransform(RollPitchYaw(0.0, 0.0, 0.3),
                                                                                  [0.045, 0.045, 0.0]), 0.1),
        "mesh": shapes.GraspObject(shapes.ConvexMesh("package://drake_hand/objects/mug.obj"),
                                   RigidTransform(RollPitchYaw(np.pi / 2, 0.0, 0.0), [0.04, 0.07, 0.0]), 0.3),
    }


def _quaternion_wxyz(rotation: np.ndarray) -> np.ndarray:
    """w, x, y, z of a rotation matrix (Shepperd's formula for w > 0), computed here."""
    w = 0.5 * np.sqrt(1.0 + np.trace(rotation))
    return np.array([w, (rotation[2, 1] - rotation[1, 2]) / (4 * w), (rotation[0, 2] - rotation[2, 0]) / (4 * w),
                     (rotation[1, 0] - rotation[0, 1]) / (4 * w)])


@pytest.mark.parametrize("kind", ["sphere", "box", "mesh"])
def test_recording_draws_the_shape_at_its_pose(finger, shaped_objects, kind):
    """The page holds the object's own geometry (a sphere of its radius, a box of its edges, the mesh's
    vertices as the OBJ file has them) and animates it at its pose."""
    obj = shaped_objects[kind]
    frames = [Frame(0.0, np.zeros(7), ()), Frame(0.5, np.full(7, 0.1), (Arrow((0.03, 0.012), (0.0, 1.0), 0.4),))]
    page = record(frames, [obj], title=f"a {kind}")
    (command,) = _object_commands(page, kind)
    (geometry,) = command["object"]["geometries"]
    if kind == "sphere":
        assert geometry["type"] == "SphereGeometry" and geometry["radius"] == pytest.approx(0.025, rel=1e-12)
    elif kind == "box":
        assert geometry["type"] == "BoxGeometry"
        assert [geometry[k] for k in ("width", "height", "depth")] == pytest.approx([0.04, 0.03, 0.05], rel=1e-12)
    else:
        positions = geometry["data"]["attributes"]["position"]
        drawn = np.frombuffer(positions["array"].data, dtype=np.float32).reshape(-1, 3)
        expected = _obj_vertices("models/objects/mug.obj")
        # Every vertex of the file is drawn (float32: 1e-7 m on a 0.1 m mug), and nothing else.
        gaps = np.linalg.norm(drawn[:, None, :] - expected[None, :, :], axis=2)
        assert gaps.min(axis=1).max() < 1e-6 and gaps.min(axis=0).max() < 1e-6
    # The object's body is animated at X_WO (its geometry sits at the body's origin).
    clips = animation_of(page)
    body = next(path for path in clips if path.endswith(f"/{kind}_0") and "visualizer" in path)
    position = track(clips[body], ".position")[-1]["value"]
    np.testing.assert_allclose(position, obj.p_WO, atol=1e-12)
    quaternion = track(clips[body], ".quaternion")[-1]["value"]  # three.js order: x, y, z, w
    wxyz = _quaternion_wxyz(np.asarray(obj.R_WO))
    np.testing.assert_allclose(np.sign(quaternion[3]) * np.array([quaternion[3], *quaternion[:3]]), wxyz, atol=1e-9)


def test_hand_recording_draws_a_box_and_follows_its_rotation(shaped_objects):
    """A box in the hand: its geometry, and each frame's pose R_now = object_rotation @ R_placed."""
    from pydrake.math import RigidTransform, RotationMatrix

    from drake_hand.physics.geometry import shapes
    from drake_hand.physics.model.hand import load_hand
    from drake_hand.viz.hand_recording import HandFrame, record_hand

    hand = load_hand()
    box = shapes.GraspObject(shapes.Box((0.03, 0.04, 0.08)), RigidTransform([0.02, 0.0, hand.palm_box_m[2][1] + 0.03]),
                             0.1)
    turn = np.array([[np.cos(0.2), -np.sin(0.2), 0.0], [np.sin(0.2), np.cos(0.2), 0.0], [0.0, 0.0, 1.0]])
    q = {digit.name: np.zeros(digit.finger.num_links) for digit in hand.digits}
    frames = [HandFrame(0.0, q, tuple(box.p_WO), ()), HandFrame(0.1, q, (0.02, 0.001, float(box.p_WO[2])), (), turn)]
    page = record_hand(frames, box, title="box in hand")
    (command,) = _object_commands(page, "box")
    assert [command["object"]["geometries"][0][k] for k in ("width", "height", "depth")] == \
        pytest.approx([0.03, 0.04, 0.08], rel=1e-12)
    clips = animation_of(page)
    body = next(path for path in clips if path.endswith("/box_0") and "visualizer" in path)
    quaternion = track(clips[body], ".quaternion")[-1]["value"]
    np.testing.assert_allclose(np.sign(quaternion[3]) * np.array([quaternion[3], *quaternion[:3]]),
                               _quaternion_wxyz(turn), atol=1e-9)  # R_placed is the identity here
    np.testing.assert_allclose(track(clips[body], ".position")[-1]["value"], [0.02, 0.001, box.p_WO[2]], atol=1e-12)
    assert RotationMatrix(turn).IsValid()


def test_record_closing_on_a_sphere_cli(capsys, tmp_path):
    """record closing --object: the page draws the sphere, and every arrow of the closing points from its
    contact point at the sphere's centre (the normal of a sphere; the arrow's start lies on the finger)."""
    out = tmp_path / "sphere.html"
    code = main(["record", "closing", "--object", "sphere,0.05", "--center", "0.045,0.04", "--frames", "6",
                 "--out", str(out), "--json"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert json.loads(captured.out)["objects"][0]["shape"] == {"kind": "sphere", "radius_m": 0.025, "diameter_m": 0.05}
    page = out.read_text()
    (command,) = _object_commands(page, "sphere")
    assert command["object"]["geometries"][0]["radius"] == pytest.approx(0.025, rel=1e-12)
    clips = animation_of(page)
    assert "/forces/0" in clips  # the closing touches the sphere
    for key in track(clips["/forces/0"], ".position")[-1:]:
        start = np.asarray(key["value"])
        toward = np.array([0.045, 0.04, 0.0]) - start
        quaternion = track(clips["/forces/0"], ".quaternion")[-1]["value"]
        x, y, z, w = quaternion
        drawn_z = np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])  # R e_z
        np.testing.assert_allclose(drawn_z, toward / np.linalg.norm(toward), atol=1e-9)
    for argv, message in ([["record", "tour", "--object", "sphere,0.05", "--out", str(out)], "draws no object"],
                          [["record", "closing", "--object", "box,0.04,0.03,0.05", "--center", "0.045,0.045",
                            "--mu", "0.3", "--out", str(tmp_path / "b.html")], "friction 'cone'"]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert len(err.strip().splitlines()) == 1 and message in err, err
    assert not (tmp_path / "b.html").exists()


def test_fem_recording_draws_its_cylinder_and_one_surface_per_frame():
    """The FEM recording on the one Meshcat path: the cylinder as a shape of its radius (as long as the
    finger is wide), one triangle mesh per frame and segment (the tetrahedron's 4 faces), each visible in
    its own frame only."""
    from pydrake.math import RigidTransform

    from drake_hand.fem.mesh import TetMesh
    from drake_hand.viz.fem_recording import record_fem_closing

    nodes = np.array([[0.0, 0.0, 0.0], [0.01, 0.0, 0.0], [0.0, 0.01, 0.0], [0.0, 0.0, 0.01]])
    mesh = TetMesh(nodes, np.array([[0, 1, 2, 3]]), (1, 1, 1))
    boxes = {"distal": (RigidTransform([0.005, 0.0, 0.0]), (0.01, 0.004, 0.012))}
    snapshots = [{"nodes_m": {"proximal": (nodes + [0.001 * k, 0.0, 0.0]).T}, "parts": {"distal": RigidTransform()}}
                 for k in range(3)]
    page = record_fem_closing(snapshots, {"proximal": mesh}, boxes, Cylinder(0.06, (0.04, 0.045)), title="fem")
    (cylinder,) = [c for c in commands(page) if c.get("type") == "set_object" and c["path"] == "/fem/cylinder"]
    geometry = cylinder["object"]["geometries"][0]
    assert geometry["type"] == "CylinderGeometry" and geometry["radiusTop"] == pytest.approx(0.03, rel=1e-12)
    assert geometry["height"] == pytest.approx(0.012, rel=1e-12)
    surfaces = [c for c in commands(page) if c.get("type") == "set_object" and "/fem/segments/proximal/" in c["path"]]
    assert len(surfaces) == 3
    clips = animation_of(page)
    for k in range(3):
        visible = {key["time"]: key["value"] for key in track(clips[f"/fem/segments/proximal/frame_{k}"], ".visible")}
        assert [t for t, shown in visible.items() if shown] == [k]  # key times are frame numbers
    assert "fem" in page and "FEM segments" in page


def test_hand_record_of_a_box_cli(capsys, tmp_path):
    """hand record --object: the SAP grasp of a box, replayed with the box drawn (its edge lengths) and moved
    as the samples say (fixed: where it was placed, the record's own position)."""
    out = tmp_path / "box.html"
    code = main(["hand", "record", "--object", "box,0.04,0.06,0.1", "--out", str(out), "--json"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    data = json.loads(captured.out)
    page = out.read_text()
    (command,) = _object_commands(page, "box")
    assert [command["object"]["geometries"][0][k] for k in ("width", "height", "depth")] == \
        pytest.approx([0.04, 0.06, 0.1], rel=1e-12)
    clips = animation_of(page)
    body = next(path for path in clips if path.endswith("/box_0") and "visualizer" in path)
    positions = track(clips[body], ".position")
    # Meshcat's recording keeps one key per 1/64 s: the 10 ms samples share some.
    assert 1 < len(positions) <= data["frames"]
    placed = data["simulation"]["object"]["position_m"]
    assert all(np.allclose(key["value"], placed, atol=1e-12) for key in positions)
