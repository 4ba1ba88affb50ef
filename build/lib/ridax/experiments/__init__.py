"""Experiments: the thesis's tasks and their readings, seed sweeps, comparisons and their
statistics, reports and the reproduction.

- :mod:`.tasks`: the thesis's vehicles by name (``task1``, ``task2-no-ri``, ...).
- :mod:`.readings`: the named readings of what the thesis leaves open.
- :mod:`.emma`: the EMMA vehicles of the appendices.
- :mod:`.sweep`: resumable seed x grid sweeps.
- :mod:`.compare`: RI against no-RI, with paired statistics.
- :mod:`.stats`: bootstrap intervals, tests, power.
- :mod:`.reports`: the task reports.
- :mod:`.reproduce`: every figure and table, and the claims.
- :mod:`.walker`: the walker's Tables 5-1 to 5-5.
"""
