"""The study: reduction check, resumable placement maps, and a complete report folder."""

import dataclasses
import json
import re

import numpy as np
import pytest

from drake_hand.cli import main
from drake_hand.physics.closed_form import contact_forces
from drake_hand.physics.equilibrium import solve_equilibrium
from drake_hand.physics.objects import Cylinder
from drake_hand.report.study import StudySettings, run_study
from drake_hand.studies.placement import PlacementGrid, placement_map
from drake_hand.studies.reduction_check import true_verdict


def test_stiff_prb_finger_makes_elastic_the_truth(finger):
    """With PRB joints 100x stiffer the full equilibrium with pins confirms the 'elastic' prediction."""
    stiff = dataclasses.replace(finger, stiffness_Nm_per_rad=np.where(
        finger.elastic, finger.stiffness_Nm_per_rad, 100 * finger.stiffness_Nm_per_rad))
    q = np.zeros(7)
    q[0], q[4], q[6] = 0.2, 0.74, 0.74
    assert contact_forces(stiff, q, (2, 6, 7), 5.0, reduction="elastic", on_surface=True).stable
    verdict = true_verdict(stiff, q, (2, 6, 7), (0.5, 0.5, 0.5), 5.0)
    assert verdict.true_stable and verdict.predicted_stable["elastic"]
    np.testing.assert_allclose(verdict.true_forces_N, verdict.predicted_forces_N["elastic"], rtol=0.05)


def test_placement_map_resumes_and_leaves_no_partial(finger, tmp_path):
    grid = PlacementGrid(0.06, np.array([0.03, 0.045]), np.array([0.0005, 0.0105]))
    # Run once, then fake an interruption: keep the header and one point (altered, to see that it is
    # reused rather than recomputed) and a line cut short.
    placement_map(finger, grid, 5.0, tmp_path, workers=1, progress=False)
    partial = tmp_path / "placement_D60mm.partial.jsonl"
    assert not partial.exists()
    header = _header_of(finger, grid, 5.0, tmp_path)
    fake = {"x_m": 0.03, "height_m": 0.0005, "center_m": [0.03, 0.0345], "contacts": [4], "forces_N": [9.0],
            "every_phalanx": False, "error": ""}
    partial.write_text(json.dumps({"header": header}) + "\n" + json.dumps(fake) + "\n" + '{"x_m": 0.045, "hei')
    points = placement_map(finger, grid, 5.0, tmp_path, workers=1, progress=False)
    assert not partial.exists()
    assert points[0].contacts == (4,) and points[0].forces_N == (9.0,)  # resumed, not recomputed
    direct = solve_equilibrium(finger, [Cylinder(0.06, points[1].center_m)], 5.0)
    assert points[1].contacts == direct.contact_links  # computed, and as the solver says
    saved = json.loads((tmp_path / "placement_D60mm.json").read_text())
    assert [p["label"] for p in saved["points"]] == [p.label for p in points]
    # A partial file of another tension is not reused.
    partial.write_text(json.dumps({"header": {**header, "tendon_N": 1.0}}) + "\n" + json.dumps(fake) + "\n")
    points = placement_map(finger, grid, 5.0, tmp_path, workers=1, progress=False)
    assert points[0].contacts != (4,)


def _header_of(finger, grid, tendon, folder):
    """The header placement_map writes, captured by interrupting a run after its first point."""
    import drake_hand.studies.placement as placement

    partial = folder / "placement_D60mm.partial.jsonl"
    original = placement.parallel_map

    def interrupted(*args, **kwargs):
        for index, point in enumerate(original(*args, **kwargs)):
            yield point
            if index == 0:
                raise KeyboardInterrupt

    placement.parallel_map = interrupted
    try:
        with pytest.raises(KeyboardInterrupt):
            placement_map(finger, grid, tendon, folder, workers=1, progress=False)
    finally:
        placement.parallel_map = original
    lines = partial.read_text().splitlines()
    assert len(lines) == 2  # the header and the one finished point: an interruption keeps them
    return json.loads(lines[0])["header"]


@pytest.fixture(scope="module")
def report_folder(finger, tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    settings = StudySettings(resolution=21, samples_per_region=1, crosscheck_samples=2, sweep_points=3,
                             quick_placement=True, simulations=1)
    summary = run_study(finger, out, settings, progress=False)
    return out, summary


def test_report_folder_is_complete(report_folder):
    out, summary = report_folder
    expected = ["report.md", "report.html", "regions.json", "regions.csv", "ranking.png", "reduction_check.json",
                "placement_D60mm.png", "placement_D84mm.png", "placement_D60mm.json", "placement_D84mm.csv",
                "sweep.png", "sweep.csv", "crosscheck.csv", "crosscheck_placements.json", "simplifications.json",
                "summary.json", "recording_tour.html", "recording_closing.html", "plan_267.png", "plan_267.json",
                "design.png", "design.json", "identify.png", "identify.json"] + [
                    f"regions_{p}_T{t}.png" for p in ("pip-dip", "positions") for t in (4, 5)]
    missing = [name for name in expected if not (out / name).exists()]
    assert not missing
    assert not list(out.glob("*.part*")) and not list(out.glob("*.partial.jsonl"))
    markdown = (out / "report.md").read_text()
    figures = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", markdown)
    assert all((out / name).exists() for name in figures)
    html = (out / "report.html").read_text()
    assert html.count("data:image/png;base64,") == len(figures)  # every figure embedded
    assert 'href="recording_tour.html"' in html and "(recording_closing.html)" in markdown


def test_report_numbers_match_regions_json(report_folder):
    out, _ = report_folder
    regions = json.loads((out / "regions.json").read_text())
    assert len(regions) == 64
    assert all({"contacts", "tendon_N", "reduction", "plane", "stable_fraction", "stable_area"} <= set(r)
               for r in regions)
    markdown = (out / "report.md").read_text()
    table = markdown.split("| set | pip-dip elastic T=4")[1].split("\n\n")[0].splitlines()[2:]
    columns = [(p, red, t) for p in ("pip-dip", "positions") for red in ("elastic", "contact") for t in (4.0, 5.0)]
    lookup = {(tuple(r["contacts"]), r["plane"], r["reduction"], r["tendon_N"]): r["stable_area"] for r in regions}
    for line in table:
        cells = [cell.strip() for cell in line.strip("|").split("|")]
        contacts = tuple(int(v) for v in cells[0].strip("{}").split(","))
        for cell, (plane, reduction, tendon) in zip(cells[1:], columns):
            assert float(cell) == pytest.approx(lookup[(contacts, plane, reduction, tendon)], rel=1e-3, abs=1e-12)


def test_study_cli_errors(capsys, tmp_path):
    code = main(["study", "--out", str(tmp_path), "--workers", "0"])
    assert code == 2 and "--workers must be >= 1" in capsys.readouterr().err
    blocker = tmp_path / "file"
    blocker.write_text("")
    code = main(["study", "--out", str(blocker), "--quick"])
    assert code == 2 and "not a folder" in capsys.readouterr().err
