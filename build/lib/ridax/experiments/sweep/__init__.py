"""Sweeps: many seeds x a grid of hyperparameters, in chunks, stored, resumable, sharded.

    import ridax
    result = ridax.sweep("task1", seeds=100_000, steps=1000,
                         grid={"learner.action_rate": [0.3, 0.5], "collision.sustain": [1, 3]},
                         out="runs/lr_sustain")
    arrays = result.load()          # "collisions_per_bin": int8 [G=4, S=100000, B=100], ...
    result.points                   # [{"learner.action_rate": 0.3, "collision.sustain": 1}, ...]

The same from the shell: ``ridax sweep task1 --seeds 100000 --steps 1000 --grid
learner.action_rate=0.3,0.5 --grid collision.sustain=1,3 --out runs/lr_sustain``.

How it runs:

- **Names.** A hyperparameter is a dotted path into ``config.params()``: ``learner.action_rate``,
  ``<reflex name>.<field>`` (``collision.sustain``), ``<critic name>.<field>``,
  ``collision_reinforcement``; :func:`param_names` lists them. Every value is checked in plain
  Python before anything is compiled or written: its type against the leaf (integers for int
  leaves such as ``sustain``, numbers otherwise), its range by building the static spec with it
  (``dataclasses.replace(config.learner, action_rate=v)`` raises the spec's own ValueError).
  The grid is the cartesian product, in the given order, the last name varying fastest.
- **One compile.** The numeric hyperparameters are traced: a chunk of seeds times a block of
  grid points is one call of ``jax.vmap(ridax.make_run(config, steps, "bins"), in_axes=(None,
  0))`` (``ridax.engine._compiled_grid(config, steps, "bins")``, jitted once); the last chunk
  is padded to the chunk size with repeated seeds (and grid points) and the padding dropped,
  so the whole sweep is one compiled program. Bins are reduced inside the
  scan, so memory does not grow with steps, and only one or two chunks are in memory at a
  time, so it does not grow with seeds either.
- **Devices.** The seed axis of each chunk is sharded over the local devices
  (``ridax.devices.shard_seeds``: a ``Mesh`` with ``NamedSharding``); the results are
  bit-identical to one device. Under ``jax.distributed`` (several processes or hosts, one shared
  directory) each process computes its share of the chunks on its own devices and process 0
  writes the manifest; see :func:`sweep` and the README.
- **Storage.** A :class:`ridax.store.SweepStore` directory: ``manifest.json`` records the
  config (task, vehicle description, steps, seeds as a range or a SHA-256 of the seed array,
  grid, chunking, array dtypes; a function in the config, such as a ``FunctionReflex``'s
  ``fn``, by its qualified name and a SHA-256 of its code, so an edited one is not resumed)
  and the ridax / jax / jaxlib / numpy versions; one checksummed ``chunks/chunk_NNNNN.npz``
  per chunk, written atomically (explicit seed arrays that are not a range also go to
  ``seeds.npz``). Kill the sweep at any moment and rerun the same call: the
  stored chunks are verified and kept, the rest computed, and the results are identical to an
  uninterrupted run. A different config in the same directory is refused (the message names
  the differing keys). A corrupted or truncated chunk is refused with a message naming the file
  (``repair=True`` / ``--repair`` deletes the damaged chunks and recomputes them); nothing
  stored is ever modified otherwise.

Chunk arrays: ``seeds`` uint32 [n], ``points`` int32 [g] (the grid indices of the chunk's
block) and, with the grid axis first, ``collisions_per_bin`` [g, n, B], ``control_per_bin``
and ``overrides_per_bin`` [g, n, B, p + 1], ``positive_per_bin`` and ``negative_per_bin`` [g, n, B] (int8 when
``bin_steps`` <= 127, else int16 or int32), and with a legs protocol ``steps_to_light`` and
``leg_collisions`` int32 [g, n, n_legs] and ``light_found`` [g, n, n_legs] (stored as int32, 1 = found).

This package is callable: ``ridax.sweep(...)`` is :func:`sweep`.

Layout: :mod:`.manifest` (what the manifest records), :mod:`.chunking` (chunk sizes and
layout), :mod:`.result` (:class:`SweepResult`, :func:`open_sweep`) and :mod:`.run`
(:func:`sweep`); the hyperparameter names and grids are the runner's
(:mod:`ridax.runner.params`), and so is the progress bar (:mod:`ridax.runner.progress`).
"""

import sys
import types

from ridax.experiments.sweep.chunking import CHUNK_MEMORY_PER_DEVICE, SEED_ALIGN, WORKING_FACTOR, auto_chunking
from ridax.runner.devices import TARGET_ARENAS_ACCELERATOR, TARGET_ARENAS_PER_DEVICE
from ridax.runner.params import grid_points, param_names, set_param
from ridax.experiments.sweep.manifest import BIN_FIELDS, EXTRA_FIELDS, SWEEP_FORMAT, SWEEP_KIND
from ridax.experiments.sweep.result import SweepResult, open_sweep
from ridax.experiments.sweep.run import sweep

__all__ = [
    "sweep",
    "open_sweep",
    "SweepResult",
    "param_names",
    "set_param",
    "grid_points",
    "auto_chunking",
    "BIN_FIELDS",
    "EXTRA_FIELDS",
    "SWEEP_FORMAT",
    "SWEEP_KIND",
    "CHUNK_MEMORY_PER_DEVICE",
    "SEED_ALIGN",
    "TARGET_ARENAS_ACCELERATOR",
    "TARGET_ARENAS_PER_DEVICE",
    "WORKING_FACTOR",
]


class _CallableModule(types.ModuleType):
    """Makes ``ridax.sweep(...)`` call :func:`sweep` while ``ridax.sweep.param_names`` etc. work."""

    def __call__(self, *args, **kwargs):
        return sweep(*args, **kwargs)


sys.modules[__name__].__class__ = _CallableModule
