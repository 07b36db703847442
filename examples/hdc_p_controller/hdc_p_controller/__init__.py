"""A user's package: a proportional position controller for the virtual cylinder."""
