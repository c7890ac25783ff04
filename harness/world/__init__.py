"""The simulated world: scene specifications, the ManiSkill3 environment, and the ray-cast camera."""
