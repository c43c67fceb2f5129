"""Cache entries that hold a Python object (the per-tick work of a system, done once)."""

from __future__ import annotations

from pydrake.common.value import AbstractValue, Value
from pydrake.systems.framework import ValueProducer


def object_value_producer(calc):
    """A ValueProducer whose value is ``calc(context)``, any Python object."""

    def calc_value(context, value: AbstractValue):
        value.set_value(calc(context))

    return ValueProducer(allocate=lambda: Value[object](None), calc=calc_value)
