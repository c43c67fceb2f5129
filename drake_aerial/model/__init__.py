"""The aerial manipulator's parameters, SDFormat model and MultibodyPlant helpers."""
