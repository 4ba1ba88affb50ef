"""The runner: a vehicle's static config, its step scanned over time and vmapped over seeds,
and what that needs.

- :mod:`.engine`: :class:`~.engine.VehicleConfig`, ``make_vehicle``, ``make_run``, ``run``,
  :class:`~.engine.Result`.
- :mod:`.params`: the traced hyperparameters by name (``"learner.alpha"``), their ranges, grids.
- :mod:`.rng`: per-seed random numbers independent of the batch.
- :mod:`.devices`: the devices the seed axis is sharded over.
- :mod:`.faults`: faults scheduled inside the compiled run.
- :mod:`.protocols`: task 2's successive legs.
- :mod:`.progress`: the progress bar.
- :mod:`.analysis`: results as xarray and pandas tables.
- :mod:`.walker_trial`: the walker's trial (its own runner, for now).
"""
