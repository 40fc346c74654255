# Description of the drake-hand anthropomorphic hand (docs/hand.md): palm, four
# rigid-soft fingers built from one template, a 4-DOF thumb. tools/make_hand_model.py
# generates models/hand.sdf and models/hand.tendons.yaml from it
# (drake_hand.physics.model.hand_spec); tests/test_hand_model.py checks they are up to date.
# Units SI. Palm frame: origin at the centre of the palmar face, x toward the fingers,
# z out of the palm, y toward the little finger (right hand, thumb at -y).
# models/README.md ("hand.sdf") gives the sources of every number.
model_name: hand
title: 'drake_hand anthropomorphic hand: four 7-link rigid-soft tendon-driven fingers and a
  4-DOF thumb on a palm carrying the motors, adult size.'
palm:
  size_m: [0.095, 0.085, 0.025]
total_mass_kg: 0.6
# FingerSpec fields (drake_hand.physics.model.finger_spec) shared by the four fingers; each
# finger's phalanx lengths are split into the template's links (4, 2, 1) equally.
finger_template:
  phalanx_sizes: [4, 2, 1]
  pulley_radii_m: [0.006, 0.005, 0.005, 0.005, 0.005, 0.004, 0.004]
  hinge_stiffness_Nm_per_rad: [0.025, 0.025, 0.025]
  hinge_limits_rad: [[-0.35, 1.57], [-0.17, 1.92], [-0.17, 1.4]]
  prb_beam: {gamma: 0.85, K_theta: 2.65, youngs_modulus_Pa: 4.3e+6, width_m: 0.016, thickness_m: 0.008}
  surface_offset_m: 0.0075
  link_width_m: 0.016
  density_kg_per_m3: 1150.0
  contact: {point_stiffness_N_per_m: 2.0e+6, hunt_crossley_dissipation_s_per_m: 50.0, relaxation_time_s: 0.1,
            mu: 0.5}
# Each finger: its name, its base's y on the palm and its phalanx lengths (split into the
# template's links); or, instead of the lengths, `model: <finger SDF URL or path>` (e.g.
# 'package://drake_hand/finger_article.sdf'): that finger model as it is (docs/hand.md).
fingers:
  - {name: index, y_m: -0.031875, phalanx_lengths_m: [0.040, 0.022, 0.016]}
  - {name: middle, y_m: -0.010625, phalanx_lengths_m: [0.045, 0.026, 0.017]}
  - {name: ring, y_m: 0.010625, phalanx_lengths_m: [0.041, 0.026, 0.017]}
  - {name: little, y_m: 0.031875, phalanx_lengths_m: [0.033, 0.018, 0.016]}
thumb:
  # CMC beside the palm's radial edge; the extended thumb points to the wrist (-x), the
  # relaxed one stands up (CMC flexion rest 1.3 rad) and flexes over toward the fingers.
  base_m: [-0.02, -0.05, -0.009]
  base_rpy_rad: [1.5707963267948966, 0.0, 3.141592653589793]
  link_lengths_m: [0.046, 0.032, 0.022]
  pulley_radii_m: [0.007, 0.006, 0.005]
  stiffness_Nm_per_rad: [0.05, 0.03, 0.025]
  spring_reference_rad: [1.3, 0.2, 0.1]
  limits_rad: [[0.3, 2.4], [-0.2, 1.4], [-0.2, 1.4]]
  abduction_rad: 0.0
  abduction_limits_rad: [-0.6, 0.6]
  servo_stiffness_Nm_per_rad: 2.0
  surface_offset_m: 0.009
  link_width_m: 0.018
sources:
  palm: 'adult palm about 85 mm wide and 95 mm long (published anthropometry); 25 mm thick to hold the motors'
  total_mass_kg: 'the article''s hand weighs about 600 g with the motors in the palm'
  phalanx_lengths_m: 'adult phalanx lengths (published anthropometry): index 40/22/16,
    middle 45/26/17, ring 41/26/17, little 33/18/16 mm; thumb metacarpal 46, proximal 32, distal 22 mm'
  finger_template: 'the default finger (models/finger.sdf): pulley radii, hinge and PRB stiffness,
    limits; 15 mm thick (surface offset 7.5 mm) and 16 mm wide, adult finger size'
  y_m: 'four fingers evenly over the 85 mm palm width (21.25 mm apart, 16 mm wide)'
  thumb: 'joint springs stiffer than the fingers'' (the thumb is thicker); abduction servo 2 N m/rad,
    80 times the MCP hinge, so an object moves it by about 0.01 rad'
