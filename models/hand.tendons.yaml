# Companion data of hand.sdf that SDF cannot hold: per digit its tendon routing,
# phalanges and contact surfaces; the palm box; the thumb's abduction servo.
# Read by drake_hand.physics.model.hand.load_hand. Generated with the SDF by
# tools/make_hand_model.py from models/hand.yaml: do not edit by hand. Units SI.
palm:
  body: palm
  # The palm's collision box in the palm frame.
  box_m: {x: [-0.0475, 0.0475], y: [-0.0425, 0.0425], z: [-0.025, 0.0]}
total_mass_kg: 0.6
digits:
  - name: index
    tendon: index_flexor
    joints:
      - {name: joint_1, pulley_radius_m: 0.006, elastic: true}
      - {name: joint_2, pulley_radius_m: 0.005, elastic: false}
      - {name: joint_3, pulley_radius_m: 0.005, elastic: false}
      - {name: joint_4, pulley_radius_m: 0.005, elastic: false}
      - {name: joint_5, pulley_radius_m: 0.005, elastic: true}
      - {name: joint_6, pulley_radius_m: 0.004, elastic: false}
      - {name: joint_7, pulley_radius_m: 0.004, elastic: true}
    links:
      - {name: link_1, contact_surface_offset_m: 0.0075}
      - {name: link_2, contact_surface_offset_m: 0.0075}
      - {name: link_3, contact_surface_offset_m: 0.0075}
      - {name: link_4, contact_surface_offset_m: 0.0075}
      - {name: link_5, contact_surface_offset_m: 0.0075}
      - {name: link_6, contact_surface_offset_m: 0.0075}
      - {name: link_7, contact_surface_offset_m: 0.0075}
    tip_frame: tip
    phalanges:
      proximal: [1, 2, 3, 4]
      middle: [5, 6]
      distal: [7]
  - name: middle
    tendon: middle_flexor
    joints:
      - {name: joint_1, pulley_radius_m: 0.006, elastic: true}
      - {name: joint_2, pulley_radius_m: 0.005, elastic: false}
      - {name: joint_3, pulley_radius_m: 0.005, elastic: false}
      - {name: joint_4, pulley_radius_m: 0.005, elastic: false}
      - {name: joint_5, pulley_radius_m: 0.005, elastic: true}
      - {name: joint_6, pulley_radius_m: 0.004, elastic: false}
      - {name: joint_7, pulley_radius_m: 0.004, elastic: true}
    links:
      - {name: link_1, contact_surface_offset_m: 0.0075}
      - {name: link_2, contact_surface_offset_m: 0.0075}
      - {name: link_3, contact_surface_offset_m: 0.0075}
      - {name: link_4, contact_surface_offset_m: 0.0075}
      - {name: link_5, contact_surface_offset_m: 0.0075}
      - {name: link_6, contact_surface_offset_m: 0.0075}
      - {name: link_7, contact_surface_offset_m: 0.0075}
    tip_frame: tip
    phalanges:
      proximal: [1, 2, 3, 4]
      middle: [5, 6]
      distal: [7]
  - name: ring
    tendon: ring_flexor
    joints:
      - {name: joint_1, pulley_radius_m: 0.006, elastic: true}
      - {name: joint_2, pulley_radius_m: 0.005, elastic: false}
      - {name: joint_3, pulley_radius_m: 0.005, elastic: false}
      - {name: joint_4, pulley_radius_m: 0.005, elastic: false}
      - {name: joint_5, pulley_radius_m: 0.005, elastic: true}
      - {name: joint_6, pulley_radius_m: 0.004, elastic: false}
      - {name: joint_7, pulley_radius_m: 0.004, elastic: true}
    links:
      - {name: link_1, contact_surface_offset_m: 0.0075}
      - {name: link_2, contact_surface_offset_m: 0.0075}
      - {name: link_3, contact_surface_offset_m: 0.0075}
      - {name: link_4, contact_surface_offset_m: 0.0075}
      - {name: link_5, contact_surface_offset_m: 0.0075}
      - {name: link_6, contact_surface_offset_m: 0.0075}
      - {name: link_7, contact_surface_offset_m: 0.0075}
    tip_frame: tip
    phalanges:
      proximal: [1, 2, 3, 4]
      middle: [5, 6]
      distal: [7]
  - name: little
    tendon: little_flexor
    joints:
      - {name: joint_1, pulley_radius_m: 0.006, elastic: true}
      - {name: joint_2, pulley_radius_m: 0.005, elastic: false}
      - {name: joint_3, pulley_radius_m: 0.005, elastic: false}
      - {name: joint_4, pulley_radius_m: 0.005, elastic: false}
      - {name: joint_5, pulley_radius_m: 0.005, elastic: true}
      - {name: joint_6, pulley_radius_m: 0.004, elastic: false}
      - {name: joint_7, pulley_radius_m: 0.004, elastic: true}
    links:
      - {name: link_1, contact_surface_offset_m: 0.0075}
      - {name: link_2, contact_surface_offset_m: 0.0075}
      - {name: link_3, contact_surface_offset_m: 0.0075}
      - {name: link_4, contact_surface_offset_m: 0.0075}
      - {name: link_5, contact_surface_offset_m: 0.0075}
      - {name: link_6, contact_surface_offset_m: 0.0075}
      - {name: link_7, contact_surface_offset_m: 0.0075}
    tip_frame: tip
    phalanges:
      proximal: [1, 2, 3, 4]
      middle: [5, 6]
      distal: [7]
  - name: thumb
    tendon: thumb_flexor
    joints:
      - {name: joint_1, pulley_radius_m: 0.007, elastic: true}
      - {name: joint_2, pulley_radius_m: 0.006, elastic: true}
      - {name: joint_3, pulley_radius_m: 0.005, elastic: true}
    links:
      - {name: link_1, contact_surface_offset_m: 0.009}
      - {name: link_2, contact_surface_offset_m: 0.009}
      - {name: link_3, contact_surface_offset_m: 0.009}
    tip_frame: tip
    phalanges:
      metacarpal: [1]
      proximal: [2]
      distal: [3]
    # The abduction actuator: a position servo (the SDF spring of this joint).
    servos:
      - {joint: abduction}
