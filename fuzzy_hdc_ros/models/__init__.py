"""Models: right-hand sides of fuzzy ODE systems, with their parameters and states."""
