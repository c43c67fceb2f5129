"""The closed loop's builder: a bus of named ports (builder.py) and one module per block
of the paper's loop and per optional feature, applied in the order of one registry
(registry.py). docs/design.md, "Adding a feature"."""
