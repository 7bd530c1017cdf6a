"""Pictures of a posed assembly: SVG and PNG, headless and deterministic.

One drawing is built in screen coordinates (:func:`drawing`) and written by
two back ends, :func:`render_svg` and :func:`render_png` (Pillow, drawn at
twice the size and filtered down for smooth lines). A picture shows each
part's lines in its colour, its points, optional point indices, hinge
markers (a ring at each hinge's primary point and a stroke along its line),
the world axes (x red, y green, z blue) and a ground grid at z = 0. The
robot is fitted to the picture with a margin. Conventions:
docs/conventions.md ("Projections").
"""

from __future__ import annotations

import io
from dataclasses import dataclass, field
from typing import TypedDict, Unpack
from xml.sax.saxutils import escape, quoteattr

import numpy as np
from numpy.typing import ArrayLike
from PIL import Image, ImageDraw, ImageFont

from app.engine.errors import ModelError
from app.engine.model import Assembly
from app.engine.pose import compiled, solve
from app.engine.transforms import Array
from app.views.projection import View, project

PALETTE = ("#4a90d9", "#e07b39", "#50a860", "#c94f7c", "#8a6fd1", "#c9a227", "#3bb3b3")
AXIS_COLORS = ("#e53935", "#43a047", "#1e88e5")
GRID_COLOR = "#d9dde3"
HINGE_COLOR = "#222222"
BACKGROUND = "#ffffff"
MAX_SIZE = 4096
DEFAULT_VIEW = View()


@dataclass(frozen=True)
class Drawing:
    """A picture in screen pixels (origin top left, y down).

    segments : (K, 4) float x0 y0 x1 y1, with ``colors`` and ``widths`` per segment
    and ``layers`` naming each segment's group ("grid", "axes", a limb name, "hinges");
    dots : (D, 2) with ``dot_colors``; rings : (H, 2); labels : (x, y, text).
    """

    width: int
    height: int
    segments: Array
    colors: tuple[str, ...]
    widths: tuple[float, ...]
    layers: tuple[str, ...]
    dots: Array
    dot_colors: tuple[str, ...]
    rings: Array
    labels: tuple[tuple[float, float, str], ...] = field(default=())


def _nice_step(span: float) -> float:
    """A round grid spacing giving about ten lines over ``span`` metres."""
    raw = max(span, 1e-6) / 10
    power = 10 ** np.floor(np.log10(raw))
    return float(min((m * power for m in (1, 2, 5, 10) if m * power >= raw), default=raw))


def _grid_lines(points: Array) -> Array:
    """(G, 2, 3) ground lines at z = 0 covering the robot's footprint."""
    lo, hi = points[:, :2].min(axis=0), points[:, :2].max(axis=0)
    span = float(max(hi - lo)) or 1.0
    step = _nice_step(span * 1.5)
    lo = np.floor((lo - span * 0.25) / step) * step
    hi = np.ceil((hi + span * 0.25) / step) * step
    xs = np.arange(lo[0], hi[0] + step / 2, step)
    ys = np.arange(lo[1], hi[1] + step / 2, step)
    along_y = np.stack(
        [np.c_[xs, np.full_like(xs, lo[1]), 0 * xs], np.c_[xs, np.full_like(xs, hi[1]), 0 * xs]], 1
    )
    along_x = np.stack(
        [np.c_[np.full_like(ys, lo[0]), ys, 0 * ys], np.c_[np.full_like(ys, hi[0]), ys, 0 * ys]], 1
    )
    return np.concatenate([along_y, along_x])


def drawing(
    assembly: Assembly,
    q: ArrayLike | None = None,
    *,
    view: View = DEFAULT_VIEW,
    width: int = 800,
    height: int = 600,
    point_indices: bool = False,
    hinges: bool = True,
    grid: bool = True,
    axes: bool = True,
) -> Drawing:
    """Pose ``assembly`` at ``q`` (default its values) and lay it out on screen."""
    if not (16 <= width <= MAX_SIZE and 16 <= height <= MAX_SIZE):
        raise ModelError(
            f"picture size must be from 16x16 to {MAX_SIZE}x{MAX_SIZE}, not {width}x{height}"
        )
    pose = solve(assembly, q)
    c = compiled(assembly)
    P = pose.points
    extent = float(np.ptp(P, axis=0).max()) if len(P) else 1.0
    extent = extent or 1.0

    world_segs: list[Array] = []
    colors: list[str] = []
    widths: list[float] = []
    layers: list[str] = []

    def add(segs: Array, color: str | list[str], width_px: float, layer: str | list[str]) -> None:
        world_segs.append(segs.reshape(-1, 2, 3))
        n = len(world_segs[-1])
        colors.extend(color if isinstance(color, list) else [color] * n)
        layers.extend(layer if isinstance(layer, list) else [layer] * n)
        widths.extend([width_px] * n)

    if grid and len(P):
        add(_grid_lines(P), GRID_COLOR, 1.0, "grid")
    if axes:
        ends = np.eye(3) * 0.15 * extent
        for k in range(3):
            add(np.stack([np.zeros(3), ends[k]])[None], AXIS_COLORS[k], 2.0, "axes")
    limb_colors = [
        assembly.shapes[limb.shape].color or PALETTE[i % len(PALETTE)]
        for i, limb in enumerate(assembly.limbs)
    ]
    for i, limb in enumerate(assembly.limbs):
        lines = assembly.shapes[limb.shape].lines
        if len(lines):
            add(pose.points_of(i)[lines], limb_colors[i], 2.0, limb.name)
    ring_world = np.zeros((0, 3))
    if hinges and len(c.joint_limb):
        Tp = pose.transforms[c.parent[c.joint_limb]]
        ring_world = np.einsum("jab,jb->ja", Tp[:, :3, :3], c.hinge_point) + Tp[:, :3, 3]
        axis = np.einsum("jab,jb->ja", Tp[:, :3, :3], c.hinge_dir) * 0.05 * extent
        add(np.stack([ring_world - axis, ring_world + axis], axis=1), HINGE_COLOR, 1.5, "hinges")

    segs3 = np.concatenate(world_segs) if world_segs else np.zeros((0, 2, 3))
    seg_xy, seg_vis = project(segs3, view)
    dot_xy, dot_vis = project(P, view)
    ring_xy, ring_vis = project(ring_world, view)

    fit = np.concatenate(
        [
            dot_xy[dot_vis],
            seg_xy[
                seg_vis.all(axis=1) & np.array([layer != "grid" for layer in layers], dtype=bool)
            ].reshape(-1, 2),
        ]
    )
    if len(fit) == 0:
        fit = np.zeros((1, 2))
    lo, hi = fit.min(axis=0), fit.max(axis=0)
    span = np.maximum(hi - lo, 1e-9)
    scale = 0.86 * min(width / span[0], height / span[1])
    centre = (lo + hi) / 2

    def to_screen(xy: Array) -> Array:
        out = (xy - centre) * scale
        return np.stack([width / 2 + out[..., 0], height / 2 - out[..., 1]], axis=-1)

    keep = seg_vis.all(axis=1)
    screen = to_screen(seg_xy[keep]).reshape(-1, 4)
    kept = np.flatnonzero(keep)
    labels: tuple[tuple[float, float, str], ...] = ()
    dots = to_screen(dot_xy[dot_vis])
    if point_indices:
        local_index = np.arange(len(P)) - c.offsets[c.point_owner]
        labels = tuple(
            (float(x) + 4, float(y) - 4, str(k))
            for (x, y), k in zip(dots, local_index[dot_vis], strict=True)
        )
    return Drawing(
        width=width,
        height=height,
        segments=screen,
        colors=tuple(colors[k] for k in kept),
        widths=tuple(widths[k] for k in kept),
        layers=tuple(layers[k] for k in kept),
        dots=dots,
        dot_colors=tuple(np.array(limb_colors)[c.point_owner][dot_vis].tolist()),
        rings=to_screen(ring_xy[ring_vis]),
        labels=labels,
    )


def svg_from_drawing(d: Drawing) -> str:
    """The drawing as an SVG document (numbers to 2 decimals: deterministic)."""
    out = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{d.width}" height="{d.height}" '
        f'viewBox="0 0 {d.width} {d.height}">',
        f'<rect width="100%" height="100%" fill="{BACKGROUND}"/>',
    ]
    group = None
    for (x0, y0, x1, y1), color, w, layer in zip(
        d.segments, d.colors, d.widths, d.layers, strict=True
    ):
        if layer != group:
            if group is not None:
                out.append("</g>")
            out.append(f'<g class="layer" data-layer={quoteattr(layer)} stroke-linecap="round">')
            group = layer
        out.append(
            f'<line x1="{x0:.2f}" y1="{y0:.2f}" x2="{x1:.2f}" y2="{y1:.2f}" '
            f'stroke="{color}" stroke-width="{w:g}"/>'
        )
    if group is not None:
        out.append("</g>")
    out.append('<g class="points">')
    out += [
        f'<circle cx="{x:.2f}" cy="{y:.2f}" r="2.5" fill="{c}"/>'
        for (x, y), c in zip(d.dots, d.dot_colors, strict=True)
    ]
    out.append('</g><g class="hinges" fill="none">')
    out += [
        f'<circle cx="{x:.2f}" cy="{y:.2f}" r="5" stroke="{HINGE_COLOR}" stroke-width="1.5"/>'
        for x, y in d.rings
    ]
    out.append('</g><g class="labels" font-family="sans-serif" font-size="11" fill="#333">')
    out += [f'<text x="{x:.2f}" y="{y:.2f}">{escape(t)}</text>' for x, y, t in d.labels]
    out.append("</g></svg>")
    return "\n".join(out) + "\n"


def png_from_drawing(d: Drawing, *, supersample: int = 2) -> bytes:
    """The drawing as PNG bytes, drawn at ``supersample`` times the size then filtered down."""
    s = supersample
    image = Image.new("RGB", (d.width * s, d.height * s), BACKGROUND)
    draw = ImageDraw.Draw(image)
    for (x0, y0, x1, y1), color, w in zip(d.segments, d.colors, d.widths, strict=True):
        draw.line([(x0 * s, y0 * s), (x1 * s, y1 * s)], fill=color, width=max(1, round(w * s)))
    r = 2.5 * s
    for (x, y), color in zip(d.dots, d.dot_colors, strict=True):
        draw.ellipse([x * s - r, y * s - r, x * s + r, y * s + r], fill=color)
    r = 5 * s
    for x, y in d.rings:
        draw.ellipse([x * s - r, y * s - r, x * s + r, y * s + r], outline=HINGE_COLOR, width=2 * s)
    if d.labels:
        font = ImageFont.load_default(size=11 * s)
        for x, y, text in d.labels:
            draw.text((x * s, y * s), text, fill="#333333", font=font, anchor="ls")
    image = image.resize((d.width, d.height), Image.Resampling.LANCZOS)
    buffer = io.BytesIO()
    image.save(buffer, format="PNG", optimize=False)
    return buffer.getvalue()


class DrawingOptions(TypedDict, total=False):
    """The keyword options of :func:`drawing` (width and height in pixels)."""

    view: View
    width: int
    height: int
    point_indices: bool
    hinges: bool
    grid: bool
    axes: bool


def render_svg(
    assembly: Assembly, q: ArrayLike | None = None, **options: Unpack[DrawingOptions]
) -> str:
    """SVG text of ``assembly`` posed at ``q``; options as for :func:`drawing`."""
    return svg_from_drawing(drawing(assembly, q, **options))


def render_png(
    assembly: Assembly, q: ArrayLike | None = None, **options: Unpack[DrawingOptions]
) -> bytes:
    """PNG bytes of ``assembly`` posed at ``q``; options as for :func:`drawing`."""
    return png_from_drawing(drawing(assembly, q, **options))
