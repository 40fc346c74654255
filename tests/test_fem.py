"""Soft segments in FEM (drake_hand.fem): meshes, materials, the PRB fit, the clamped cantilever
against the Timoshenko beam, the CLI's bad input, the cached results."""

import json
import math

import numpy as np
import pytest

from drake_hand.cli import main
from drake_hand.errors import InputError
from drake_hand.fem.materials import POLYMERS, gent_youngs_modulus_Pa
from drake_hand.fem.mesh import box_mesh
from drake_hand.fem.prb import arc_tip_moment, elastica_tip_force, fit_prb
from drake_hand.fem.segment import Segment, bend_segment
from drake_hand.physics.model.finger import models_directory

# -- meshes and materials -------------------------------------------------------------------------


def test_box_mesh_fills_the_box_with_positive_tetrahedra():
    dut = box_mesh(0.044, 0.008, 0.016, 3)
    volumes = dut.volumes_m3()
    assert np.all(volumes > 0)  # Drake's orientation
    # The tetrahedra tile the box: their volumes add up to L h b (to round-off).
    assert math.isclose(volumes.sum(), 0.044 * 0.008 * 0.016, rel_tol=1e-12)
    nx, ny, nz = dut.divisions
    assert ny == 3 and dut.num_nodes == (nx + 1) * (ny + 1) * (nz + 1) and dut.num_elements == 6 * nx * ny * nz
    # Conforming: every interior triangle is shared by exactly two tetrahedra, every boundary one by one,
    # and the boundary triangles' area is the box's surface.
    faces = {}
    for tet in dut.tetrahedra:
        for drop in range(4):
            key = tuple(sorted(np.delete(tet, drop)))
            faces[key] = faces.get(key, 0) + 1
    assert set(faces.values()) <= {1, 2}
    boundary = np.array([key for key, count in faces.items() if count == 1])
    p = dut.nodes_m[boundary]
    area = 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1).sum()
    assert math.isclose(area, 2 * (0.044 * 0.008 + 0.044 * 0.016 + 0.008 * 0.016), rel_tol=1e-12)


@pytest.mark.parametrize("length, thickness, width, resolution", [(0.0, 0.008, 0.016, 2), (0.044, -1.0, 0.016, 2),
                                                                  (0.044, 0.008, 0.016, 0),
                                                                  (0.044, 0.008, 0.016, 400)])
def test_box_mesh_refuses_what_it_cannot_mesh(length, thickness, width, resolution):
    with pytest.raises(InputError):
        box_mesh(length, thickness, width, resolution)


def test_gent_modulus_of_the_article_polymers():
    # Gent (1958) tabulates E ~ 3.6 MPa at Shore 60A and ~21 MPa at 90A; the relation grows with S.
    assert POLYMERS["polymer-2"].youngs_modulus_Pa == pytest.approx(3.6e6, rel=0.01)
    assert POLYMERS["polymer-1"].youngs_modulus_Pa == pytest.approx(20.8e6, rel=0.01)
    assert np.all(np.diff([gent_youngs_modulus_Pa(s) for s in range(10, 100, 10)]) > 0)
    with pytest.raises(InputError):
        gent_youngs_modulus_Pa(100.0)


# -- the PRB fit on exact beams -------------------------------------------------------------------


def test_elastica_small_load_is_the_linear_beam():
    EI, L, F = 2.0, 0.5, 1e-4
    a, b, theta = elastica_tip_force(F, length_m=L, bending_stiffness_Nm2=EI)
    assert b == pytest.approx(F * L**3 / (3 * EI), rel=1e-4)  # Euler-Bernoulli; nonlinearity ~ (b/L)^2
    assert theta == pytest.approx(F * L**2 / (2 * EI), rel=1e-4)
    assert a == pytest.approx(L, abs=1e-6 * L)


def test_prb_fit_of_the_elastica_gives_howells_values():
    # Howell, Compliant Mechanisms (2001), section 5.3: gamma = 0.8517, K_Theta = 2.65 (2.61-2.68) for a
    # tip force perpendicular to the beam, fitted up to Theta ~ 64 deg; our loads reach Theta ~ 57 deg.
    EI, L = 1.0, 1.0
    loads = np.linspace(5 / 6, 5, 6)
    tips = np.array([elastica_tip_force(v, length_m=L, bending_stiffness_Nm2=EI)[:2] for v in loads])
    dut = fit_prb(tips, loads, "force", length_m=L, bending_stiffness_Nm2=EI)
    assert dut.gamma == pytest.approx(0.8517, abs=0.01)
    assert dut.K_theta == pytest.approx(2.65, abs=0.05)
    assert dut.max_position_error < 0.005  # Howell: tip position within 0.5 % of L


def test_prb_fit_of_the_circular_arc_gives_howells_moment_values():
    # Howell's end-moment PRB: gamma = 0.7346, K_Theta = 2.0643 (c_theta = 1.5164).
    EI, L = 1.0, 1.0
    loads = np.linspace(0.25, 1.5, 6)
    tips = np.array([arc_tip_moment(v, length_m=L, bending_stiffness_Nm2=EI)[:2] for v in loads])
    dut = fit_prb(tips, loads, "moment", length_m=L, bending_stiffness_Nm2=EI)
    assert dut.gamma == pytest.approx(0.7346, abs=0.015)
    assert dut.K_theta == pytest.approx(2.0643, abs=0.06)


# -- Drake's FEM against the Timoshenko beam --------------------------------------------------------


def _timoshenko_m(force_N, L, h, b, E, nu):
    """delta = F L^3 / (3 E I) + F L / (k G A), Cowper's k = 10 (1 + nu) / (12 + 11 nu) of a rectangle."""
    inertia = b * h**3 / 12
    k = 10 * (1 + nu) / (12 + 11 * nu)
    return force_N * L**3 / (3 * E * inertia) + force_N * L / (k * E / (2 * (1 + nu)) * b * h)


def test_slender_cantilever_converges_to_timoshenko_from_below():
    # A slender cantilever (L/h = 11) under a tip force small enough to be linear (deflection ~ 1e-3 L).
    L, h, b, E, nu, F = 0.044, 0.004, 0.004, 3e6, 0.3, 2.5e-4
    segment = Segment(L, h, b, E, nu)
    expected = _timoshenko_m(F, L, h, b, E, nu)
    deflections = [bend_segment(segment, [F], resolution=n).states[0].tip_m[1] for n in (2, 3, 4)]
    # Displacement-based FEM is stiffer than the continuum (a lower bound on the compliance), and
    # refinement closes the gap monotonically; 0.5 % allows for SAP's regularised tip constraint.
    assert all(d < 1.005 * expected for d in deflections)
    assert deflections[0] < deflections[1] < deflections[2]
    # Linear tetrahedra lock in bending: at 4 elements through the thickness a slender beam reaches
    # 70-85 % of its deflection. The error falls between O(h) (pre-asymptotic, as measured here) and
    # O(h^2) (asymptotic), so the Richardson extrapolations of the two finest meshes with p = 2 and
    # p = 1 bracket the converged deflection: Timoshenko must lie between them (5 % slack each way).
    d3, d4 = deflections[1:]
    p2 = d4 + (d4 - d3) / ((4 / 3) ** 2 - 1)
    p1 = d4 + (d4 - d3) / ((4 / 3) - 1)
    assert 0.7 < d4 / expected < 0.85
    assert 0.95 * p2 < expected < 1.05 * p1


@pytest.mark.slow
def test_fem_prb_fit_of_a_slender_beam_gives_howells_values():
    # A slender cantilever (L/h = 20, the finger's modulus) at 2 elements through the thickness, tip force up to
    # F L^2 / (E I) = 5 (Theta ~ 57 deg, inside the range of Howell's fit).
    L, h, b, E, nu = 0.08, 0.004, 0.008, 4.3e6, 0.3
    segment = Segment(L, h, b, E, nu)
    EI = E * b * h**3 / 12
    loads = np.linspace(5 / 6, 5, 6) * EI / L**2
    small = 1e-3 * loads[-1]
    run = bend_segment(segment, [small, *loads], resolution=2)
    fit = fit_prb(run.tip_m[1:], run.loads[1:], "force", length_m=L, bending_stiffness_Nm2=EI)
    # gamma is a shape of the tip path, which locking (a uniform over-stiffness) barely changes: Howell's 0.8517
    # within 0.02 (the elastica's own fit over these loads gives 0.847).
    assert fit.gamma == pytest.approx(0.8517, abs=0.02)
    # K_Theta scales with the locked stiffness: divided by the small-load ratio to the Timoshenko beam it is
    # Howell's 2.65 within 5 % (the elastica's fit: 2.68).
    ratio = run.states[0].tip_m[1] / _timoshenko_m(small, L, h, b, E, nu)
    assert 0.4 < ratio < 0.7  # locked, as linear tetrahedra at 2 elements are
    assert fit.K_theta * ratio == pytest.approx(2.65, rel=0.05)


# -- the command line -------------------------------------------------------------------------------


@pytest.mark.parametrize("arguments, message", [
    (["--thickness", "0"], "thickness must be positive"),
    (["--poisson", "0.5"], "Poisson's ratio"),
    (["--resolution", "300"], "cannot mesh"),
    (["--length", "nan"], "--length"),
])
def test_fem_segment_bad_input_exits_2_with_one_line(arguments, message, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["fem", "segment", *arguments, "--out", str(out)]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and "Traceback" not in captured.err
    assert not out.exists()


def test_cached_segment_results_match_the_model():
    # The cached results the study reads were made from the current default finger's segment.
    from drake_hand.fem.study import model_chain

    chain = model_chain()
    for load in ("force", "moment"):  # (segment_slender.json is a beam of the model's modulus, not its segment)
        path = models_directory() / "fem" / f"segment_{load}.json"
        cached = json.loads(path.read_text())
        assert cached["segment"]["length_m"] == pytest.approx(chain["length_m"], rel=1e-12)
        assert cached["segment"]["thickness_m"] == pytest.approx(chain["beam"]["thickness_m"], rel=1e-12)
        assert cached["segment"]["youngs_modulus_Pa"] == pytest.approx(chain["beam"]["youngs_modulus_Pa"], rel=1e-12)
        assert cached["model_prb"]["stiffness_Nm_per_rad"] == pytest.approx(chain["stiffness_Nm_per_rad"])


# -- the finger closing ----------------------------------------------------------------------------------


@pytest.mark.slow
def test_coarse_fem_finger_touches_the_phalanges_the_prb_finger_touches():
    # The 60 mm cylinder 0.5 mm above the open finger's proximal phalanx: the PRB finger's equilibrium at 5 N
    # touches links 3, 5 and 7, one per phalanx (the README's example). Checked against the PRB solve itself.
    from drake_hand.fem.finger import fem_closing
    from drake_hand.physics.geometry.objects import Cylinder
    from drake_hand.physics.model.finger import load_finger
    from drake_hand.physics.statics.equilibrium import solve_equilibrium

    cylinder = Cylinder(0.06, (0.03, 0.0345))
    finger = load_finger()
    prb = solve_equilibrium(finger, [cylinder], 5.0)
    prb_phalanges = {finger.phalanx_of(link) for link in prb.contact_links}
    dut = fem_closing(cylinder, 5.0, resolution=2)
    touching = {entry["phalanx"] for entry in dut["states"][-1]["phalanges"] if entry["touching"]}
    assert touching == prb_phalanges
    # Every force is a push, below the tendon's (no phalanx can press harder than T r / l allows).
    assert all(0 <= entry["normal_force_N"] < 5.0 for entry in dut["states"][-1]["phalanges"])


def test_cached_closings_compare_fem_with_prb_on_three_cylinders():
    cached = json.loads((models_directory() / "fem" / "closing.json").read_text())
    assert len(cached["closings"]) >= 3
    for closing in cached["closings"]:
        final = closing["states"][-1]
        assert final["tendon_N"] == pytest.approx(cached["tendon_N"])
        for entry in final["phalanges"]:
            # The difference is what its name says, and no touching phalanx has a patch of zero or negative size.
            assert entry["difference_N"] == pytest.approx(entry["normal_force_N"] - entry["prb_normal_force_N"])
            assert (entry["patch_extent_m"] is not None) == entry["touching"]
            if entry["touching"]:
                assert 0 <= entry["patch_extent_m"] <= entry["phalanx_length_m"] + 0.01


def test_fem_segment_writes_its_json_and_figure(tmp_path, capsys):
    # One element through the thickness (28 nodes): seconds. The JSON's numbers are checked against the
    # model (its own PRB) and the beam formula, not against the FEM (the slow tests do that).
    out = tmp_path / "segment"
    assert main(["fem", "segment", "--resolution", "1", "--levels", "2", "--out", str(out), "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert (out / "fem_segment.png").is_file() and json.loads((out / "fem_segment.json").read_text()) == payload
    segment = payload["segment"]
    EI = segment["youngs_modulus_Pa"] * segment["width_m"] * segment["thickness_m"] ** 3 / 12
    assert payload["howell_stiffness_Nm_per_rad"] == pytest.approx(0.85 * 2.65 * EI / segment["length_m"])
    chain = payload["model_prb"]
    L = chain["length_m"]
    compliance = sum((L - x) ** 2 / k for x, k in zip(chain["joint_positions_m"], chain["stiffness_Nm_per_rad"]))
    assert chain["tip_compliance_m_per_N"] == pytest.approx(compliance)
    run = payload["resolutions"][0]
    assert run["nodes"] == 28 and len(run["path"]) == 2
    assert 0 < run["deflection_ratio"] < 1  # one linear tetrahedron through the thickness locks badly


def test_fem_report_section_states_only_what_the_cached_results_say(tmp_path):
    # The study's FEM section for the default finger (the study tests run another finger, for which the
    # section is skipped), checked by the study tests' own claim checker against fem.json.
    from test_study import claim_problems

    from drake_hand.report.claims import Facts
    from drake_hand.report.document import Report
    from drake_hand.report.fem import fem_part

    report, timings = Report("FEM"), {}
    fem_part(tmp_path, report, Facts(tmp_path), timings)
    (tmp_path / "report.md").write_text(report.markdown())
    (tmp_path / "claims.json").write_text(json.dumps(report.claims))
    assert "fem_s" in timings  # the section was written, not skipped
    assert all((tmp_path / name).is_file() for name in ("fem.json", "fem_segment_force.png", "fem_closing.png"))
    assert claim_problems(tmp_path) == []
