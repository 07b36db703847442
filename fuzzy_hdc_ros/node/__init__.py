"""``hdc_node``: the fuzzy cylinder (or the dry-friction model) as a virtual ROS 2 device.

One idea per module: :mod:`.spec` (parameter table), :mod:`.config` (validated settings),
:mod:`.params` (ROS declarations), :mod:`.layout` (wire formats), :mod:`.timing` (tick
pacing), :mod:`.safety` (command checks), :mod:`.joint` (joint_states effort),
:mod:`.diagnostics`, :mod:`.recording`, :mod:`.node` (the Node), :mod:`.main` (entry).
Only :mod:`.params`, :mod:`.diagnostics`, :mod:`.node` and :mod:`.main` import rclpy.
"""
