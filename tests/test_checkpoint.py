"""Tests for ridax.checkpoint: bitwise round trips, every refusal, atomic writes."""

from __future__ import annotations

import io
import json
import tempfile
import zipfile
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from flax import struct
from hypothesis import given, settings
from hypothesis import strategies as st

from ridax.io import checkpoint
from ridax.io.checkpoint import CheckpointError

SEEDS = 4


@struct.dataclass
class Params:
    w: jax.Array
    b: jax.Array


@struct.dataclass
class State:
    params: Params
    extra: dict
    step: jax.Array
    key: jax.Array
    name: str = struct.field(pytree_node=False, default="rrnn")


def make_state(offset: float = 0.0) -> State:
    k = jax.random.split(jax.random.PRNGKey(0), 4)
    return State(
        params=Params(
            w=jax.random.normal(k[0], (SEEDS, 3, 5)) + offset,
            b=jax.random.normal(k[1], (SEEDS, 5)).astype(jnp.bfloat16),
        ),
        extra={
            "mask": jax.random.bernoulli(k[2], 0.5, (SEEDS, 7)),
            "hist": (jnp.arange(SEEDS * 2, dtype=jnp.int32).reshape(SEEDS, 2), jnp.zeros((SEEDS,), jnp.uint8)),
        },
        step=jnp.full((SEEDS,), 17, jnp.int32),
        key=jax.random.split(k[3], SEEDS),  # legacy uint32 keys
    )


META = {"learner": "rrnn", "config": {"hidden": 5, "lr": 1e-3, "layers": (3, 5)}}


def assert_bitwise_equal(a, b) -> None:
    la, ta = jax.tree_util.tree_flatten(a)
    lb, tb = jax.tree_util.tree_flatten(b)
    assert ta == tb
    for x, y in zip(la, lb):
        x, y = np.asarray(x), np.asarray(y)
        assert x.dtype == y.dtype and x.shape == y.shape
        assert x.tobytes() == y.tobytes()


@pytest.fixture
def saved(tmp_path):
    state = make_state()
    path = checkpoint.save(tmp_path / "state.npz", state, META)
    return path, state


# ---------------------------------------------------------------------------- happy paths
def test_round_trip_bitwise(saved):
    path, state = saved
    loaded, meta = checkpoint.load(path, like=state, expect={"learner": "rrnn"})
    assert_bitwise_equal(loaded, state)
    assert isinstance(loaded, State) and loaded.name == "rrnn"
    assert all(isinstance(x, jax.Array) for x in jax.tree_util.tree_leaves(loaded))
    assert meta == json.loads(json.dumps(META))  # tuples come back as lists
    assert checkpoint.read_metadata(path) == meta


def test_a_checkpoint_records_the_ridax_version_that_wrote_it(saved):
    import ridax
    from ridax.io.files import NpzReader

    with NpzReader(saved[0], checkpoint.CheckpointError, checkpoint.FORMAT, (checkpoint.VERSION,)) as r:
        assert r.header["ridax"] == ridax.__version__


def test_round_trip_with_shape_dtype_template(saved):
    path, state = saved
    like = jax.tree_util.tree_map(lambda x: jax.ShapeDtypeStruct(x.shape, x.dtype), state)
    loaded, _ = checkpoint.load(path, like=like, expect={"config": META["config"]})
    assert_bitwise_equal(loaded, state)


def test_typed_prng_keys_round_trip(tmp_path):
    tree = {"key": jax.random.split(jax.random.key(3), SEEDS), "x": jnp.ones((SEEDS,))}
    path = checkpoint.save(tmp_path / "k.npz", tree, {})
    loaded, _ = checkpoint.load(path, like=jax.eval_shape(lambda: tree))
    assert loaded["key"].dtype == tree["key"].dtype
    assert np.array_equal(jax.random.key_data(loaded["key"]), jax.random.key_data(tree["key"]))
    with pytest.raises(CheckpointError, match=r"dtype mismatch for leaf \['key'\]"):
        checkpoint.load(path, like={"key": jnp.zeros((SEEDS, 2), jnp.uint32), "x": tree["x"]})


def test_path_without_suffix_kept_exactly(tmp_path):
    state = make_state()
    path = checkpoint.save(tmp_path / "ckpt", state, META)
    assert path == tmp_path / "ckpt" and path.is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ckpt"]
    loaded, _ = checkpoint.load(tmp_path / "ckpt", like=state)
    assert_bitwise_equal(loaded, state)


def test_overwrite_replaces(tmp_path):
    p = tmp_path / "s.npz"
    checkpoint.save(p, make_state(0.0), META)
    checkpoint.save(p, make_state(1.0), {"learner": "other"})
    loaded, meta = checkpoint.load(p, like=make_state())
    assert_bitwise_equal(loaded, make_state(1.0))
    assert meta == {"learner": "other"}


# ---------------------------------------------------------------------------- refusals
def test_missing_file(tmp_path):
    with pytest.raises(CheckpointError, match="not found"):
        checkpoint.load(tmp_path / "nope.npz", like=make_state())
    with pytest.raises(CheckpointError, match="not found"):
        checkpoint.read_metadata(tmp_path / "nope.npz")


def test_truncated(saved):
    path, state = saved
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(CheckpointError, match="truncated or corrupted"):
        checkpoint.load(path, like=state)


def test_flipped_byte_in_leaf_data(saved):
    path, state = saved
    data = bytearray(path.read_bytes())
    leaf = np.asarray(state.params.w).tobytes()
    at = data.find(leaf)
    assert at > 0
    data[at + len(leaf) // 2] ^= 0xFF
    path.write_bytes(bytes(data))
    with pytest.raises(CheckpointError, match="corrupt"):
        checkpoint.load(path, like=state)


def _rewrite(path: Path, edit) -> None:
    """Rebuild the zip with valid CRCs, applying ``edit(name, array) -> array`` to members."""
    with zipfile.ZipFile(path) as zf:
        members = {n: np.lib.format.read_array(io.BytesIO(zf.read(n))) for n in zf.namelist()}
    with zipfile.ZipFile(path, "w") as zf:
        for n, a in members.items():
            buf = io.BytesIO()
            np.lib.format.write_array(buf, edit(n, a))
            zf.writestr(n, buf.getvalue())


def test_checksum_mismatch_with_valid_zip(saved):
    path, state = saved
    _rewrite(path, lambda n, a: a + 1 if n == ".step.npy" else a)
    with pytest.raises(CheckpointError, match="SHA-256 checksum mismatch"):
        checkpoint.load(path, like=state)


def _edit_header(path: Path, **changes) -> None:
    def edit(n, a):
        if n != "__ridax__.npy":
            return a
        h = json.loads(a.tobytes())
        h.update(changes)
        return np.frombuffer(json.dumps(h).encode(), np.uint8)

    _rewrite(path, edit)


def test_wrong_format_version(saved):
    path, state = saved
    _edit_header(path, version=99)
    with pytest.raises(CheckpointError, match="unsupported ridax-checkpoint format version 99"):
        checkpoint.load(path, like=state)


def test_plain_npz_is_not_a_checkpoint(tmp_path):
    p = tmp_path / "plain.npz"
    np.savez(p, a=np.zeros(3))
    with pytest.raises(CheckpointError, match="not a ridax-checkpoint"):
        checkpoint.load(p, like={"a": np.zeros(3)})
    with pytest.raises(CheckpointError, match="not a ridax-checkpoint"):
        checkpoint.read_metadata(p)


def test_other_format_marker(saved):
    path, state = saved
    _edit_header(path, format="something-else")
    with pytest.raises(CheckpointError, match="not a ridax-checkpoint"):
        checkpoint.load(path, like=state)


def test_text_file_is_not_a_checkpoint(tmp_path):
    p = tmp_path / "notes.npz"
    p.write_text("hello, not a checkpoint\n")
    with pytest.raises(CheckpointError, match="not a ridax-checkpoint file"):
        checkpoint.load(p, like=make_state())


def test_metadata_mismatch(saved):
    path, state = saved
    with pytest.raises(CheckpointError, match=r"'learner' mismatch: expected 'ppo', found 'rrnn'"):
        checkpoint.load(path, like=state, expect={"learner": "ppo"})
    with pytest.raises(CheckpointError, match=r"no key 'seed'"):
        checkpoint.load(path, like=state, expect={"seed": 1})


def test_template_keys_differ(saved):
    path, state = saved
    like = state.replace(extra={**state.extra, "new": jnp.zeros(3)})
    with pytest.raises(CheckpointError, match=r"leaf keys differ.*not the checkpoint: \[\.extra\['new'\]\]"):
        checkpoint.load(path, like=like)
    like = state.replace(extra={"mask": state.extra["mask"]})
    with pytest.raises(CheckpointError, match=r"in the checkpoint but not the template: \[\.extra\['hist'\]"):
        checkpoint.load(path, like=like)


def test_shape_mismatch(saved):
    path, state = saved
    like = state.replace(params=state.params.replace(w=jnp.zeros((SEEDS, 3, 6))))
    with pytest.raises(
        CheckpointError,
        match=r"shape mismatch for leaf \.params\.w: stored \(4, 3, 5\), "
        r"template expects \(4, 3, 6\)",
    ):
        checkpoint.load(path, like=like)


def test_dtype_mismatch(saved):
    path, state = saved
    like = state.replace(step=jax.ShapeDtypeStruct((SEEDS,), jnp.float32))
    with pytest.raises(
        CheckpointError, match=r"dtype mismatch for leaf \.step: stored int32, template expects float32"
    ):
        checkpoint.load(path, like=like)


def test_unserialisable_metadata(tmp_path):
    with pytest.raises(CheckpointError, match="JSON"):
        checkpoint.save(tmp_path / "x.npz", make_state(), {"f": object()})
    assert list(tmp_path.iterdir()) == []


# ---------------------------------------------------------------------------- atomicity
class Boom(Exception):
    pass


def _fail_on_nth_write(monkeypatch, n: int, exc: type[BaseException] = Boom) -> None:
    real = np.lib.format.write_array
    calls = {"n": 0}

    def flaky(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] == n:
            raise exc("simulated crash mid-write")
        return real(*args, **kwargs)

    monkeypatch.setattr(np.lib.format, "write_array", flaky)


@pytest.mark.parametrize("exc", [Boom, KeyboardInterrupt])
def test_atomic_no_file_after_crash(tmp_path, monkeypatch, exc):
    _fail_on_nth_write(monkeypatch, 3, exc)
    with pytest.raises(exc):
        checkpoint.save(tmp_path / "state.npz", make_state(), META)
    assert list(tmp_path.iterdir()) == []


def test_atomic_old_file_survives_crash(tmp_path, monkeypatch):
    p = checkpoint.save(tmp_path / "state.npz", make_state(0.0), META)
    _fail_on_nth_write(monkeypatch, 4)
    with pytest.raises(Boom):
        checkpoint.save(p, make_state(1.0), {"learner": "new"})
    assert [q.name for q in tmp_path.iterdir()] == ["state.npz"]
    loaded, meta = checkpoint.load(p, like=make_state())
    assert_bitwise_equal(loaded, make_state(0.0))
    assert meta["learner"] == "rrnn"


# ---------------------------------------------------------------------------- property
DTYPES = [
    np.float32,
    np.float16,
    jnp.bfloat16,
    np.int8,
    np.int16,
    np.int32,
    np.uint8,
    np.uint32,
    np.complex64,
    np.bool_,
]


@st.composite
def leaves(draw):
    dtype = np.dtype(draw(st.sampled_from(DTYPES)))
    shape = tuple(draw(st.lists(st.integers(0, 4), max_size=3)))
    n = int(np.prod(shape))
    if dtype == np.bool_:
        return np.array(draw(st.lists(st.booleans(), min_size=n, max_size=n)), np.bool_).reshape(shape)
    raw = draw(st.binary(min_size=n * dtype.itemsize, max_size=n * dtype.itemsize))
    return np.frombuffer(raw, np.uint8).view(dtype).reshape(shape).copy()  # any bit pattern, NaNs too


@settings(max_examples=30, deadline=None)
@given(
    tree=st.dictionaries(st.text("abcxyz_", min_size=1, max_size=4), leaves(), min_size=1, max_size=4),
    nested=st.booleans(),
)
def test_round_trip_property(tree, nested):
    tree = {"outer": [tree, {"z": jnp.float32(1.5)}]} if nested else tree
    with tempfile.TemporaryDirectory() as d:
        path = checkpoint.save(Path(d) / "p", tree, {"n": 1})
        loaded, meta = checkpoint.load(
            path,
            like=jax.tree_util.tree_map(lambda x: jax.ShapeDtypeStruct(np.shape(x), np.asarray(x).dtype), tree),
            expect={"n": 1},
        )
    assert_bitwise_equal(loaded, tree)
