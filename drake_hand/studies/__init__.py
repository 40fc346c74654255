"""Studies built on the physics core: the tendon sweep, stable regions, the reduction check,
placement maps, the closed-form vs Drake cross-check, and the sweep executor."""
