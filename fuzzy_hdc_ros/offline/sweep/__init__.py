"""Scenario sweeps: a YAML spec crossed into scenarios, run offline in this process or on
Dask, results content-addressed in a store, one table (``fuzzy-hdc sweep``, docs/SWEEPS.md).

- :mod:`.keys`: the scenario keys, their checks and defaults;
- :mod:`.spec`: a spec file to a checked, expanded :class:`~.spec.Sweep`;
- :mod:`.scenario`: one scenario run offline, its summary metrics;
- :mod:`.store`: results by content hash, written atomically;
- :mod:`.bands`: a scenario's full bands as MCAP or CSV;
- :mod:`.run`: the execution (sequential or Dask) and :func:`~.run.run_sweep`;
- :mod:`.table`: the results table (Parquet, CSV, Markdown).
"""
