"""Closed-loop diagram of the paper (Fig. 3), its simulation, metrics, figures and graphs."""
