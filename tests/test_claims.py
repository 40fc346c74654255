"""The claims' predicates on constructed data: each family's verdict flips when one value crosses its
threshold, ties and grid flips are untestable, the sentence's rule over its variants, the impact on a
constructed spike. The expected verdicts are written out here from the thresholds the claims state
(docs/claims.md), not computed by the predicates."""

import copy

import numpy as np
import pytest

from drake_hand.studies.article_claims import evaluate_claims

# Independent copies of the stated thresholds (docs/claims.md).
RESOLUTION_N = 0.05
SETS = [(1, 5, 7), (1, 6, 7), (2, 5, 7), (2, 6, 7), (3, 5, 7), (3, 6, 7), (4, 5, 7), (4, 6, 7)]


def _by_id(data):
    return {c.id: c for c in evaluate_claims(data, "test")}


def _variant(claim, name):
    return next(v for v in claim.variants if v.name == name)


# -- Fig. 5 -----------------------------------------------------------------------------------------


def _fig5(final_free, final_locked=None):
    """Straight-line ramps from 0 at the 3.5 N onset to the given forces at 5 N, pins that stick."""
    final_locked = final_locked or final_free
    tendon = np.linspace(0, 5, 31)
    ramp = np.clip((tendon - 3.5) / 1.5, 0, None)
    curves = []
    for link in (1, 5, 2, 3, 4, 6, 7):
        free = (ramp * final_free[link]).tolist()
        curves.append({"link": link, "tendon_N": tendon.tolist(), "force_N": free, "other_links_N": [0.0] * 31,
                       "closed_form_contact_N": (ramp * final_locked[link]).tolist(),
                       "closed_form_elastic_N": free, "sliding": [False] * 31, "mcp_torque_Nm": 0.011,
                       "mcp_lever_m": 0.035, "error": ""})
    return {"tendon_onset_N": 3.5, "tendon_final_N": 5.0, "mu": 2.0, "pairs": [[1, 5], [2, 3], [4, 6]],
            "curves": curves}


ARTICLE_LIKE = {1: 0.94, 2: 2.5, 3: 2.5, 4: 1.78, 5: 0.94, 6: 1.78, 7: 0.68}


def test_force_values_flip_across_ten_percent():
    claims = _by_id({"fig5": _fig5(ARTICLE_LIKE)})
    assert claims["sec41-force-values"].verdict == "supported"
    assert claims["sec41-force-values"].kind == "model"
    low = (ARTICLE_LIKE | {4: 1.78 * 0.89})  # 11 % below: outside 10 %
    claims = _by_id({"fig5": _fig5(low)})
    assert _variant(claims["sec41-force-values"], "free").verdict == "contradicted"
    # One reading contradicts, the other supports: the sentence's verdict is untestable (they disagree).
    claims = _by_id({"fig5": _fig5(low, ARTICLE_LIKE)})
    assert _variant(claims["sec41-force-values"], "locked").verdict == "supported"
    assert claims["sec41-force-values"].verdict == "untestable"
    assert "disagree" in claims["sec41-force-values"].evidence
    # The MCP note: (T r1 - k1 q1)/lever = 0.011/0.035 = 0.31 N; 1.58 N needs r1 = 1.58 * 35 mm / 1.5 N > 9 mm.
    item = next(i for i in _variant(claims["sec41-force-values"], "free").items if i.name == "f4")
    assert "0.31 N" in item.evidence and "no plausible finger" in item.evidence


def test_order_and_best_links_are_strict_beyond_the_resolution():
    claims = _by_id({"fig5": _fig5(ARTICLE_LIKE)})
    assert claims["sec41-order"].verdict == "supported"
    assert claims["sec41-links23-best"].verdict == "supported"
    swapped = (ARTICLE_LIKE | {7: 1.0})  # f7 above f1 = f5
    claim = _by_id({"fig5": _fig5(swapped)})["sec41-order"]
    assert _variant(claim, "locked").verdict == "contradicted"
    # With every joint free, link 1's sticking pin is statically indeterminate: that item is untestable, and
    # the two readings disagree.
    item = next(i for i in _variant(claim, "free").items if i.name == "{1,5} > {7}")
    assert item.verdict == "untestable" and "indeterminate" in item.evidence
    assert claim.verdict == "untestable"
    tied = (ARTICLE_LIKE | {7: 0.94 - 0.5 * RESOLUTION_N})  # within the resolution of f1 = f5
    item = next(i for i in _variant(_by_id({"fig5": _fig5(tied)})["sec41-order"], "locked").items
                if i.name == "{1,5} > {7}")
    assert item.verdict == "untestable" and "tie" in item.evidence


def test_link2_least_tendon_against_every_other_link():
    # Ramps from 3.5 N: link j reaches the smallest final force (f7 = 0.68 N) at T = 3.5 + 1.5 * 0.68 / f_j.
    claims = _by_id({"fig5": _fig5(ARTICLE_LIKE | {3: 2.4})})
    assert claims["sec42-link2-least-tendon"].verdict == "supported"
    assert claims["sec42-link2-least-tendon"].section == "4.2"
    # Link 3 above link 2: T_3 = 3.5 + 1.02 / 3.0 = 3.84 N < T_2 = 3.5 + 1.02 / 2.5 = 3.91 N by more than 0.05 N.
    assert _by_id({"fig5": _fig5(ARTICLE_LIKE | {3: 3.0})})["sec42-link2-least-tendon"].verdict == "contradicted"
    # Link 4 at 2.45 N: T_4 - T_2 = 1.02 (1/2.45 - 1/2.5) = 0.008 N, a tie (untestable item); the rest support.
    tied = _by_id({"fig5": _fig5(ARTICLE_LIKE | {4: 2.45})})["sec42-link2-least-tendon"]
    item = next(i for i in _variant(tied, "free").items if i.name == "link 2 vs link 4")
    assert item.verdict == "untestable" and tied.verdict == "supported"
    # Link 5 above link 2: contradicted.
    assert _by_id({"fig5": _fig5(ARTICLE_LIKE | {5: 3.2})})["sec42-link2-least-tendon"].verdict == "contradicted"


def test_pairs_alike_against_the_article_discrepancy():
    claims = _by_id({"fig5": _fig5(ARTICLE_LIKE)})
    assert claims["sec51-pairs-alike"].verdict == "supported" and claims["sec51-pairs-alike"].kind == "experiment"
    # Mean |f4 - f6| over the ramp is half the final difference: 0.26 N final -> 0.13 N > 0.12 N.
    apart = (ARTICLE_LIKE | {6: 1.78 + 0.26})
    assert _by_id({"fig5": _fig5(apart)})["sec51-pairs-alike"].verdict == "contradicted"
    near = (ARTICLE_LIKE | {6: 1.78 + 0.22})
    assert _by_id({"fig5": _fig5(near)})["sec51-pairs-alike"].verdict == "supported"


def test_force_rises_and_a_slid_pin_is_untestable():
    data = _fig5(ARTICLE_LIKE)
    assert _by_id({"fig5": data})["sec41-force-rises"].verdict == "supported"
    dropping = copy.deepcopy(data)
    curve = dropping["curves"][1]   # link 5 (link 1's free reading is indeterminate)
    curve["force_N"][-1] = curve["force_N"][-2] - 2 * RESOLUTION_N
    assert _variant(_by_id({"fig5": dropping})["sec41-force-rises"], "free").verdict == "contradicted"
    slid = copy.deepcopy(data)
    slid["curves"][0]["sliding"][-1] = True
    item = _variant(_by_id({"fig5": slid})["sec41-force-rises"], "free").items[0]
    assert item.verdict == "untestable" and "slid" in item.evidence


# -- Sec. 4.2 regions -------------------------------------------------------------------------------


def _regions(areas_fine, areas_coarse=None, *, low_factor=0.5, cell=1e-6):
    """Regions of one (plane, reduction) at two grids: areas at 5 N, and low_factor of them at 4 N."""
    areas_coarse = areas_coarse or areas_fine
    rows = []
    for resolution, areas in ((81, areas_fine), (41, areas_coarse)):
        for s in SETS:
            for tendon, factor in ((5.0, 1.0), (4.0, low_factor)):
                rows.append({"contacts": list(s), "tendon_N": tendon, "reduction": "contact", "plane": "pip-dip",
                             "stable_area": areas[s] * factor, "area_units": "rad^2", "resolution": resolution,
                             "cell_area": cell * (4 if resolution == 41 else 1)})
    return rows


ARTICLE_AREAS = {(1, 5, 7): 1.0, (2, 6, 7): 1.1, (2, 5, 7): 0.6, (3, 5, 7): 0.62, (4, 5, 7): 0.64, (4, 6, 7): 0.66,
                 (1, 6, 7): 0.2, (3, 6, 7): 0.22}


def test_region_claims_follow_the_article_order_and_flip_with_it():
    claims = _by_id({"regions": _regions(ARTICLE_AREAS)})
    for claim_id in ("sec42-larger-tension", "sec42-ranking", "sec42-avoid-small-sets", "sec42-avoid-link1",
                     "sec42-best-set"):
        assert claims[claim_id].verdict == "supported", claim_id
    beaten = (ARTICLE_AREAS | {(4, 5, 7): 1.5})
    claims = _by_id({"regions": _regions(beaten)})
    assert claims["sec42-best-set"].verdict == "contradicted"
    smaller = _by_id({"regions": _regions(ARTICLE_AREAS, low_factor=1.2)})
    assert smaller["sec42-larger-tension"].verdict == "contradicted"


def test_ties_and_empty_regions_are_untestable():
    tied = (ARTICLE_AREAS | {(1, 5, 7): 1.1})  # equal to {2,6,7}
    claim = _by_id({"regions": _regions(tied)})["sec42-best-set"]
    assert claim.verdict == "untestable" and "ties" in claim.evidence
    # The elastic reduction's structure: every {a, b, 7} with the same b alike -> link 1 indistinguishable.
    elastic = {s: (1.0 if s[1] == 5 else 0.5) for s in SETS}
    assert _by_id({"regions": _regions(elastic)})["sec42-avoid-link1"].verdict == "untestable"
    empty = (ARTICLE_AREAS | {(3, 6, 7): 0.0})
    variant = _by_id({"regions": _regions(empty)})["sec42-larger-tension"].variants[0]
    item = next(i for i in variant.items if i.name == "{3,6,7}")
    assert item.verdict == "untestable" and "empty at both" in item.evidence


def test_a_verdict_that_flips_between_grids_is_untestable():
    # {2,6,7}: 1.5 on the fine grid, 1.2 on the coarse one (grid error 0.3); the others 1.0 on both. The
    # tolerance of Eq. (3) is 0.3 + one cell + 1 % of 1.5 = 0.315: the fine grid's lead 0.5 is beyond it
    # (supported), the coarse grid's 0.2 is a tie (untestable): the verdict flips.
    fine = {s: 1.0 for s in SETS} | {(2, 6, 7): 1.5}
    coarse = {s: 1.0 for s in SETS} | {(2, 6, 7): 1.2}
    variant = _by_id({"regions": _regions(fine, coarse)})["sec42-best-set"].variants[0]
    assert variant.verdict == "untestable" and "flips between grids" in variant.evidence
    # The same lead on both grids: supported.
    steady = _by_id({"regions": _regions(fine, fine)})["sec42-best-set"].variants[0]
    assert steady.verdict == "supported"


def test_hinges_softer_flips_at_ten_times():
    finger = {"stiffness_Nm_per_rad": [0.025, 0.3, 0.3, 0.3, 0.025, 0.3, 0.025],
              "elastic": [True, False, False, False, True, False, True]}
    assert _by_id({"regions": _regions(ARTICLE_AREAS), "finger": finger})["sec42-hinges-softer"].verdict == "supported"
    finger["stiffness_Nm_per_rad"][5] = 0.2  # 8 x the hinges
    assert _by_id({"regions": _regions(ARTICLE_AREAS), "finger": finger})["sec42-hinges-softer"].verdict == \
        "contradicted"


# -- Sec. 5.2 ---------------------------------------------------------------------------------------


def _run(sensors, diameter, forces, times=None, placement="geometric", prediction=None):
    forces = np.asarray(forces, float)
    axis = np.linspace(0, 1, len(forces)) if times is None else np.asarray(times)
    histories = [{"source": source, "axis": axis.tolist(), "tendon_N": axis.tolist(), "forces_N": forces.tolist(),
                  "error": ""} for source in ("quasistatic-tension", "quasistatic-motor", "simulation")]
    return {"diameter_m": diameter, "sensors": list(sensors), "placement": placement, "center_m": [0.0, 0.05],
            "setup_message": "", "model_prediction": prediction or {}, "histories": histories}


def _forces(rows):
    """rows of {link: force} -> (K, 7)."""
    out = np.zeros((len(rows), 7))
    for k, row in enumerate(rows):
        for link, f in row.items():
            out[k, link - 1] = f
    return out


def test_link6_unloaded_reads_only_the_sensor_and_flips_at_the_resolution():
    # A contact on link 5 (not instrumented) carries force: the sensors do not see it.
    quiet = _forces([{}, {1: 0.3, 5: 0.8}, {1: 0.5, 7: 0.2, 5: 1.0, 6: RESOLUTION_N * 0.8}])
    fig7 = {"runs": [_run((1, 6, 7), 0.06, quiet)]}
    assert _by_id({"fig7": fig7})["sec52-167-link6-unloaded"].verdict == "supported"
    assert _by_id({"fig7": fig7})["sec52-167-links1-7-pressed"].verdict == "supported"
    loud = quiet.copy()
    loud[2, 5] = RESOLUTION_N * 1.2
    assert _by_id({"fig7": {"runs": [_run((1, 6, 7), 0.06, loud)]}})["sec52-167-link6-unloaded"].verdict == \
        "contradicted"
    # No sensor reads anything: the run says nothing.
    silent = {"runs": [_run((1, 6, 7), 0.06, _forces([{}, {4: 1.0}]))]}
    assert _by_id({"fig7": silent})["sec52-167-link6-unloaded"].verdict == "untestable"


def test_84mm_link1_lost_and_link7_only():
    lost = _forces([{}, {1: 0.5}, {1: 0.6, 7: 0.3}, {1: 0.01, 7: 0.4}])
    claims = _by_id({"fig7": {"runs": [_run((1, 6, 7), 0.084, lost)]}})
    assert claims["sec52-167-84mm-link1-lost"].verdict == "supported"
    assert claims["sec52-167-84mm-link7-only"].verdict == "supported"
    kept = lost.copy()
    kept[-1, 0] = 0.2
    claims = _by_id({"fig7": {"runs": [_run((1, 6, 7), 0.084, kept)]}})
    assert claims["sec52-167-84mm-link1-lost"].verdict == "contradicted"
    assert claims["sec52-167-84mm-link7-only"].verdict == "contradicted"
    # 84 mm not computed: untestable with the reason.
    claims = _by_id({"fig7": {"runs": [_run((1, 6, 7), 0.06, lost)]}})
    assert claims["sec52-167-84mm-link1-lost"].verdict == "untestable"


def test_267_all_pressed_from_the_moment_all_three_read_force():
    held = _forces([{}, {2: 0.2}, {2: 0.3, 6: 0.2, 7: 0.1}, {2: 0.3, 6: 0.2, 7: 0.2}])
    assert _by_id({"fig7": {"runs": [_run((2, 6, 7), 0.06, held)]}})["sec52-267-all-pressed"].verdict == "supported"
    dropped = held.copy()
    dropped[-1, 5] = 0.04
    assert _by_id({"fig7": {"runs": [_run((2, 6, 7), 0.06, dropped)]}})["sec52-267-all-pressed"].verdict == \
        "contradicted"


def test_link1_impact_on_a_constructed_spike():
    times = np.arange(0, 0.3, 0.005)
    spike = np.zeros((len(times), 7))
    touch = 10
    spike[touch:, 0] = 0.3            # settles at 0.3 N
    spike[touch:touch + 3, 0] = 1.5   # 1.5 N within the first 20 ms
    fig7 = {"runs": [_run((1, 6, 7), 0.06, spike, times), _run((1, 6, 7), 0.084, spike, times)]}
    claim = _by_id({"fig7": fig7})["sec52-link1-impact"]
    assert claim.verdict == "supported"
    assert [v.name for v in claim.variants] == ["geometric/simulation"]
    # No spike: the peak is the settled force (1x, not 2x).
    flat = spike.copy()
    flat[touch:touch + 3, 0] = 0.3
    assert _by_id({"fig7": {"runs": [_run((1, 6, 7), 0.06, flat, times)]}})["sec52-link1-impact"].verdict == \
        "contradicted"
    # "often": one spike in two runs is half of them.
    both = {"runs": [_run((1, 6, 7), 0.06, spike, times), _run((1, 6, 7), 0.084, flat, times)]}
    assert _by_id({"fig7": both})["sec52-link1-impact"].verdict == "supported"
    # One sample's impulse (a 1 ms-sampled run whose first contact step alone reads 5 N) is no spike: the
    # peak is the force held for 1 ms.
    fine = np.arange(0, 0.3, 0.001)
    impulse = np.zeros((len(fine), 7))
    impulse[50:, 0] = 0.3
    impulse[50, 0] = 5.0
    assert _by_id({"fig7": {"runs": [_run((1, 6, 7), 0.06, impulse, fine)]}})["sec52-link1-impact"].verdict == \
        "contradicted"
    impulse[51:53, 0] = 0.9   # held 1 ms at 0.9 N: 3 x the settled force
    assert _by_id({"fig7": {"runs": [_run((1, 6, 7), 0.06, impulse, fine)]}})["sec52-link1-impact"].verdict == \
        "supported"
    # {2,6,7} runs never count, whatever they show.
    other = {"runs": [_run((2, 6, 7), 0.06, flat, times)]}
    assert _by_id({"fig7": other})["sec52-link1-impact"].verdict == "untestable"


def test_model_validated_compares_predicted_signs_with_the_sensors():
    forces = _forces([{}, {1: 0.3, 7: 0.2}])
    agree = {"runs": [_run((1, 6, 7), 0.06, forces, prediction={"elastic": [0.5, -0.1, 0.2]})]}
    assert _by_id({"fig7": agree})["sec52-model-validated"].verdict == "supported"
    disagree = {"runs": [_run((1, 6, 7), 0.06, forces, prediction={"elastic": [0.5, 0.1, 0.2]})]}
    assert _by_id({"fig7": disagree})["sec52-model-validated"].verdict == "contradicted"


# -- Sec. 5.3 ---------------------------------------------------------------------------------------


def _outcome(contacts, forces):
    return {"center_m": [0, 0], "contacts": list(contacts), "forces_N": list(forces),
            "margin_N": min(forces) if forces else 0.0, "error": ""}


def test_sec53_counts_and_margins():
    fig8 = [{"diameter_m": 0.06, "planned": {"achievable": True},
             "planned_outcome": _outcome((2, 6, 7), (0.5, 0.4, 0.6)),
             "random": [_outcome((2,), (0.2,)), _outcome((7,), (0.3,)), _outcome((2, 7), (0.6, 0.7))]}]
    claims = _by_id({"fig8": fig8})
    assert claims["sec53-planned-more-contacts"].verdict == "supported"
    assert claims["sec53-random-one-contact"].verdict == "supported"
    assert claims["sec53-multiple-contacts-margin"].verdict == "supported"  # 0.5 vs 0.25 N
    fig8[0]["planned_outcome"] = _outcome((2,), (0.5,))
    assert _by_id({"fig8": fig8})["sec53-planned-more-contacts"].verdict == "contradicted"
    fig8[0]["planned"]["achievable"] = False  # the best placement found is no plan
    assert _by_id({"fig8": fig8})["sec53-planned-more-contacts"].verdict == "untestable"


@pytest.mark.parametrize("part", ["fig5", "regions", "fig7", "fig8"])
def test_a_missing_part_is_untestable(part):
    claims = evaluate_claims({}, "test")
    assert all(c.verdict == "untestable" for c in claims)
    assert any(part in c.evidence for c in claims)
