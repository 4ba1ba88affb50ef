"""ridax.learners.MLP and ridax.learners.ARP: learning behind the collision RI, determinism, the
update rules (eqs. 3-6, 3-7), the reflex wrapper, validation and the learner registry."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.stats
from hypothesis import given, settings, strategies as st
from hypothesis.extra import numpy as hnp

import ridax
from ridax import sensors
from ridax.runner import engine
from ridax.runner import rng
from ridax.core import Proposal, Teacher
from ridax.learners import ARP, LEARNERS, MLP, RRNN, Forward, Perceptron, arp as arp_lib
from ridax.learners.base import Tabled, sized
from ridax.worlds.grid.reflexes import from_function
from ridax.experiments.sweep import param_names, set_param

from helpers import assert_trees_bitwise_equal, seed_slice

N_INPUTS = sensors.SONAR_INPUTS
SEEDS, STEPS = 128, 100
NEW = {"mlp": MLP(), "arp": ARP()}


@pytest.fixture(scope="module", params=sorted(NEW))
def rida(request):
    """(learner, task-1 RIDA config, Result over seeds 0..127 x 100 steps, record="bins")."""
    learner = NEW[request.param]
    config = ridax.tasks.task1(learner=learner)
    return learner, config, ridax.run(config, seeds=SEEDS, steps=STEPS, record="bins")


def test_registry_names_every_learner():
    assert LEARNERS == {"forward": Forward, "perceptron": Perceptron, "rrnn": RRNN, "mlp": MLP, "arp": ARP}
    for name, cls in LEARNERS.items():
        assert cls.name == name


def test_a_learner_knows_no_world_until_sized():
    """A learner's action count comes from the world: unset it refuses to say how much noise or
    how many weights it needs; a VehicleConfig sizes it to the grid's five moves; given, it is kept."""
    for cls in (RRNN, Perceptron, MLP, ARP):
        with pytest.raises(ValueError, match=r"learner.n_actions: .* has not been sized"):
            cls().n_noise
        assert ridax.tasks.task1(learner=cls()).learner.n_actions == ridax.arena.N_ACTIONS
        assert cls(n_actions=3).n_init(4) != cls(n_actions=5).n_init(4)
    for learner in NEW.values():
        assert learner.action_spec == jax.ShapeDtypeStruct((), jnp.int32)
    with pytest.raises(ValueError, match=r"learner: mlp proposes one of 3 actions, but the grid world has 5"):
        ridax.tasks.task1(learner=MLP(n_actions=3))


def test_rida_collides_less_in_the_second_half(rida):
    learner, _, result = rida
    bins = np.asarray(result.collisions_per_bin)
    assert np.asarray(result.finite).all()
    first, second = bins[:, :5].sum(1), bins[:, 5:].sum(1)
    p = scipy.stats.wilcoxon(first - second, alternative="greater", zero_method="wilcox").pvalue
    assert second.mean() < first.mean() and p < 1e-3, (learner.name, first.mean(), second.mean(), p)


def test_results_are_deterministic_and_batch_independent(rida):
    _, config, result = rida
    again = ridax.run(config, seeds=SEEDS, steps=STEPS, record="bins")
    assert_trees_bitwise_equal(again, result)
    # the same seeds at other positions among other neighbours (same batch size: no recompile)
    shifted = ridax.run(config, seeds=np.arange(64, 64 + SEEDS), steps=STEPS, record="bins")
    for i in (64, 100, 127):
        assert_trees_bitwise_equal(seed_slice(shifted, i - 64), seed_slice(result, i))


def test_hyperparameters_are_traced_swept_and_checked(rida):
    learner, config, result = rida
    fields = {"mlp": ("learning_rate", "momentum", "action_noise", "init_scale"), "arp": ("rate", "penalty", "beta")}
    assert {f"learner.{f}" for f in fields[learner.name]} <= set(param_names(config))
    name = f"learner.{fields[learner.name][0]}"
    program = engine._compiled(config, STEPS, "bins")
    frozen = ridax.run(config, SEEDS, STEPS, set_param(config, config.params(), name, 0.0), record="bins")
    programs = program._cache_size()
    slower = ridax.run(config, SEEDS, STEPS, set_param(config, config.params(), name, 0.05), record="bins")
    assert program._cache_size() == programs  # a new value is not a new program
    counts = [np.asarray(r.collisions_per_bin) for r in (result, frozen, slower)]
    assert not np.array_equal(counts[0], counts[1]) and not np.array_equal(counts[1], counts[2])
    with pytest.raises(ValueError, match=name):
        engine.check_params(config, set_param(config, config.params(), name, -1.0))


@pytest.mark.parametrize(
    "make, field",
    [
        (lambda: MLP(learning_rate=-0.1), "learner.learning_rate"),
        (lambda: MLP(momentum=1.0), "learner.momentum"),
        (lambda: MLP(action_noise=float("nan")), "learner.action_noise"),
        (lambda: MLP(hidden=0), "learner.hidden"),
        (lambda: MLP(n_actions=2.5), "learner.n_actions"),
        (lambda: ARP(beta=0.0), "learner.beta"),
        (lambda: ARP(rate="fast"), "learner.rate"),
        (lambda: ARP(penalty=-1.0), "learner.penalty"),
        (lambda: ARP(init_scale=float("inf")), "learner.init_scale"),
    ],
)
def test_bad_values_are_refused_naming_the_field(make, field):
    with pytest.raises(ValueError, match=field):
        make()


_mlp = MLP(hidden=8, n_actions=5)
_mlp_step = jax.jit(_mlp.step)
_mlp_init = jax.jit(lambda params, u: _mlp.init(params, N_INPUTS, u))


def test_mlp_update_is_the_generalized_delta_rule_with_momentum():
    """Eq. 3-6: dw(n) = alpha dw(n-1) + eta delta y, i.e. dw(n) = alpha dw(n-1) - eta dE/dw."""
    params = _mlp.params().replace(learning_rate=jnp.float32(0.4), momentum=jnp.float32(0.7))
    state = _mlp_init(params, jnp.linspace(0.05, 0.95, _mlp.n_init(N_INPUTS)))
    u = jnp.zeros(_mlp.n_noise)
    xs = np.eye(3, dtype=np.float32)[[[0, 1, 2, 1, 0], [2, 2, 1, 0, 0], [1, 0, 0, 1, 2]]].reshape(3, -1)
    nets = []
    for x, r in zip(xs, (0.0, -1.0, 0.5)):  # the first R is ignored: no step awaits its update
        nets.append(state.net)
        previous = state
        _, state = _mlp_step(params, state, jnp.asarray(x), jnp.float32(r), u, None)
    nets.append(state.net)
    assert_trees_bitwise_equal(nets[1], nets[0])

    def loss(net):
        q = _mlp.values(previous.replace(net=net), previous.last_x)
        return 0.5 * (0.5 - q[previous.last_action]) ** 2

    grads = jax.jit(jax.grad(loss))(nets[2])
    for w3, w2, w1, g in zip(*(jax.tree.leaves(t) for t in (nets[3], nets[2], nets[1], grads))):
        np.testing.assert_allclose(w3 - w2, 0.7 * (w2 - w1) - 0.4 * g, rtol=1e-5, atol=1e-6)


def test_mlp_learns_for_the_action_it_chose_not_the_greedy_one():
    """Noise forces a non-greedy choice; the next step's update moves only that action's output
    column and bias (the error is the chosen action's, as A_R-P's is its chosen unit's)."""
    params = _mlp.params().replace(action_noise=jnp.float32(100.0), momentum=jnp.float32(0.0))
    state = _mlp_init(params, jnp.linspace(0.05, 0.95, _mlp.n_init(N_INPUTS)))
    x = jnp.asarray(np.eye(3, dtype=np.float32)[[0, 1, 2, 1, 0]].reshape(-1))
    greedy = int(np.argmax(np.asarray(_mlp.values(state, x))))
    chosen = (greedy + 2) % 5
    u = jnp.zeros(_mlp.n_noise).at[chosen].set(0.999)  # signed(u, 100): +99.8 for chosen, -100 the rest
    action, state = _mlp_step(params, state, x, jnp.float32(0.0), u, None)
    assert int(action) == chosen != greedy
    before = state.net["params"]["out"]
    _, after = _mlp_step(params, state, x, jnp.float32(-1.0), jnp.zeros(_mlp.n_noise), None)
    after = after.net["params"]["out"]
    moved_kernel = np.flatnonzero((np.asarray(after["kernel"]) != np.asarray(before["kernel"])).any(axis=0))
    moved_bias = np.flatnonzero(np.asarray(after["bias"]) != np.asarray(before["bias"]))
    assert moved_kernel.tolist() == [chosen] and moved_bias.tolist() == [chosen]


def test_arp_spins_follow_eq_3_7():
    """Prob(s = +1) = 1 / (1 + exp(-2 beta h)); a unit fires when its uniform falls below it."""
    model = ARP(beta=0.7, n_actions=5)
    params = model.params()
    w = np.random.default_rng(1).uniform(-1, 1, (N_INPUTS + 1, 5)).astype(np.float32)
    state = arp_lib.ARPState(w=jnp.asarray(w), last_x=jnp.zeros(N_INPUTS + 1), last_action=jnp.int32(0), pending=False)
    x = np.eye(3, dtype=np.float32)[[0, 1, 2, 1, 0]].reshape(-1)
    h = np.append(x, 1.0) @ w
    p = np.asarray(jax.jit(model.probabilities)(params, state, jnp.asarray(x)))
    np.testing.assert_allclose(p, 1 / (1 + np.exp(-2 * 0.7 * h)), rtol=1e-5)
    below, above = np.clip(p - 1e-3, 0, None), np.clip(p + 1e-3, None, 0.999)
    step = jax.jit(model.step)
    everyone, _ = step(params, state, jnp.asarray(x), 0.0, jnp.append(below, 0.5), None)
    assert int(everyone) == int(np.argmax(h))  # all fire: the strongest unit acts
    nobody, _ = step(params, state, jnp.asarray(x), 0.0, jnp.append(above, 0.7), None)
    assert int(nobody) == 3  # none fires: the uniform choice, floor(0.7 * 5)


_reward_penalty = jax.jit(arp_lib.reward_penalty)


@settings(max_examples=60, deadline=None)
@given(
    w=hnp.arrays(np.float32, (N_INPUTS + 1, 5), elements=st.floats(-3, 3, width=32)),
    x=hnp.arrays(np.float32, N_INPUTS, elements=st.sampled_from([0.0, 1.0])),
    action=st.integers(0, 4),
    reinforcement=st.sampled_from([-1.0, -0.5, 0.0, 0.5, 1.0]),
    rate=st.floats(0.0, 2.0, width=32),
    beta=st.floats(0.125, 5.0, width=32),
)
def test_arp_update_reinforces_only_the_chosen_unit_toward_its_target(w, x, action, reinforcement, rate, beta):
    """A reward never lowers the chosen unit's firing probability for that input, a penalty never
    raises it, and no other unit changes (A_R-P, 3.3.3.1.4)."""
    params = ARP(rate=float(rate), beta=float(beta)).params()
    inputs = jnp.append(jnp.asarray(x), 1.0)
    dw = np.asarray(_reward_penalty(params, jnp.asarray(w), inputs, jnp.int32(action), jnp.float32(reinforcement)))
    assert np.isfinite(dw).all()
    assert not np.delete(dw, action, axis=1).any()
    change = float(np.asarray(inputs) @ dw[:, action])
    assert change <= 0.0 if reinforcement < 0 else change >= 0.0


@settings(max_examples=20, deadline=None)
@given(
    x=hnp.arrays(np.float32, N_INPUTS, elements=st.floats(-10, 10, width=32)),
    u=hnp.arrays(np.float32, 5, elements=st.floats(0, 1, width=32, exclude_max=True)),
    reinforcement=st.floats(-5, 5, width=32),
    seed=st.integers(0, 2**32 - 1),
)
def test_mlp_actions_are_always_valid_and_states_finite(x, u, reinforcement, seed):
    params = _mlp.params()
    state = _mlp.init(
        params, N_INPUTS, rng.uniform("hash", jnp.uint32(seed), 0, rng.STREAM_INIT, (_mlp.n_init(N_INPUTS),))
    )
    for _ in range(2):
        action, state = _mlp_step(params, state, jnp.asarray(x), jnp.float32(reinforcement), jnp.asarray(u), None)
        assert 0 <= int(action) < 5
    assert all(np.isfinite(np.asarray(leaf)).all() for leaf in jax.tree.leaves(state))


_choose = jax.jit(arp_lib.choose)


@settings(max_examples=60, deadline=None)
@given(
    # no subnormals: XLA:CPU flushes them to zero, so 1e-45 and 0 tie there
    h=hnp.arrays(np.float32, 5, elements=st.floats(-5, 5, width=32, allow_subnormal=False)),
    fire=hnp.arrays(np.bool_, 5),
    u=st.floats(0, 1, width=32, exclude_max=True),
)
def test_arp_acts_on_its_strongest_firing_unit(h, fire, u):
    action = int(_choose(jnp.asarray(h), jnp.asarray(fire), jnp.float32(u)))
    assert 0 <= action < 5
    if fire.any():
        assert fire[action] and h[action] == h[fire].max()
    else:
        assert action == min(int(np.float32(u) * 5), 4)


class _Ahead:
    """A small gymnax-protocol env: each step the wall is a random distance d in 0..4 ahead (obs:
    one-hot [5]); F (action 2) at d < 2 runs into it (reward -1), any other move is safe."""

    default_params = None

    def action_space(self, params=None):
        return ridax.worlds.spaces.Discrete(5)

    def reset(self, key, params=None):
        distance = (jax.random.key_data(key)[-1] % 5).astype(jnp.int32)  # the key's own bits: no PRNG to compile
        return jax.nn.one_hot(distance, 5), distance

    def step(self, key, distance, action, params=None):
        obs, new = self.reset(key)
        return obs, new, jnp.where((distance < 2) & (action == 2), -1.0, 0.0), jnp.bool_(False), {}


def _wall_reflex():
    """RI_1: when the DA's F would run into the wall, turn L instead and send -1."""

    def propose(params, senses, below, u):
        return Proposal((jnp.argmax(senses["obs"]) < 2) & (below == 2), jnp.int32(0), jnp.float32(-1.0))

    return from_function("wall", rank=1, fn=propose)


@pytest.mark.parametrize("name", sorted(NEW))
def test_the_learner_drives_a_gymnax_env_behind_the_reflex_wrapper(name):
    """The DA picks the actions of a gymnax-protocol env inside a jitted scan; the wrapper's RI
    overrides its moves into the wall, and its reward ("replace": the RI's R when it won) teaches
    it, so the RI overrides a learning DA less and less, and less than the same DA frozen."""
    env = ridax.ReflexWrapper(_Ahead(), (_wall_reflex(),), reward="replace")
    learner, n = sized(NEW[name], env.action_space(env.default_params).n), 5  # sized by the env's actions
    env_params = env.default_params
    no_teacher = Teacher(taught=jnp.bool_(False), action=jnp.int32(0))

    @jax.jit
    def rollout(keys, u_init, u_steps, learner_params):
        def one(keys, u_init, u_steps):
            obs, state = env.reset(keys[0], env_params)
            da = learner.init(learner_params, n, u_init)

            def body(carry, inputs):
                obs, state, da, reward = carry
                key, u = inputs
                action, da = learner.step(learner_params, da, obs, reward, u, no_teacher)
                obs, state, reward, done, info = env.step(key, state, action, env_params)
                return (obs, state, da, reward), (action, info["overrode"], reward)

            carry = (obs, state, da, jnp.float32(0.0))
            return jax.lax.scan(body, carry, (keys[1:], u_steps))[1]

        return jax.vmap(one)(keys, u_init, u_steps)

    seeds, steps = 32, 100
    u_init, u_steps = (
        np.random.default_rng(0).random(shape, np.float32)
        for shape in ((seeds, learner.n_init(n)), (seeds, steps, learner.n_noise))
    )
    keys = jax.random.split(jax.random.key(0), (seeds, steps + 1))
    run = lambda params: rollout(keys, u_init, u_steps, params)  # noqa: E731
    actions, overrode, reward = (np.asarray(a) for a in run(learner.params()))
    rate = {"mlp": "learning_rate", "arp": "rate"}[name]
    _, frozen, _ = run(learner.params().replace(**{rate: jnp.float32(0.0)}))
    assert ((actions >= 0) & (actions < 5)).all()
    np.testing.assert_array_equal(reward, np.where(overrode, -1.0, 0.0))  # the RI always catches the wall
    assert overrode.sum() > 0
    assert overrode[:, 50:].sum() < 0.5 * overrode[:, :50].sum()
    assert overrode.sum() < 0.5 * np.asarray(frozen).sum()


def test_a_tabled_learner_acts_with_the_rows_of_its_table():
    """Tabled sizes a learner to its table and turns the chosen index into that row (the walker's
    RIDA driver: an RRNN whose five actions are five drive commands)."""
    table = ((-1.0, 1.0), (1.0, 1.0), (1.0, -1.0))
    tabled = Tabled(RRNN(features=4), table)
    assert tabled.learner.n_actions == 3 and tabled.name == "rrnn"
    params = tabled.params()
    state = tabled.init(params, 2, jnp.linspace(0.1, 0.9, tabled.n_init(2)))
    x = jnp.array([1.0, 0.0])
    action, _ = tabled.step(params, state, x, jnp.float32(0.0), jnp.full(tabled.n_noise, 0.5), None)
    index, _ = tabled.learner.step(params, state, x, jnp.float32(0.0), jnp.full(tabled.n_noise, 0.5), None)
    assert action.shape == (2,) and np.array_equal(np.asarray(action), np.asarray(table[int(index)], np.float32))
    assert np.array_equal(np.asarray(tabled.act(state, x)), np.asarray(table[int(tabled.learner.act(state, x))]))
    with pytest.raises(ValueError, match=r"learner.n_actions: 5, but the table has 3 actions"):
        Tabled(RRNN(n_actions=5), table)


def test_forward_goes_forward_and_consumes_no_randomness():
    """Task 0's DA: the grid world's F every step, no weights, no noise, no learning."""
    forward = Forward()
    state = forward.init(forward.params(), 15, jnp.zeros(0))
    action, after = forward.step(forward.params(), state, jnp.zeros(15), jnp.float32(-1.0), jnp.zeros(0))
    assert int(action) == int(forward.act(after, jnp.zeros(15))) == ridax.arena.FORWARD == 2
    assert forward.n_noise == 0 and forward.n_init(15) == 0 and forward.end_phase(forward.params(), after) is after
    assert int(Forward(action=0).act(state, jnp.zeros(15))) == 0


@pytest.mark.parametrize("n, ok", [(0, False), (1, True), (4096, True), (4097, False), (2.5, False), (True, False)])
def test_a_learners_action_count_is_a_count(n, ok):
    for cls in (RRNN, Perceptron, MLP, ARP):
        if ok:
            assert cls(n_actions=n).n_actions == n
        else:
            with pytest.raises(ValueError, match=r"learner.n_actions"):
                cls(n_actions=n)
