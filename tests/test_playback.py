"""Tests for ridax.playback (thesis 7.2.4): pictures of a recorded run."""

from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from PIL import Image

from ridax.views import playback as pb
from ridax.views.playback import (
    CAPTION_PX,
    COLLISION_COLOR,
    DA_COLOR,
    DELTAS,
    FREE_COLOR,
    LIGHT_COLOR,
    REFLEX_COLOR,
    TEXT_COLOR,
    TRAIL_COLOR,
    WALL_COLOR,
    cell_center,
    frame_indices,
    frame_size,
    render_frame,
    render_path,
    save_gif,
    save_path_png,
    side_by_side,
)

MAP = [
    "......",
    "..#...",
    "..#...",
    "......",
    "....#.",
]
WALLS = np.array([[ch == "#" for ch in line] for line in MAP])
H, W = WALLS.shape
CELL = 16


def simulate(walls, start=(0, 0, 0), actions=(), seed=None, steps=0):
    """Tiny reference simulator: an action is a turn in {-1, 0, +1} (45 degree
    units) then one step along the new heading; a step into a wall (or off the
    map) is a collision and leaves the vehicle where it was.  winner = 1 on a
    collision (a reflex fired), else 0."""
    r, c, h = start
    if seed is not None:
        rng = np.random.default_rng(seed)
        actions = rng.integers(-1, 2, size=steps)
    rows, cols, heads, collided, winner = [r], [c], [h], [], []
    hh, ww = walls.shape
    for a in actions:
        h = (h + int(a)) % 8
        dr, dc = DELTAS[h]
        nr, nc = r + dr, c + dc
        hit = not (0 <= nr < hh and 0 <= nc < ww) or bool(walls[nr, nc])
        if not hit:
            r, c = nr, nc
        rows.append(r), cols.append(c), heads.append(h)
        collided.append(hit), winner.append(1 if hit else 0)
    return (np.array(rows), np.array(cols), np.array(heads), np.array(collided, dtype=bool), np.array(winner))


def px(img, r, c, cell_px=CELL):
    return img.convert("RGB").getpixel(cell_center(r, c, cell_px))


def bumpy_run():
    """Goes right along row 0 into the east wall (collides twice), then down."""
    acts = [0, 0, 0, 0, 0, 0, 0, 2, 0]  # heading 4 = east; then turn to 6 = down
    return simulate(WALLS, start=(0, 0, 4), actions=acts)


def test_bumpy_run_fixture_is_what_the_tests_assume():
    rows, cols, heads, collided, winner = bumpy_run()
    assert collided.sum() == 2
    assert set(zip(rows[:-1][collided], cols[:-1][collided])) == {(0, W - 1)}
    assert (rows[-1], cols[-1]) == (2, W - 1)


# ---------------------------------------------------------------- geometry


@pytest.mark.parametrize("cell_px", [4, 9, 16, 32])
def test_frame_has_expected_pixel_size(cell_px):
    rows, cols, heads, collided, winner = bumpy_run()
    img = render_frame(WALLS, rows, cols, heads, 3, collided, winner, cell_px=cell_px)
    map_height = CAPTION_PX + (H + 2) * cell_px
    assert img.width == (W + 2) * cell_px and img.height > map_height  # the legend band below the map
    assert img.size == frame_size(H, W, cell_px)
    assert img.mode == "RGB"


def test_row_zero_is_at_the_top_and_column_zero_at_the_left():
    walls = np.zeros((4, 5), dtype=bool)
    walls[0, 4] = True  # top-right
    img = render_frame(walls, [3], [0], [0], 0, trail=False, cell_px=CELL)
    x0, y0 = (4 + 1) * CELL + CELL // 2, CAPTION_PX + (0 + 1) * CELL + CELL // 2
    assert img.getpixel((x0, y0)) == WALL_COLOR
    assert img.getpixel((x0, CAPTION_PX + (3 + 1) * CELL + CELL // 2)) == FREE_COLOR  # (3, 4)


def test_wall_cells_border_and_free_cells_have_their_colours():
    rows, cols, heads, collided, winner = simulate(WALLS, start=(4, 0, 0))
    img = render_frame(WALLS, rows, cols, heads, 0, collided, winner, cell_px=CELL)
    for r in range(H):
        for c in range(W):
            if (r, c) == (4, 0):
                continue
            want = WALL_COLOR if WALLS[r, c] else FREE_COLOR
            assert px(img, r, c) == want, (r, c)
    for r, c in [(-1, -1), (-1, 3), (H, W), (2, -1), (2, W)]:  # the border
        assert px(img, r, c) == WALL_COLOR, (r, c)


def test_light_is_a_yellow_disc_on_its_cell():
    img = render_frame(WALLS, [4], [0], [0], 0, light=(3, 4), cell_px=CELL)
    assert px(img, 3, 4) == LIGHT_COLOR
    assert px(img, 0, 5) == FREE_COLOR
    assert LIGHT_COLOR not in [px(img, r, c) for r in range(H) for c in range(W) if (r, c) != (3, 4)]


# ---------------------------------------------------------------- the vehicle


def test_vehicle_cell_has_vehicle_colour_by_controller():
    rows, cols, heads, collided, winner = bumpy_run()
    # winner[t-1] colours frame t: steps 5 and 6 (into the wall) were a reflex's
    for t in range(1, len(rows)):
        img = render_frame(WALLS, rows, cols, heads, t, collided, winner, cell_px=CELL)
        want = REFLEX_COLOR if winner[t - 1] >= 1 else DA_COLOR
        assert px(img, rows[t], cols[t]) == want, t
    # without winner the vehicle is drawn in the DA colour
    img = render_frame(WALLS, rows, cols, heads, 6, collided, cell_px=CELL)
    assert px(img, rows[6], cols[6]) == DA_COLOR
    # a reflex index > 1 is a reflex too
    w = np.full(len(rows) - 1, 3)
    img = render_frame(WALLS, rows, cols, heads, 2, collided, w, cell_px=CELL)
    assert px(img, rows[2], cols[2]) == REFLEX_COLOR


@pytest.mark.parametrize("heading", range(8))
def test_vehicle_triangle_points_along_its_heading(heading):
    cell = 32
    walls = np.zeros((3, 3), dtype=bool)
    img = render_frame(walls, [1], [1], [heading], 0, cell_px=cell, trail=False)
    cx, cy = cell_center(1, 1, cell)
    drow, dcol = DELTAS[heading]
    n = float(np.hypot(drow, dcol))
    ux, uy = dcol / n, drow / n  # x = column (right), y = row (down)
    ahead = (round(cx + 0.2 * cell * ux), round(cy + 0.2 * cell * uy))
    behind = (round(cx - 0.38 * cell * ux), round(cy - 0.38 * cell * uy))
    assert img.getpixel((cx, cy)) == DA_COLOR
    assert img.getpixel(ahead) == DA_COLOR
    assert img.getpixel(behind) == FREE_COLOR


def test_heading_zero_points_west_on_the_picture():
    walls = np.zeros((3, 3), dtype=bool)
    img = render_frame(walls, [1], [1], [0], 0, cell_px=32, trail=False)
    cx, cy = cell_center(1, 1, 32)
    assert img.getpixel((cx - 8, cy)) == DA_COLOR
    assert img.getpixel((cx + 12, cy)) == FREE_COLOR


# ---------------------------------------------------------------- trail, collisions


def test_trail_joins_consecutive_poses_only_when_asked():
    rows, cols, heads, collided, winner = bumpy_run()
    (x0, y0), (x1, y1) = cell_center(0, 1, CELL), cell_center(0, 2, CELL)
    mid = ((x0 + x1) // 2, (y0 + y1) // 2)
    img = render_frame(WALLS, rows, cols, heads, 4, collided, winner, cell_px=CELL)
    assert img.getpixel(mid) == TRAIL_COLOR
    img = render_frame(WALLS, rows, cols, heads, 4, collided, winner, cell_px=CELL, trail=False)
    assert img.getpixel(mid) != TRAIL_COLOR
    img = render_frame(WALLS, rows, cols, heads, 1, collided, winner, cell_px=CELL)
    assert img.getpixel(mid) != TRAIL_COLOR  # not reached yet at t=1


def _red_cells(img, exclude=()):
    return {(r, c) for r in range(H) for c in range(W) if (r, c) not in exclude and px(img, r, c) == COLLISION_COLOR}


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_collision_dots_appear_exactly_at_collided_cells(seed):
    rows, cols, heads, collided, winner = simulate(WALLS, start=(3, 1, 1), seed=seed, steps=60)
    assert collided.any() and not collided.all()
    T = len(rows) - 1
    for t in sorted({0, T // 3, T // 2, T}):
        img = render_frame(WALLS, rows, cols, heads, t, collided, winner, cell_px=CELL)
        vehicle = (rows[t], cols[t])
        want = {(rows[s], cols[s]) for s in range(t) if collided[s]} - {vehicle}
        assert _red_cells(img, exclude={vehicle}) == want, t
    still = render_path(WALLS, rows, cols, heads, collided, cell_px=CELL)
    want = {(rows[s], cols[s]) for s in range(T) if collided[s]} - {(rows[-1], cols[-1])}
    assert _red_cells(still, exclude={(rows[-1], cols[-1])}) == want


def test_no_collisions_no_red():
    rows, cols, heads, _, winner = simulate(WALLS, start=(3, 0, 2), actions=[0, 0, 0])
    img = render_frame(WALLS, rows, cols, heads, 3, None, winner, cell_px=CELL)
    assert _red_cells(img) == set()
    arena_part = img.crop((0, 0, img.width, CAPTION_PX + (H + 2) * CELL))  # the legend has its red dot
    assert COLLISION_COLOR not in {c for _, c in arena_part.getcolors(1 << 16)}


@pytest.mark.parametrize("cell_px", [4, 32])
def test_every_picture_has_a_legend_with_each_symbol(cell_px):
    """The band under the map shows a swatch of every colour the map uses, with its text."""
    from ridax.views.playback import LEGEND

    rows, cols, heads, collided, winner = bumpy_run()
    for img in (
        render_frame(WALLS, rows, cols, heads, 3, collided, winner, cell_px=cell_px),
        render_path(WALLS, rows, cols, heads, collided, cell_px=cell_px),
    ):
        band = img.crop((0, CAPTION_PX + (H + 2) * cell_px, img.width, img.height))
        colours = {c for _, c in band.getcolors(1 << 16)}
        assert {color for _, color, _ in LEGEND} <= colours
        assert TEXT_COLOR in colours


def test_caption_reports_time_and_collisions():
    # the caption band changes with t and with the collision count
    rows, cols, heads, collided, winner = bumpy_run()

    def band(img):
        return img.crop((0, 0, img.width, CAPTION_PX)).tobytes()

    a = render_frame(WALLS, rows, cols, heads, 5, collided, winner, cell_px=CELL)
    b = render_frame(WALLS, rows, cols, heads, 6, collided, winner, cell_px=CELL)
    c = render_frame(WALLS, rows, cols, heads, 6, np.zeros_like(collided), winner, cell_px=CELL)
    assert band(a) != band(b) != band(c)
    caption = np.asarray(a.crop((0, 0, a.width, CAPTION_PX))).reshape(-1, 3)
    assert (caption != np.array(pb.CAPTION_BG)).any(axis=1).any()


# ---------------------------------------------------------------- GIF


def test_gif_has_one_frame_per_pose(tmp_path):
    rows, cols, heads, collided, winner = bumpy_run()
    out = save_gif(tmp_path / "run.gif", WALLS, rows, cols, heads, collided, winner, light=(3, 4), cell_px=CELL, fps=5)
    assert out == tmp_path / "run.gif"
    with Image.open(out) as im:
        assert im.format == "GIF"
        assert im.n_frames == len(rows)
        assert im.size == frame_size(H, W, CELL)
        assert im.info["duration"] == 200
        assert im.info.get("loop") == 0
        # frames come back with exact colours (fixed palette, no dithering)
        for t in (0, 5, len(rows) - 1):
            im.seek(t)
            rgb = im.convert("RGB")
            want = REFLEX_COLOR if winner[max(t - 1, 0)] else DA_COLOR
            assert px(rgb, rows[t], cols[t]) == want
            assert px(rgb, 1, 2) == WALL_COLOR
            assert px(rgb, 3, 4) == LIGHT_COLOR
    assert os.listdir(tmp_path) == ["run.gif"]


def test_gif_keeps_frames_of_a_vehicle_standing_still(tmp_path):
    # Pillow merges identical consecutive frames; the caption must prevent that
    n = 12
    out = save_gif(tmp_path / "still.gif", WALLS, [3] * n, [3] * n, [0] * n, cell_px=CELL)
    with Image.open(out) as im:
        assert im.n_frames == n


@pytest.mark.parametrize("max_frames", [1, 2, 7, 25, 61, 400])
def test_gif_respects_max_frames(tmp_path, max_frames):
    rows, cols, heads, collided, winner = simulate(WALLS, start=(3, 1, 1), seed=3, steps=60)
    out = save_gif(tmp_path / "g.gif", WALLS, rows, cols, heads, collided, winner, cell_px=8, max_frames=max_frames)
    with Image.open(out) as im:
        assert im.n_frames == min(max_frames, len(rows))
        im.seek(im.n_frames - 1)  # the last frame shows the last pose
        assert px(im.convert("RGB"), rows[-1], cols[-1], 8) in (DA_COLOR, REFLEX_COLOR)


def test_frame_indices_examples():
    assert list(frame_indices(5, 400)) == [0, 1, 2, 3, 4]
    assert list(frame_indices(11, 3)) == [0, 5, 10]
    assert list(frame_indices(10, 1)) == [9]
    assert list(frame_indices(1, 1)) == [0]


@settings(max_examples=200, deadline=None)
@given(n=st.integers(1, 5000), m=st.integers(2, 600))
def test_frame_indices_are_even_distinct_and_keep_ends(n, m):
    idx = frame_indices(n, m)
    assert len(idx) == min(n, m)
    assert idx[0] == 0 and idx[-1] == n - 1
    gaps = np.diff(idx)
    assert np.all(gaps >= 1)
    if len(gaps):
        assert gaps.max() - gaps.min() <= 1  # evenly spaced


# ---------------------------------------------------------------- PNG


def test_path_png_opens_and_shows_the_whole_run(tmp_path):
    rows, cols, heads, collided, _ = bumpy_run()
    out = save_path_png(tmp_path / "sub" / "path.png", WALLS, rows, cols, heads, collided, light=(4, 0), cell_px=CELL)
    assert out == tmp_path / "sub" / "path.png"
    with Image.open(out) as im:
        assert im.format == "PNG"
        assert im.size == frame_size(H, W, CELL)
        rgb = im.convert("RGB")
    assert px(rgb, rows[-1], cols[-1]) == DA_COLOR  # vehicle at the final pose
    assert px(rgb, 0, W - 1) == COLLISION_COLOR
    assert px(rgb, 4, 0) == LIGHT_COLOR
    assert px(rgb, 1, 2) == WALL_COLOR
    (x0, y0), (x1, _) = cell_center(0, 2, CELL), cell_center(0, 3, CELL)
    assert rgb.getpixel(((x0 + x1) // 2, y0)) == TRAIL_COLOR
    assert os.listdir(out.parent) == ["path.png"]


# ---------------------------------------------------------------- validation


def _good():
    rows, cols, heads, collided, winner = bumpy_run()
    return dict(walls=WALLS, rows=rows, cols=cols, headings=heads, collided=collided, winner=winner, light=(3, 4))


def _bad_cases():
    g = _good()
    T = len(g["rows"]) - 1
    cases = [
        ("cols", dict(cols=g["cols"][:-1])),
        ("headings", dict(headings=np.append(g["headings"], 0))),
        ("collided", dict(collided=g["collided"][:-1])),
        ("collided", dict(collided=np.zeros(T + 1, dtype=bool))),
        ("winner", dict(winner=g["winner"][:-1])),
        ("winner", dict(winner=-np.ones(T, dtype=int))),
        ("rows", dict(rows=np.where(np.arange(T + 1) == 3, -1, g["rows"]))),
        ("rows", dict(rows=np.where(np.arange(T + 1) == 3, H, g["rows"]))),
        ("cols", dict(cols=np.where(np.arange(T + 1) == 2, W, g["cols"]))),
        ("wall", dict(rows=np.r_[1, g["rows"][1:]], cols=np.r_[2, g["cols"][1:]])),
        ("headings", dict(headings=np.where(np.arange(T + 1) == 4, 8, g["headings"]))),
        ("headings", dict(headings=np.where(np.arange(T + 1) == 0, -1, g["headings"]))),
        ("headings", dict(headings=g["headings"] + 0.5)),
        ("light", dict(light=(H, 0))),
        ("light", dict(light=(0,))),
        ("walls", dict(walls=WALLS[0])),
        (
            "rows",
            dict(rows=g["rows"].reshape(-1, 1), cols=g["cols"].reshape(-1, 1), headings=g["headings"].reshape(-1, 1)),
        ),
    ]
    return cases


@pytest.mark.parametrize(
    "what,name,patch",
    # save_path_png takes no winner
    [
        (what, n, p)
        for what in ("frame", "gif", "png")
        for n, p in _bad_cases()
        if not (what == "png" and n == "winner")
    ],
)
def test_invalid_input_raises_naming_the_argument_and_writes_nothing(tmp_path, name, patch, what):
    kw = {**_good(), **patch}
    target = tmp_path / f"out.{what}"
    with pytest.raises(ValueError, match=name):
        if what == "frame":
            render_frame(t=0, cell_px=CELL, **kw)
        elif what == "gif":
            save_gif(target, cell_px=CELL, **kw)
        else:
            kw.pop("winner")
            save_path_png(target, cell_px=CELL, **kw)
    assert os.listdir(tmp_path) == []


def test_valid_baseline_of_the_invalid_cases_is_accepted(tmp_path):
    # guards the test above: it must fail on the patch, not on the baseline
    kw = _good()
    render_frame(t=0, cell_px=CELL, **kw)
    save_gif(tmp_path / "a.gif", cell_px=CELL, **kw)
    kw.pop("winner")
    save_path_png(tmp_path / "a.png", cell_px=CELL, **kw)


@pytest.mark.parametrize("t", [-1, 11, 2.5, None])
def test_render_frame_rejects_bad_t(t):
    kw = _good()
    assert len(kw["rows"]) == 10
    with pytest.raises(ValueError, match="t"):
        render_frame(t=t, **kw)


@pytest.mark.parametrize(
    "kw,name", [(dict(fps=0), "fps"), (dict(max_frames=0), "max_frames"), (dict(cell_px=2), "cell_px")]
)
def test_save_gif_rejects_bad_options(tmp_path, kw, name):
    rows, cols, heads, collided, winner = bumpy_run()
    with pytest.raises(ValueError, match=name):
        save_gif(tmp_path / "x.gif", WALLS, rows, cols, heads, collided, winner, **kw)
    assert os.listdir(tmp_path) == []


def test_accepts_int_walls_and_jax_like_arrays():
    rows, cols, heads, collided, winner = bumpy_run()
    img = render_frame(
        WALLS.astype(np.int32),
        rows.astype(np.int32),
        list(cols),
        tuple(heads),
        np.int64(3),
        collided.astype(np.int8),
        winner,
        cell_px=CELL,
    )
    assert px(img, 1, 2) == WALL_COLOR


# ---------------------------------------------------------------- atomic writes


@pytest.mark.parametrize("what", ["gif", "png"])
def test_failed_write_leaves_old_file_and_no_temp(tmp_path, monkeypatch, what):
    rows, cols, heads, collided, winner = bumpy_run()
    target = tmp_path / f"run.{what}"
    target.write_bytes(b"old")

    def boom(self, fp, *a, **k):
        fp.write(b"partial")  # half-written temp file, then a crash
        raise OSError("disk full")

    monkeypatch.setattr(Image.Image, "save", boom)
    with pytest.raises(OSError, match="disk full"):
        if what == "gif":
            save_gif(target, WALLS, rows, cols, heads, collided, winner, cell_px=CELL)
        else:
            save_path_png(target, WALLS, rows, cols, heads, collided, cell_px=CELL)
    assert target.read_bytes() == b"old"
    assert os.listdir(tmp_path) == [target.name]


@pytest.mark.parametrize("what", ["gif", "png"])
def test_save_replaces_existing_file_and_leaves_no_temp(tmp_path, what):
    rows, cols, heads, collided, winner = bumpy_run()
    target = tmp_path / f"run.{what}"
    target.write_bytes(b"old")
    if what == "gif":
        save_gif(str(target), WALLS, rows, cols, heads, collided, winner, cell_px=CELL)
    else:
        save_path_png(str(target), WALLS, rows, cols, heads, collided, cell_px=CELL)
    assert os.listdir(tmp_path) == [target.name]
    with Image.open(target) as im:
        assert im.format == what.upper()


# ---------------------------------------------------------------- side by side


def test_side_by_side_pastes_images_under_labels():
    a = Image.new("RGB", (40, 30), (255, 0, 0))
    b = Image.new("RGB", (50, 20), (0, 0, 255))
    out = side_by_side([a, b], ["RIDA", "DA-only"], gap=8, label_px=20)
    assert out.size == (40 + 50 + 3 * 8, 20 + 30 + 8)
    assert out.getpixel((8 + 20, 20 + 15)) == (255, 0, 0)
    assert out.getpixel((8 + 40 + 8 + 25, 20 + 10)) == (0, 0, 255)
    assert out.getpixel((8 + 40 + 8 + 25, 20 + 25)) == FREE_COLOR  # below b
    label_band = np.asarray(out.crop((0, 0, out.width, 20))).reshape(-1, 3)
    assert (label_band != np.array(FREE_COLOR)).any(axis=1).any()  # labels drawn


def test_side_by_side_of_two_runs():
    r1 = render_path(WALLS, *bumpy_run()[:4], cell_px=CELL)
    rows, cols, heads, collided, _ = simulate(WALLS, start=(3, 1, 1), seed=5, steps=30)
    r2 = render_path(WALLS, rows, cols, heads, collided, cell_px=CELL)
    out = side_by_side([r1, r2], ["RIDA", "DA-only"])
    fw, fh = frame_size(H, W, CELL)
    assert out.size == (2 * fw + 3 * 8, 20 + fh + 8)


@pytest.mark.parametrize("images,labels", [([], []), ([Image.new("RGB", (2, 2))], []), (["not an image"], ["x"])])
def test_side_by_side_rejects_bad_input(images, labels):
    with pytest.raises(ValueError):
        side_by_side(images, labels)


def test_saved_files_get_the_usual_permissions(tmp_path):
    # the temp file is created 0600; the result must look like a plain open()
    rows, cols, heads, collided, winner = bumpy_run()
    old = os.umask(0o022)
    try:
        g = save_gif(tmp_path / "a.gif", WALLS, rows, cols, heads, collided, winner, cell_px=CELL)
        p = save_path_png(tmp_path / "a.png", WALLS, rows, cols, heads, collided, cell_px=CELL)
    finally:
        os.umask(old)
    assert g.stat().st_mode & 0o777 == 0o644
    assert p.stat().st_mode & 0o777 == 0o644


def test_a_long_plot_title_wraps_inside_the_figure():
    import numpy as np

    from ridax.views import plots
    from ridax.experiments.stats import mean_ci

    title = "task 2, RIDA: light-RI activations and positive reinforcement (fig. 7-12), 1000 seeds"
    curve = np.ones((3, 5))
    fig = plots._figure({"a": mean_ci(curve)}, {}, {"a": curve}, "step", "per 10 steps", 10, title)
    fig.canvas.draw()
    box = fig.axes[0].title.get_window_extent(fig.canvas.get_renderer())
    assert box.x0 >= 0 and box.x1 <= fig.bbox.width and box.y1 <= fig.bbox.height
    assert "\n" in fig.axes[0].get_title()


def test_a_jump_to_the_next_legs_start_draws_no_line_through_the_wall():
    import numpy as np

    from ridax.views import playback

    walls = np.zeros((5, 9), bool)
    walls[0, :] = walls[-1, :] = walls[:, 0] = walls[:, -1] = True
    walls[1:4, 4] = True  # a wall between the two legs
    rows = np.array([2, 2, 2, 2, 2])  # leg 1: (2,1) -> (2,3); leg 2 starts at (2,5) -> (2,7)
    cols = np.array([1, 2, 3, 5, 7 - 1])
    img = np.asarray(playback.render_path(walls, rows, cols, np.zeros(5, int), cell_px=16).convert("RGB"))
    wall_x, wall_y = playback.cell_center(2, 4, 16)
    assert tuple(img[wall_y, wall_x]) != playback.TRAIL_COLOR  # the wall cell's centre: no trail across it
    leg_x, leg_y = playback.cell_center(2, 2, 16)
    assert tuple(img[leg_y, leg_x]) == playback.TRAIL_COLOR  # the legs themselves are drawn
