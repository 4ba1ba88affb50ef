"""Telemetry (ridax run --record, ridax.telemetry) and its playback (ridax playback, ridax.playback)."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

import ridax
from ridax.views import playback
from ridax.experiments import tasks
from ridax.io import telemetry
from ridax.cli.app import main
from ridax.views.playback import TRAIL_COLOR, WALL_COLOR, cell_center

SEEDS, STEPS, RECORDED = 6, 60, (1, 4)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """Task 2 (two RIs, a light) run over 6 seeds; seeds 1 and 4 recorded and written."""
    config = tasks.task2(leg_steps=20)
    full = ridax.run(config, seeds=SEEDS, steps=STEPS)
    recorder = telemetry.Recorder(RECORDED)
    recorder.add("RIDA", config, np.arange(SEEDS), STEPS)
    (path,) = recorder.write(tmp_path_factory.mktemp("telemetry"))
    return config, full, telemetry.load(path)


def test_telemetry_round_trips_and_is_the_runs_own(recorded):
    """What a recorded seed's file holds is what the same seed gives in the run that records
    nothing: poses, collisions, winners and reinforcement, bit for bit."""
    config, full, recording = recorded
    assert recording.label == "RIDA" and recording.components == list(config.components)
    assert list(recording.seeds) == list(RECORDED) and recording.light == config.light_cell
    assert np.array_equal(recording.walls, config.arena.walls)
    for k, seed in enumerate(RECORDED):
        a = recording.arrays
        assert np.array_equal(a["poses"][k], np.asarray(full.poses)[seed])
        assert np.array_equal(a["collided"][k], np.asarray(full.collisions)[seed])
        assert np.array_equal(a["winner"][k], np.asarray(full.winner)[seed])
        assert np.array_equal(a["reinforcement"][k], np.asarray(full.reinforcement)[seed])


def test_telemetry_is_consistent_with_the_arbitration(recorded):
    """The winner is active; the action is the DA's proposal when the DA wins, else the winning
    RI's; the sonar ring reads one level per sensor; each step's pose follows from the last."""
    _, _, recording = recorded
    for seed in RECORDED:
        s = recording.steps(seed)
        winner = s["winner"].astype(int)
        da = winner == 0
        assert np.array_equal(s["action"][da], s["da_action"][da])
        for t in np.flatnonzero(~da):
            assert s["ri_active"][t, winner[t] - 1]
            assert s["action"][t] == s["ri_action"][t, winner[t] - 1]
        assert np.all(s["sense_sonar"].reshape(-1, 5, 3).sum(-1) == 1)
        assert s["poses"].shape[0] == winner.shape[0] + 1
    assert any((recording.steps(seed)["winner"] > 0).any() for seed in RECORDED)  # the RIs did act


def test_path_picture_shows_the_path_and_the_walls_where_the_map_has_them(recorded, tmp_path):
    _, _, recording = recorded
    out = playback.save_recording(tmp_path / "path.png", recording, 4)
    with Image.open(out) as im:
        img = im.convert("RGB")
    h, w = recording.walls.shape
    assert img.size == playback.frame_size(h, w)
    colours = {c for _, c in img.getcolors(1 << 16)}
    assert TRAIL_COLOR in colours  # the path is drawn
    for r, c in zip(*np.nonzero(recording.walls)):
        assert img.getpixel(cell_center(r, c)) == WALL_COLOR
    poses = recording.steps(4)["poses"]
    assert all(img.getpixel(cell_center(r, c)) != WALL_COLOR for r, c, _ in poses)


def test_animation_has_a_frame_per_pose_with_the_read_out_panel(recorded, tmp_path):
    _, _, recording = recorded
    out = playback.save_recording(tmp_path / "run.gif", recording, 1, max_frames=500)
    h, w = recording.walls.shape
    n_poses = recording.steps(1)["poses"].shape[0]
    with Image.open(out) as im:
        assert im.n_frames == n_poses
        width, height = im.size
    assert (width, height) == (playback.frame_size(h, w)[0] + playback.PANEL_PX, playback.frame_size(h, w)[1])
    a, b = (np.asarray(playback.render_recording(recording, 1, t)) for t in (3, 4))
    panel = slice(playback.frame_size(h, w)[0], None)
    assert not np.array_equal(a[:, panel], b[:, panel])  # the read-outs change with the step


def test_the_panel_of_step_t_names_step_ts_controller(recorded):
    """At a step whose controller differs from the step before's, the read-out panel follows
    winner[t]: changing winner[t] changes it, changing winner[t - 1] does not."""
    _, _, recording = recorded
    steps = recording.steps(1)
    winner = steps["winner"].astype(int)
    changes = np.flatnonzero(winner[1:] != winner[:-1]) + 1
    assert changes.size, "the recorded seed never changes controller"
    t = int(changes[0])

    def panel(**replace):
        edited = dict(steps)
        for index, value in replace.items():
            edited["winner"] = edited["winner"].copy()
            edited["winner"][int(index[1:])] = value
        return np.asarray(playback._panel(recording, edited, t, 200))

    shown = panel()
    np.testing.assert_array_equal(panel(**{f"t{t - 1}": winner[t]}), shown)
    assert not np.array_equal(panel(**{f"t{t}": winner[t - 1]}), shown)


def test_two_runs_side_by_side(recorded, tmp_path):
    _, _, recording = recorded
    single = playback.render_recording(recording, 4)
    both = playback.render_recording([recording, recording], 4)
    assert both.width > 2 * single.width and both.height > single.height


def run_cli(argv, capsys):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def test_run_record_then_playback(tmp_path, capsys):
    out = tmp_path / "run"
    code, _, _ = run_cli(["run", "task1", "--seeds", "4", "--steps", "30", "--record", "2", "--out", str(out)], capsys)
    assert code == 0
    files = sorted(p.name for p in out.glob("*.telemetry.npz"))
    assert files == ["DA-only.telemetry.npz", "RI-only.telemetry.npz", "RIDA.telemetry.npz"]
    rida = telemetry.load(out / "RIDA.telemetry.npz")
    arrays = np.load(out / "RIDA.npz")
    assert np.array_equal(rida.arrays["poses"][0], arrays["poses"][2])
    code, stdout, _ = run_cli(
        [
            "playback",
            str(out / "RIDA.telemetry.npz"),
            str(out / "DA-only.telemetry.npz"),
            "--out",
            str(tmp_path / "p.gif"),
        ],
        capsys,
    )
    assert code == 0 and "seed 2" in stdout
    with Image.open(tmp_path / "p.gif") as im:
        assert im.n_frames == 31


@pytest.mark.parametrize(
    "argv,words",
    [
        (["--seed", "3", "--out", "{tmp}/x.png"], "seed 3 was not recorded"),
        (["--out", "{tmp}/x.jpg"], "unknown image format '.jpg'"),
        (["--out", "/proc/no/such/x.png"], "cannot make the folder"),
    ],
)
def test_playback_bad_input_is_one_line(recorded, tmp_path, capsys, argv, words):
    _, _, recording = recorded
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    code, out, err = run_cli(["playback", str(recording.path), *argv], capsys)
    assert code == 2 and words in err and len(err.strip().splitlines()) == 1
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("damage", ["truncated", "foreign", "missing"])
def test_damaged_or_foreign_telemetry_file_is_one_line(recorded, tmp_path, capsys, damage):
    _, _, recording = recorded
    bad = tmp_path / "bad.npz"
    if damage == "truncated":
        bad.write_bytes(recording.path.read_bytes()[:2000])
    elif damage == "foreign":
        np.savez(bad, poses=np.zeros((1, 2, 3)))
    else:
        bad = tmp_path / "absent.npz"
    code, _, err = run_cli(["playback", str(bad), "--out", str(tmp_path / "x.png")], capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1 and "telemetry file" in err
    assert not (tmp_path / "x.png").exists()


@pytest.mark.parametrize(
    "extra,words",
    [
        (["--record", "1"], "give --out"),
        (["--record", "9", "--out", "{tmp}/o"], "seed 9 is not run"),
        (["--record", "x", "--out", "{tmp}/o"], "--record: expected an integer"),
    ],
)
def test_run_record_bad_input_is_one_line(tmp_path, capsys, extra, words):
    extra = [a.replace("{tmp}", str(tmp_path)) for a in extra]
    code, _, err = run_cli(["run", "task0", "--seeds", "4", *extra], capsys)
    assert code == 2 and words in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()


def test_a_run_that_records_nothing_runs_the_same_program():
    """record='telemetry' is a separate program; 'full' and 'bins' are untouched by it."""
    config = tasks.task1()
    assert ridax.run(config, seeds=2, steps=5).telemetry is None
    with pytest.raises(ValueError, match="record='telemetry'"):
        telemetry.save("unused.npz", config, ridax.run(config, seeds=2, steps=5))


def test_a_light_task_records_each_of_its_vehicles(tmp_path, capsys):
    out = tmp_path / "t2"
    argv = ["run", "task2", "--seeds", "3", "--leg-steps", "10", "--record", "0,2", "--out", str(out), "--no-progress"]
    code, _, _ = run_cli(argv, capsys)
    assert code == 0
    for label in ("RIDA", "no-RI"):
        recording = telemetry.load(out / f"{label}.telemetry.npz")
        assert list(recording.seeds) == [0, 2]
        assert np.array_equal(recording.arrays["winner"], np.load(out / f"{label}.npz")["winner"][[0, 2]])
