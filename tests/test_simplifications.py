"""The article's simplifications measured on the model (drake_hand.studies.simplifications)."""

import dataclasses

import numpy as np
import pytest

from drake_hand.physics.statics.closed_form import contact_forces
from drake_hand.studies.regions import all_regions
from drake_hand.studies.simplifications import simplification_errors, stable_samples

SUMMARY = {"elastic": {"samples": 7, "median_force_error_rel": 0.1, "max_force_error_rel": 0.3,
                       "agreement_rate": 0.75}}


@pytest.fixture(scope="module")
def regions(finger):
    return all_regions(finger, resolution=21, planes=("pip-dip",))


def test_samples_are_stable_points_of_elastic_pip_dip_regions(finger, regions):
    samples = stable_samples(finger, regions, per_region=5)
    assert samples
    stable_regions = [r for r in regions if r.reduction == "elastic" and np.any(r.stable)]
    assert len(samples) == sum(min(5, int(np.sum(r.stable))) for r in stable_regions)
    for contacts, tendon, q, at in samples:
        # Each sample is a point where the 'elastic' closed form presses all three contacts.
        assert contact_forces(finger, q, contacts, tendon, contact_at=at, reduction="elastic").stable


def test_offset_enters_only_through_friction(finger, regions):
    errors = simplification_errors(finger, regions, SUMMARY, per_region=5)
    # Without friction the surface offset drops out of the closed form: zero up to rounding (1e-9 of the force).
    assert errors["zero_thickness_frictionless"]["max_rel"] < 1e-9
    # With friction it does not (mu J2 carries the offset): a change well above rounding.
    assert errors["zero_thickness"]["max_rel"] > 1e-6
    assert errors["mu_eta_zero"]["max_rel"] > 1e-6
    assert errors["locked_prb"] == {"samples": 7, "median_rel": 0.1, "max_rel": 0.3, "verdict_agreement": 0.75,
                                    "note": errors["locked_prb"]["note"]}


def test_a_finger_without_thickness_has_no_thickness_error(finger, regions):
    thin = dataclasses.replace(finger, contact_surface_offset_m=np.zeros(finger.num_links))
    errors = simplification_errors(thin, all_regions(thin, resolution=21, planes=("pip-dip",)), SUMMARY,
                                   per_region=5)
    assert errors["zero_thickness"]["samples"] > 0
    assert errors["zero_thickness"]["max_rel"] == 0.0  # surface and axis are the same points
    assert "0 mm off the axis" in errors["zero_thickness"]["note"]
