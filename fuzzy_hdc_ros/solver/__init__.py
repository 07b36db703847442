"""The fuzzy Euler solver: problem (a model's right-hand side) separate from method."""
