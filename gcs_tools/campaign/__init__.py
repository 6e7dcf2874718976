"""Campaigns: many seeded flights on Dask, one row each in ``runs.csv`` (interfaces.md section 9, docs/campaigns.md).

``spec`` checks SPEC.toml, ``runner`` flies one run, ``driver`` runs them on
a LocalCluster or any scheduler, ``table`` writes ``runs.csv``, ``summary``
writes ``summary.md`` and the figures, ``cli`` is ``minirotor campaign``.
"""
