"""The baseline of ``drake-aerial compare``: the same arm on a quadrotor-type base (one
thrust along body z, full torque) under Lee, Leok & McClamroch's geometric SE(3)
controller, the arm's joints tracking the end-effector pose the base allows.

``reference``, ``held_joints`` (the joints out of the arm's plane it holds),
``level_start`` and ``geometric`` are pure math; ``systems`` and ``diagram`` the Drake
wrappers (docs/design.md §9)."""
