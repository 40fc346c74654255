"""The records a recording draws: a force arrow and a frame of the finger.

Plain data (numpy only), so that the frame sources (`drake_hand.studies.frames`)
build them from solver results without loading Meshcat, and the recordings
(`drake_hand.viz.recording`, `drake_hand.viz.hand_recording`) draw them
without solving anything.
"""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True)
class Arrow:
    """A contact force: point on the finger (m), unit direction of the push, force (N), label.

    Point and direction are (x, y) in the finger plane, or (x, y, z) for the hand."""

    point_m: tuple[float, ...]
    direction: tuple[float, ...]
    force_N: float
    label: str = ""


@dataclasses.dataclass(frozen=True)
class Frame:
    """The finger at one instant: time (s), joint angles (rad), its force arrows and (optional)
    a caption shown on screen while the frame is displayed (the tour names its contact set)."""

    time_s: float
    q_rad: np.ndarray
    arrows: tuple[Arrow, ...]
    caption: str = ""
