"""Soft finger segments as finite elements (Drake deformable bodies): meshes, materials, the
clamped-segment bending with its pseudo-rigid-body fit, and the finger closing with FEM segments."""
