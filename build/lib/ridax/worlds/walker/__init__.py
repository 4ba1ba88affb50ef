"""SOLENODON IV, the thesis's six-legged walker (5.3), on Brax's MJX pipeline.

- :mod:`.course`: the pylon course (two lanes, a 180-degree turn, 47 pylons, one wall).
- :mod:`.scene`: the body's MJCF (``envs/walker/solenodon.xml``) on a course, with pruned
  contact pairs.
- :mod:`.gait`: two drive commands to twelve leg servo targets (a tripod gait).
- :mod:`.env`: :class:`WalkerEnv`, a Brax ``PipelineEnv`` (``reset(rng)``, ``step(state,
  action)``) vmapped over many walkers.
- :mod:`.reflexes`: the whisker RI (strategies 1-5, sustain in seconds) and the
  light-seeking RI, as :class:`ridax.core.Reflex` components over the drive commands.
- :mod:`.drivers`: stochastic lane-following drivers (four profiles).
- The trials are the runner's (:mod:`ridax.runner.walker_trial`), Tables 5-1 to 5-5 and their
  statistics the experiments' (:mod:`ridax.experiments.walker`), ``ridax walker ...`` the
  CLI's (:mod:`ridax.cli.walker`): a world imports no runner.
- :mod:`ridax._brax_compat`: what brax's trainers need from jax that jax 0.10 dropped, installed
  when :mod:`.env` is imported.
"""

import importlib

#: Loaded on first use (PEP 562), so ``ridax --help`` and the grid never import brax or MuJoCo.
_NAMES = {"Course": "ridax.worlds.walker.course", "WalkerEnv": "ridax.worlds.walker.env"}

__all__ = ["Course", "WalkerEnv"]


def __getattr__(name: str):
    if name in _NAMES:
        value = getattr(importlib.import_module(_NAMES[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'ridax.worlds.walker' has no attribute {name!r}")


def __dir__():
    return sorted([*globals(), *_NAMES])
