"""Worlds: what a RIDA vehicle senses and acts in, each behind the same seam.

A world gives the RIDA core (:mod:`ridax.core`) its senses, an optional ``probe(action)``
for senses that test a candidate move, and applies the one action arbitration chose. Each
world is also a gymnax-protocol environment (``reset(key, params)``, ``step(key, state,
action, params)``), so other JAX training code can drive it, with or without
:class:`ridax.ReflexWrapper` in front of its policy.

- :mod:`ridax.worlds.grid`: the thesis's simulated grid arena (7.2): ASCII maps, whiskers,
  sonar and light sensors, the grid reflexes, :class:`ridax.ArenaEnv`.
- ``ridax.worlds.walker`` (planned): the six-legged walking vehicle SOLENODON IV (5.3) on
  Brax/MJX, whose actions are two drive commands.
"""
