"""Facts of the source article (Li et al., Electronics 13(7) 1319, 2024), in one place.

Numbers only, in SI units; the text that cites them is built from these values, so that
the study, the sweep, the identification and the experiments compare against one copy.
"""

from __future__ import annotations

# Sec. 4.1: single contacts, first touched at T = 3.5 N, forces at T = 5 N (None: not given).
SEC41_ONSET_N = 3.5
SEC41_FINAL_N = 5.0
SEC41_FORCES_N = {1: 0.94, 2: None, 3: None, 4: 1.78, 5: 0.94, 6: 1.78, 7: 0.68}
# Sec. 4.1 / Fig. 3: links whose force changes alike with the tendon.
SEC41_PAIRS = ((1, 5), (2, 3), (4, 6))

# Sec. 4.2: ranking of the 8 three-contact sets by stable-region size (ties share a rank).
SEC42_RANKING = (
    ((1, 5, 7), 1), ((2, 6, 7), 1),
    ((2, 5, 7), 2), ((3, 5, 7), 2), ((4, 5, 7), 2), ((4, 6, 7), 2),
    ((1, 6, 7), 3), ((3, 6, 7), 3),
)
# Sec. 4.2 and 5.2: the contact set the article recommends.
RECOMMENDED_SET = (2, 6, 7)
# Sec. 4.2 stable regions were drawn at these tendon tensions.
SEC42_TENSIONS_N = (4.0, 5.0)

# Sec. 5.1 / Fig. 5: mean absolute model-experiment errors (N) for the sensor under links
# (1, 5), (2, 3) and (4, 6).
SEC51_MEAN_ABS_ERROR_N = {(1, 5): 0.09, (2, 3): 0.03, (4, 6): 0.12}
# Sec. 5.2: the cylinder diameter the article names.
SEC52_DIAMETER_m = 0.084


def sec41_measurements() -> list[tuple[int, float, float, float]]:
    """(link, tendon_N, force_N, tendon_onset_N) of every Sec. 4.1 force the article gives."""
    return [(link, SEC41_FINAL_N, force, SEC41_ONSET_N) for link, force in SEC41_FORCES_N.items()
            if force is not None]
