"""An independent reading of the article's claims from the experiments' files, for the tests.

Written from the claims' stated thresholds and rules (docs/claims.md), without importing
drake_hand.studies.article_claims: `variant_verdicts(data)` gives {claim id: {variant: verdict}}
and `sentence(verdicts)` the rule R1 over them.
"""

import math

import numpy as np

RES = 0.05                     # sensor resolution, N
TENDON_TOL = 0.05              # tendon forces compared to, N
VALUE_TOL = 0.10               # Sec. 4.1 values, relative
ALIKE_TOL = 0.10               # Sec. 4.1 pairs, relative to the pair's mean force
DISCREPANCY = {(1, 5): 0.09, (2, 3): 0.03, (4, 6): 0.12}
ARTICLE_N = {1: 0.94, 4: 1.78, 5: 0.94, 6: 1.78, 7: 0.68}
ORDER = [(2, 3), (4, 6), (1, 5), (7,)]
RANK = {(1, 5, 7): 1, (2, 6, 7): 1, (2, 5, 7): 2, (3, 5, 7): 2, (4, 5, 7): 2, (4, 6, 7): 2, (1, 6, 7): 3, (3, 6, 7): 3}
SMALL = [(1, 6, 7), (3, 6, 7)]
S, C, U = "supported", "contradicted", "untestable"


def every(verdicts):
    """R2."""
    return C if C in verdicts else S if S in verdicts else U


def sentence(verdicts):
    """R1."""
    testable = set(verdicts) - {U}
    return testable.pop() if len(testable) == 1 else U


def _strict(a, b, tol):
    return S if a - b > tol else C if b - a > tol else U


def _unreadable(curve):
    f = curve["force_N"]
    others = curve["other_links_N"]
    # A pin on link 1 that does not slide: one joint equation, two force components (indeterminate).
    return bool(curve["error"] or any(curve["sliding"]) or (others and max(others) > RES)
                or (f and max(f) > RES and f[-1] <= RES) or curve["link"] == 1)


def fig5_verdicts(fig5):
    out = {k: {} for k in ("sec41-force-rises", "sec41-force-values", "sec41-pairs-alike", "sec41-links23-best",
                           "sec41-order", "sec42-link2-least-tendon", "sec51-pairs-alike", "sec51-discrepancy-order")}
    curves = {c["link"]: c for c in fig5["curves"]}
    onset, final = fig5["tendon_onset_N"], fig5["tendon_final_N"]
    grid = np.linspace(onset, final, 21)
    for reading, key in (("locked", "closed_form_contact_N"), ("free", "force_N")):
        ok = {link: not (reading == "free" and _unreadable(c)) for link, c in curves.items()}
        end = {link: c[key][-1] for link, c in curves.items() if ok[link]}
        rises = []
        for link, c in curves.items():
            if not ok[link]:
                continue
            t, f = np.array(c["tendon_N"]), np.array(c[key])
            after = f[t >= onset - 1e-9]
            rises.append(S if after[-1] - after[0] > RES and np.max(-np.diff(after), initial=0) <= RES else C)
        out["sec41-force-rises"][reading] = every(rises)
        out["sec41-force-values"][reading] = every([S if abs(end[k] - v) <= VALUE_TOL * v else C
                                                    for k, v in ARTICLE_N.items() if k in end])

        def ramp(link, key=key):
            return np.interp(grid, curves[link]["tendon_N"], curves[link][key])

        alike, measured, gaps = [], [], {}
        for a, b in DISCREPANCY:
            if not (ok[a] and ok[b]):
                continue
            gap = float(np.mean(np.abs(ramp(a) - ramp(b))))
            gaps[(a, b)] = gap
            alike.append(S if gap <= ALIKE_TOL * np.mean(0.5 * (ramp(a) + ramp(b))) else C)
            measured.append(S if gap <= DISCREPANCY[(a, b)] else C)
        out["sec41-pairs-alike"][reading] = every(alike)
        out["sec51-pairs-alike"][reading] = every(measured)
        out["sec51-discrepancy-order"][reading] = every(
            [_strict(gaps[p], gaps[(2, 3)], 0.01) for p in ((1, 5), (4, 6)) if p in gaps and (2, 3) in gaps])
        for claim, groups in (("sec41-links23-best", [(2, 3), (4, 6, 1, 5, 7)]), ("sec41-order", ORDER)):
            items = []
            for upper, lower in zip(groups[:-1], groups[1:]):
                if all(k in end for k in upper + lower):
                    items.append(_strict(min(end[k] for k in upper), max(end[k] for k in lower), RES))
            out[claim][reading] = every(items)
        out["sec42-link2-least-tendon"][reading] = _least_tendon(curves, end, key)
    return out


def _least_tendon(curves, end, key):
    """Tendon force at which each pin first reaches the smallest final force; link 2 lowest (3 not lower)."""
    if 2 not in end or min(end.values()) <= 2 * RES:
        return U
    target = min(end.values())
    need = {}
    for link in end:
        t, f = np.array(curves[link]["tendon_N"]), np.array(curves[link][key])
        i = int(np.nonzero(f >= target)[0][0])
        need[link] = t[i] if i == 0 else t[i - 1] + (target - f[i - 1]) * (t[i] - t[i - 1]) / (f[i] - f[i - 1])
    items = []
    for link in end:
        if link == 3:
            items.append(C if need[3] < need[2] - TENDON_TOL else S)
        elif link != 2:
            items.append(_strict(need[link], need[2], TENDON_TOL))
    return every(items)


def region_verdicts(regions, finger):
    claims = ("sec42-larger-tension", "sec42-ranking", "sec42-avoid-small-sets", "sec42-avoid-link1", "sec42-best-set")
    out = {k: {} for k in claims}
    table = {}
    for r in regions:
        table.setdefault((r["reduction"], r["plane"]), {}).setdefault(r["resolution"], {})[
            (tuple(r["contacts"]), r["tendon_N"])] = (r["stable_area"], r["cell_area"])
    for (reduction, plane), grids in table.items():
        fine, coarse = max(grids), min(grids)
        cell = max(c for _, c in grids[coarse].values())

        def area(s, t, g, grids=grids):
            return grids[g][(s, t)][0]

        def err(s, t, fine=fine, coarse=coarse):
            return abs(area(s, t, fine) - area(s, t, coarse))

        def rel(s, ts, t, tt, g, fine=fine, cell=cell):
            tol = err(s, ts) + err(t, tt) + cell + 0.01 * max(area(s, ts, fine), area(t, tt, fine))
            return _strict(area(s, ts, g), area(t, tt, g), tol)

        sets = sorted({s for s, t in grids[fine] if t == 5.0})
        per_grid = {k: [] for k in claims}
        for g in (fine, coarse):
            items = []
            for s in sets:
                if all(area(s, t, gg) == 0 for t in (4.0, 5.0) for gg in (fine, coarse)):
                    items.append(U)
                else:
                    items.append(rel(s, 5.0, s, 4.0, g))
            per_grid["sec42-larger-tension"].append(every(items))
            pairs = [rel(s, 5.0, t, 5.0, g) for s in RANK for t in RANK if RANK[s] < RANK[t]]
            testable = [p for p in pairs if p != U]
            if not testable or len(testable) < 0.5 * len(pairs):
                per_grid["sec42-ranking"].append(U)
            else:
                per_grid["sec42-ranking"].append(S if testable.count(S) >= 0.75 * len(testable) else C)
            per_grid["sec42-avoid-small-sets"].append(every([rel(t, 5.0, s, 5.0, g) for s in SMALL
                                                             for t in RANK if t not in SMALL]))
            one, other = [s for s in sets if 1 in s], [s for s in sets if 1 not in s]
            means = [float(np.mean([area(s, 5.0, g) for s in group])) for group in (other, one)]
            tol = (np.mean([err(s, 5.0) for s in one]) + np.mean([err(s, 5.0) for s in other]) + cell
                   + 0.01 * max(means))
            per_grid["sec42-avoid-link1"].append(_strict(means[0], means[1], tol))
            relations = [rel((2, 6, 7), 5.0, s, 5.0, g) for s in sets if s != (2, 6, 7)]
            per_grid["sec42-best-set"].append(C if C in relations else U if U in relations else S)
        for claim in claims:
            a, b = per_grid[claim]
            out[claim][f"{reduction}/{plane}"] = a if a == b else U
    k, elastic = np.array(finger["stiffness_Nm_per_rad"]), np.array(finger["elastic"])
    out["sec42-hinges-softer"] = {"model": S if k[~elastic].min() >= 10 * k[elastic].max() else C}
    return out


def fig7_verdicts(fig7):
    out = {k: {} for k in ("sec52-167-link6-unloaded", "sec52-167-links1-7-pressed", "sec52-167-84mm-link1-lost",
                           "sec52-167-84mm-link7-only", "sec52-267-all-pressed", "sec52-link1-impact",
                           "sec52-model-validated")}
    sources = ("quasistatic-tension", "quasistatic-motor", "simulation")

    def forces(run, source):
        h = [h for h in run["histories"] if h["source"] == source]
        if not h or h[0]["error"] or not h[0]["forces_N"]:
            return None, None
        return np.array(h[0]["forces_N"]), np.array(h[0]["axis"])

    for source in sources:
        six, seventeen, lost, only7, spikes = [], [], [], [], []
        for run in (r for r in fig7["runs"] if r["sensors"] == [1, 6, 7] and r["placement"] == "geometric"):
            f, t = forces(run, source)
            if f is None:
                continue
            if np.any(f[:, [0, 5, 6]] > RES):
                six.append(S if f[:, 5].max() <= RES else C)
                seventeen.append(S if f[:, 0].max() > RES and f[:, 6].max() > RES else C)
            if math.isclose(run["diameter_m"], 0.084):
                lost.append(S if f[:, 0].max() > RES and f[-1, 0] <= RES else C)
                only7.append(S if f[-1, 6] > RES and f[-1, 0] <= RES and f[-1, 5] <= RES else C)
            if source == "simulation":
                touched = np.flatnonzero(f[:, 0] > RES)
                if len(touched):
                    t0 = t[touched[0]]
                    base = f[(t > t0 + 0.02) & (t <= t0 + 0.1), 0]
                    if len(base):
                        # the largest force that every sample of a 1 ms window reads
                        peak = max((f[k:np.nonzero(t >= t[k] + 0.001 - 1e-9)[0][0] + 1, 0].min()
                                    for k in np.nonzero((t >= t0) & (t <= t0 + 0.02))[0]
                                    if t[-1] >= t[k] + 0.001 - 1e-9), default=0.0)
                        spikes.append(peak >= 2 * base.mean() and peak - base.mean() > 2 * RES)
        out["sec52-167-link6-unloaded"][f"geometric/{source}"] = every(six)
        out["sec52-167-links1-7-pressed"][f"geometric/{source}"] = every(seventeen)
        if any(math.isclose(r["diameter_m"], 0.084) for r in fig7["runs"]):
            out["sec52-167-84mm-link1-lost"][f"geometric/{source}"] = every(lost)
            out["sec52-167-84mm-link7-only"][f"geometric/{source}"] = every(only7)
        if source == "simulation":
            out["sec52-link1-impact"]["geometric/simulation"] = (U if not spikes else
                                                                  S if sum(spikes) >= 0.5 * len(spikes) else C)
        for placement in sorted({r["placement"] for r in fig7["runs"]}):
            items = []
            for run in (r for r in fig7["runs"] if r["sensors"] == [2, 6, 7] and r["placement"] == placement):
                f, _ = forces(run, source) if run["histories"] else (None, None)
                if f is None:
                    continue
                trio = f[:, [1, 5, 6]]
                together = np.flatnonzero(np.all(trio > RES, axis=1))
                items.append(S if len(together) and np.all(trio[together[0]:] > RES) else C)
            out["sec52-267-all-pressed"][f"{placement}/{source}"] = every(items)
        for reduction in sorted({r for run in fig7["runs"] for r in (run["model_prediction"] or {})}):
            items = []
            for run in (r for r in fig7["runs"] if r["placement"] == "geometric"):
                f, _ = forces(run, source) if run["histories"] else (None, None)
                prediction = (run["model_prediction"] or {}).get(reduction)
                if f is None or prediction is None:
                    continue
                predicted = [k for k, p in zip(run["sensors"], prediction) if p is not None and p > 0]
                observed = [k for k in run["sensors"] if f[-1, k - 1] > RES]
                items.append(S if predicted == observed else C)
            out["sec52-model-validated"][f"{reduction}/{source}"] = every(items)
    return out


def fig8_verdicts(fig8):
    planned = [len(e["planned_outcome"]["contacts"]) >= 2 for e in fig8
               if e["planned"]["achievable"] and e["planned_outcome"] and not e["planned_outcome"]["error"]]
    counts = [len(o["contacts"]) for e in fig8 for o in e["random"] if not o["error"]]
    outcomes = [o for e in fig8 for o in ([e["planned_outcome"]] if e["planned_outcome"] else []) + e["random"]
                if not o["error"]]
    many = [o["margin_N"] for o in outcomes if len(o["contacts"]) >= 2]
    one = [o["margin_N"] for o in outcomes if len(o["contacts"]) == 1]
    return {"sec53-planned-more-contacts": {"quasistatic-tension": every([S if p else C for p in planned])},
            "sec53-random-one-contact": {"quasistatic-tension": U if not counts else
                                         S if np.median(counts) == 1 else C},
            "sec53-multiple-contacts-margin": {"quasistatic-tension": U if not (many and one) else
                                               _strict(np.mean(many), np.mean(one), RES)}}


def variant_verdicts(data):
    """{claim id: {variant name: verdict}} from the files' data (fig5, regions, fig7, fig8, finger)."""
    out = {}
    out |= fig5_verdicts(data["fig5"])
    out |= region_verdicts(data["regions"], data["finger"])
    out |= fig7_verdicts(data["fig7"])
    out |= fig8_verdicts(data["fig8"])
    return out
