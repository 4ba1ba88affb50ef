"""Worlds: what a RIDA vehicle senses and acts in, each behind the same seam.

A world gives the RIDA core (:mod:`ridax.core`) its senses, an optional ``probe(action)``
for senses that test a candidate move, and applies the one action arbitration chose. Each
world also runs under another library's protocol (the grid as a gymnax environment,
:class:`ridax.ArenaEnv` in :mod:`ridax.wrappers.arena_env`; the walker as a Brax
``PipelineEnv``), so other JAX training code can drive it, with or without
:class:`ridax.ReflexWrapper` in front of its policy.

- :mod:`ridax.worlds.grid`: the thesis's simulated grid arena (7.2): ASCII maps, whiskers,
  sonar and light sensors, the world's config (:class:`ridax.GridWorld`), the grid reflexes.
- :mod:`ridax.worlds.walker`: the six-legged walking vehicle SOLENODON IV (5.3) on Brax/MJX,
  whose actions are two drive commands.

A world imports no other world, no learner and no runner (``tests/test_layers.py``).
"""
