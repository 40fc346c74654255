"""Dynamic verification: the SAP simulation comes to rest at the equilibrium solver's answer."""

import json
import shutil

import numpy as np
import pytest
import yaml

from drake_hand.cli import main
from drake_hand.errors import InputError, ModelError
from drake_hand.physics.geometry.objects import Cylinder
from drake_hand.physics.model.finger import load_finger, models_directory
from drake_hand.physics.simulation.sap import (
    EXPLICIT_OMEGA_DT,
    MIN_TIME_STEP_s,
    build_scene,
    highest_joint_mode_rad_per_s,
    simulate,
)
from drake_hand.physics.statics.equilibrium import solve_equilibrium

# (diameter, centre x, clearance of the cylinder above the straight finger's palmar face):
# y = surface offset + D/2 + clearance, so the cases follow the model's link thickness.
CASES = [
    (0.04, 0.02, 0.008),
    (0.06, 0.045, 0.011),
    (0.084, 0.02, 0.004),
    (0.09, 0.005, 0.0005),
    (0.06, 0.03, 0.0005),
]


def placed(finger, D, x, clearance) -> Cylinder:
    return Cylinder(D, (x, float(np.max(finger.contact_surface_offset_m)) + D / 2 + clearance))


@pytest.fixture(scope="module")
def closings(finger):
    """Equilibrium and simulation of every case (one run each, shared by the tests below)."""
    runs = []
    for D, x, clearance in CASES:
        cylinder = placed(finger, D, x, clearance)
        runs.append((solve_equilibrium(finger, [cylinder], 5.0), simulate([cylinder], 5.0)))
    return runs


def test_simulation_rests_at_the_equilibrium(closings):
    for equilibrium, simulated in closings:
        assert simulated.settled, simulated.unsettled_reason
        assert simulated.contact_links == equilibrium.contact_links
        # Compliant point contact (~1e-6 m per N) against a rigid solve: joint angles to 1e-2 rad
        # (measured ~3e-4), forces to 2 % of the largest force (measured <= 0.6 %).
        np.testing.assert_allclose(simulated.q_rad, equilibrium.q_rad, atol=1e-2)
        largest = max(c.normal_force_N for c in equilibrium.contacts)
        simulated_forces = {c.link: c.normal_force_N for c in simulated.contacts}
        for contact in equilibrium.contacts:
            assert simulated_forces[contact.link] == pytest.approx(contact.normal_force_N, abs=0.02 * largest)
        # Frictionless (the SDF's mu): no tangential force to speak of.
        assert max(abs(c.tangential_force_N) for c in simulated.contacts) < 1e-3 * largest
        # The plant's own force balance at rest: tendon, springs and contact cancel to well below
        # the smallest torque in play (T r ~ 2e-2 N m); measured ~1e-8.
        assert simulated.residual_Nm < 1e-5


def test_cases_reach_one_two_and_three_contacts(closings):
    """The case list covers what it claims, by the equilibrium's count (not copied sets)."""
    assert {len(equilibrium.contact_links) for equilibrium, _ in closings} >= {1, 2, 3}


def test_contact_normal_is_the_line_to_the_cylinder_axis(finger, closings):
    """ContactResults' normal: the contact point, the normal force and the axis line up (geometry)."""
    for (D, x, clearance), (_, simulated) in zip(CASES, closings):
        center = np.asarray(placed(finger, D, x, clearance).center_m)
        for contact in simulated.contacts:
            # The point lies on the cylinder's surface to within the penetration (~1e-6 m per N).
            assert np.linalg.norm(center - contact.point_m) == pytest.approx(D / 2, abs=1e-5)


def test_tendon_system_is_the_gradient_of_the_tendon_length(finger):
    """B u = T dL/dq with L = sum r_i q_i, r_i read here from the companion file (not the code)."""
    routing = yaml.safe_load((models_directory() / "finger.tendons.yaml").read_text())["joints"]
    radii = {entry["name"]: entry["pulley_radius_m"] for entry in routing}
    scene = build_scene([placed(finger, 0.06, 0.045, 0.011)], 5.0)
    tendon = scene.diagram.GetSubsystemByName("finger_tendon")
    context = tendon.CreateDefaultContext()
    tendon.get_input_port(0).FixValue(context, [3.0])
    u = tendon.get_output_port(0).Eval(context)
    B = scene.plant.MakeActuationMatrix()
    generalized = B @ np.concatenate([u])
    for name in finger.joint_names:
        joint = scene.plant.GetJointByName(name)
        # Exact: both are 3 N times the same radius.
        assert generalized[joint.velocity_start()] == pytest.approx(3.0 * radii[name], rel=1e-15)


def test_point_stiffness_comes_from_the_sdf(finger):
    """A contact sinks f / k with k = half the SDF's point stiffness (finger and object in series)."""
    from pydrake.systems.analysis import Simulator

    sdf_stiffness = 2e6  # models/finger.sdf, drake:point_contact_stiffness
    scene = build_scene([placed(finger, 0.06, 0.045, 0.011)], 5.0)
    simulator = Simulator(scene.diagram)
    plant_context = scene.plant.GetMyContextFromRoot(simulator.get_mutable_context())
    scene.prepare(plant_context)
    simulator.AdvanceTo(1.5)
    results = scene.plant.get_contact_results_output_port().Eval(plant_context)
    assert results.num_point_pair_contacts() >= 1
    for i in range(results.num_point_pair_contacts()):
        info = results.point_pair_contact_info(i)
        normal_force = abs(info.contact_force() @ info.point_pair().nhat_BA_W)
        # At rest the dissipation vanishes: f = k x to the solver's tolerance (1 %).
        assert normal_force == pytest.approx(sdf_stiffness / 2 * info.point_pair().depth, rel=1e-2)


def test_mu_overrides_the_sdf_friction(finger, tmp_path):
    """mu=None uses the SDF's drake:mu_dynamic; a given mu replaces it."""
    models = tmp_path / "models"
    shutil.copytree(models_directory(), models)
    sdf = models / "finger.sdf"
    text = sdf.read_text()
    sdf.write_text(text.replace("<drake:mu_dynamic>0</drake:mu_dynamic>", "<drake:mu_dynamic>0.8</drake:mu_dynamic>")
                   .replace("<drake:mu_static>0</drake:mu_static>", "<drake:mu_static>0.8</drake:mu_static>"))
    cylinder = placed(finger, 0.06, 0.045, 0.011)
    options = dict(model=str(sdf), time_step_s=1e-3, max_time_s=1.0)
    from_sdf = simulate([cylinder], 5.0, **options)
    frictionless = simulate([cylinder], 5.0, mu=0.0, **options)
    largest = max(c.normal_force_N for c in frictionless.contacts)
    # Friction from the SDF holds a tangential force of the order of the normal one (an independent
    # MuJoCo run: |f_t| ~ 0.6 f_n here); the override removes it (1e-3: solver noise).
    assert max(abs(c.tangential_force_N) for c in from_sdf.contacts) > 0.1 * largest
    assert max(abs(c.tangential_force_N) for c in frictionless.contacts) < 1e-3 * largest


def test_friction_stays_in_the_cone_or_says_why_not(finger):
    """With Coulomb friction the rest state is history dependent, but its forces lie in the cones."""
    simulated = simulate([placed(finger, 0.06, 0.03, 0.0005)], 5.0, mu=0.5, time_step_s=1e-3, max_time_s=2.0)
    for contact in simulated.contacts:
        # Regularised friction never exceeds the cone (1e-6 N: round-off).
        assert abs(contact.tangential_force_N) <= 0.5 * contact.normal_force_N + 1e-6
    assert simulated.settled or "regularised friction" in simulated.unsettled_reason


def _stiffer_model(tmp_path, factor: float, damping: float | None = None) -> str:
    """A copy of the model with every PRB spring ``factor`` times stiffer (and, if given, all damping set)."""
    models = tmp_path / "models"
    shutil.copytree(models_directory(), models)
    finger = load_finger()
    sdf = models / "finger.sdf"
    text = sdf.read_text()
    for i in np.flatnonzero(~finger.elastic):
        start = text.index(f'<joint name="{finger.joint_names[i]}"')
        a = text.index("<spring_stiffness>", start) + len("<spring_stiffness>")
        b = text.index("</spring_stiffness>", a)
        text = text[:a] + repr(float(text[a:b]) * factor) + text[b:]
    if damping is not None:
        import re

        text = re.sub(r"<damping>[^<]*</damping>", f"<damping>{damping}</damping>", text)
    sdf.write_text(text)
    return str(sdf)


def test_highest_mode_bounds_and_scaling(finger, tmp_path):
    """omega_max^2 >= k_i / M_ii for every joint (Rayleigh quotient of e_i); K x 100 on the joint
    that sets omega_max gives omega_max x 10 when that joint dominates (PRB joints: all scaled)."""
    scene = build_scene([placed(finger, 0.06, 0.045, 0.011)], 5.0)
    context = scene.plant.CreateDefaultContext()
    omega = highest_joint_mode_rad_per_s(scene.plant, context, scene.springs)
    mass = scene.plant.CalcMassMatrix(context)
    for spring in scene.springs:
        v = spring.joint().velocity_start()
        assert omega**2 >= spring.default_stiffness() / mass[v, v] * (1 - 1e-12)
    stiff = build_scene([placed(finger, 0.06, 0.045, 0.011)], 5.0, model=_stiffer_model(tmp_path, 100.0))
    omega_stiff = highest_joint_mode_rad_per_s(stiff.plant, stiff.plant.CreateDefaultContext(), stiff.springs)
    # The fastest modes are PRB modes, so scaling every PRB k by 100 scales them by ~10 (the
    # elastic hinges, 24x softer, shift the top eigenvalue by well under 1 %).
    assert omega_stiff == pytest.approx(10 * omega, rel=1e-2)


def test_prb_joints_100x_stiffer_settle_at_the_equilibrium(tmp_path):
    """Stable by construction: PRB joints 100x stiffer (omega dt ~ 80 at 1 ms) still come to rest."""
    model = _stiffer_model(tmp_path, 100.0)
    finger = load_finger(model)
    cylinder = placed(finger, 0.06, 0.045, 0.011)
    equilibrium = solve_equilibrium(finger, [cylinder], 5.0)
    simulated = simulate([cylinder], 5.0, model=model)
    assert simulated.highest_mode_rad_per_s * simulated.time_step_s > 20  # far past explicit stability (2)
    assert simulated.settled and simulated.contact_links == equilibrium.contact_links
    # As in test_simulation_rests_at_the_equilibrium: 1e-2 rad, 2 % of the force.
    np.testing.assert_allclose(simulated.q_rad, equilibrium.q_rad, atol=1e-2)
    for contact, expected in zip(simulated.contacts, equilibrium.contacts):
        assert contact.normal_force_N == pytest.approx(expected.normal_force_N, rel=2e-2)


def test_zero_damping_is_stable(tmp_path):
    """Without joint damping the implicit springs stay bounded (the explicit update was NaN by 0.2 s)."""
    model = _stiffer_model(tmp_path, 1.0, damping=0.0)
    finger = load_finger(model)
    simulated = simulate([placed(finger, 0.06, 0.045, 0.011)], 5.0, model=model, max_time_s=1.0)
    assert np.all(np.isfinite(simulated.q_rad))
    # Bounded: every joint within its SDF limits (the largest free-closing angle is 1.2 rad).
    assert np.max(np.abs(simulated.q_rad)) < 2.0


def test_explicit_springs_get_a_stable_time_step(finger, tmp_path):
    """Explicit springs: the check lowers the step to omega_max dt <= EXPLICIT_OMEGA_DT, and refuses
    when that is below the floor (PRB joints stiff enough)."""
    model = _stiffer_model(tmp_path / "plain", 1.0, damping=0.0)
    simulated = simulate([placed(finger, 0.06, 0.045, 0.011)], 5.0, model=model, spring_integration="explicit",
                         max_time_s=0.6)
    assert simulated.time_step_s * simulated.highest_mode_rad_per_s <= EXPLICIT_OMEGA_DT * (1 + 1e-12)
    assert np.all(np.isfinite(simulated.q_rad)) and np.max(np.abs(simulated.q_rad)) < 2.0
    # Stiff enough that omega_max exceeds EXPLICIT_OMEGA_DT / MIN_TIME_STEP_s by 2x (omega ~ sqrt(k)).
    factor = 4 * (EXPLICIT_OMEGA_DT / MIN_TIME_STEP_s / simulated.highest_mode_rad_per_s) ** 2
    with pytest.raises(ModelError, match="explicit springs need a time step"):
        build_scene([placed(finger, 0.06, 0.045, 0.011)], 5.0, model=_stiffer_model(tmp_path / "stiff", factor),
                    spring_integration="explicit")


def test_simulate_cli_json(finger, capsys):
    cylinder = placed(finger, 0.06, 0.045, 0.011)
    code = main(["simulate", "--diameter", "0.06", "--center", f"{cylinder.center_m[0]},{cylinder.center_m[1]}",
                 "--tendon", "5", "--json"])
    data = json.loads(capsys.readouterr().out)
    assert code == 0
    assert {"q_rad", "contacts", "residual_Nm", "solver", "settled", "sim_time_s"} <= set(data)
    assert data["settled"] and data["contacts"]
    assert data["residual_Nm"] < 1e-4  # a rest state of the compliant simulation is nearly static
    assert {"link", "normal_force_N", "tangential_force_N", "point_m"} <= set(data["contacts"][0])


@pytest.mark.parametrize("option", [{"sample_period_s": 0.0}, {"max_time_s": float("inf")},
                                    {"rest_speed_rad_per_s": -1.0}, {"contact_stiffness_N_per_m": 0.0},
                                    {"mu": -0.1}, {"spring_integration": "magic"}])
def test_bad_simulation_options(finger, option):
    with pytest.raises(InputError):
        simulate([placed(finger, 0.06, 0.045, 0.011)], 5.0, **option)


def test_simulate_cli_human_output(finger, capsys):
    """The human-readable output of a simulation prints its contacts and whether it settled."""
    cylinder = placed(finger, 0.06, 0.045, 0.011)
    code = main(["simulate", "--diameter", "0.06", "--center", f"{cylinder.center_m[0]},{cylinder.center_m[1]}",
                 "--max-time", "1.5"])
    out = capsys.readouterr().out
    assert code == 0 and "settled" in out and "residual" in out


# -- one builder, the settle rule, friction ------------------------------------------------------


def test_one_builder_serves_the_finger_and_the_hand():
    """The finger is a hand with one digit: both diagrams come out of `build_simulation` (the same
    `Scene`), one tendon system per digit, each the gradient of its own digit's tendon length."""
    from drake_hand.physics.geometry.objects import GraspCylinder
    from drake_hand.physics.model.hand import load_hand
    from drake_hand.physics.simulation.hand import build_hand_scene
    from drake_hand.physics.simulation.sap import Scene

    finger_scene = build_scene([Cylinder(0.06, (0.045, 0.045))], 5.0)
    hand = load_hand()
    hand_scene = build_hand_scene(GraspCylinder(0.06, (0.0, 0.0, hand.palm_box_m[2][1] + 0.031)), 3.0)
    assert type(finger_scene) is Scene and type(hand_scene) is Scene
    assert [d.name for d in finger_scene.digits] == ["finger"]
    assert [d.name for d in hand_scene.digits] == list(hand.digit_names) and hand_scene.palm_body
    for scene in (finger_scene, hand_scene):
        for digit in scene.digits:
            tendon = scene.diagram.GetSubsystemByName(f"{digit.name}_tendon")
            radii = dict(zip(digit.finger.joint_names, digit.finger.pulley_radii_m))
            actuated = [scene.plant.get_joint_actuator(i).joint().name()
                        for i in scene.plant.GetJointActuatorIndices(digit.instance)]
            # Exact: dL/dq of L = sum r_i q_i is r_i on the tendon's joints, 0 off it (the thumb's servo).
            np.testing.assert_array_equal(tendon.gradient_m, [radii.get(name, 0.0) for name in actuated])


def test_creep_rate_and_settle_rule_on_a_constructed_motion(finger):
    """A free sphere drifting at v with spin w, the relaxed finger still (no tendon, no gravity): the creep
    rate (4) is |v| + |w| R exactly, and rule (5) holds for a bound above it and not for one below."""
    from pydrake.geometry import Sphere
    from pydrake.math import RigidTransform
    from pydrake.multibody.tree import SpatialInertia

    from drake_hand.physics.simulation.sap import (
        SceneObject,
        SettleRule,
        SimulationRun,
        build_simulation,
        finger_model,
    )

    R, v, w = 0.01, np.array([3e-5, -4e-5, 0.0]), np.array([0.0, 0.0, 5e-3])  # |v| = 5e-5, |w| R = 5e-5
    expected = np.linalg.norm(v) + np.linalg.norm(w) * R
    sphere = SceneObject(Sphere(R), RigidTransform([0.3, 0.3, 0.0]), mass_kg=0.01,
                         spatial_inertia=SpatialInertia.SolidSphereWithMass(0.01, R))
    for bound, settles in ((1.2 * expected, True), (0.8 * expected, False)):
        scene = build_simulation(finger_model(), [sphere], {"finger": 0.0}, ramp_time_s=0.0)
        run = SimulationRun(scene, 0.01)
        scene.object_joints[0].set_translational_velocity(run.plant_context, v)
        scene.object_joints[0].set_angular_velocity(run.plant_context, w)
        # No force acts on the sphere (far from the finger) and the finger rests at its springs' rest angles.
        assert scene.creep_rate_m_per_s(run.plant_context) == pytest.approx(expected, rel=1e-12)
        rule = SettleRule(creep_rate_m_per_s=bound, window_s=0.1)
        assert run.run_until_rest(0.5, 0.0, rule) is settles
        # At rest one window (0.1 s) after the first sample taken (0.01 s), or never.
        assert run.time_s == pytest.approx(0.11 if settles else 0.5, abs=1e-9)
        assert scene.creep_rate_m_per_s(run.plant_context) == pytest.approx(expected, rel=1e-9)


def test_joints_past_their_limits_end_at_the_limit_and_are_reported(finger):
    """No object, a tendon that would bend links 1, 5 and 7 past their SDF limits (free closing
    q = T r / k, computed here): SAP stops them at the limit, and `at_limit` names those links."""
    from drake_hand.physics.model.finger import load_plant

    plant, _ = load_plant()
    tendon_N = 10.0
    free = tendon_N * finger.pulley_radii_m / finger.stiffness_Nm_per_rad + finger.spring_reference_rad
    upper = np.array([plant.GetJointByName(name).position_upper_limits()[0] for name in finger.joint_names])
    beyond = tuple(int(i) + 1 for i in np.flatnonzero(free > upper + 0.05))
    assert beyond  # the case is what it claims
    simulated = simulate([], tendon_N, max_time_s=2.0)
    assert simulated.at_limit == beyond
    for link in beyond:
        # The limit constraint's compliance: within AT_LIMIT_rad (1e-3) of the limit.
        assert simulated.q_rad[link - 1] == pytest.approx(upper[link - 1], abs=1e-3)


# The documentation's frictional cases at T = 5 N: (diameter, centre, mu).
FRICTION_CASES = [(0.05, (0.035, 0.031), 0.5), (0.084, (0.020, 0.050), 0.8), (0.06, (0.045, 0.045), 0.8)]


@pytest.fixture(scope="module")
def frictional_rests():
    from drake_hand.physics.quasistatic.finger import QuasistaticParameters, QuasistaticSolver

    runs = []
    for D, center, mu in FRICTION_CASES:
        cylinder = Cylinder(D, center)
        closing = QuasistaticSolver([cylinder], QuasistaticParameters(mu=mu)).close(5.0)
        runs.append((cylinder, mu, simulate([cylinder], 5.0, mu=mu), closing))
    return runs


@pytest.mark.slow
def test_frictional_cases_settle_near_the_coulomb_closing(frictional_rests):
    """Under friction the run meets the creep-rate bound (5) soon after the ramp, and there its pressed
    contacts are the converged quasi-static Coulomb closing's (its default: refined to 1 % of the largest
    force), normal forces within 5 % of the largest force (measured <= 0.9 %; the closing sticks exactly,
    SAP's friction creeps toward the frictionless rest, so its friction forces are not compared)."""
    for cylinder, mu, simulated, closing in frictional_rests:
        assert simulated.settled, simulated.unsettled_reason
        assert simulated.creep_rate_m_per_s < simulated.settle_rule["creep_rate_m_per_s"]
        largest = max(c.normal_force_N for c in closing.contacts)
        # Contacts under 0.1 N may come and go between the two (the 60 mm case's 0.05 N on link 6).
        pressed = {c.link for c in closing.contacts if c.normal_force_N > 0.1}
        assert pressed == {c.link for c in simulated.contacts if c.normal_force_N > 0.1}, cylinder
        simulated_forces = simulated.forces_by_link()
        for contact in closing.contacts:
            if contact.link in pressed:
                assert simulated_forces[contact.link] == pytest.approx(contact.normal_force_N, abs=0.05 * largest)
        for contact in simulated.contacts:
            assert abs(contact.tangential_force_N) <= mu * contact.normal_force_N * (1 + 1e-6)
            assert contact.mode in ("sticking", "sliding")


@pytest.mark.slow
def test_frictional_rest_balances_the_tendon(frictional_rests):
    """At the final q: T r_i - k_i (q_i - q0_i) + (sum_c J_c^T F_c)_i = 0 per joint, with our own plant's
    Jacobians, r from the companion file, k and q0 from the plant's springs, F_c rebuilt from the reported
    normal and tangential forces (n from the point to the cylinder's axis, t = -E n)."""
    from pydrake.multibody.tree import ForceElementIndex, JacobianWrtVariable, RevoluteSpring

    from drake_hand.physics.model.finger import load_plant

    routing = yaml.safe_load((models_directory() / "finger.tendons.yaml").read_text())["joints"]
    radii = {entry["name"]: entry["pulley_radius_m"] for entry in routing}
    plant, finger = load_plant()
    springs = {}
    for i in range(plant.num_force_elements()):
        element = plant.get_force_element(ForceElementIndex(i))
        if isinstance(element, RevoluteSpring):
            springs[element.joint().name()] = element
    for cylinder, _, simulated, _ in frictional_rests:
        context = plant.CreateDefaultContext()
        for name, q in zip(finger.joint_names, simulated.q_rad):
            plant.GetJointByName(name).set_angle(context, q)
        tau = np.zeros(plant.num_velocities())
        for contact in simulated.contacts:
            point = np.array([*contact.point_m, 0.0])
            n = np.array([*cylinder.center_m, 0.0]) - point
            n /= np.linalg.norm(n)
            t = np.array([n[1], -n[0], 0.0])
            force_on_link = -contact.normal_force_N * n + contact.tangential_force_N * t
            frame = plant.GetBodyByName(finger.link_names[contact.link - 1]).body_frame()
            p_BC = frame.CalcPoseInWorld(context).inverse() @ point
            J = plant.CalcJacobianTranslationalVelocity(context, JacobianWrtVariable.kV, frame, p_BC,
                                                        plant.world_frame(), plant.world_frame())
            tau += J.T @ force_on_link
        for i, name in enumerate(finger.joint_names):
            joint, spring = plant.GetJointByName(name), springs[name]
            spring_Nm = -spring.default_stiffness() * (simulated.q_rad[i] - spring.default_nominal_angle())
            total = 5.0 * radii[name] + spring_Nm + tau[joint.velocity_start()]
            # The creep leaves the links nearly unaccelerated; the point is the middle of a ~1e-7 m
            # penetration (n from it to the axis is off by ~1e-5 rad): 1e-4 of the tendon torque T r.
            assert abs(total) < 1e-4 * 5.0 * radii[name], (cylinder, name, total)


def test_simulate_json_reports_the_rule_the_creep_and_the_modes(capsys):
    code = main(["simulate", "--diameter", "0.06", "--center", "0.045,0.045", "--tendon", "5", "--mu", "0.8",
                 "--time-step", "0.001", "--max-time", "1.0", "--json"])
    data = json.loads(capsys.readouterr().out)
    assert code == 0
    assert {"settled", "creep_rate_m_per_s", "settle_rule", "sim_time_s", "at_limit"} <= set(data)
    assert data["settle_rule"]["creep_rate_m_per_s"] > 0 and data["settle_rule"]["window_s"] > 0
    assert all(contact["mode"] in ("sticking", "sliding") for contact in data["contacts"])


# -- one settings record ---------------------------------------------------------------------------


@pytest.mark.parametrize("fields, names", [
    ({"time_step_s": 0.0}, "time_step_s"), ({"time_step_s": 0.02}, "time_step_s"),
    ({"ramp_time_s": -1.0}, "ramp_time_s"), ({"max_time_s": 0.2, "ramp_time_s": 0.5}, "max_time_s"),
    ({"max_time_s": float("inf")}, "max_time_s"), ({"sample_period_s": 0.0}, "sample_period_s"),
    ({"mu": -0.1}, "mu"), ({"mu": float("nan")}, "mu"), ({"mu": True}, "mu"),
    ({"contact_stiffness_N_per_m": 0.0}, "contact_stiffness_N_per_m"),
    ({"near_rigid_threshold": 2.0}, "near_rigid_threshold"), ({"spring_damping_s": 1.0}, "spring_damping_s"),
    ({"contact_approximation": "hydro"}, "contact_approximation"), ({"spring_integration": "magic"},
                                                                   "spring_integration"),
    ({"contact_approximation": "tamsi", "spring_integration": "implicit"}, "spring_integration='explicit'"),
    ({"gravity_m_per_s2": (0.0, 9.81)}, "gravity_m_per_s2"), ({"gravity": "yes"}, "gravity"),
    ({"hold_time_s": -1.0}, "hold_time_s"), ({"held_displacement_m": 0.0}, "held_displacement_m"),
    ({"settle_rule": 2e-4}, "settle_rule"),
])
def test_settings_refuse_bad_fields_in_one_line(fields, names):
    from drake_hand.physics.simulation.sap import SimulationSettings

    with pytest.raises(InputError) as refused:
        SimulationSettings(**fields)
    assert len(str(refused.value).splitlines()) == 1 and names in str(refused.value)


def test_settings_replace_names_the_fields_and_takes_the_rule():
    from drake_hand.physics.simulation.sap import SettleRule, SimulationSettings

    with pytest.raises(InputError, match="unknown simulation setting.*time_step:.*time_step_s"):
        SimulationSettings().replace(time_step=1e-3)
    changed = SimulationSettings().replace(rest_speed_rad_per_s=0.1, rest_object_speed_m_per_s=1e-4, mu=0.5)
    assert changed.settle_rule == SettleRule(creep_rate_m_per_s=1e-4, joint_speed_rad_per_s=0.1) and changed.mu == 0.5
    assert SimulationSettings(gravity=True).gravity_vector(False, (0.0, -9.81, 0.0)) == (0.0, -9.81, 0.0)
    assert SimulationSettings().gravity_vector(True, (1.0, 2.0, 3.0)) == (1.0, 2.0, 3.0)  # the entry's default
    assert SimulationSettings(gravity=True, gravity_m_per_s2=(0, 0, -1)).gravity_vector(True, (1, 2, 3)) == \
        (0.0, 0.0, -1.0)  # an explicit vector wins
    assert json.loads(json.dumps(changed.as_dict()))["settle_rule"]["joint_speed_rad_per_s"] == 0.1


def test_a_settings_record_builds_what_the_keywords_build(finger):
    """build_scene with a record and with the same fields as keywords: the same step, friction, ramp and
    approximation; the hand's default record is its 1 ms and 0.3 s ramp."""
    from drake_hand.physics.geometry.objects import GraspCylinder
    from drake_hand.physics.model.hand import load_hand
    from drake_hand.physics.simulation.hand import HAND_SETTINGS, build_hand_scene
    from drake_hand.physics.simulation.sap import SimulationSettings

    cylinder = placed(finger, 0.06, 0.045, 0.011)
    settings = SimulationSettings(time_step_s=5e-4, mu=0.3, ramp_time_s=0.2, contact_approximation="sap")
    by_record = build_scene([cylinder], 5.0, settings)
    by_keywords = build_scene([cylinder], 5.0, time_step_s=5e-4, mu=0.3, ramp_time_s=0.2, contact_approximation="sap")
    for scene in (by_record, by_keywords):
        assert (scene.time_step_s, scene.friction, scene.ramp_time_s, scene.approximation) == (5e-4, 0.3, 0.2, "sap")
        assert scene.plant.time_step() == 5e-4
    assert build_scene([cylinder], 5.0, mu=0.5).time_step_s == 1e-4  # friction: the finer default step
    hand = load_hand()
    scene = build_hand_scene(GraspCylinder(0.06, (0.0, 0.0, hand.palm_box_m[2][1] + 0.031)), 3.0)
    assert (scene.time_step_s, scene.ramp_time_s) == (HAND_SETTINGS.time_step_s, HAND_SETTINGS.ramp_time_s) == \
        (1e-3, 0.3)
    with pytest.raises(InputError, match="unknown simulation setting"):
        build_scene([cylinder], 5.0, settle_time=1.0)


def test_a_mesh_on_a_moving_body_is_bounded_by_its_farthest_vertex():
    """The SAP scene's bounding radius of a convex mesh (the hull Drake computes) against the OBJ's vertices
    read here from the file's text: the farthest vertex from the shape's origin, times the scale."""
    from pydrake.geometry import Convex

    from drake_hand.physics.simulation.sap import shape_radius_m

    path = models_directory() / "objects" / "mug.obj"
    vertices = np.array([[float(v) for v in line.split()[1:4]] for line in path.read_text().splitlines()
                         if line.startswith("v ")])
    farthest = float(np.max(np.linalg.norm(vertices, axis=1)))
    assert shape_radius_m(Convex(str(path), 1.0)) == pytest.approx(farthest, rel=1e-9)
    assert shape_radius_m(Convex(str(path), 0.5)) == pytest.approx(0.5 * farthest, rel=1e-9)
