"""What the controller can measure, as pure math: the sensors' models (an IMU, motion
capture, joint encoders), the error-state Kalman filter that fuses them, and their
configurations. The Drake systems that wrap them live in ``drake_aerial.systems``."""
