"""3-D views of a run in Meshcat: the plant's geometry, the desired and actual
end-effector paths, and a self-contained HTML replay."""
