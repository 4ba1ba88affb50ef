"""The playback module (thesis 7.2.4): turn a recorded run into pictures.

Pillow only -- no ffmpeg, no matplotlib, no JAX.  Everything here takes plain
numpy arrays (JAX arrays work too: they go through ``np.asarray``).

Picture layout (all functions that draw an arena use it)::

    +------------------------------+  <- caption band, CAPTION_PX high
    | t=12 collisions=3 DA         |
    +------------------------------+
    | border (one wall cell thick) |
    |   row 0, col 0 ... col W-1   |
    |   ...                        |
    |   row H-1                    |
    | border                       |
    +------------------------------+

so a frame is ``(W + 2) * cell_px`` wide and ``CAPTION_PX + (H + 2) * cell_px``
high (:func:`frame_size`), and cell (r, c) is the square whose top-left pixel is
``((c + 1) * cell_px, CAPTION_PX + (r + 1) * cell_px)`` (:func:`cell_box`,
:func:`cell_center`).  Row 0 is at the top (line i of the ASCII map = row i),
column 0 at the left; heading 0 (drow=+1) points down the picture.

What a frame at step t shows (:func:`render_frame`):

* walls (and the border: everything outside the map is wall) dark grey, free
  cells white with light grey grid lines, the light (if any) as a yellow disc;
* the trail: the poses 0..t joined by a polyline through the cell centres;
* a red dot at the centre of every cell from which a move *so far* (steps
  0..t-1) tried to enter a wall -- the thesis's "each dot on the perimeter
  represents a collision".  Dots are drawn on top of the trail, under the
  vehicle;
* the vehicle at pose t as a triangle pointing along ``headings[t]``, filled
  blue when the learning controller DA was in control and orange when a reflex
  overrode it.  The colour is that of the step that brought the vehicle to this
  pose, ``winner[t - 1]`` (for t = 0, the first step's ``winner[0]``).  When
  that step was a collision the triangle gets a red outline;
* the caption ``t=<t> collisions=<collided[:t].sum()>`` plus ``DA`` or
  ``reflex k``.

Frame t's caption always differs from frame t-1's, which matters for GIFs:
Pillow merges consecutive identical frames, and the caption keeps one frame per
recorded step.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from ridax.io.files import atomic_write
from ridax.worlds.grid.arena import DELTAS

__all__ = [
    "DELTAS",
    "CAPTION_PX",
    "WALL_COLOR",
    "FREE_COLOR",
    "GRID_COLOR",
    "TRAIL_COLOR",
    "COLLISION_COLOR",
    "DA_COLOR",
    "REFLEX_COLOR",
    "LIGHT_COLOR",
    "START_COLOR",
    "TEXT_COLOR",
    "frame_size",
    "cell_box",
    "cell_center",
    "frame_indices",
    "render_frame",
    "render_path",
    "save_gif",
    "save_path_png",
    "side_by_side",
    "render_recording",
    "save_recording",
    "check_image_path",
]

N_HEADINGS = len(DELTAS)

CAPTION_PX = 18  # height of the caption band above the arena, in pixels

WALL_COLOR = (64, 64, 64)
FREE_COLOR = (255, 255, 255)
GRID_COLOR = (215, 215, 215)
TRAIL_COLOR = (0, 150, 136)
COLLISION_COLOR = (220, 30, 30)
DA_COLOR = (30, 90, 220)
REFLEX_COLOR = (255, 140, 0)
LIGHT_COLOR = (255, 215, 0)
START_COLOR = (40, 170, 40)
TEXT_COLOR = (0, 0, 0)
OUTLINE_COLOR = (20, 20, 20)
CAPTION_BG = (240, 240, 240)

# Every colour a drawing uses (lines and shapes are drawn without antialiasing,
# text with fontmode "1"), so GIF frames quantize to this palette exactly.
_PALETTE_COLORS = [
    FREE_COLOR,
    WALL_COLOR,
    GRID_COLOR,
    TRAIL_COLOR,
    COLLISION_COLOR,
    DA_COLOR,
    REFLEX_COLOR,
    LIGHT_COLOR,
    START_COLOR,
    TEXT_COLOR,
    OUTLINE_COLOR,
    CAPTION_BG,
]

_MIN_CELL_PX = 4


# --------------------------------------------------------------------------
# geometry
# --------------------------------------------------------------------------


def frame_size(height: int, width: int, cell_px: int = 32) -> tuple[int, int]:
    """(width_px, height_px) of a picture of an ``height x width`` map, legend included."""
    width_px = (width + 2) * cell_px
    return width_px, CAPTION_PX + (height + 2) * cell_px + _legend_height(width_px)


def cell_box(r: int, c: int, cell_px: int = 32) -> tuple[int, int, int, int]:
    """(x0, y0, x1, y1) pixel box of cell (r, c), inclusive; r, c may be -1 or H/W
    (the border)."""
    x0 = (c + 1) * cell_px
    y0 = CAPTION_PX + (r + 1) * cell_px
    return x0, y0, x0 + cell_px - 1, y0 + cell_px - 1


def cell_center(r: int, c: int, cell_px: int = 32) -> tuple[int, int]:
    """(x, y) pixel at the centre of cell (r, c)."""
    x0, y0, _, _ = cell_box(r, c, cell_px)
    return x0 + cell_px // 2, y0 + cell_px // 2


def frame_indices(n_poses: int, max_frames: int) -> np.ndarray:
    """Which of ``n_poses`` poses become GIF frames: all of them when they fit,
    otherwise ``max_frames`` evenly spaced ones, always the first and the last."""
    if n_poses <= max_frames:
        return np.arange(n_poses)
    if max_frames == 1:
        return np.array([n_poses - 1])
    last = n_poses - 1
    k = np.arange(max_frames, dtype=np.int64)
    # integer floor division: spacing last/(max_frames-1) >= 1, so distinct
    return (k * last) // (max_frames - 1)


# --------------------------------------------------------------------------
# validation
# --------------------------------------------------------------------------


def _int_array(name: str, x, ndim: int = 1) -> np.ndarray:
    try:
        a = np.asarray(x)
    except Exception as e:  # pragma: no cover - exotic inputs
        raise ValueError(f"{name}: cannot be read as an array ({e})") from None
    if a.ndim != ndim:
        raise ValueError(f"{name}: expected a {ndim}-d array, got shape {a.shape}")
    if a.dtype == bool:
        a = a.astype(np.int64)
    elif np.issubdtype(a.dtype, np.floating):
        if not np.all(np.isfinite(a)) or not np.all(a == np.round(a)):
            raise ValueError(f"{name}: expected integers, got non-integral values")
        a = a.astype(np.int64)
    elif not np.issubdtype(a.dtype, np.integer):
        raise ValueError(f"{name}: expected an integer array, got dtype {a.dtype}")
    return a.astype(np.int64)


def _check_walls(walls) -> np.ndarray:
    w = np.asarray(walls)
    if w.ndim != 2 or w.shape[0] < 1 or w.shape[1] < 1:
        raise ValueError(f"walls: expected a non-empty [H, W] array, got shape {w.shape}")
    if w.dtype != bool:
        if not (np.issubdtype(w.dtype, np.integer) or np.issubdtype(w.dtype, np.floating)):
            raise ValueError(f"walls: expected a bool array, got dtype {w.dtype}")
        if not np.all((w == 0) | (w == 1)):
            raise ValueError("walls: expected a bool (or 0/1) array")
        w = w.astype(bool)
    return w


def _check_cell_px(cell_px) -> int:
    if isinstance(cell_px, bool) or int(cell_px) != cell_px or cell_px < _MIN_CELL_PX:
        raise ValueError(f"cell_px: expected an integer >= {_MIN_CELL_PX}, got {cell_px!r}")
    return int(cell_px)


def _check_light(light, walls: np.ndarray):
    if light is None:
        return None
    try:
        lr, lc = light
    except (TypeError, ValueError):
        raise ValueError(f"light: expected (row, col), got {light!r}") from None
    try:
        ok = float(lr) == int(lr) and float(lc) == int(lc)
    except (TypeError, ValueError, OverflowError):
        ok = False
    if not ok:
        raise ValueError(f"light: expected integer (row, col), got {light!r}")
    lr, lc = int(lr), int(lc)
    h, w = walls.shape
    if not (0 <= lr < h and 0 <= lc < w):
        raise ValueError(f"light: ({lr}, {lc}) lies outside the {h}x{w} arena")
    return lr, lc


def _check_run(walls, rows, cols, headings, collided, winner, light):
    """Validate a recorded run; return cleaned numpy arrays.  Raises ValueError
    naming the offending argument."""
    walls = _check_walls(walls)
    h, w = walls.shape
    rows = _int_array("rows", rows)
    cols = _int_array("cols", cols)
    headings = _int_array("headings", headings)
    n = rows.shape[0]
    if n < 1:
        raise ValueError("rows: the trajectory needs at least the starting pose")
    if cols.shape[0] != n:
        raise ValueError(f"cols: length {cols.shape[0]} != len(rows) = {n}")
    if headings.shape[0] != n:
        raise ValueError(f"headings: length {headings.shape[0]} != len(rows) = {n}")
    t_steps = n - 1
    if collided is None:
        collided = np.zeros(t_steps, dtype=bool)
    else:
        c = np.asarray(collided)
        if c.ndim != 1 or c.shape[0] != t_steps:
            raise ValueError(f"collided: expected shape [{t_steps}] (one per step, T = len(rows) - 1), got {c.shape}")
        if c.dtype != bool:
            if not np.all((c == 0) | (c == 1)):
                raise ValueError("collided: expected a bool array")
            c = c.astype(bool)
        collided = c
    if winner is not None:
        winner = _int_array("winner", winner)
        if winner.shape[0] != t_steps:
            raise ValueError(
                f"winner: expected shape [{t_steps}] (one per step, T = len(rows) - 1), got {winner.shape}"
            )
        if np.any(winner < 0):
            raise ValueError("winner: expected 0 (DA) or k >= 1 (reflex k), got a negative value")
    bad = np.flatnonzero((rows < 0) | (rows >= h))
    if bad.size:
        raise ValueError(f"rows: row {rows[bad[0]]} at step {bad[0]} lies outside 0..{h - 1}")
    bad = np.flatnonzero((cols < 0) | (cols >= w))
    if bad.size:
        raise ValueError(f"cols: column {cols[bad[0]]} at step {bad[0]} lies outside 0..{w - 1}")
    bad = np.flatnonzero(walls[rows, cols])
    if bad.size:
        i = bad[0]
        raise ValueError(f"rows/cols: the pose at step {i}, cell ({rows[i]}, {cols[i]}), is inside a wall")
    bad = np.flatnonzero((headings < 0) | (headings >= N_HEADINGS))
    if bad.size:
        raise ValueError(f"headings: heading {headings[bad[0]]} at step {bad[0]} lies outside 0..{N_HEADINGS - 1}")
    light = _check_light(light, walls)
    return walls, rows, cols, headings, collided, winner, light


# --------------------------------------------------------------------------
# drawing
# --------------------------------------------------------------------------


def _font(size: int = 11):
    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1: bitmap font, no size argument
        return ImageFont.load_default()


#: The legend under every picture: (kind, colour, text).
LEGEND = (
    ("triangle", DA_COLOR, "DA in control"),
    ("triangle", REFLEX_COLOR, "a reflex in control"),
    ("dot", COLLISION_COLOR, "collision"),
    ("line", TRAIL_COLOR, "path"),
    ("dot", LIGHT_COLOR, "light"),
    ("ring", START_COLOR, "start"),
)
LEGEND_ROW_PX = 14
_SWATCH_PX = 10


def _legend_items(width_px: int) -> list[tuple[int, int, tuple]]:
    """(x, row, item) of each legend entry, wrapped to ``width_px``."""
    font, x, row, out = _font(), 4, 0, []
    for item in LEGEND:
        w = _SWATCH_PX + 4 + int(font.getlength(item[2])) + 10
        if x + w > width_px and x > 4:
            x, row = 4, row + 1
        out.append((x, row, item))
        x += w
    return out


def _legend_height(width_px: int) -> int:
    return (_legend_items(width_px)[-1][1] + 1) * LEGEND_ROW_PX + 4


def _draw_legend(img: Image.Image, top: int) -> None:
    d = ImageDraw.Draw(img)
    d.fontmode = "1"
    d.rectangle((0, top, img.width - 1, img.height - 1), fill=CAPTION_BG)
    for x, row, (kind, color, text) in _legend_items(img.width):
        y = top + 3 + row * LEGEND_ROW_PX
        box = (x, y + 1, x + _SWATCH_PX, y + 1 + _SWATCH_PX)
        if kind == "triangle":
            d.polygon([(x, y + 11), (x + 5, y + 1), (x + 10, y + 11)], fill=color, outline=OUTLINE_COLOR)
        elif kind == "dot":
            d.ellipse(box, fill=color)
        elif kind == "ring":
            d.ellipse(box, outline=color, width=2)
        else:
            d.line((x, y + 6, x + _SWATCH_PX, y + 6), fill=color, width=3)
        d.text((x + _SWATCH_PX + 4, y), text, fill=TEXT_COLOR, font=_font())


def _background(walls: np.ndarray, light, cell_px: int) -> Image.Image:
    """Walls, border, free cells, grid lines, light; empty caption band; the legend."""
    h, w = walls.shape
    img = Image.new("RGB", frame_size(h, w, cell_px), WALL_COLOR)
    _draw_legend(img, CAPTION_PX + (h + 2) * cell_px)
    d = ImageDraw.Draw(img)
    d.rectangle((0, 0, img.width - 1, CAPTION_PX - 1), fill=CAPTION_BG)
    for r in range(h):
        for c in range(w):
            if not walls[r, c]:
                x0, y0, x1, y1 = cell_box(r, c, cell_px)
                # outline = grid line; adjacent free cells share a light 2px seam
                d.rectangle((x0, y0, x1, y1), fill=FREE_COLOR, outline=GRID_COLOR)
    if light is not None:
        cx, cy = cell_center(light[0], light[1], cell_px)
        rad = max(2, int(round(0.36 * cell_px)))
        d.ellipse((cx - rad, cy - rad, cx + rad, cy + rad), fill=LIGHT_COLOR, outline=OUTLINE_COLOR)
    return img


def _draw_trail(d: ImageDraw.ImageDraw, rows, cols, upto: int, cell_px: int):
    """The path to pose ``upto``, broken where the vehicle jumped (a new leg's start) rather
    than moved to a neighbouring cell, so no line runs through a wall."""
    segment = []
    for i in range(upto + 1):
        if segment and max(abs(int(rows[i]) - int(rows[i - 1])), abs(int(cols[i]) - int(cols[i - 1]))) > 1:
            if len(segment) >= 2:
                d.line(segment, fill=TRAIL_COLOR, width=max(1, cell_px // 10))
            segment = []
        segment.append(cell_center(int(rows[i]), int(cols[i]), cell_px))
    if len(segment) >= 2:
        d.line(segment, fill=TRAIL_COLOR, width=max(1, cell_px // 10))


def _draw_collisions(d: ImageDraw.ImageDraw, rows, cols, collided, upto: int, cell_px: int):
    """Red dots at the cells from which steps 0..upto-1 bumped into a wall."""
    idx = np.flatnonzero(collided[:upto])
    cells = {(int(rows[i]), int(cols[i])) for i in idx}
    rad = max(2, cell_px // 6)
    for r, c in sorted(cells):
        cx, cy = cell_center(r, c, cell_px)
        d.ellipse((cx - rad, cy - rad, cx + rad, cy + rad), fill=COLLISION_COLOR)


def _draw_vehicle(d: ImageDraw.ImageDraw, r: int, c: int, heading: int, cell_px: int, fill, outline=OUTLINE_COLOR):
    cx, cy = cell_center(r, c, cell_px)
    drow, dcol = DELTAS[heading]
    ux, uy = float(dcol), float(drow)  # x right = +col, y down = +row
    norm = (ux * ux + uy * uy) ** 0.5
    ux, uy = ux / norm, uy / norm
    px, py = -uy, ux
    s = cell_px
    tip = (cx + 0.42 * s * ux, cy + 0.42 * s * uy)
    bx, by = cx - 0.30 * s * ux, cy - 0.30 * s * uy
    left = (bx + 0.30 * s * px, by + 0.30 * s * py)
    right = (bx - 0.30 * s * px, by - 0.30 * s * py)
    width = 1 if outline == OUTLINE_COLOR else max(2, cell_px // 12)
    d.polygon([tip, left, right], fill=fill, outline=outline, width=width)


def _draw_caption(d: ImageDraw.ImageDraw, text: str):
    d.fontmode = "1"  # no antialiasing: keeps frames inside the GIF palette
    d.text((4, 3), text, fill=TEXT_COLOR, font=_font())


def _controller(winner, t: int, n_steps: int):
    """Who controlled the step that led to pose t (the first step for t = 0);
    None when unknown."""
    if winner is None or n_steps == 0:
        return None
    return int(winner[max(t - 1, 0)])


def _frame_on(
    bg: Image.Image, rows, cols, headings, collided, winner, t: int, cell_px: int, trail: bool
) -> Image.Image:
    img = bg.copy()
    d = ImageDraw.Draw(img)
    n_steps = rows.shape[0] - 1
    if trail:
        _draw_trail(d, rows, cols, t, cell_px)
    _draw_collisions(d, rows, cols, collided, t, cell_px)
    who = _controller(winner, t, n_steps)
    fill = REFLEX_COLOR if (who is not None and who >= 1) else DA_COLOR
    bumped = t >= 1 and bool(collided[t - 1])
    _draw_vehicle(
        d,
        int(rows[t]),
        int(cols[t]),
        int(headings[t]),
        cell_px,
        fill,
        outline=COLLISION_COLOR if bumped else OUTLINE_COLOR,
    )
    text = f"t={t}  collisions={int(np.count_nonzero(collided[:t]))}"
    if who is not None:
        text += "  DA" if who == 0 else f"  reflex {who}"
    _draw_caption(d, text)
    return img


def render_frame(
    walls, rows, cols, headings, t, collided=None, winner=None, light=None, cell_px: int = 32, trail: bool = True
) -> Image.Image:
    """The arena at step t (0 <= t <= T) as an RGB image of :func:`frame_size`.

    ``rows, cols, headings``: int [T+1] poses; ``collided``: bool [T] (step s's
    move tried to enter a wall); ``winner``: int [T] (0 = DA, k >= 1 = reflex k);
    ``light``: optional (row, col).  See the module docstring for what is drawn.
    Raises ValueError (naming the argument) on inconsistent input.
    """
    cell_px = _check_cell_px(cell_px)
    walls, rows, cols, headings, collided, winner, light = _check_run(
        walls, rows, cols, headings, collided, winner, light
    )
    n_steps = rows.shape[0] - 1
    try:
        ok = not isinstance(t, bool) and int(t) == t
    except (TypeError, ValueError):
        ok = False
    if not ok or not 0 <= int(t) <= n_steps:
        raise ValueError(f"t: expected an integer in 0..{n_steps} (T = len(rows) - 1), got {t!r}")
    bg = _background(walls, light, cell_px)
    return _frame_on(bg, rows, cols, headings, collided, winner, int(t), cell_px, bool(trail))


def render_path(walls, rows, cols, headings, collided=None, light=None, cell_px: int = 32) -> Image.Image:
    """The whole path as one still picture (thesis figs. 7-5 / 7-8): trail,
    every collision dot, a green ring on the start cell, the vehicle at its final
    pose, caption ``T=<steps> collisions=<total>``."""
    cell_px = _check_cell_px(cell_px)
    walls, rows, cols, headings, collided, _, light = _check_run(walls, rows, cols, headings, collided, None, light)
    n_steps = rows.shape[0] - 1
    img = _background(walls, light, cell_px)
    d = ImageDraw.Draw(img)
    _draw_trail(d, rows, cols, n_steps, cell_px)
    _draw_collisions(d, rows, cols, collided, n_steps, cell_px)
    sx, sy = cell_center(int(rows[0]), int(cols[0]), cell_px)
    rad = max(3, int(round(0.4 * cell_px)))
    d.ellipse((sx - rad, sy - rad, sx + rad, sy + rad), outline=START_COLOR, width=max(1, cell_px // 12))
    _draw_vehicle(d, int(rows[-1]), int(cols[-1]), int(headings[-1]), cell_px, DA_COLOR)
    _draw_caption(d, f"T={n_steps}  collisions={int(np.count_nonzero(collided))}")
    return img


# --------------------------------------------------------------------------
# files
# --------------------------------------------------------------------------


def _atomic_save(path, write) -> Path:
    """Write ``path`` atomically via ``write(fileobj)`` (``ridax._io.atomic_write``)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return atomic_write(path, write)


def _palette_image() -> Image.Image:
    pal = Image.new("P", (1, 1))
    flat = [v for col in _PALETTE_COLORS for v in col]
    flat += list(_PALETTE_COLORS[0]) * (256 - len(_PALETTE_COLORS))
    pal.putpalette(flat)
    return pal


def save_gif(
    path,
    walls,
    rows,
    cols,
    headings,
    collided=None,
    winner=None,
    light=None,
    cell_px: int = 32,
    fps: float = 8,
    max_frames: int = 400,
) -> Path:
    """Animated GIF of the run, one frame per pose (``render_frame`` t = 0..T),
    evenly subsampled to ``max_frames`` (first and last kept) when T+1 is more;
    ``fps`` frames per second, looping.  Written atomically; returns the path.
    Nothing is written when the input is invalid (ValueError)."""
    cell_px = _check_cell_px(cell_px)
    walls, rows, cols, headings, collided, winner, light = _check_run(
        walls, rows, cols, headings, collided, winner, light
    )
    try:
        fps_ok = not isinstance(fps, bool) and float(fps) > 0 and np.isfinite(float(fps))
    except (TypeError, ValueError):
        fps_ok = False
    if not fps_ok:
        raise ValueError(f"fps: expected a positive number, got {fps!r}")
    if isinstance(max_frames, bool) or int(max_frames) != max_frames or max_frames < 1:
        raise ValueError(f"max_frames: expected an integer >= 1, got {max_frames!r}")
    idx = frame_indices(rows.shape[0], int(max_frames))
    bg = _background(walls, light, cell_px)
    frames = (_frame_on(bg, rows, cols, headings, collided, winner, int(t), cell_px, True) for t in idx)
    return _save_frames(path, frames, fps)


def _save_frames(path, frames, fps: float) -> Path:
    """RGB ``frames`` as a looping GIF at ``fps``, quantized to the drawing palette, atomically."""
    pal = _palette_image()
    frames = [frame.quantize(palette=pal, dither=Image.Dither.NONE) for frame in frames]
    # GIF stores frame delays in 1/100 s; round to that (at least 2/100 s,
    # below which many viewers slow the animation down)
    duration = 10 * max(2, int(round(100.0 / float(fps))))

    def write(tmp):
        frames[0].save(tmp, format="GIF", save_all=True, append_images=frames[1:], duration=duration, loop=0)

    return _atomic_save(path, write)


def save_path_png(path, walls, rows, cols, headings, collided=None, light=None, cell_px: int = 32) -> Path:
    """:func:`render_path` written atomically as a PNG; returns the path.
    Nothing is written when the input is invalid (ValueError)."""
    img = render_path(walls, rows, cols, headings, collided=collided, light=light, cell_px=cell_px)
    return _atomic_save(path, lambda tmp: img.save(tmp, format="PNG"))


def side_by_side(images: Sequence[Image.Image], labels: Sequence[str], gap: int = 8, label_px: int = 20) -> Image.Image:
    """Paste pictures left to right on white, each under its label (e.g. RIDA vs
    DA-only, thesis fig. 7-8).  The result is ``sum(widths) + gap * (n + 1)``
    wide and ``label_px + max(heights) + gap`` high; images are top-aligned."""
    images = list(images)
    labels = list(labels)
    if not images:
        raise ValueError("images: expected at least one image")
    if len(labels) != len(images):
        raise ValueError(f"labels: {len(labels)} labels for {len(images)} images")
    for i, im in enumerate(images):
        if not isinstance(im, Image.Image):
            raise ValueError(f"images: item {i} is not a PIL image ({type(im).__name__})")
    width = sum(im.width for im in images) + gap * (len(images) + 1)
    height = label_px + max(im.height for im in images) + gap
    out = Image.new("RGB", (width, height), FREE_COLOR)
    d = ImageDraw.Draw(out)
    d.fontmode = "1"
    font = _font(13)
    x = gap
    for im, label in zip(images, labels):
        out.paste(im.convert("RGB"), (x, label_px))
        d.text((x + 2, 3), str(label), fill=TEXT_COLOR, font=font)
        x += im.width + gap
    return out


# --------------------------------------------------------------------------
# telemetry playback (thesis 7.2.4, fig. 7-3): a recorded run with its read-outs
# --------------------------------------------------------------------------

PANEL_PX = 210  # width of the read-out panel beside an animated frame
IMAGE_FORMATS = (".png", ".gif")
_LEVEL_LETTERS = "nmf"  # near, middle, far (7.2.3)
_RING_NAMES = ("L90", "L45", "F", "R45", "R90")


def _levels(one_hot) -> list[str]:
    """A ring's one-hot levels [15] as five letters (n near, m middle, f far), S0 to S4."""
    levels = np.asarray(one_hot).reshape(len(_RING_NAMES), len(_LEVEL_LETTERS)).argmax(1)
    return [_LEVEL_LETTERS[v] for v in levels]


def _panel(recording, steps: dict, t: int, height: int) -> Image.Image:
    """The read-outs of step t (what the vehicle sensed at pose t and what it then did)."""
    from ridax.io.telemetry import ACTION_NAMES

    img = Image.new("RGB", (PANEL_PX, height), CAPTION_BG)
    d = ImageDraw.Draw(img)
    d.fontmode = "1"
    font, y = _font(), 4
    n_steps = steps["winner"].shape[0]

    def line(text, color=TEXT_COLOR):
        nonlocal y
        d.text((6, y), text, fill=color, font=font)
        y += 14

    def row(label, cells):  # a label and the five ring sensors' columns
        nonlocal y
        d.text((6, y), label, fill=TEXT_COLOR, font=font)
        for i, cell in enumerate(cells):
            d.text((62 + 29 * i, y), cell, fill=TEXT_COLOR, font=font)
        y += 14

    if t >= n_steps:
        line(f"step {t}: the end of the run")
        return img
    line(f"step {t} of {n_steps}")
    row("ring", _RING_NAMES)
    row("sonar", _levels(steps["sense_sonar"][t]))
    if "sense_light" in steps:
        row("light", _levels(steps["sense_light"][t]))
        row("photo", [f"{v:.2f}" for v in steps["sense_light_intensity"][t]])
    whiskers = steps["whiskers"][t]
    line(f"whiskers: left {'touches' if whiskers[0] else 'free'}, right {'touches' if whiskers[1] else 'free'}")
    winner = int(steps["winner"][t])
    line(f"DA proposes {ACTION_NAMES[int(steps['da_action'][t])]}", DA_COLOR if winner == 0 else TEXT_COLOR)
    for k, name in enumerate(recording.components[1:], start=1):
        active = bool(steps["ri_active"][t, k - 1])
        proposal = ACTION_NAMES[int(steps["ri_action"][t, k - 1])] if active else "-"
        line(
            f"RI {k} {name}: {'active, ' + proposal if active else 'quiet'}",
            REFLEX_COLOR if winner == k else TEXT_COLOR,
        )
    who = recording.components[winner] if winner >= 0 else "stopped"
    line(f"in control: {who}", REFLEX_COLOR if winner > 0 else DA_COLOR)
    line(f"action {ACTION_NAMES[int(steps['action'][t])]}   R = {float(steps['reinforcement'][t]):+.2f}")
    if steps["collided"][t]:
        line("collision", COLLISION_COLOR)
    return img


def _recording_frame(recording, steps: dict, t: int, cell_px: int) -> Image.Image:
    poses = steps["poses"]
    t = min(t, poses.shape[0] - 1)
    frame = render_frame(
        recording.walls,
        poses[:, 0],
        poses[:, 1],
        poses[:, 2],
        t,
        steps["collided"],
        steps["winner"],
        recording.light,
        cell_px,
    )
    out = Image.new("RGB", (frame.width + PANEL_PX, frame.height), CAPTION_BG)
    out.paste(frame, (0, 0))
    out.paste(_panel(recording, steps, t, frame.height), (frame.width, 0))
    return out


def _recording_path(recording, steps: dict, cell_px: int) -> Image.Image:
    poses = steps["poses"]
    return render_path(
        recording.walls, poses[:, 0], poses[:, 1], poses[:, 2], steps["collided"], recording.light, cell_px
    )


def check_image_path(path) -> Path:
    """``path`` as a Path if it names a PNG or a GIF; ValueError naming the format otherwise."""
    path = Path(path)
    if path.suffix.lower() not in IMAGE_FORMATS:
        raise ValueError(f"{path}: unknown image format {path.suffix or '(none)'!r}; use .png or .gif")
    return path


def render_recording(recordings, seed: int, t: int | None = None, cell_px: int = 32) -> Image.Image:
    """One recorded seed as a picture (figs. 7-5, 7-8): ``t=None`` the whole path with its
    collisions; else the frame at pose t with the read-out panel of step t (the readings, the
    DA's proposal, each RI's activation and proposal, who is in control, the action, R).
    ``recordings``: a :class:`ridax.telemetry.Recording` or several, drawn side by side under
    their labels (RIDA and no-RI, as fig. 7-8)."""
    recordings = list(recordings) if isinstance(recordings, (list, tuple)) else [recordings]
    steps = [r.steps(seed) for r in recordings]
    cell_px = _check_cell_px(cell_px)
    if t is None:
        images = [_recording_path(r, s, cell_px) for r, s in zip(recordings, steps)]
    else:
        images = [_recording_frame(r, s, t, cell_px) for r, s in zip(recordings, steps)]
    if len(images) == 1:
        return images[0]
    return side_by_side(images, [f"{r.label}, seed {seed}" for r in recordings])


def save_recording(path, recordings, seed: int, cell_px: int = 32, fps: float = 8, max_frames: int = 400) -> Path:
    """Write one recorded seed of one or more recordings (side by side) to ``path``: a
    ``.png`` still of the whole path, or a ``.gif`` animation with the read-out panel, one
    frame per pose (evenly subsampled to ``max_frames``). Written atomically; ValueError (an
    unknown format, a seed not recorded) before anything is written."""
    path = check_image_path(path)
    recordings = list(recordings) if isinstance(recordings, (list, tuple)) else [recordings]
    n_poses = max(r.steps(seed)["poses"].shape[0] for r in recordings)  # unrecorded seeds fail here
    if path.suffix.lower() == ".png":
        img = render_recording(recordings, seed, None, cell_px)
        return _atomic_save(path, lambda tmp: img.save(tmp, format="PNG"))
    frames = (render_recording(recordings, seed, int(t), cell_px) for t in frame_indices(n_poses, int(max_frames)))
    return _save_frames(path, frames, fps)
