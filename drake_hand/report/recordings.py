"""Part 8 of the study: the Meshcat recordings."""

from __future__ import annotations

from pathlib import Path

from drake_hand.output import write_json_atomic
from drake_hand.physics.geometry.objects import Cylinder
from drake_hand.physics.model.finger import Finger
from drake_hand.report.claims import Facts, const, op, ref
from drake_hand.report.common import StudyRun, StudySettings
from drake_hand.report.document import Report


def _recordings(finger: Finger, placements, out: Path, settings: StudySettings) -> dict:
    """The tour and the closing on the placement of the maps with a pressed contact on every phalanx and
    the largest smallest force; without one, the placement with the most contacts (then the largest force)."""
    from drake_hand.studies.frames import closing_frames, tour_frames
    from drake_hand.viz.recording import record, write_recording

    frames, legend = tour_frames(finger, settings.tendon_N)
    tour = write_recording(out / "recording_tour.html", record(
        frames, [], title=f"The three-contact sets at their most robust stable configuration, "
        f"T = {settings.tendon_N:g} N", legend=legend, model=finger.model, pins=True))
    candidates = [(d, p) for d, points in placements.items() for p in points]
    every = [(d, p) for d, p in candidates if p.every_phalanx]
    touching = [(d, p) for d, p in candidates if p.contacts]
    if every:
        basis, (diameter, point) = "every_phalanx", max(every, key=lambda dp: min(dp[1].forces_N))
        description = "the placement of the maps with a pressed contact on every phalanx and the largest smallest force"
    elif touching:
        basis, (diameter, point) = "most_contacts", max(touching, key=lambda dp: (len(dp[1].contacts),
                                                                                  min(dp[1].forces_N)))
        description = ("no placement of the maps presses every phalanx: the one with the most contacts and the "
                       "largest smallest force")
    else:
        basis, (diameter, point) = "none", candidates[0]
        description = "no placement of the maps touches the finger: the first grid position"
    cylinder = Cylinder(diameter, point.center_m)
    frames = closing_frames(finger, [cylinder], settings.tendon_N)
    closing = write_recording(out / "recording_closing.html", record(
        frames, [cylinder], title=f"Closing on a D = {1e3 * cylinder.diameter_m:.0f} mm cylinder at "
        f"({1e3 * cylinder.center_m[0]:.1f}, {1e3 * cylinder.center_m[1]:.1f}) mm, T ramped to "
        f"{settings.tendon_N:g} N", legend=[description, "equilibrium at each tendon step (quasi-static closing)"],
        model=finger.model))
    return {"tour": Path(tour).name, "tour_sets": len(legend), "closing": Path(closing).name,
            "closing_basis": basis, "closing_description": description, "cylinder_diameter_m": diameter,
            "cylinder_center_m": list(cylinder.center_m), "map_contacts": list(point.contacts),
            "closing_contacts": [a.label for a in frames[-1].arrows]}


def _recordings_section(report: Report, facts: Facts) -> None:
    report.heading("8. Recordings (open in a browser)")

    def at(*path):
        return ref("recordings.json", *path)

    closing = facts.data["recordings.json"]["closing_contacts"]
    report.bullets([
        ("[{tour}]({tour}): the {sets} three-contact sets, each at the configuration where its 'elastic' margin "
         "is largest, with the contact forces as arrows", {"tour": facts.quote(at("tour"), ""),
                                                            "sets": facts.quote(at("tour_sets"), "d")}),
        ("[{closing}]({closing}): the finger closing as the tendon ramps, force arrows growing, on a {diameter} mm "
         "cylinder: {description} (final contacts: {contacts})",
         {"closing": facts.quote(at("closing"), ""),
          "diameter": facts.quote(op("mul", at("cylinder_diameter_m"), const(1e3)), ".0f"),
          "description": facts.quote(at("closing_description"), ""),
          "contacts": facts.quote(op("join", at("closing_contacts"), const(", ")), "") if closing else "none"}),
    ])


def recordings_part(run: StudyRun, placements: dict) -> None:
    """Part 8: the 8-set tour and the finger closing on the best placement of the maps."""
    with run.timed("recordings_s"):
        write_json_atomic(run.out / "recordings.json", _recordings(run.finger, placements, run.out, run.settings))
        run.facts.load("recordings.json")
    _recordings_section(run.report, run.facts)
