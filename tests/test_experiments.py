"""The article's experiments: claims recomputed from the files written, seeded random placements,
unreachable targets and untouchable diameters.

The claims are re-derived here from the JSON files the run wrote, with this file's own reading of
each claim (not the predicates of drake_hand.studies.experiments), so a verdict the table shows is
one the data gives.
"""

import csv
import json
import math

import numpy as np
import pytest
from claims_reference import sentence, variant_verdicts

from drake_hand.article import RECOMMENDED_SET, SEC41_MODEL_FORCES_N, SEC52_DIAMETER_m
from drake_hand.cli import main
from drake_hand.errors import InputError
from drake_hand.physics.geometry.objects import Cylinder
from drake_hand.physics.quasistatic.finger import QuasistaticParameters, QuasistaticSolver
from drake_hand.report.experiments import ExperimentSettings, article_planner, run_experiments
from drake_hand.studies.experiments import (
    PlannedPlacement,
    check_diameters,
    evaluate_claims,
    grasp_histories,
    random_placements,
    random_vs_planned,
)
from drake_hand.studies.placement import PLACEMENT_HEIGHT_m, placement_box

# A sensor reads force above 0.05 N (the claims' stated resolution; an independent copy of the number).
PRESSED = 0.05
TINY = ExperimentSettings(diameters_m=(SEC52_DIAMETER_m,), random_count=3, steps=20, regions_resolution=21,
                          plan_seed_grid=(3, 2), plan_programs=1, workers=1,
                          sim_time_step_s=1e-3, sim_hold_s=0.3)


@pytest.fixture(scope="module")
def folder(finger, tmp_path_factory):
    out = tmp_path_factory.mktemp("experiments")
    run_experiments(finger, out, TINY, progress=False)
    return out


def _read(folder, name):
    return json.loads((folder / name).read_text())


def test_folder_holds_every_file_and_well_formed_claims(folder, finger):
    for name in ("claims.json", "claims.csv", "fig5_pins.json", "fig5_pins.csv", "fig5_pins.png", "regions.json",
                 "fig7_grasps.json", "fig7_quasistatic.png", "fig7_motor.png", "fig7_simulation.png",
                 "fig8_random.json", "fig8_random.csv", "fig8_random.png", "experiments.md", "experiments.html"):
        assert (folder / name).stat().st_size > 0, name
    claims = _read(folder, "claims.json")
    assert len({c["id"] for c in claims}) == len(claims)
    assert not any("/" in c["id"] for c in claims)  # one verdict per sentence, variants nested
    for claim in claims:
        assert {"id", "section", "kind", "quote", "claim", "tolerance", "model", "verdict", "evidence", "rule",
                "variants"} <= set(claim)
        assert claim["verdict"] in ("supported", "contradicted", "untestable")
        assert claim["kind"] == ("model" if claim["section"].startswith("4") else "experiment")
        assert claim["model"] == finger.model and claim["evidence"]
        # The sentence's rule over its variants, recomputed here.
        testable = {v["verdict"] for v in claim["variants"]} - {"untestable"}
        expected = testable.pop() if len(testable) == 1 else "untestable"
        assert claim["verdict"] == expected, claim["id"]
    with open(folder / "claims.csv", newline="") as stream:
        assert [row["verdict"] for row in csv.DictReader(stream)] == [c["verdict"] for c in claims]
    markdown = (folder / "experiments.md").read_text()
    assert all(c["id"] in markdown for c in claims)


def _by_id(folder):
    return {c["id"]: c for c in _read(folder, "claims.json")}


def _every_verdict_follows_from_the_files(folder):
    """Every variant's verdict and every sentence's, recomputed by tests/claims_reference.py (its own
    reading of the thresholds and rules, not the predicates) from the files the run wrote."""
    claims = _by_id(folder)
    data = {"fig5": _read(folder, "fig5_pins.json"), "regions": _read(folder, "regions.json"),
            "fig7": _read(folder, "fig7_grasps.json"), "fig8": _read(folder, "fig8_random.json"),
            "finger": _read(folder, "settings.json")["finger"]}
    expected = variant_verdicts(data)
    assert set(expected) == set(claims)
    for claim_id, variants in expected.items():
        ours = {v["variant"]: v["verdict"] for v in claims[claim_id]["variants"]}
        assert ours == variants, claim_id
        assert claims[claim_id]["verdict"] == sentence(list(variants.values())), claim_id


def test_every_verdict_follows_from_the_files(folder):
    _every_verdict_follows_from_the_files(folder)


@pytest.mark.slow
def test_every_verdict_follows_from_the_files_on_the_article_finger(tmp_path):
    from drake_hand.physics.model.finger import load_finger

    run_experiments(load_finger("package://drake_hand/finger_article.sdf"), tmp_path, TINY, progress=False)
    _every_verdict_follows_from_the_files(tmp_path)


def _variant(claim, name):
    return next(v for v in claim["variants"] if v["variant"] == name)


def test_sec41_force_values_follow_from_the_pin_curves(folder):
    """The article's model outputs against the locked reading (the closed form) and the free one (the closing)."""
    claims, fig5 = _by_id(folder), _read(folder, "fig5_pins.json")
    claim = claims["sec41-force-values"]
    for reading, key in (("locked", "closed_form_contact_N"), ("free", "force_N")):
        verdicts = []
        for link, value in SEC41_MODEL_FORCES_N.items():
            curve = next((c for c in fig5["curves"] if c["link"] == link), None)
            if value is None or curve is None:
                continue
            if reading == "free" and (curve["error"] or any(curve["sliding"]) or max(curve["other_links_N"]) > PRESSED
                                      or (max(curve["force_N"]) > PRESSED and curve["force_N"][-1] <= PRESSED)):
                continue
            verdicts.append(abs(curve[key][-1] - value) <= 0.1 * value)
        expected = "untestable" if not verdicts else ("supported" if all(verdicts) else "contradicted")
        assert _variant(claim, reading)["verdict"] == expected, reading


def test_sec52_and_sec53_verdicts_follow_from_the_closings(folder):
    claims, fig7, fig8 = _by_id(folder), _read(folder, "fig7_grasps.json"), _read(folder, "fig8_random.json")
    for source in ("quasistatic-tension", "quasistatic-motor", "simulation"):
        runs = [r for r in fig7["runs"] if r["sensors"] == [1, 6, 7] and r["placement"] == "geometric"]
        verdicts = []
        for run in runs:
            history = next((h for h in run["histories"] if h["source"] == source), None)
            if history is None or history["error"]:
                continue
            f = np.array(history["forces_N"])
            if not np.any(f[:, [0, 5, 6]] > PRESSED):
                continue
            verdicts.append(np.max(f[:, 5]) <= PRESSED)   # link 6's sensor only
        expected = "untestable" if not verdicts else ("supported" if all(verdicts) else "contradicted")
        assert _variant(claims["sec52-167-link6-unloaded"], f"geometric/{source}")["verdict"] == expected
        runs = [r for r in fig7["runs"] if r["sensors"] == list(RECOMMENDED_SET) and r["placement"] == "geometric"]
        verdicts = []
        for run in runs:
            history = next((h for h in run["histories"] if h["source"] == source), None)
            if history is None or history["error"]:
                continue
            trio = np.array(history["forces_N"])[:, [1, 5, 6]]
            together = np.flatnonzero(np.all(trio > PRESSED, axis=1))
            verdicts.append(bool(len(together)) and bool(np.all(trio[together[0]:] > PRESSED)))
        expected = "untestable" if not verdicts else ("supported" if all(verdicts) else "contradicted")
        assert _variant(claims["sec52-267-all-pressed"], f"geometric/{source}")["verdict"] == expected
    counts = [len(o["contacts"]) for e in fig8 for o in e["random"] if not o["error"]]
    assert claims["sec53-random-one-contact"]["verdict"] == (
        "supported" if np.median(counts) == 1 else "contradicted")
    # Every contact counted is pressed at the sensor resolution.
    assert all(f > PRESSED for e in fig8 for o in e["random"] for f in o["forces_N"])


def test_random_placements_are_reproducible_from_the_seed(finger):
    first = random_placements(finger, 0.06, 5, seed=7)
    assert first == random_placements(finger, 0.06, 5, seed=7)
    assert first != random_placements(finger, 0.06, 5, seed=8)
    # Inside the placement box, whatever the seed (the box comes from the model's parameters).
    (x_lo, x_hi), (y_lo, y_hi) = placement_box(finger, 0.06)
    assert all(x_lo <= x <= x_hi and y_lo <= y <= y_hi for x, y in first)
    plan = PlannedPlacement(0.06, RECOMMENDED_SET, False, first[0], message="stub")
    runs = [random_vs_planned(finger, [plan], count=2, seed=3, workers=1, progress=False)[0] for _ in range(2)]
    assert runs[0].random == runs[1].random
    # Each outcome is what the frictional closing itself gives at that centre.
    outcome = runs[0].random[0]
    direct = QuasistaticSolver([Cylinder(0.06, outcome.center_m)], QuasistaticParameters(mu=0.8, steps=40),
                               model=finger.model).close(5.0)
    assert outcome.contacts == tuple(link for link, f in direct.forces_by_link().items() if f > PRESSED)


def test_unreachable_target_is_untestable_with_the_reason(finger):
    def nothing(finger, diameter, target, tendon):
        return PlannedPlacement(diameter, target, False, None, message="no placement reaches it (stub)")

    grasps = grasp_histories(finger, nothing, diameters_m=(0.06,), sets=(RECOMMENDED_SET,), steps=15,
                             time_step_s=1e-3, hold_s=0.3, progress=False)
    planned = [run for run in grasps.runs if run.placement == "planned"]
    assert planned and all(not run.histories for run in planned)
    claims = {c.id: c for c in evaluate_claims({"fig7": grasps.as_dict()}, finger.model)}
    for source in ("quasistatic-tension", "simulation"):
        variant = next(v for v in claims["sec52-267-all-pressed"].variants if v.name == f"planned/{source}")
        assert variant.verdict == "untestable" and "no placement reaches it (stub)" in variant.evidence
    # 84 mm was not asked for: that is the reason given.
    assert "84 mm not among the diameters" in claims["sec52-167-84mm-link1-lost"].evidence
    # The parts not computed are untestable too, never an error.
    assert {c.verdict for c in claims.values() if c.section in ("4.1", "4.2", "5.3")} == {"untestable"}


def test_the_sensor_setup_is_tangent_to_the_three_sensor_links(finger):
    """Eq. (2)'s placement, checked with the finger's own face gaps at the set-up posture."""
    from drake_hand.physics.geometry.objects import Cylinder, face_gaps
    from drake_hand.studies.experiments import sensor_setup

    setup = sensor_setup(finger, 0.06, RECOMMENDED_SET)
    assert setup.found, setup.message
    gaps = face_gaps(finger, np.array(setup.posture_rad), [Cylinder(0.06, setup.center_m)]).gap_m
    assert all(abs(gaps[k - 1]) < 1e-4 for k in RECOMMENDED_SET)      # touching (0.1 mm)
    assert all(gaps[k - 1] > -1e-6 for k in range(1, 8) if k not in RECOMMENDED_SET)
    # On the default finger the proximal links 2-4 (33 mm) exceed the middle phalanx (26 mm): a cylinder
    # tangent to links 1 and 6 cannot reach link 7 (a = b > 33 mm > L_mid), so {1,6,7} has no set-up.
    assert not sensor_setup(finger, 0.06, (1, 6, 7)).found


def test_the_real_planner_answers_for_the_model(finger):
    """plan_placement behind the planner seam: an answer for the asked diameter and set, with its reason."""
    answer = article_planner(seed_grid=(3, 2), programs=1)(finger, 0.06, RECOMMENDED_SET, 5.0)
    assert answer.diameter_m == 0.06 and answer.target == RECOMMENDED_SET
    assert answer.achievable == (answer.contacts == RECOMMENDED_SET)
    assert answer.achievable or "not achievable" in answer.message


def test_diameters_the_finger_cannot_touch_are_refused(finger, tmp_path, capsys):
    for bad in (0.0, -0.06, math.nan, 3.0):
        with pytest.raises(InputError, match="diameter"):
            check_diameters(finger, [bad])
    assert check_diameters(finger, [0.06, 0.084]) == (0.06, 0.084)
    # At 5 mN no point of the freely closing finger moves by more than sum|q| * (finger length), below
    # the smallest lift of a placement above the palmar face: nothing can be touched.
    assert np.sum(finger.free_closing_angles(0.005)) * np.sum(finger.link_lengths_m) < PLACEMENT_HEIGHT_m[0]
    with pytest.raises(InputError, match="cannot touch a 60.0 mm cylinder"):
        check_diameters(finger, [0.06], tendon_N=0.005)
    # The command refuses before any work: status 2, one line.
    assert main(["experiments", "--quick", "--diameters", "0.06,0", "--out", str(tmp_path / "x")]) == 2
    error = capsys.readouterr().err
    assert len(error.strip().splitlines()) == 1 and "diameter" in error
    assert not (tmp_path / "x" / "claims.json").exists()


def test_command_prints_one_json_object_with_the_written_claims(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["experiments", "--quick", "--diameters", "0.084", "--random", "2", "--seed", "5", "--json",
                 "--out", str(out)]) == 0
    captured = capsys.readouterr()
    payload = json.loads(captured.out)  # stdout is one JSON object and nothing else
    assert payload["claims"] == json.loads((out / "claims.json").read_text())
    assert payload["settings"]["seed"] == 5 and payload["settings"]["random_count"] == 2
    assert sum(payload["verdicts"].values()) == len(payload["claims"])
    # Without a terminal, progress is a line per finished part on stderr.
    assert all(f"experiments: {part} done in" in captured.err for part in ("fig5", "regions", "fig7", "fig8"))
    # The human output (without --json) lists every claim with its verdict.
    from drake_hand.cli import COMMANDS

    COMMANDS["experiments"].show(payload)
    shown = capsys.readouterr().out
    assert all(claim["id"] in shown and claim["verdict"] in shown for claim in payload["claims"])
