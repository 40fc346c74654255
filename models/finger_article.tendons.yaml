# Companion data of finger_article.sdf that SDF cannot hold: tendon routing, phalanx
# grouping and the palmar contact surface. Read by drake_hand.physics.model.finger.load_finger.
# Generated with the SDF by tools/make_finger_model.py from its spec: do not edit by hand.
# Units SI. Joints and links are numbered 1..n as in the article: joint i (O_i)
# sits at the proximal end of link i. models/README.md gives the sources.
joints:
  # pulley_radius_m: tendon moment arm r_i at O_i (tendon torque T * r_i).
  # elastic: true for the soft hinges, false for the pseudo-rigid-body joints.
  - {name: joint_1, pulley_radius_m: 0.00501743, elastic: true}
  - {name: joint_2, pulley_radius_m: 0.00719809, elastic: false}
  - {name: joint_3, pulley_radius_m: 0.00719809, elastic: false}
  - {name: joint_4, pulley_radius_m: 0.00719809, elastic: false}
  - {name: joint_5, pulley_radius_m: 0.004041, elastic: true}
  - {name: joint_6, pulley_radius_m: 0.00690799, elastic: false}
  - {name: joint_7, pulley_radius_m: 0.0037225, elastic: true}
links:
  # contact_surface_offset_m: distance from the link axis to its palmar face.
  - {name: link_1, contact_surface_offset_m: 0.0085}
  - {name: link_2, contact_surface_offset_m: 0.0085}
  - {name: link_3, contact_surface_offset_m: 0.0085}
  - {name: link_4, contact_surface_offset_m: 0.0085}
  - {name: link_5, contact_surface_offset_m: 0.0085}
  - {name: link_6, contact_surface_offset_m: 0.0085}
  - {name: link_7, contact_surface_offset_m: 0.0085}
# The fingertip frame of the SDF that ends the distal link.
tip_frame: tip
# The palm's collision box in the finger base frame; its palmar face is flush with the links'.
palm_box_m: {x: [-0.024, 0.0], y: [-0.0085, 0.0085]}
phalanges:
  proximal: [1, 2, 3, 4]
  middle: [5, 6]
  distal: [7]
# Pseudo-rigid-body beam behind the stiffness of the PRB joints (Howell):
# K = gamma * K_theta * E * I / L, I = b h^3 / 12, L = mean length of the two
# links a PRB joint connects. Documentation and a consistency test, not an input.
prb_beam:
  gamma: 0.85
  K_theta: 2.65
  youngs_modulus_Pa: 4.3e+06
  width_m: 0.016
  thickness_m: 0.01
