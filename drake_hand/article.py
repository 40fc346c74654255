"""Facts of the source article (Li et al., Electronics 13(7) 1319, 2024), in one place.

Numbers only, in SI units; the text that cites them is built from these values, so that
the study, the sweep, the identification and the experiments compare against one copy.
What each number *is* matters as much as its value:

* Sec. 4.1's forces are outputs of the article's own model (the closed form with contacts
  at mid-link, ``l_i^x = l_i / 2``), not measurements;
* Sec. 5.1's 0.09, 0.03 and 0.12 N are the mean absolute differences *between the two
  links of each pair* (1 and 5, 2 and 3, 4 and 6) pressed on the six-axis sensor, which the
  article attributes to the links' separation on the finger; they are not errors of the
  model against the experiment (the article gives none).
"""

from __future__ import annotations

# Sec. 4.1: single contacts, first touched at T = 3.5 N, the article's MODEL forces at T = 5 N
# (None: not given). Outputs of the article's closed form, not measurements.
SEC41_ONSET_N = 3.5
SEC41_FINAL_N = 5.0
SEC41_MODEL_FORCES_N = {1: 0.94, 2: None, 3: None, 4: 1.78, 5: 0.94, 6: 1.78, 7: 0.68}
# The name the sweep, the plots and the calibration use (the same dictionary).
SEC41_FORCES_N = SEC41_MODEL_FORCES_N
# Sec. 4.1 / Fig. 3: links whose force changes alike with the tendon.
SEC41_PAIRS = ((1, 5), (2, 3), (4, 6))
# Sec. 4.1: "when the contact point lies on links 2 and 3, the force transmission efficiency is
# the highest, followed by links 4 and 6" and, from its numbers, then 1 and 5 (0.94 N), then 7
# (0.68 N): groups of links, most force per tendon force first.
SEC41_ORDER = ((2, 3), (4, 6), (1, 5), (7,))

# Sec. 4.2: ranking of the 8 three-contact sets by stable-region size (ties share a rank).
SEC42_RANKING = (
    ((1, 5, 7), 1), ((2, 6, 7), 1),
    ((2, 5, 7), 2), ((3, 5, 7), 2), ((4, 5, 7), 2), ((4, 6, 7), 2),
    ((1, 6, 7), 3), ((3, 6, 7), 3),
)
# Sec. 4.2: the sets with smaller regions, "recommended to be avoided".
SEC42_AVOID_SETS = ((1, 6, 7), (3, 6, 7))
# Sec. 4.2 and 5.2: the contact set the article recommends.
RECOMMENDED_SET = (2, 6, 7)
# Sec. 4.2 stable regions were drawn at these tendon tensions.
SEC42_TENSIONS_N = (4.0, 5.0)

# Sec. 5.1 / Fig. 5: mean absolute difference (N) between the forces measured under the two
# links of each pair (1 and 5, 2 and 3, 4 and 6) on the six-axis sensor. The article calls the
# pairs aligned at these differences and attributes them to the links' separation.
SEC51_PAIR_DISCREPANCY_N = {(1, 5): 0.09, (2, 3): 0.03, (4, 6): 0.12}
# Sec. 5.2: the thin-film sensors (IMS-C10A) read 0-10 N.
SEC52_SENSOR_RANGE_N = (0.0, 10.0)
# Sec. 5.2: the two sensor layouts (links carrying a sensor).
SEC52_SENSOR_SETS = ((1, 6, 7), RECOMMENDED_SET)
# Sec. 5.2: the cylinder diameter the article names.
SEC52_DIAMETER_m = 0.084


def sec41_model_outputs() -> list[tuple[int, float, float, float]]:
    """(link, tendon_N, force_N, tendon_onset_N) of every Sec. 4.1 force the article's model gives."""
    return [(link, SEC41_FINAL_N, force, SEC41_ONSET_N) for link, force in SEC41_MODEL_FORCES_N.items()
            if force is not None]
