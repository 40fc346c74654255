"""The tendon sweep of the article's Fig. 3: contact force on each link against the tendon force.

For each link j a cylinder (default D = 20 mm) is placed so that the freely
closing finger first touches link j, at mid-link on its palmar surface, when
the tendon reaches T_onset (3.5 N, as in the article): the finger's free-
closing configuration q_i = T_onset r_i / k_i puts the mid-link surface point
at P, and the cylinder's centre goes to P + R y_j. The placement is checked
along the whole free closing (no other link, and not link j itself, touches
before T_onset); when a cylinder that large would touch early, its diameter is
reduced until it does not. Then T rises to T_final (5 N) and the equilibrium
solver (`drake_hand.physics.statics.equilibrium`, every joint free) gives the force on every
link at each tendon step. With ``friction="cone"`` the finger closes instead with
Coulomb friction (|f_t| <= mu f_n, rolling resistance eta): one quasi-static
closing (`drake_hand.physics.quasistatic.finger`) per link from T_onset to T_final, whose
history gives the force against the tendon directly (its ramp steps land on the
sweep's tensions); ``friction="fixed"`` with mu > 0 is the article's fixed ratio in
the equilibrium solver.

Joint limits: the free closing stops each joint at its limit (q_i = clip(T r_i / k_i,
q_lo,i, q_hi,i), `drake_hand.physics.statics.equilibrium.free_closing_within_limits`), so the
onset configuration, the placement check and the start of every closing lie inside the
model's limits, and the equilibrium keeps them there (its bounds).

Beside it stand two closed-form readings of the article's single-contact
model at the locked onset configuration: the ``contact`` rule f_j = tau_j / l_j^x
(Eq. (9) on row and column j; tau_j = (T - T_onset) r_j there, because the
springs balanced T_onset r_j at onset) and the ``elastic`` rule (the MCP, PIP or
DIP joint of the link's phalanx kept). The closed form evaluated at the
solved final configuration must reproduce the solved forces: the study checks
that as it goes.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import numpy as np

from drake_hand.article import SEC41_FINAL_N, SEC41_FORCES_N, SEC41_ONSET_N
from drake_hand.errors import InputError
from drake_hand.output import write_csv_atomic, write_json_atomic, write_text_atomic
from drake_hand.physics.geometry.objects import (
    Cylinder,
    MAX_DIAMETER_m,
    cylinder_on_face,
    face_gaps,
    validate_cylinders,
)
from drake_hand.physics.model.finger import Finger
from drake_hand.physics.statics.closed_form import contact_forces
from drake_hand.physics.statics.equilibrium import (
    AT_LIMIT_rad,
    EquilibriumResult,
    EquilibriumSolver,
    free_closing_within_limits,
)
from drake_hand.studies.friction import coulomb_parameters, coulomb_ramp
from drake_hand.studies.progress import track

SMALLEST_DIAMETER_m = 0.002


@dataclasses.dataclass(frozen=True)
class LinkSweep:
    """The sweep of one link.

    Args:
        link: the link the cylinder is placed against.
        cylinder: the placement used.
        tendon_N: tendon steps (K,), T_onset first.
        forces_N: equilibrium force on every link at every step (K, n).
        q_rad: equilibrium configurations (K, n).
        closed_form_contact_N: the article's locked-onset 'contact' rule for link j (K,).
        closed_form_elastic_N: the locked-onset 'elastic' rule for link j (K,).
        closed_form_check_rel: largest relative difference between the closed form at the
            solved final configuration and the solved forces (on-face contacts; without friction,
            None with it: the closed form has no Coulomb friction).
        tangential_N: friction force on every link at every step (K, n), along its tangent.
        friction: the friction model (``fixed`` or ``cone``), mu and eta of the sweep.
        at_limit: the joints (1-based) resting on a position limit at T_final.
    """

    link: int
    cylinder: Cylinder
    tendon_N: np.ndarray
    forces_N: np.ndarray
    q_rad: np.ndarray
    closed_form_contact_N: np.ndarray
    closed_form_elastic_N: np.ndarray
    closed_form_check_rel: float | None
    tangential_N: np.ndarray | None = None
    friction: dict | None = None
    at_limit: tuple[int, ...] = ()


def onset_cylinder(finger: Finger, link: int, tendon_onset_N: float, diameter_m: float,
                   contact_at: float = 0.5) -> Cylinder:
    """A cylinder the free-closing finger first touches on ``link`` at ``contact_at`` when T = T_onset.

    The diameter is reduced (by 30 % steps) until no link touches earlier.
    """
    if not 1 <= link <= finger.num_links:
        raise InputError(f"unknown link {link}: this finger has links 1..{finger.num_links}")
    _check_diameter(diameter_m)
    q_onset = free_closing_within_limits(finger, tendon_onset_N)
    diameter = diameter_m
    while diameter >= SMALLEST_DIAMETER_m:
        cylinder = cylinder_on_face(finger, q_onset, link, contact_at * finger.link_lengths_m[link - 1], diameter)
        if _touches_first_at_onset(finger, cylinder, link, tendon_onset_N):
            return cylinder
        diameter *= 0.7
    raise InputError(
        f"no cylinder of diameter >= {SMALLEST_DIAMETER_m} m touches link {link} first at T = "
        f"{tendon_onset_N} N: another link always gets there earlier"
    )


def _touches_first_at_onset(finger: Finger, cylinder: Cylinder, link: int, tendon_onset_N: float) -> bool:
    try:
        validate_cylinders(finger, [cylinder])
    except InputError:
        return False
    for tension in np.linspace(0.0, tendon_onset_N, 201)[:-1]:
        if np.min(face_gaps(finger, free_closing_within_limits(finger, tension), [cylinder]).gap_m) <= 0.0:
            return False
    at_onset = face_gaps(finger, free_closing_within_limits(finger, tendon_onset_N), [cylinder]).gap_m
    others = np.delete(at_onset, link - 1)
    return abs(at_onset[link - 1]) < 1e-12 and bool(np.all(others > 0.0))


def sweep_link(finger: Finger, link: int, *, tendon_onset_N: float = SEC41_ONSET_N,
               tendon_final_N: float = SEC41_FINAL_N, points: int = 16, diameter_m: float = 0.02,
               friction: str = "fixed", mu: float = 0.0, eta_m: float = 0.0) -> LinkSweep:
    """Force on every link while T rises from T_onset to T_final against the onset cylinder of ``link``."""
    _check_options(tendon_onset_N, tendon_final_N, points, diameter_m)
    coulomb = coulomb_parameters(friction, mu, eta_m)
    cylinder = onset_cylinder(finger, link, tendon_onset_N, diameter_m)
    tensions = np.linspace(tendon_onset_N, tendon_final_N, points)
    if coulomb is not None:
        forces, tangential, configurations, result = _coulomb_sweep(finger, cylinder, tensions, coulomb)
    else:
        forces, tangential, configurations, result = _equilibrium_sweep(finger, cylinder, tensions, mu)

    # The article's single-contact readings at the locked onset configuration.
    q_onset = free_closing_within_limits(finger, tendon_onset_N)
    locked = {
        rule: contact_forces(finger, np.broadcast_to(q_onset, (points, finger.num_links)), (link,), tensions,
                             reduction=rule).normal_N[:, 0]
        for rule in ("contact", "elastic")
    }
    # The closed form at the solved final configuration reproduces the solved forces.
    check = 0.0 if friction == "fixed" and mu == 0 else None
    on_face = [c for c in result.contacts if c.on_face] if result else []
    if check is not None and on_face and len(on_face) == len(result.contacts):
        links = [c.link for c in on_face]
        fractions = [c.along_link_m / finger.link_lengths_m[c.link - 1] for c in on_face]
        closed = contact_forces(finger, result.q_rad, links, tendon_final_N, contact_at=fractions,
                                reduction="contact", on_surface=True)
        solved = np.array([c.normal_force_N for c in on_face])
        check = float(np.max(np.abs(closed.normal_N - solved) / np.abs(solved)))
    return LinkSweep(
        link=link,
        cylinder=cylinder,
        tendon_N=tensions,
        forces_N=np.array(forces),
        q_rad=np.array(configurations),
        closed_form_contact_N=locked["contact"],
        closed_form_elastic_N=locked["elastic"],
        closed_form_check_rel=check,
        tangential_N=tangential,
        friction={"model": "coulomb" if coulomb is not None else "fixed ratio", "mu": float(mu),
                  "eta_m": float(eta_m)},
        at_limit=tuple(i + 1 for i, q in enumerate(configurations[-1])
                       if min(abs(q - finger.lower_limits_rad[i]),
                              abs(q - finger.upper_limits_rad[i])) <= AT_LIMIT_rad),
    )


def _equilibrium_sweep(finger: Finger, cylinder: Cylinder, tensions: np.ndarray, mu: float):
    """The equilibrium continued from the free-closing onset configuration, one tendon step at a time."""
    solver = EquilibriumSolver(finger, [cylinder], mu=mu)
    q = free_closing_within_limits(finger, tensions[0])
    forces, tangential, configurations = [], [], []
    result: EquilibriumResult | None = None
    for k, tension in enumerate(tensions):
        if k > 0:
            result = solver.solve(tension, q_start=q, tendon_start_N=tensions[k - 1], tendon_steps=1)
            q = result.q_rad
        normal, friction = _link_rows(finger, result.contacts if result else ())
        forces.append(normal)
        tangential.append(friction)
        configurations.append(q.copy())
    return np.array(forces), np.array(tangential), np.array(configurations), result


def _coulomb_sweep(finger: Finger, cylinder: Cylinder, tensions: np.ndarray, parameters):
    """One quasi-static Coulomb closing from the free-closing onset configuration at T_onset to T_final
    (`drake_hand.studies.friction.coulomb_ramp`), read at the sweep's tensions."""
    if finger.model is None:
        raise InputError("the Coulomb closing needs a finger loaded from its SDF (finger.model)")
    states, result = coulomb_ramp([cylinder], tensions, parameters, model=finger.model,
                                  q_start=free_closing_within_limits(finger, tensions[0]))
    rows = [_link_rows(finger, contacts) for _, contacts in states]
    return (np.array([normal for normal, _ in rows]), np.array([tangential for _, tangential in rows]),
            np.array([q for q, _ in states]), result)


def _link_rows(finger: Finger, contacts) -> tuple[np.ndarray, np.ndarray]:
    """Normal and tangential force on every link (summed over objects)."""
    normal, tangential = np.zeros(finger.num_links), np.zeros(finger.num_links)
    for contact in contacts:
        normal[contact.link - 1] += contact.normal_force_N
        tangential[contact.link - 1] += contact.tangential_force_N
    return normal, tangential


def _check_options(tendon_onset_N: float = SEC41_ONSET_N, tendon_final_N: float = SEC41_FINAL_N, points: int = 16,
                   diameter_m: float = 0.02) -> None:
    """The sweep's options, checked once before any solve (defaults: those of `sweep_link`)."""
    if not 0 < tendon_onset_N < tendon_final_N:
        raise InputError(f"need 0 < T_onset < T_final, got {tendon_onset_N} and {tendon_final_N}")
    if points < 2:
        raise InputError(f"points must be >= 2, got {points}")
    _check_diameter(diameter_m)


def _check_diameter(diameter_m: float) -> None:
    if not np.isfinite(diameter_m) or not SMALLEST_DIAMETER_m <= diameter_m <= MAX_DIAMETER_m:
        raise InputError(f"the sweep's cylinder diameter must be in [{SMALLEST_DIAMETER_m}, {MAX_DIAMETER_m}] m, "
                         f"got {diameter_m}")


def tendon_sweep(finger: Finger, *, links: list[int] | None = None, progress: bool = True,
                 **options) -> list[LinkSweep]:
    """`sweep_link` for every link (default all), with a progress bar."""
    links = links or list(range(1, finger.num_links + 1))
    _check_options(**{key: value for key, value in options.items() if key not in ("friction", "mu", "eta_m")})
    coulomb_parameters(options.get("friction", "fixed"), options.get("mu", 0.0), options.get("eta_m", 0.0))
    unknown = [link for link in links if not 1 <= link <= finger.num_links]
    if unknown:
        raise InputError(f"unknown link(s) {unknown}: this finger has links 1..{finger.num_links}")
    return [sweep_link(finger, link, **options)
            for link in track(links, total=len(links), description="tendon sweep", unit="link", enabled=progress)]


def summary_rows(sweeps: list[LinkSweep]) -> list[dict]:
    """One row per link at T_final: our forces beside the article's."""
    rows = []
    for sweep in sweeps:
        final = sweep.forces_N[-1]
        rows.append({
            "link": sweep.link,
            "diameter_m": sweep.cylinder.diameter_m,
            "center_m": list(sweep.cylinder.center_m),
            "tendon_onset_N": float(sweep.tendon_N[0]),
            "tendon_final_N": float(sweep.tendon_N[-1]),
            "force_N": float(final[sweep.link - 1]),
            "other_contacts": {str(j + 1): float(f) for j, f in enumerate(final) if f > 0 and j + 1 != sweep.link},
            "closed_form_contact_rule_N": float(sweep.closed_form_contact_N[-1]),
            "closed_form_elastic_rule_N": float(sweep.closed_form_elastic_N[-1]),
            "article_N": SEC41_FORCES_N.get(sweep.link),
            "closed_form_check_rel": sweep.closed_form_check_rel,
            "joints_at_limit": list(sweep.at_limit),
        })
        if sweep.friction is not None and (sweep.friction["mu"] > 0 or sweep.friction["model"] == "coulomb"):
            rows[-1] |= {"friction": sweep.friction,
                         "tangential_force_N": float(sweep.tangential_N[-1][sweep.link - 1])}
    return rows


def write_sweep(sweeps: list[LinkSweep], out_dir: str | os.PathLike) -> dict[str, Path]:
    """Writes sweep.csv (every step), sweep.json (summary) and sweep_table.md (the figure:
    `drake_hand.viz.plots.plot_sweep`)."""
    out = Path(out_dir)
    steps = []
    for sweep in sweeps:
        for k, tension in enumerate(sweep.tendon_N):
            steps.append({
                "placed_on_link": sweep.link,
                "tendon_N": float(tension),
                **{f"force_link_{j + 1}_N": float(f) for j, f in enumerate(sweep.forces_N[k])},
                "closed_form_contact_rule_N": float(sweep.closed_form_contact_N[k]),
                "closed_form_elastic_rule_N": float(sweep.closed_form_elastic_N[k]),
            })
            if sweep.friction is not None and sweep.friction["mu"] > 0:
                steps[-1] |= {f"tangential_link_{j + 1}_N": float(f) for j, f in enumerate(sweep.tangential_N[k])}
    rows = summary_rows(sweeps)
    files = {
        "csv": write_csv_atomic(out / "sweep.csv", steps),
        "json": write_json_atomic(out / "sweep.json", rows),
        "table": write_text_atomic(out / "sweep_table.md", summary_table(rows)),
    }
    return files


def summary_table(rows: list[dict]) -> str:
    def number(value):
        return "—" if value is None else f"{value:.3f}"

    lines = [
        "| link | ours: equilibrium (all joints free) [N] | closed form, locked onset, `contact` rule [N] "
        "| closed form, locked onset, `elastic` rule [N] | article §4.1 [N] | other links touched |",
        "|---|---|---|---|---|---|",
    ]
    for row in rows:
        others = ", ".join(f"{link}: {force:.3f}" for link, force in row["other_contacts"].items()) or "none"
        lines.append(
            f"| {row['link']} | {number(row['force_N'])} | {number(row['closed_form_contact_rule_N'])} | "
            f"{number(row['closed_form_elastic_rule_N'])} | {number(row['article_N'])} | {others} |"
        )
    return "\n".join(lines) + "\n"
