"""Dynamics of the aerial manipulator in the paper's coordinates."""
