"""Test utilities for code that runs on an rclpy graph (``graph``: fresh contexts on random
domains, bounded waits, matching, teardown).

Importing this package imports nothing else; ``fuzzy_hdc_ros.testing.graph`` imports rclpy
only when a function that needs it runs.
"""
