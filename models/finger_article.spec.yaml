# Spec of the finger calibrated to the article (models/finger_article.sdf).
# Regenerate the model with tools/make_finger_model.py; tools/calibrate_article_finger.py
# rewrites pulley_radii_m and hinge_stiffness_Nm_per_rad (the fit to the article's Sec. 5.1 and
# Sec. 5.2 measurements in the full closing) and the calibration record beside it. Units SI;
# 'sources' says where each number comes from (models/README.md, section "finger_article.sdf").
model_name: drake_hand_finger_article
title: 'drake_hand finger calibrated to the article (Li et al., Electronics 13(7) 1319, 2024): planar
  7-link pseudo-rigid-body model of a tendon-driven rigid-soft finger, adult index-finger size.'
link_lengths_m: [0.0235, 0.003, 0.003, 0.0105, 0.013, 0.013, 0.016]
phalanx_sizes: [4, 2, 1]
pulley_radii_m: [0.0050174342255240425, 0.007198092363946238, 0.007198092363946238, 0.007198092363946238,
  0.004040995988231146, 0.00690798669240279, 0.0037224987669832645]
hinge_stiffness_Nm_per_rad: [0.02591826275352226, 0.015205959547593099, 0.03522559966900247]
hinge_limits_rad:
- [-0.35, 1.57]
- [-0.17, 1.92]
- [-0.17, 1.4]
prb_beam: {gamma: 0.85, K_theta: 2.65, youngs_modulus_Pa: 4300000.0, width_m: 0.016, thickness_m: 0.01}
prb_limit_rad: 2.2
hinge_damping_Nms_per_rad: 0.0002
prb_damping_Nms_per_rad: 0.001
surface_offset_m: 0.0085
link_width_m: 0.016
density_kg_per_m3: 1150.0
palm_size_m: [0.024, 0.017, 0.016]
palm_mass_kg: 0.01
contact: {point_stiffness_N_per_m: 2000000.0, hunt_crossley_dissipation_s_per_m: 50.0, relaxation_time_s: 0.1,
  mu: 0.0}
sources:
  contact: 'as the default finger: 2e6 N/m per side, 50 s/m, 0.1 s, frictionless by default (tools
    set mu per run; rubber pads 0.8)'
  damping: 'as the default finger: 2e-4 N m s/rad on the hinges, 1e-3 on the PRB joints'
  density_kg_per_m3: 1150, between cast polyurethane and printed rigid parts (as the default finger)
  hinge_limits_rad: 'adult active range of motion: MCP -20..90 deg, PIP -10..110 deg, DIP -10..80
    deg (as the default finger)'
  hinge_stiffness_Nm_per_rad: MCP, PIP, DIP fitted with the pulley radii (the same fit), each 0.0025-0.075
    N m/rad (a tenth to three times the default finger's 0.025)
  link_lengths_m: 'adult index finger, published anthropometry: proximal 40 mm (index 40), middle
    26 mm (middle finger 26; index 22), distal 16 mm (index 16). Split by the tangent geometry of
    models/README.md: l2+l3+l4 = 16.5 mm < L_mid = 26 mm, so a cylinder tangent to both phalanges
    can touch link 1 (b > 16.5 mm) or link 2 (13.5 < b < 16.5 mm) with link 6 (b > l5 = 13 mm); l5
    = l6 = 13 mm (the Sec. 4.2 positions plane takes the middle links equal); l4 = 10.5 mm so that
    a pin at mid-link 4 is reachable at the 3.5 N onset (a shorter link 4 lies inside the PIP''s inner
    corner, d tan(q_PIP/2) = 4.1-4.6 mm, of the 17 mm thick finger); l2 = l3 = 3 mm'
  link_width_m: 16 mm, an adult finger's width (16-20 mm)
  palm_size_m: 24 x 17 x 16 mm base box, its palmar face flush with the links'
  prb_beam: Howell's PRB model, gamma 0.85, K_theta 2.65; E = 4.3 MPa, a cast polyurethane of Shore
    ~60A (the default finger's material); a 10 mm thick, 16 mm wide flexible core inside the 17 mm
    finger
  pulley_radii_m: fitted with the hinges (tools/calibrate_article_finger.py, optimization/calibration.py)
    to the article's Sec. 5.1 pair agreement and its Sec. 5.2 sensor observations in the full closing
    (every joint free); r2 = r3 = r4 (one pulley size along the flexible segment), each 2-8 mm, inside
    the 8.5 mm palmar offset; residuals in models/finger_article.calibration.json
  surface_offset_m: '8.5 mm: a 17 mm thick finger (adult fingers are 15-18 mm thick); every pulley
    radius lies inside it'
