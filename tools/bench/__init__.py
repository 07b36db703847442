"""Benchmarks and investigation harnesses (``make bench``, ``make soak``); not installed.

``registry.py`` declares what a workload is, ``page.py`` writes docs/BENCHMARKS.md, each
other module is one workload (``WORKLOAD``) and, for some, a command line of its own.
"""
