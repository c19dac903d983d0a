"""Animation of a run's deformed mesh (`FieldHistory`): a GIF, and an MP4 where ffmpeg exists.

One frame per stored instant. Each frame draws the rigid pose as a grey ghost and the deformed
mesh on top with the elastic displacement magnified (the factor is written on the frame, and
chosen by `auto_magnification` unless given), beams blue, cylinders orange, rigid edges black,
with the time stamp. A spatial mesh is drawn in the plane of its two widest axes.
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexdyn.io import atomic_write_bytes
from flexdyn.results import FieldHistory

FloatArray = NDArray[np.float64]

__all__ = ["animate", "auto_magnification", "round_factor", "write_gif", "stamp_text", "blit_frames", "KIND_STYLE"]

#: colour and line width of each cell kind
KIND_STYLE = {"beam": ("tab:blue", 2.2), "cylinder": ("tab:orange", 3.5), "rigid": ("0.15", 2.2)}


def round_factor(x: float) -> float:
    """The largest 1-2-5 number not above ``x`` (at least 1)."""
    if not math.isfinite(x) or x <= 1.0:
        return 1.0
    e = 10.0 ** math.floor(math.log10(x))
    return max(f * e for f in (1.0, 2.0, 5.0, 10.0) if f * e <= x)


def auto_magnification(fields: FieldHistory, *, fraction: float = 0.05) -> float:
    """A round factor (1-2-5) that makes the largest elastic displacement about ``fraction`` of
    the mesh's size (1 when the deformation is already that large)."""
    pos = fields.nodes[None] + fields.rigid
    size = float(np.linalg.norm(pos.reshape(-1, fields.dim).max(axis=0) - pos.reshape(-1, fields.dim).min(axis=0)))
    largest = float(np.max(np.linalg.norm(fields.elastic, axis=2))) if fields.elastic.size else 0.0
    return round_factor(fraction * size / largest) if largest > 0 else 1.0


def _plane(fields: FieldHistory) -> tuple[int, int]:
    if fields.dim == 2:
        return 0, 1
    pos = (fields.nodes[None] + fields.rigid).reshape(-1, 3)
    order = np.argsort(-np.ptp(pos, axis=0))
    a, b = sorted(int(k) for k in order[:2])
    return a, b


def render_frames(fields: FieldHistory, *, magnification: float, title: str = "", dpi: int = 80) -> list[NDArray[np.uint8]]:
    """The RGB frames (one per stored instant) as arrays (h, w, 3)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    ia, ib = _plane(fields)
    rigid_all = (fields.nodes[None] + fields.rigid)[:, :, [ia, ib]]
    deformed_all = rigid_all + magnification * fields.elastic[:, :, [ia, ib]]
    both = np.concatenate([rigid_all, deformed_all], axis=1).reshape(-1, 2)
    lo, hi = both.min(axis=0), both.max(axis=0)
    pad = 0.06 * float(max(hi - lo)) + 1e-9
    fig, ax = plt.subplots(figsize=(6.4, 4.8), dpi=dpi, layout="constrained")
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal")
    axis = "xyz"
    ax.set_xlabel(f"{axis[ia]} (m)")
    ax.set_ylabel(f"{axis[ib]} (m)")
    ax.grid(True, alpha=0.3)
    ax.set_title(title or "deformed mechanism")
    colours = [KIND_STYLE[k][0] for k in fields.cell_kind]
    widths = [KIND_STYLE[k][1] for k in fields.cell_kind]
    ghost = LineCollection(rigid_all[0][fields.cells], colors="0.75", linewidths=widths, zorder=1)
    live = LineCollection(deformed_all[0][fields.cells], colors=colours, linewidths=widths, zorder=2)
    ax.add_collection(ghost)
    ax.add_collection(live)
    dots, = ax.plot(deformed_all[0][:, 0], deformed_all[0][:, 1], "o", ms=2.5, color="k", zorder=3)
    ax.plot([], [], color="0.75", lw=2, label="rigid pose")
    for kind in sorted(set(fields.cell_kind)):
        ax.plot([], [], color=KIND_STYLE[kind][0], lw=2, label=f"{kind} (deformed)")
    fig.legend(loc="outside lower center", ncols=4, fontsize=8, frameon=False)
    ax.text(0.02, 0.97, f"elastic displacement x {magnification:g}", transform=ax.transAxes, va="top", fontsize=9,
            bbox={"facecolor": "white", "alpha": 0.85, "edgecolor": "0.6"})
    def update(i: int) -> None:
        ghost.set_segments(rigid_all[i][fields.cells])
        live.set_segments(deformed_all[i][fields.cells])
        dots.set_data(deformed_all[i][:, 0], deformed_all[i][:, 1])

    frames = blit_frames(fig, ax, (ghost, live, dots), update, [f"t = {float(t):.3f} s" for t in fields.time], dpi=dpi)
    plt.close(fig)
    return frames


def blit_frames(fig: Any, ax: Any, moving: Sequence[Any], update: Callable[[int], None], stamps: Sequence[str], *,
                dpi: int) -> list[NDArray[np.uint8]]:
    """RGB frames (h, w, 3) of a figure whose ``moving`` artists (on ``ax``) change from frame to
    frame: the still parts are drawn once (layout included), then each frame restores them,
    calls ``update(i)``, draws only the moving artists and stamps ``stamps[i]`` at the top right
    (`stamp_text`). A 3D axes works too: its projection is fixed by the first full draw."""
    from PIL import Image

    for artist in moving:
        artist.set_animated(True)
    fig.canvas.draw()
    fig.set_layout_engine("none")
    background = fig.canvas.copy_from_bbox(fig.bbox)
    frames = []
    w, h = fig.canvas.get_width_height()
    for i, text in enumerate(stamps):
        update(i)
        fig.canvas.restore_region(background)
        for artist in moving:
            ax.draw_artist(artist)
        image = Image.frombuffer("RGBA", (w, h), fig.canvas.buffer_rgba(), "raw", "RGBA", 0, 1).convert("RGB")
        stamp_text(image, text, dpi=dpi)
        frames.append(np.asarray(image))
    return frames


def animate(
    fields: FieldHistory,
    path: str | Path,
    *,
    magnification: float | None = None,
    title: str = "",
    duration_s: float = 6.0,
    mp4: bool = True,
) -> dict[str, Any]:
    """Write the animation as a GIF at ``path`` (and ``path`` with ``.mp4`` when ffmpeg is on
    the PATH and ``mp4``); frames shown for ``duration_s`` in all (at least 40 ms each).

    Returns ``{"gif": Path, "mp4": Path | None, "frames": n, "magnification": factor}``."""
    if len(fields.time) < 2:
        raise ValueError(f"animate: {len(fields.time)} stored instants; need at least 2")
    factor = auto_magnification(fields) if magnification is None else float(magnification)
    if not (math.isfinite(factor) and factor > 0):
        raise ValueError(f"animate: magnification = {magnification!r} must be a positive number")
    frames = render_frames(fields, magnification=factor, title=title)
    ms = max(40, int(round(1000 * duration_s / len(frames))))
    gif = write_gif(frames, Path(path), frame_ms=ms)
    mp4_path = None
    if mp4 and shutil.which("ffmpeg"):
        mp4_path = _write_mp4(frames, Path(path).with_suffix(".mp4"), fps=1000.0 / ms)
    return {"gif": gif, "mp4": mp4_path, "frames": len(frames), "magnification": factor}


def write_gif(frames: list[NDArray[np.uint8]], path: Path, *, frame_ms: int) -> Path:
    """Write RGB frames (h, w, 3) as a looping GIF (atomically), ``frame_ms`` ms each."""
    import io

    from PIL import Image

    # one palette for the whole film (from the first and last frames), each frame mapped onto it
    # without dithering: the drawing has few colours, and per-frame palettes cost 25 ms a frame
    palette = Image.fromarray(np.concatenate([frames[0], frames[-1]], axis=0)).quantize(colors=255, dither=Image.Dither.NONE)
    images = [Image.fromarray(f).quantize(palette=palette, dither=Image.Dither.NONE) for f in frames]
    buf = io.BytesIO()
    # optimize=False: keep every frame (Pillow would merge frames that look alike)
    images[0].save(buf, format="GIF", save_all=True, append_images=images[1:], duration=frame_ms, loop=0, optimize=False,
                   disposal=1)
    return atomic_write_bytes(path, buf.getvalue())


def stamp_text(image: Any, text: str, *, dpi: int) -> None:
    """Draw ``text`` at the top right of a PIL image (matplotlib's text costs ~30 ms a frame)."""
    from PIL import ImageDraw, ImageFont

    font = ImageFont.load_default(size=max(10, int(0.16 * dpi)))
    ImageDraw.Draw(image).text((int(0.97 * image.width), int(0.015 * image.height)), text, fill=(0, 0, 0), font=font,
                               anchor="ra")


def _write_mp4(frames: list[NDArray[np.uint8]], path: Path, *, fps: float) -> Path:
    """Pipe the frames to ffmpeg (H.264, even frame size), into a temporary file then renamed."""
    import subprocess

    h, w = frames[0].shape[0] // 2 * 2, frames[0].shape[1] // 2 * 2
    tmp = path.with_name(f".{path.name}.part.mp4")
    cmd = ["ffmpeg", "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{w}x{h}", "-r", f"{fps:.4g}",
           "-i", "-", "-pix_fmt", "yuv420p", "-vcodec", "libx264", str(tmp)]
    data = b"".join(np.ascontiguousarray(f[:h, :w]).tobytes() for f in frames)
    subprocess.run(cmd, input=data, check=True)
    tmp.replace(path)
    return path
