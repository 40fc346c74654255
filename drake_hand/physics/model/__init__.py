"""The models: the finger (SDF + companion data -> `Finger`, its plant), the hand (a YAML description
-> a multi-digit plant), their descriptions and the chain's kinematics.

* `finger`
* `finger_spec`
* `hand`
* `hand_spec`
* `kinematics`
"""
