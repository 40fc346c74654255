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

from drake_hand.article import RECOMMENDED_SET, SEC41_FORCES_N, SEC51_MEAN_ABS_ERROR_N, SEC52_DIAMETER_m
from drake_hand.cli import main
from drake_hand.errors import InputError
from drake_hand.physics.objects import Cylinder
from drake_hand.physics.quasistatic import QuasistaticParameters, QuasistaticSolver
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

# A contact carries force above 1 mN (the experiments' reading; an independent copy of the number).
PRESSED = 1e-3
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
    for claim in claims:
        assert set(claim) == {"id", "section", "claim", "model", "verdict", "evidence"}
        assert claim["verdict"] in ("supported", "contradicted", "untestable")
        assert claim["model"] == finger.model and claim["evidence"]
    with open(folder / "claims.csv", newline="") as stream:
        assert [row["verdict"] for row in csv.DictReader(stream)] == [c["verdict"] for c in claims]
    markdown = (folder / "experiments.md").read_text()
    assert all(c["id"] in markdown for c in claims)


def _by_id(folder):
    return {c["id"]: c for c in _read(folder, "claims.json")}


def test_sec41_verdicts_follow_from_the_pin_curves(folder):
    claims, fig5 = _by_id(folder), _read(folder, "fig5_pins.json")
    final = {curve["link"]: curve["force_N"][-1] for curve in fig5["curves"]}
    # The force at the end of the ramp is that of the last tendon step, which is the final tension.
    assert all(math.isclose(curve["tendon_N"][-1], fig5["tendon_final_N"]) for curve in fig5["curves"])

    def scale(link):
        return next((e for pair, e in SEC51_MEAN_ABS_ERROR_N.items() if link in pair),
                    max(SEC51_MEAN_ABS_ERROR_N.values()))

    within = all(abs(final[link] - value) <= scale(link) for link, value in SEC41_FORCES_N.items()
                 if value is not None)
    assert claims["sec41-force-values"]["verdict"] == ("supported" if within else "contradicted")
    best23 = min(final[2], final[3]) > max(f for link, f in final.items() if link not in (2, 3))
    assert claims["sec41-links23-best"]["verdict"] == ("supported" if best23 else "contradicted")
    # Pairs alike: the curves compared at the same tensions (both links were ramped on the same steps).
    alike = True
    for a, b in fig5["pairs"]:
        ca = next(c for c in fig5["curves"] if c["link"] == a)
        cb = next(c for c in fig5["curves"] if c["link"] == b)
        grid = np.linspace(fig5["tendon_onset_N"], fig5["tendon_final_N"], 21)
        gap = np.mean(np.abs(np.interp(grid, ca["tendon_N"], ca["force_N"]) - np.interp(grid, cb["tendon_N"],
                                                                                          cb["force_N"])))
        alike &= gap <= SEC51_MEAN_ABS_ERROR_N[(a, b)]
    assert claims["sec41-pairs-alike"]["verdict"] == ("supported" if alike else "contradicted")
    # Model error: the closed-form curve against the closing, from the onset on.
    agree = True
    for a, b in fig5["pairs"]:
        for link in (a, b):
            curve = next(c for c in fig5["curves"] if c["link"] == link)
            tendon = np.array(curve["tendon_N"])
            after = tendon >= fig5["tendon_onset_N"]
            error = np.mean(np.abs(np.array(curve["force_N"])[after] - np.array(curve["closed_form_contact_N"])[after]))
            agree &= error <= SEC51_MEAN_ABS_ERROR_N[(a, b)]
    assert claims["sec51-model-error"]["verdict"] == ("supported" if agree else "contradicted")


def test_sec42_verdicts_follow_from_the_regions(folder):
    claims, regions = _by_id(folder), _read(folder, "regions.json")
    for plane in ("pip-dip", "positions"):
        for reduction in ("elastic", "contact"):
            area = {(tuple(r["contacts"]), r["tendon_N"]): r["stable_area"] for r in regions
                    if r["plane"] == plane and r["reduction"] == reduction}
            sets = {s for s, _ in area}
            larger = all(area[(s, 5.0)] >= area[(s, 4.0)] for s in sets)
            assert claims[f"sec42-larger-tension/{reduction}/{plane}"]["verdict"] == (
                "supported" if larger else "contradicted")
            best = max(area[(s, 5.0)] for s in sets)
            first = math.isclose(area[(RECOMMENDED_SET, 5.0)], best, rel_tol=1e-9)
            assert claims[f"sec42-best-set/{reduction}/{plane}"]["verdict"] == (
                "supported" if first else "contradicted")
            with_one = np.mean([area[(s, 5.0)] for s in sets if 1 in s])
            without = np.mean([area[(s, 5.0)] for s in sets if 1 not in s])
            assert claims[f"sec42-avoid-link1/{reduction}/{plane}"]["verdict"] == (
                "supported" if with_one < without else "contradicted")


def test_sec52_and_sec53_verdicts_follow_from_the_closings(folder):
    claims, fig7, fig8 = _by_id(folder), _read(folder, "fig7_grasps.json"), _read(folder, "fig8_random.json")
    for source in ("quasistatic-tension", "quasistatic-motor", "simulation"):
        for target, claim_id in (((1, 6, 7), f"sec52-167-link6-unloaded/{source}"),
                                 (RECOMMENDED_SET, f"sec52-267-all-pressed/{source}")):
            runs = [r for r in fig7["runs"] if tuple(r["planned"]["target"]) == tuple(target)]
            reached = [r for r in runs if r["planned"]["achievable"]]
            claim = claims[claim_id]
            if not reached:
                # An unreachable target is untestable, and says why: the planner's own message.
                assert claim["verdict"] == "untestable"
                assert all(r["planned"]["message"] in claim["evidence"] for r in runs)
                continue
            forces = [np.array(next(h for h in r["histories"] if h["source"] == source)["forces_N"])
                      for r in reached]
            if target == (1, 6, 7):
                holds = all(np.max(f[:, 5]) <= PRESSED for f in forces)
            else:
                holds = True
                for f in forces:
                    trio = f[:, [1, 5, 6]]
                    together = np.flatnonzero(np.all(trio > PRESSED, axis=1))
                    holds &= bool(len(together)) and bool(np.all(trio[together[0]:] > PRESSED))
            assert claim["verdict"] == ("supported" if holds else "contradicted")
    rows = [(len(e["planned_outcome"]["contacts"]), np.mean([len(o["contacts"]) for o in e["random"]]))
            for e in fig8 if e["planned_outcome"]]
    if rows:
        assert claims["sec53-planned-more-contacts"]["verdict"] == (
            "supported" if all(p > m for p, m in rows) else "contradicted")
    counts = [len(o["contacts"]) for e in fig8 for o in e["random"]]
    assert claims["sec53-random-one-contact"]["verdict"] == (
        "supported" if np.median(counts) == 1 else "contradicted")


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

    grasps = grasp_histories(finger, nothing, diameters_m=(0.06,), progress=False)
    assert all(not run.histories for run in grasps.runs)
    claims = {c.id: c for c in evaluate_claims({"fig7": grasps.as_dict()}, finger.model)}
    for source in ("quasistatic-tension", "simulation"):
        for claim_id in (f"sec52-167-link6-unloaded/{source}", f"sec52-267-all-pressed/{source}"):
            assert claims[claim_id].verdict == "untestable"
            assert "no placement reaches it (stub)" in claims[claim_id].evidence
    # 84 mm was not asked for: that is the reason given.
    assert "84 mm not among the diameters" in claims["sec52-167-84mm-link1-lost/simulation"].evidence
    # The parts not computed are untestable too, never an error.
    assert {c.verdict for c in claims.values() if c.section in ("4.1", "4.2", "5.3")} == {"untestable"}


def test_a_reached_target_gets_a_computed_verdict(finger):
    """A planner that claims {2,6,7} at a placement: the verdict is the closing's, whatever it is."""
    (x_lo, x_hi), (y_lo, _) = placement_box(finger, 0.06)
    center = (0.5 * (x_lo + x_hi), y_lo + 0.002)

    def claims_it(finger, diameter, target, tendon):
        return PlannedPlacement(diameter, target, True, center, message="")

    grasps = grasp_histories(finger, claims_it, diameters_m=(0.06,), sets=(RECOMMENDED_SET,), steps=15,
                             time_step_s=1e-3, hold_s=0.3, progress=False)
    claim = next(c for c in evaluate_claims({"fig7": grasps.as_dict()}, finger.model)
                 if c.id == "sec52-267-all-pressed/quasistatic-tension")
    forces = grasps.runs[0].history("quasistatic-tension").forces_N[:, [1, 5, 6]]
    together = np.flatnonzero(np.all(forces > PRESSED, axis=1))
    holds = bool(len(together)) and bool(np.all(forces[together[0]:] > PRESSED))
    assert claim.verdict == ("supported" if holds else "contradicted")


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
