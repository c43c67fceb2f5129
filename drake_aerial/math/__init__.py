"""Pure math: jets (Taylor-mode arithmetic) and the SO(3) maps of the paper."""
