"""The paper's controllers as pure math: the locked law (39), the hybrid attitude error
(22)-(26) and the shape law (27)."""
