"""ridax.learners.RRNN: initial weights, winner-take-all features, delayed TD updates, validation."""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from hypothesis.extra import numpy as hnp
from scipy.stats import kstest

import ridax
from ridax import sensors
from ridax.runner import rng
from ridax.experiments import tasks
from ridax.learners import RRNN, RRNNState

from helpers import N_SEEDS, run_small

N_INPUTS = sensors.SONAR_INPUTS
#: a sonar reading: one unit per ring sensor
X = jnp.asarray(np.eye(3, dtype=np.float32)[[0, 1, 2, 1, 0]].reshape(-1))


def fresh_state(model: RRNN, seed: int = 3, zero_critic: bool = False) -> RRNNState:
    u = rng.uniform("hash", jnp.uint32(seed), 0, rng.STREAM_INIT, (model.n_init(N_INPUTS),))
    state = model.init(model.params(), N_INPUTS, u)
    if zero_critic:  # P(x) = 0 everywhere, so R' is R itself
        state = state.replace(critic_w=jnp.zeros_like(state.critic_w), critic_b=jnp.float32(0.0))
    return state


def action_values(model: RRNN, state: RRNNState, x=X):
    """a [5] with zero noise, from the state's current weights."""
    params = model.params()
    g = model.features_of(params, state.v, x, jnp.zeros(model.features))
    return np.asarray(g @ state.w)


def zeros_u(model: RRNN):
    return jnp.zeros(model.n_noise, jnp.float32)


# --- init --------------------------------------------------------------------------------


@pytest.mark.parametrize("store", ["dense", "auto"])
def test_init_shapes_and_zero_traces(store):
    model = RRNN(n_actions=5, features=7, feature_trace_store=store)
    state = fresh_state(model)
    assert model.n_init(N_INPUTS) == N_INPUTS * 7 + 7 * 5 + 7 + 1
    assert model.n_noise == 7 + 5
    shapes = {
        "v": (N_INPUTS, 7),
        "w": (7, 5),
        "trace_w": (7, 5),
        "critic_w": (7,),
        "critic_b": (),
        "last_g": (7,),
        "last_p": (),
        "pending": (),
    }
    # the default delta = 0 keeps the last input, from which trace_v is rebuilt (the lean layout)
    shapes.update({"trace_v": (N_INPUTS, 7)} if store == "dense" else {"last_x": (N_INPUTS,)})
    for name, shape in shapes.items():
        assert getattr(state, name).shape == shape, name
    assert (state.trace_v is None) == (store == "auto") and (state.last_x is None) == (store == "dense")
    assert not np.asarray(state.trace_w).any()
    assert not bool(state.pending)


def test_lean_layout_gives_the_stored_layouts_floats():
    """The lean layout is the same arithmetic: a task-1 run is bit-identical to the stored trace's."""
    base = tasks.task1()
    lean, dense = base, base.replace(learner=dataclasses.replace(base.learner, feature_trace_store="dense"))
    assert lean.learner.rebuilds_feature_trace and not dense.learner.rebuilds_feature_trace
    a, b = (ridax.run(c, seeds=[0, 3, 77], steps=120, record="full") for c in (lean, dense))
    for field in ("collisions", "winner", "reinforcement", "poses"):
        np.testing.assert_array_equal(np.asarray(getattr(a, field)), np.asarray(getattr(b, field)))
    for field in ("v", "w", "trace_w", "critic_w", "last_g"):
        np.testing.assert_array_equal(getattr(a.final.learner, field), getattr(b.final.learner, field))
    rebuilt = a.final.learner.last_x[:, :, None] * a.final.learner.last_g[:, None, :]
    np.testing.assert_array_equal(rebuilt, b.final.learner.trace_v)


def test_a_swept_feature_trace_compiles_the_stored_trace():
    """delta = 0 is specialised only where delta is not swept: a grid or params over it get the
    stored trace, and params that give the lean spec another delta are flagged, not wrong."""
    config = tasks.task1()
    params = config.params()
    params = params.replace(learner=params.learner.replace(feature_trace=jnp.float32(0.3)))
    want = ridax.run(
        config.replace(learner=dataclasses.replace(config.learner, feature_trace=0.3)), seeds=4, steps=30, record="bins"
    )
    got = ridax.run(config, seeds=4, steps=30, params=params, record="bins")
    assert got.final.learner.trace_v is not None
    np.testing.assert_array_equal(got.collisions_per_bin, want.collisions_per_bin)
    np.testing.assert_array_equal(got.final.learner.v, want.final.learner.v)
    assert ridax.engine.generalised(config, {"feature_trace"}).learner.feature_trace_store == "dense"
    # the lean program fed another delta directly (make_run, no checks) goes non-finite
    out = ridax.jit(ridax.make_run(config, 30, "bins"))(jnp.arange(4, dtype=jnp.uint32), params)
    assert (np.asarray(out.nonfinite_at) > 0).all()


def test_init_weights_uniform_in_minus_one_one():
    model = RRNN(n_actions=5, features=40)
    state = fresh_state(model)
    weights = np.concatenate([np.ravel(state.v), np.ravel(state.w), np.ravel(state.critic_w), [float(state.critic_b)]])
    assert weights.size == model.n_init(N_INPUTS)
    assert weights.min() >= -1.0 and weights.max() <= 1.0
    assert kstest(weights, "uniform", args=(-1.0, 2.0)).pvalue > 1e-3
    # different seeds give different weights
    assert not np.array_equal(np.asarray(fresh_state(model, seed=4).v), np.asarray(state.v))


def test_params_mirror_the_spec():
    model = RRNN(n_actions=5, feature_rate=0.25, discount=0.5)
    params = model.params()
    assert float(params.feature_rate) == 0.25 and float(params.discount) == 0.5
    assert params.action_noise.dtype == jnp.float32


# --- winner-take-all -------------------------------------------------------------------------


@settings(max_examples=40, deadline=None)
@given(data=st.data())
def test_winner_take_all_keeps_exactly_the_local_maxima(data):
    features = data.draw(st.integers(1, 10))
    hood = data.draw(st.integers(0, min(3, features)))
    n = data.draw(st.integers(1, 5))
    # small integers: x @ v is exact, and ties happen
    v = data.draw(hnp.arrays(np.float32, (n, features), elements=st.integers(-4, 4).map(float)))
    x = data.draw(hnp.arrays(np.float32, (n,), elements=st.sampled_from([0.0, 1.0])))
    model = RRNN(n_actions=5, features=features, neighbourhood=hood, feature_noise=0.0)
    g = np.asarray(jax.jit(model.features_of)(model.params(), v, x, jnp.zeros(features)))
    f = x @ v
    for i in range(features):
        window = f[max(0, i - hood) : i + hood + 1]
        expected = f[i] if f[i] == window.max() else 0.0
        assert g[i] == expected, (i, f, g)


def test_feature_noise_is_bounded_by_its_scale():
    model = RRNN(n_actions=5, features=6, neighbourhood=0, feature_noise=0.5)
    v = jnp.zeros((N_INPUTS, 6))
    u = rng.uniform("hash", jnp.uint32(1), 1, rng.STREAM_LEARNER, (6,))
    g = np.asarray(model.features_of(model.params(), v, X, u))  # N = 0: g = f = the noise
    assert (np.abs(g) <= 0.5).all() and np.abs(g).max() > 0.0


# --- learning ------------------------------------------------------------------------------


def test_no_update_on_the_first_step():
    model = RRNN(n_actions=5, features=8)
    state = fresh_state(model)
    step = jax.jit(model.step)
    _, after = step(model.params(), state, X, jnp.float32(-1.0), zeros_u(model))
    for name in ("v", "w", "critic_w", "critic_b"):
        np.testing.assert_array_equal(getattr(after, name), getattr(state, name), err_msg=name)
    assert bool(after.pending)
    # the second step does learn from the same reinforcement
    _, later = step(model.params(), after, X, jnp.float32(-1.0), zeros_u(model))
    assert not np.array_equal(np.asarray(later.w), np.asarray(after.w))


def test_punished_action_value_falls_and_only_its_column_changes():
    """R = -1 with zero noise and a zero critic: a_j drops by alpha' |g|^2, other a_k stay."""
    model = RRNN(
        n_actions=5,
        features=10,
        feature_rate=0.0,
        action_rate=0.5,
        action_trace=0.0,
        discount=0.0,
        feature_noise=0.0,
        action_noise=0.0,
    )
    params, u, step = model.params(), zeros_u(model), jax.jit(model.step)
    state = fresh_state(model, zero_critic=True)
    j, s1 = step(params, state, X, jnp.float32(0.0), u)
    j = int(j)
    before = action_values(model, s1)
    assert int(np.argmax(before)) == j
    _, s2 = step(params, s1, X, jnp.float32(-1.0), u)
    after = action_values(model, s2)
    g = np.asarray(s1.last_g)
    assert after[j] < before[j]
    np.testing.assert_allclose(after[j], before[j] - 0.5 * (g @ g), rtol=1e-5)
    others = np.arange(5) != j
    np.testing.assert_array_equal(after[others], before[others])


def test_repeated_punishment_makes_the_da_abandon_the_action():
    model = RRNN(n_actions=5, features=20, feature_noise=0.0, action_noise=0.0)  # default rates
    params, u = model.params(), zeros_u(model)
    state = fresh_state(model, seed=11, zero_critic=True)
    step = jax.jit(model.step)
    first, state = step(params, state, X, jnp.float32(0.0), u)
    action = first
    for _ in range(30):
        reward = jnp.float32(-1.0) if int(action) == int(first) else jnp.float32(0.0)
        action, state = step(params, state, X, reward, u)
        if int(action) != int(first):
            break
    assert int(action) != int(first)


def test_critic_modes_learn_differently():
    printed, conventional = RRNN(features=8, critic="printed", n_actions=5), RRNN(features=8, n_actions=5)
    outcomes = []
    for model in (printed, conventional):
        state = fresh_state(model)
        u = zeros_u(model)
        _, state = model.step(model.params(), state, X, jnp.float32(0.0), u)
        _, state = model.step(model.params(), state, X, jnp.float32(-1.0), u)
        outcomes.append(state)
    assert not np.array_equal(np.asarray(outcomes[0].critic_b), np.asarray(outcomes[1].critic_b))
    assert not np.array_equal(np.asarray(outcomes[0].w), np.asarray(outcomes[1].w))
    assert float(outcomes[0].last_p) in (-1.0, 1.0)  # the printed critic is sign-valued


@pytest.mark.filterwarnings("ignore::ridax.runner.engine.DivergenceWarning")  # the printed form, on purpose
def test_both_critic_modes_run_in_a_vehicle(task1_config, task1_full):
    printed = run_small(task1_config.replace(learner=RRNN(critic="printed")))
    for result in (printed, task1_full):
        for leaf in jax.tree.leaves(result.final.learner):
            assert np.isfinite(np.asarray(leaf, np.float64)).all()
    assert not np.array_equal(np.asarray(printed.final.learner.w), np.asarray(task1_full.final.learner.w))
    assert printed.collisions.shape == task1_full.collisions.shape == (N_SEEDS, 25)


# --- validation ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    "field, value",
    [
        ("feature_rate", math.nan),
        ("feature_rate", -0.1),
        ("feature_rate", 1.5),
        ("action_rate", math.nan),
        ("action_rate", -1.0),
        ("action_rate", 2.0),
        ("critic_rate", 1.01),
        ("critic_rate", -0.5),
        ("critic_rate", math.inf),
        ("discount", 1.5),
        ("discount", -0.1),
        ("discount", math.nan),
        ("feature_trace", 1.0),
        ("action_trace", 1.0),
        ("action_trace", -0.1),
        ("feature_trace", math.nan),
        ("feature_noise", -0.1),
        ("action_noise", math.nan),
        ("critic", "fancy"),
        ("features", 0),
        ("features", 2.5),
        ("neighbourhood", -1),
        ("neighbourhood", 30),
    ],
)
def test_invalid_hyperparameters_raise_naming_the_field(field, value):
    with pytest.raises(ValueError, match=f"^learner\\.{field}:"):
        RRNN(**{field: value})


def test_boundary_values_are_accepted():
    RRNN(
        feature_rate=0.0,
        action_rate=1.0,
        critic_rate=1.0,
        discount=1.0,
        feature_trace=0.999,
        action_trace=0.0,
        features=1,
        neighbourhood=0,
    )
    RRNN(features=4, neighbourhood=4)


@settings(max_examples=300, deadline=None)
@given(
    st.lists(
        st.sampled_from([-2.0, -1.0, 0.0, 1.0, 2.0, float("nan"), float("inf"), -float("inf")]), min_size=1, max_size=7
    )
)
def test_the_compare_chain_argmax_is_jnps_argmax(values):
    """The RRNN's action is the first largest unit, or the first NaN, exactly as jnp.argmax."""
    from ridax.learners.rrnn import _argmax

    a = jnp.asarray(values, jnp.float32)
    assert int(_argmax(a)) == int(jnp.argmax(a))
