"""fuzzy_hdc_ros: a fuzzy-differential-equation hydraulic cylinder as a virtual ROS 2 device.

Layers (no ROS imports below ``node``/``bag``/``cli``):
``fuzzy`` (level-wise fuzzy arithmetic) -> ``models`` (right-hand sides) ->
``solver`` (fuzzy Euler with branch choice) -> ``node`` / ``bag`` / ``cli``.
"""

__version__ = "0.1.0"
