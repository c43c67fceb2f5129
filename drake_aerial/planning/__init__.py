"""Flat-output trajectories and the flatness inverse (Proposition 1, Theorem 1)."""
