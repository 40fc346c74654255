"""Shared fixtures: the default finger and its Drake statics (loaded once)."""

import os

import numpy as np
import pytest

os.environ.setdefault("MPLBACKEND", "Agg")

from drake_hand.physics.model import load_finger  # noqa: E402
from drake_hand.physics.statics import DrakeStatics  # noqa: E402

# The 8 three-contact sets of the article's Sec. 4.2: {a, b, 7}, a in 1..4, b in 5..6.
THREE_CONTACT_SETS = [(a, b, 7) for a in (1, 2, 3, 4) for b in (5, 6)]


@pytest.fixture(scope="session")
def finger():
    return load_finger()


@pytest.fixture(scope="session")
def statics(finger):
    return DrakeStatics(finger)


@pytest.fixture
def rng():
    return np.random.default_rng(20240331)
