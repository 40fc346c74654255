"""The study: reduction check, resumable placement maps, and a complete report folder."""

import dataclasses
import json
import math
import re
import shutil
import string
from pathlib import Path

import numpy as np
import pytest
import yaml

from drake_hand.cli import main
from drake_hand.physics.geometry.objects import Cylinder
from drake_hand.physics.model.finger import load_finger, models_directory
from drake_hand.physics.statics.closed_form import contact_forces
from drake_hand.physics.statics.equilibrium import solve_equilibrium
from drake_hand.report.study import StudySettings, run_study
from drake_hand.studies.executor import LocalPool
from drake_hand.studies.placement import PlacementGrid, placement_map
from drake_hand.studies.reduction_check import true_verdict


def test_stiff_prb_finger_makes_elastic_the_truth(finger):
    """With PRB joints 100x stiffer the full equilibrium with pins confirms the 'elastic' prediction."""
    stiff = dataclasses.replace(finger, stiffness_Nm_per_rad=np.where(
        finger.elastic, finger.stiffness_Nm_per_rad, 100 * finger.stiffness_Nm_per_rad))
    q = np.zeros(7)
    q[0], q[4], q[6] = 0.2, 0.74, 0.74
    assert contact_forces(stiff, q, (2, 6, 7), 5.0, reduction="elastic", on_surface=True).stable
    verdict = true_verdict(stiff, q, (2, 6, 7), (0.5, 0.5, 0.5), 5.0)
    assert verdict.true_stable and verdict.predicted_stable["elastic"]
    np.testing.assert_allclose(verdict.true_forces_N, verdict.predicted_forces_N["elastic"], rtol=0.05)


def test_placement_map_resumes_and_leaves_no_partial(finger, tmp_path):
    grid = PlacementGrid(0.06, np.array([0.03, 0.045]), np.array([0.0005, 0.0105]))
    # Run once, then fake an interruption: keep the header and one point (altered, to see that it is
    # reused rather than recomputed) and a line cut short.
    placement_map(finger, grid, 5.0, tmp_path, executor=LocalPool(1), progress=False)
    partial = tmp_path / "placement_D60mm.partial.jsonl"
    assert not partial.exists()
    header = _header_of(finger, grid, 5.0, tmp_path)
    fake = {"x_m": 0.03, "height_m": 0.0005, "center_m": [0.03, 0.0345], "contacts": [4], "forces_N": [9.0],
            "every_phalanx": False, "error": ""}
    partial.write_text(json.dumps({"header": header}) + "\n" + json.dumps({"key": [0.03, 0.0005], "result": fake})
                       + "\n" + '{"key": [0.045, 0.0005], "resu')
    points = placement_map(finger, grid, 5.0, tmp_path, executor=LocalPool(1), progress=False)
    assert not partial.exists()
    assert points[0].contacts == (4,) and points[0].forces_N == (9.0,)  # resumed, not recomputed
    direct = solve_equilibrium(finger, [Cylinder(0.06, points[1].center_m)], 5.0)
    assert points[1].contacts == direct.contact_links  # computed, and as the solver says
    saved = json.loads((tmp_path / "placement_D60mm.json").read_text())
    assert [p["label"] for p in saved["cells"]] == [p.label for p in points]
    # A partial file of another tension is not reused.
    partial.write_text(json.dumps({"header": {**header, "tendon_N": 1.0}}) + "\n"
                       + json.dumps({"key": [0.03, 0.0005], "result": fake}) + "\n")
    points = placement_map(finger, grid, 5.0, tmp_path, executor=LocalPool(1), progress=False)
    assert points[0].contacts != (4,)


class _InterruptedPool(LocalPool):
    """The local pool, interrupted (Ctrl-C) after its first result."""

    def run(self, *args, **kwargs):
        for index, outcome in enumerate(super().run(*args, **kwargs)):
            yield outcome
            if index == 0:
                raise KeyboardInterrupt


def _header_of(finger, grid, tendon, folder):
    """The header placement_map writes, captured by interrupting a run after its first point."""
    partial = folder / "placement_D60mm.partial.jsonl"
    with pytest.raises(KeyboardInterrupt):
        placement_map(finger, grid, tendon, folder, executor=_InterruptedPool(1), progress=False)
    lines = partial.read_text().splitlines()
    assert len(lines) == 2  # the header and the one finished point: an interruption keeps them
    return json.loads(lines[0])["header"]


def _modified_model(folder):
    """The default model with the PIP and DIP pulley radii swapped and the soft hinges 3x stiffer,
    written as an SDF and its companion file (the report must stay true on it)."""
    source = models_directory()
    companion = yaml.safe_load((source / "finger.tendons.yaml").read_text())
    joints = {joint["name"]: joint for joint in companion["joints"]}
    joints["joint_5"]["pulley_radius_m"], joints["joint_7"]["pulley_radius_m"] = (
        joints["joint_7"]["pulley_radius_m"], joints["joint_5"]["pulley_radius_m"])
    sdf = (source / "finger.sdf").read_text()
    for joint in companion["joints"]:
        if joint["elastic"]:
            pattern = re.compile(rf'(<joint name="{joint["name"]}".*?<spring_stiffness>)([^<]+)(</spring_stiffness>)',
                                 re.S)
            sdf, count = pattern.subn(lambda m: m.group(1) + repr(3 * float(m.group(2))) + m.group(3), sdf)
            assert count == 1
    (folder / "stiff_swapped.sdf").write_text(sdf)
    (folder / "stiff_swapped.tendons.yaml").write_text(yaml.safe_dump(companion))
    return str(folder / "stiff_swapped.sdf")


@pytest.fixture(scope="module")
def modified_finger(finger, tmp_path_factory):
    dut = load_finger(_modified_model(tmp_path_factory.mktemp("model")))
    # The modification took: r5 and r7 swapped, the soft hinges stiffer, the PRB joints as they were.
    assert dut.pulley_radii_m[4] == finger.pulley_radii_m[6] and dut.pulley_radii_m[6] == finger.pulley_radii_m[4]
    np.testing.assert_allclose(dut.stiffness_Nm_per_rad[dut.elastic], 3 * finger.stiffness_Nm_per_rad[finger.elastic])
    np.testing.assert_allclose(dut.stiffness_Nm_per_rad[~dut.elastic], finger.stiffness_Nm_per_rad[~finger.elastic])
    return dut


def _drawn_text_boxes(figure) -> list[tuple[str, tuple[float, float, float, float]]]:
    """(text, (x0, y0, x1, y1) in pixels) of every non-empty text the figure draws (recorded while it draws)."""
    import matplotlib.text

    boxes = []
    original = matplotlib.text.Text.draw

    def draw(self, renderer):
        original(self, renderer)
        if self.get_visible() and self.get_text().strip():
            box = self.get_window_extent(renderer)
            boxes.append((self.get_text(), (box.x0, box.y0, box.x1, box.y1)))

    matplotlib.text.Text.draw = draw
    try:
        figure.canvas.draw()
    finally:
        matplotlib.text.Text.draw = original
    return boxes


def text_overlaps(figure, tolerance_px: float = 1.0) -> list[str]:
    """Pairs of drawn texts whose boxes overlap by more than ``tolerance_px`` both ways, and texts
    that leave the figure (a label cut off at its edge)."""
    boxes = _drawn_text_boxes(figure)
    width, height = figure.canvas.get_width_height()
    problems = [f"{text!r} leaves the figure" for text, (x0, y0, x1, y1) in boxes
                if x0 < -tolerance_px or y0 < -tolerance_px or x1 > width + tolerance_px or y1 > height + tolerance_px]
    for i, (a, (ax0, ay0, ax1, ay1)) in enumerate(boxes):
        for b, (bx0, by0, bx1, by1) in boxes[i + 1:]:
            if min(ax1, bx1) - max(ax0, bx0) > tolerance_px and min(ay1, by1) - max(ay0, by0) > tolerance_px:
                problems.append(f"{a!r} overlaps {b!r}")
    return problems


@pytest.fixture(scope="module")
def report_folder(modified_finger, tmp_path_factory):
    """The study on a small grid; every figure it draws is checked for overlapping labels as it is saved."""
    import drake_hand.viz.plots as plots

    out = tmp_path_factory.mktemp("report")
    settings = StudySettings(resolution=21, samples_per_region=1, crosscheck_samples=2, sweep_points=3,
                             quick_placement=True, simulations=1)
    overlaps: dict[str, list[str]] = {}
    save = plots.save_figure_atomic

    def checked_save(figure, path, **kwargs):
        overlaps[Path(path).name] = text_overlaps(figure)
        return save(figure, path, **kwargs)

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(plots, "save_figure_atomic", checked_save)
        summary = run_study(modified_finger, out, settings, progress=False)
    return out, {**summary, "text_overlaps": overlaps}


def test_no_figure_of_the_study_has_overlapping_labels(report_folder):
    _, summary = report_folder
    overlaps = summary["text_overlaps"]
    assert len(overlaps) >= 20  # every figure passed the check (the study draws over twenty)
    assert {name: problems for name, problems in overlaps.items() if problems} == {}


def test_the_overlap_check_sees_overlapping_labels():
    import matplotlib.pyplot as plt

    figure, axis = plt.subplots(figsize=(3, 2))
    axis.text(0.5, 0.5, "a label")
    axis.text(0.52, 0.5, "another label")
    try:
        assert any("overlaps" in problem for problem in text_overlaps(figure))
    finally:
        plt.close(figure)


def test_the_summary_recomputed_from_the_data(report_folder):
    """The summary's sentences, recomputed from the data files with this test's own reading of them."""
    out, _ = report_folder
    markdown = (out / "report.md").read_text()
    summary = markdown.split("## Summary")[1].split("## Contents")[0]
    claims = json.loads((out / "experiments_claims.json").read_text())
    counts = {verdict: sum(c["verdict"] == verdict for c in claims) for verdict in ("supported", "contradicted",
                                                                                   "untestable")}
    assert (f"Of the article's {len(claims)} claims tested on our finger, {counts['supported']} are supported, "
            f"{counts['contradicted']} contradicted and {counts['untestable']} untestable") in summary
    cells = json.loads((out / "placement_D60mm.json").read_text())["cells"]
    touched = sum(1 for cell in cells if cell["contacts"])
    every = sum(1 for cell in cells if cell["every_phalanx"])
    assert f"at {len(cells)} placements, the finger touches it at {touched}; a pressed contact on every " \
           f"phalanx holds at {every}" in summary
    rates = json.loads((out / "reduction_check.json").read_text())["summary"]
    assert (f"the 'elastic' reduction predicts stability right at {rates['elastic']['agreement_rate']:.0%} of the "
            f"samples and the article's 'contact' reduction at {rates['contact']['agreement_rate']:.0%}") in summary
    timings = json.loads((out / "timings.json").read_text())
    parts = sum(value for key, value in timings.items() if key.endswith("_s") and key != "total_s")
    assert timings["total_s"] == pytest.approx(parts, rel=1e-12)
    assert f"This run took {timings['total_s'] / 60:.1f} min" in summary
    # Every finding links to a section of the report, and the contents list every section.
    links = re.findall(r"\(\[more\]\(#([\w-]+)\)\)", summary)
    headings = re.findall(r"^## (.+)$", markdown, flags=re.MULTILINE)
    slugs = {re.sub(r"[^\w\- ]", "", h.strip().lower()).replace(" ", "-") for h in headings}
    assert len(links) >= 5 and set(links) <= slugs
    html = (out / "report.html").read_text()
    assert all(f'id="{link}"' in html for link in links)
    assert "<details>" in html and 'class="badge badge-' in html


def test_report_folder_is_complete(report_folder):
    out, summary = report_folder
    expected = ["report.md", "report.html", "regions.json", "regions.csv", "ranking.png", "reduction_check.json",
                "placement_D60mm.png", "placement_D84mm.png", "placement_D60mm.json", "placement_D84mm.csv",
                "sweep.png", "sweep.csv", "crosscheck.csv", "crosscheck_placements.json", "simplifications.json",
                "summary.json", "recording_tour.html", "recording_closing.html", "plan_267.png", "plan_267.json",
                "design.png", "design.json", "identify.png", "identify.json"] + [
                    f"regions_{p}_T{t}.png" for p in ("pip-dip", "positions") for t in (4, 5)]
    missing = [name for name in expected if not (out / name).exists()]
    assert not missing
    assert not list(out.glob("*.part*")) and not list(out.glob("*.partial.jsonl"))
    markdown = (out / "report.md").read_text()
    figures = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", markdown)
    assert all((out / name).exists() for name in figures)
    html = (out / "report.html").read_text()
    assert html.count("data:image/png;base64,") == len(figures)  # every figure embedded
    assert 'href="recording_tour.html"' in html and "(recording_closing.html)" in markdown


def test_report_numbers_match_regions_json(report_folder):
    out, _ = report_folder
    regions = json.loads((out / "regions.json").read_text())
    assert len(regions) == 64
    assert all({"contacts", "tendon_N", "reduction", "plane", "stable_fraction", "stable_area"} <= set(r)
               for r in regions)
    markdown = (out / "report.md").read_text()
    table = markdown.split("| set | pip-dip elastic T=4")[1].split("\n\n")[0].splitlines()[2:]
    columns = [(p, red, t) for p in ("pip-dip", "positions") for red in ("elastic", "contact") for t in (4.0, 5.0)]
    lookup = {(tuple(r["contacts"]), r["plane"], r["reduction"], r["tendon_N"]): r["stable_area"] for r in regions}
    for line in table:
        cells = [cell.strip() for cell in line.strip("|").split("|")]
        contacts = tuple(int(v) for v in cells[0].strip("{}").split(","))
        for cell, (plane, reduction, tendon) in zip(cells[1:], columns):
            assert float(cell) == pytest.approx(lookup[(contacts, plane, reduction, tendon)], rel=1e-3, abs=1e-12)


def test_study_cli_errors(capsys, tmp_path):
    code = main(["study", "--out", str(tmp_path), "--workers", "0"])
    assert code == 2 and "--workers must be >= 1" in capsys.readouterr().err
    blocker = tmp_path / "file"
    blocker.write_text("")
    code = main(["study", "--out", str(blocker), "--quick"])
    assert code == 2 and "not a folder" in capsys.readouterr().err


# -- the prose states only what the data beside it says ----------------------------------------------
#
# An evaluator of the claim records of its own (not drake_hand.report.claims): every number a sentence
# quotes is recomputed from the data files, every comparison that chose a sentence's words is decided
# again, and no sentence holds a digit that is not a quoted part (or a citation such as "Eq. (9)").


def _many(values):
    return list(values[0]) if len(values) == 1 and isinstance(values[0], list) else list(values)


def _competition_ranks(values, rel):
    tolerance = rel * max(abs(v) for v in values)
    return [1 + sum(w - v > tolerance for w in values) for v in values]


def _orders_alike(a, b):
    pairs = [(i, j) for i in range(len(a)) for j in range(i + 1, len(a))]
    return all(np.sign(a[j] - a[i]) == np.sign(b[j] - b[i]) for i, j in pairs)


OPERATIONS = {
    "min": lambda *v: min(_many(v)), "max": lambda *v: max(_many(v)), "sum": lambda *v: sum(_many(v)),
    "mean": lambda *v: sum(_many(v)) / len(_many(v)), "median": lambda *v: float(np.median(_many(v))),
    "len": len, "add": lambda a, b: a + b, "sub": lambda a, b: a - b, "mul": lambda a, b: a * b,
    "div": lambda a, b: a / b, "abs": abs, "not": np.logical_not, "and": np.logical_and,
    "count": lambda *v: int(sum(np.sum(x) for x in _many(v))),
    "mask": lambda rows: np.array([[c == "1" for c in row] for row in rows]),
    "argmax": lambda *v: int(np.argmax(_many(v))), "pick": lambda i, *v: _many(v)[i],
    "all": lambda *v: all(_many(v)), "any": lambda *v: any(_many(v)), "eq": lambda a, b: a == b,
    "lt": lambda a, b: a < b, "le": lambda a, b: a <= b, "gt": lambda a, b: a > b, "ge": lambda a, b: a >= b,
    "if": lambda c, a, b: a if c else b, "list": lambda *v: list(v),
    "field": lambda rows, key: [row[key] for row in rows], "lengths": lambda rows: [len(r) for r in rows],
    "select": lambda values, keep: [v for v, k in zip(values, keep) if k],
    "count_eq": lambda values, x: sum(v == x for v in values),
    "count_contains": lambda rows, x: sum(x in row for row in rows),
    "join": lambda values, sep: sep.join(map(str, values)), "nz": lambda v: 0.0 if v is None else v,
    "concat": lambda *v: [x for values in v for x in values],
    "ranks": _competition_ranks, "same_order": _orders_alike,
    "removesuffix": lambda text, suffix: text[:-len(suffix)] if text.endswith(suffix) else text,
}
COMPARE = {"<": lambda a, b: a < b, "<=": lambda a, b: a <= b, ">": lambda a, b: a > b,
           ">=": lambda a, b: a >= b, "==": lambda a, b: a == b, "!=": lambda a, b: a != b}
# What may carry digits outside a quoted part: citations of the article, section numbers, names of
# variables (q5, J2) and signs in definitions (u_i < 0); any other digit in a sentence would be a number
# typed in, not computed.
CITATIONS = re.compile(r"Eq\. \(\d+\)(–\(\d+\))?|§\d+(\.\d+)*|Fig\. \d+|\*Electronics\* 13\(7\) 1319, 2024"
                       r"|[Ss]ection \d+|μ = η = 0|[<>] 0\b|\b[A-Za-z]+_?\d+\b")


def _evaluate(expression, folder, cache):
    if "const" in expression:
        return expression["const"]
    if "source" in expression:
        if expression["source"] not in cache:
            cache[expression["source"]] = json.loads((folder / expression["source"]).read_text())
        value = cache[expression["source"]]
        for key in expression["at"]:
            value = value[key]
        return value
    return OPERATIONS[expression["op"]](*(_evaluate(arg, folder, cache) for arg in expression["args"]))


def _formatted(value, fmt):
    if fmt == "label":
        return "{" + ",".join(str(v) for v in value) + "}"
    if fmt == "pct":  # a fraction as a percentage: whole percents from 10 %, two digits, then e-notation
        value = 100 * value
        if value == 0 or abs(value) >= 10:
            return f"{round(value):,}\N{NO-BREAK SPACE}%"
        return ("%.2g\N{NO-BREAK SPACE}%%" if abs(value) >= 0.1 else "%.1e\N{NO-BREAK SPACE}%%") % value
    return format(value, fmt)


def _same(a, b):
    if isinstance(a, float) or isinstance(b, float):
        return math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-15)  # JSON round trip of a float: exact up to repr
    return a == b


def _prose_blocks(markdown: str) -> list[str]:
    """Paragraphs and bullets of the report: not headings, tables, figures or their captions."""
    blocks, after_figure = [], False
    for block in markdown.split("\n\n"):
        block = block.strip()
        if not block or block.startswith(("#", "|")):
            after_figure = False
            continue
        if block.startswith("!["):
            after_figure = True
            continue
        if after_figure and block.startswith("*") and block.endswith("*"):
            after_figure = False
            continue
        after_figure = False
        if block.startswith("- "):  # bullets; the summary's end with a link to their section
            lines = [re.sub(r" \(\[more\]\(#[\w-]+\)\)$", "", line[2:]) for line in block.splitlines()]
            blocks += [line for line in lines if not re.fullmatch(r"\[[^\]]+\]\(#[\w-]+\)", line)]  # contents
        else:
            blocks.append(block)
    return blocks


def claim_problems(folder) -> list[str]:
    """Everything in report.md that the data files beside it do not say (empty: the report is true)."""
    claims = json.loads((folder / "claims.json").read_text())
    texts = {claim["text"] for claim in claims}
    problems = [f"unrecorded prose: {block[:80]}" for block in _prose_blocks((folder / "report.md").read_text())
                if block not in texts]
    cache: dict = {}
    for claim in claims:
        parts = claim["parts"]
        where = claim["text"][:60]
        if claim["template"].format(**{name: part["text"] for name, part in parts.items()}) != claim["text"]:
            problems.append(f"text is not its template filled: {where}")
        fields = {field for _, field, _, _ in string.Formatter().parse(claim["template"]) if field}
        if fields != set(parts):
            problems.append(f"parts recorded but not said, or said but not recorded: {where}")
        typed = [re.sub(r"\{[a-zA-Z_0-9]+\}", "", claim["template"])] + [
            part["text"] for part in parts.values() if part["kind"] == "text"]
        for piece in typed:
            if re.search(r"\d", CITATIONS.sub("", piece)):
                problems.append(f"a number typed into the prose: {CITATIONS.sub('', piece)[:80]!r}")
        for name, part in parts.items():
            if part["kind"] == "quote":
                value = _evaluate(part["expression"], folder, cache)
                value = value.item() if isinstance(value, np.generic) else value
                if not _same(value, part["value"]) or _formatted(value, part["format"]) != part["text"]:
                    problems.append(f"{name} = {part['text']} but the data say {value!r}: {where}")
            elif part["kind"] == "verdict":
                holds = bool(COMPARE[part["comparison"]](_evaluate(part["left"], folder, cache),
                                                         _evaluate(part["right"], folder, cache)))
                if part["text"] != (part["if_true"] if holds else part["if_false"]):
                    problems.append(f"{name} says {part['text']!r} but the comparison is {holds}: {where}")
    return problems


def test_report_states_only_what_its_data_say(report_folder):
    out, _ = report_folder
    claims = json.loads((out / "claims.json").read_text())
    quoted = [part for claim in claims for part in claim["parts"].values() if part["kind"] == "quote"]
    decided = [part for claim in claims for part in claim["parts"].values() if part["kind"] == "verdict"]
    assert len(quoted) > 100 and len(decided) > 10  # the check below is not vacuous
    assert claim_problems(out) == []


def test_the_claim_check_fails_on_a_report_its_data_contradict(report_folder, tmp_path):
    out, _ = report_folder
    shutil.copytree(out, tmp_path / "copy")
    copy = tmp_path / "copy"
    # A quoted number: the sweep's closed-form force on the last link, as if the data said otherwise.
    sweep = json.loads((copy / "sweep.json").read_text())
    sweep[-1]["closed_form_contact_rule_N"] += 0.5
    (copy / "sweep.json").write_text(json.dumps(sweep))
    # A comparison: the reduction check, with the agreement rates of the two reductions exchanged.
    check = json.loads((copy / "reduction_check.json").read_text())
    summary = check["summary"]
    summary["elastic"]["agreement_rate"], summary["contact"]["agreement_rate"] = (
        summary["contact"]["agreement_rate"] - 0.01, summary["elastic"]["agreement_rate"] + 0.01)
    (copy / "reduction_check.json").write_text(json.dumps(check))
    # And a sentence typed in.
    report = (copy / "report.md").read_text()
    (copy / "report.md").write_text(report.replace("## 5.", "Our f7 is 0.60 N.\n\n## 5.", 1))
    problems = claim_problems(copy)
    assert any("but the data say" in p and "§4.1 forces" in p for p in problems)  # the sweep's paragraph
    assert any("but the comparison is" in p and "agrees" in p for p in problems)  # the reduction verdict
    assert any(p.startswith("unrecorded prose: Our f7") for p in problems)
