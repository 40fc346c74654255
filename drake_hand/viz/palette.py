"""The colours and axis names every figure shares.

`CONTACT_SETS` gives each contact set one colour in every figure (placement maps of any
diameter, the friction maps, the experiments), independent of which other sets a figure
shows: the colour is looked up by the set, not by its rank among the figure's labels.
Sets are ranked once, by (number of links, links), over every set of one to three links
of a 7-link finger (63 sets) — singles first, so {7} and {6,7} never share a colour —
and the rank indexes (modulo its length: the last sets of three links share the first colours
of the pairs, which rarely meet in one figure) a fixed list of 64 distinguishable colours (matplotlib's tab20
dark shades, then its light shades, tab20b, tab20c, Set3, without their greys). Larger sets or links beyond 7
take the colour their rank modulo that list gives. "none" (no contact) is light grey and
"invalid" (no valid placement) dark grey.

`AXIS_LABELS` names each axis quantity once, so that the same quantity reads the same in
every figure; `FULL_WIDTH_in` and `HALF_WIDTH_in` size figures for the report's page
(`drake_hand.report.document` shows a figure at most `PAGE_WIDTH_px` wide, 100 px per inch).
"""

from __future__ import annotations

import itertools

from matplotlib import colormaps
from matplotlib.colors import ListedColormap, to_rgba

PAGE_WIDTH_px = 1000
FIGURE_DPI = 100
# One colour per digit of the hand (and the palm) in every hand figure.
DIGIT_COLORS = {"index": "C0", "middle": "C1", "ring": "C2", "little": "C4", "thumb": "C3", "palm": "0.3"}
FULL_WIDTH_in = PAGE_WIDTH_px / FIGURE_DPI
HALF_WIDTH_in = 0.62 * FULL_WIDTH_in

AXIS_LABELS = {
    "x": "x [mm] (along the straight finger)",
    "y": "y [mm] (toward the palm)",
    "center_x": "cylinder centre x [mm] (along the straight finger)",
    "height": "height h above the finger [mm]",  # of the cylinder's lowest point above the palmar surface
    "tendon": "tendon force T [N]",
    "contact_force": "contact force [N]",
    "margin": "force margin (smallest contact force) [N]",
}

NONE_COLOR = to_rgba("0.88")
INVALID_COLOR = to_rgba("0.45")


def _colors() -> list[tuple[float, float, float, float]]:
    """The list, without its greys (they are "none" and "invalid") and without repeats."""
    tab20 = colormaps["tab20"].colors
    colours = [*tab20[0::2], *tab20[1::2], *colormaps["tab20b"].colors, *colormaps["tab20c"].colors,
               *colormaps["Set3"].colors]
    chosen = []
    for colour in colours:
        rgba = to_rgba(colour)
        if max(rgba[:3]) - min(rgba[:3]) > 0.1 and rgba not in chosen:
            chosen.append(rgba)
    return chosen


class ContactSetPalette:
    """One colour per contact set, the same in every figure (see the module docstring)."""

    def __init__(self, links: int = 7, largest_set: int = 3):
        self.colors = _colors()
        sets = [combo for size in range(1, largest_set + 1)
                for combo in itertools.combinations(range(1, links + 1), size)]
        self.rank = {combo: index for index, combo in enumerate(sets)}

    @staticmethod
    def key(contacts) -> tuple[int, ...] | str:
        """A set as a sorted tuple of links, from links or a label ("{2,6,7}", "2+6+7", "none", "invalid")."""
        if isinstance(contacts, str):
            text = contacts.strip()
            if text in ("none", "invalid", "{}", ""):
                return "none" if text in ("none", "{}", "") else "invalid"
            text = text.strip("{}").replace("+", ",")
            contacts = [int(item) for item in text.split(",") if item.strip()]
        links = tuple(sorted(int(link) for link in contacts))
        return links if links else "none"

    def color(self, contacts) -> tuple[float, float, float, float]:
        """The RGBA colour of a contact set (links, a tuple, or a label)."""
        key = self.key(contacts)
        if key == "none":
            return NONE_COLOR
        if key == "invalid":
            return INVALID_COLOR
        rank = self.rank.get(key)
        if rank is None:
            rank = len(self.rank) + sum(key) * 31 + len(key)
        return self.colors[rank % len(self.colors)]

    def colormap(self, labels) -> ListedColormap:
        """A colormap whose entry k is the colour of ``labels[k]`` (for an image of label indices)."""
        return ListedColormap([self.color(label) for label in labels])


CONTACT_SETS = ContactSetPalette()
