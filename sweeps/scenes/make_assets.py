"""Write the input images and sketches of the shipped scenes (paper Sec. 10, Figs. 14-17).

Run from the repository root::

    python sweeps/scenes/make_assets.py

Every asset in ``sweeps/scenes/assets/`` is rewritten from one seeded generator, so the
files come out the same bytes on every run. Coordinates are window pixels, origin top-left,
y down; the window is 1000 x 700 px and the initialization region is its top 350 rows.
Fig. 18 (regular patterns) needs no inputs.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

Sketch = dict[str, list[list[list[float]]]]


# ---------------------------------------------------------------------------------------
# helpers


def _to_image(rgb: np.ndarray) -> Image.Image:
    """An RGB picture from a float array of shape (H, W, 3) in 0..255."""
    return Image.fromarray(np.clip(np.rint(rgb), 0, 255).astype(np.uint8), "RGB")


def _save(img: Image.Image, path: Path) -> None:
    """Save a PNG small and without metadata, so reruns give the same bytes."""
    img.save(path, format="PNG", optimize=True)
    print(f"wrote {path} ({path.stat().st_size // 1024} KiB, {img.size[0]}x{img.size[1]})")


def _gradient(
    height: int, width: int, stops: list[tuple[float, tuple[int, int, int]]]
) -> np.ndarray:
    """A vertical colour gradient, shape (height, width, 3), through ``(y, rgb)`` stops."""
    ys = np.arange(height) + 0.5
    at = [s[0] for s in stops]
    cols = np.stack([np.interp(ys, at, [s[1][c] for s in stops]) for c in range(3)], axis=-1)
    return np.broadcast_to(cols[:, None, :], (height, width, 3)).copy()


def _blend(
    base: np.ndarray, colour: np.ndarray | tuple[float, ...], alpha: np.ndarray
) -> np.ndarray:
    """``base`` over-painted with ``colour`` at opacity ``alpha`` (shape (H, W))."""
    return base * (1.0 - alpha[..., None]) + np.asarray(colour, dtype=float) * alpha[..., None]


def _profile(n: int, *, rng: np.random.Generator, roughness: float = 0.55) -> np.ndarray:
    """A mountain-like 1-D profile of length ``n`` in [0, 1] by midpoint displacement."""
    size = 1 << int(np.ceil(np.log2(n - 1)))
    h = np.zeros(size + 1)
    h[[0, -1]] = rng.uniform(0.0, 0.5, 2)
    step, amp = size, 1.0
    while step > 1:
        half = step // 2
        mids = np.arange(half, size, step)
        h[mids] = 0.5 * (h[mids - half] + h[mids + half]) + amp * rng.uniform(-0.5, 0.5, mids.size)
        step, amp = half, amp * roughness
    h = h[:n]
    return (h - h.min()) / (h.max() - h.min())


def _halftone_histogram(img: Image.Image) -> np.ndarray:
    """Fractions of pixels at grey levels 0, 85, 170, 255 after Floyd-Steinberg to 4 levels."""
    levels = [0, 85, 170, 255]
    palette = Image.new("P", (1, 1))
    palette.putpalette([v for g in levels for v in (g, g, g)] * 64)
    grey = img.convert("L").convert("RGB")
    dithered = np.asarray(
        grey.quantize(palette=palette, dither=Image.Dither.FLOYDSTEINBERG).convert("L")
    )
    return np.array([np.mean(dithered == g) for g in levels])


def _report_levels(name: str, img: Image.Image, minimum: float) -> None:
    """Print the 4-level halftone histogram of ``img`` and check every level is common."""
    hist = _halftone_histogram(img)
    print(f"{name}: 4-level Floyd-Steinberg histogram " + " ".join(f"{h:.1%}" for h in hist))
    assert hist.min() > minimum, f"{name}: a grey level is below {minimum:.0%}"


# ---------------------------------------------------------------------------------------
# sketches (Sec. 5.2): ridge lines and arc-like curves crossing them


def _segments_cross(p1: np.ndarray, p2: np.ndarray, q1: np.ndarray, q2: np.ndarray) -> bool:
    """Whether segments p1-p2 and q1-q2 intersect (orientation test, touching counts)."""

    def orient(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> float:
        return float((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))

    d1, d2 = orient(q1, q2, p1), orient(q1, q2, p2)
    d3, d4 = orient(p1, p2, q1), orient(p1, p2, q2)
    return d1 * d2 <= 0 and d3 * d4 <= 0


def _crossings(a: np.ndarray, b: np.ndarray) -> int:
    """Number of segment pairs of polylines ``a`` and ``b`` (shape (n, 2)) that intersect."""
    return sum(
        _segments_cross(a[i], a[i + 1], b[j], b[j + 1])
        for i in range(len(a) - 1)
        for j in range(len(b) - 1)
    )


def _ridge(
    bottom: tuple[float, float], top: tuple[float, float], *, rng: np.random.Generator, n: int = 10
) -> np.ndarray:
    """A ridge line from ``bottom`` to ``top``, shape (n, 2), with a gentle sideways bend."""
    t = np.linspace(0.0, 1.0, n)
    bend = rng.uniform(-18.0, 18.0) * np.sin(np.pi * t) + rng.uniform(-5.0, 5.0) * np.sin(
        2 * np.pi * t
    )
    x = bottom[0] + (top[0] - bottom[0]) * t + bend
    y = bottom[1] + (top[1] - bottom[1]) * t
    return np.column_stack([x, y])


def _ridge_x(ridge: np.ndarray, y: float) -> float:
    """The x of a ridge (y decreasing along it) at height ``y``; NaN outside its span."""
    if not ridge[-1, 1] <= y <= ridge[0, 1]:
        return float("nan")
    return float(np.interp(y, ridge[::-1, 1], ridge[::-1, 0]))


def _arc(
    apex: tuple[float, float],
    width: float,
    *,
    rng: np.random.Generator,
    bottom: float = 345.0,
    n: int = 15,
) -> np.ndarray:
    """A mountain-profile cap (inverted U), shape (n, 2), peaking at ``apex``."""
    t = np.linspace(-1.0, 1.0, n)
    drop = (
        width
        * rng.uniform(0.22, 0.32)
        * np.where(t < 0, rng.uniform(0.8, 1.2), rng.uniform(0.8, 1.2))
    )
    drop = np.minimum(drop, bottom - apex[1])
    y = apex[1] + drop * np.abs(t) ** rng.uniform(1.5, 2.0)
    return np.column_stack([apex[0] + 0.5 * width * t, y])


def _sketch(
    ends: list[tuple[tuple[float, float], tuple[float, float]]],
    apex_ys: list[list[float]],
    *,
    rng: np.random.Generator,
    width: int = 1000,
    init_height: int = 350,
    alpha: float = 0.3,
) -> Sketch:
    """Ridges through ``ends`` and arcs peaking on them at ``apex_ys``, checked to cross.

    An arc's width follows the paper's ellipse size ``2 a = A_m - 2 alpha P(y)`` (Sec. 5.2,
    ``A_m`` = width / ridge count, ``P(y)`` measured up from the region's bottom), so arcs
    shrink bottom-up, limited to 60..250 px and to the room left by neighbouring ridges.
    """
    ridges = [np.round(_ridge(b, t, rng=rng), 1) for b, t in ends]  # checked as written
    a_max = width / len(ridges)
    arcs: list[np.ndarray] = []
    for k, (ridge, ys) in enumerate(zip(ridges, apex_ys, strict=True)):
        for y0 in ys:
            y = y0 + rng.uniform(-8.0, 8.0)
            x = _ridge_x(ridge, y)
            others = [abs(_ridge_x(r, y) - x) for j, r in enumerate(ridges) if j != k]
            room = min([g for g in others if np.isfinite(g)], default=np.inf)
            w = (a_max - 2 * alpha * (init_height - y)) * rng.uniform(0.85, 1.0)
            w = float(np.clip(min(w, 1.5 * room), 60.0, 250.0))
            cx = np.clip(x + rng.uniform(-0.1, 0.1) * w, 0.5 * w + 5, width - 0.5 * w - 5)
            arcs.append(np.round(_arc((cx, y), w, rng=rng), 1))
            assert _crossings(arcs[-1], ridge) == 1, f"arc at y={y:.0f} misses its ridge {k}"
            for j, r in enumerate(ridges):
                assert j == k or _crossings(arcs[-1], r) == 0, f"arc on ridge {k} crosses ridge {j}"
    for line in [*ridges, *arcs]:
        assert (line[:, 0] >= 0).all() and (line[:, 0] <= width).all()
        assert (line[:, 1] >= 0).all() and (line[:, 1] < init_height).all()
    return {
        "ridges": [r.tolist() for r in ridges],
        "arcs": [a.tolist() for a in arcs],
    }


def _write_sketch(sketch: Sketch, stem: Path, *, size: tuple[int, int] = (1000, 350)) -> None:
    """Write ``stem``.json (one polyline a line) and ``stem``.png (ridges blue, arcs green)."""
    lines = []
    for key in ("ridges", "arcs"):
        rows = ",\n".join("    " + json.dumps(p, separators=(", ", ": ")) for p in sketch[key])
        lines.append(f'  "{key}": [\n{rows}\n  ]')
    text = "{\n" + ",\n".join(lines) + "\n}\n"
    json_path = stem.with_suffix(".json")
    json_path.write_text(text)
    assert json.loads(text) == sketch
    print(f"wrote {json_path} ({len(sketch['ridges'])} ridges, {len(sketch['arcs'])} arcs)")
    img = Image.new("RGB", size, (255, 255, 255))
    draw = ImageDraw.Draw(img)
    for key, colour in (("ridges", (30, 80, 220)), ("arcs", (20, 160, 60))):
        for p in sketch[key]:
            draw.line([tuple(q) for q in p], fill=colour, width=3, joint="curve")
    _save(img, stem.with_suffix(".png"))


def fig14_sketch(*, rng: np.random.Generator) -> Sketch:
    """Fig. 14a: four ridges slanting up-right like ranges receding, 14 arcs along them."""
    bottoms = np.array([85.0, 325.0, 565.0, 800.0]) + rng.uniform(-12, 12, 4)
    shifts = rng.uniform(105, 140, 4)
    tops = [62.0, 90.0, 70.0, 100.0]
    ends = [((b, 342.0), (b + s, t)) for b, s, t in zip(bottoms, shifts, tops, strict=True)]
    # Arc apexes: the ellipse under an arc hangs 2b below it (Sec. 5.2), so even the
    # lowest arcs sit about 100 px above the region's bottom, where their ellipses
    # still hold a wide cap of grains.
    apex_ys = [[242, 176, 116, 72], [244, 168, 106], [240, 180, 124, 78], [242, 164, 118]]
    return _sketch(ends, [[float(y) for y in ys] for ys in apex_ys], rng=rng)


def fig15_sketch(*, rng: np.random.Generator) -> Sketch:
    """Fig. 15b: three ridges leaning toward a central far peak, eight arcs."""
    ends = [
        ((150.0, 342.0), (385.0, 105.0)),
        ((560.0, 342.0), (600.0, 65.0)),
        ((890.0, 342.0), (770.0, 140.0)),
    ]
    apex_ys = [[236.0, 160.0, 108.0], [248.0, 156.0, 76.0], [232.0, 148.0]]
    return _sketch(ends, apex_ys, rng=rng)


# ---------------------------------------------------------------------------------------
# pictures


def _clouds(
    height: int, width: int, *, rng: np.random.Generator, count: int, y_range: tuple[float, float]
) -> np.ndarray:
    """Soft cloud opacity in [0, 1], shape (height, width): clusters of flat Gaussian puffs."""
    yy, xx = np.mgrid[0:height, 0:width].astype(float)
    density = np.zeros((height, width))
    for _ in range(count):
        cx, cy = rng.uniform(0, width), rng.uniform(*y_range)
        length = rng.uniform(120, 260)
        for _ in range(rng.integers(5, 10)):
            px = cx + rng.uniform(-0.5, 0.5) * length
            py = cy + rng.uniform(-10, 6)
            sx, sy = rng.uniform(25, 55), rng.uniform(9, 18)
            density += rng.uniform(0.5, 1.0) * np.exp(
                -(((xx - px) / sx) ** 2 + ((yy - py) / sy) ** 2)
            )
    return 1.0 - np.exp(-1.5 * density)


def _silhouette(width: int, height: int, profile: np.ndarray) -> np.ndarray:
    """Mask of shape (height, width) of pixels below the surface ``profile`` (y per column)."""
    return (np.arange(height)[:, None] + 0.5) >= profile[None, :]


def fig14_background(
    *, rng: np.random.Generator, width: int = 1000, height: int = 700
) -> Image.Image:
    """Fig. 14f: pale sky, a few soft clouds, faint far mountains (light, so sand stands out)."""
    img = _gradient(
        height, width, [(0, (176, 204, 232)), (330, (222, 234, 244)), (460, (238, 242, 245))]
    )
    img = _blend(
        img, (252, 252, 253), 0.85 * _clouds(height, width, rng=rng, count=5, y_range=(50, 240))
    )
    far = 300 + 110 * _profile(width, rng=rng, roughness=0.58)
    near = 365 + 90 * _profile(width, rng=rng, roughness=0.55)
    img[_silhouette(width, height, far)] = (208, 219, 236)
    img[_silhouette(width, height, near)] = (192, 207, 230)
    haze = np.clip((np.arange(height) - 330) / 140, 0, 1) ** 2 * 0.35
    img = _blend(img, (236, 240, 244), np.broadcast_to(haze[:, None], (height, width)))
    return _to_image(img)


def fig15_source(*, rng: np.random.Generator, width: int = 1000, height: int = 350) -> Image.Image:
    """Stand-in for Fig. 3a (a photographed sand picture): overlapping peaks with banded
    strata parallel to their slopes, under a sky that lightens toward the top."""
    img = _gradient(
        height, width, [(0, (250, 250, 248)), (200, (214, 218, 224)), (350, (200, 204, 212))]
    )
    yy = np.arange(height)[:, None] + 0.5
    x = np.arange(width) + 0.5
    # (centre x, apex y, left slope, right slope), back to front
    peaks = [
        (150, 95, 0.9, 0.75),
        (420, 40, 0.8, 0.95),
        (760, 70, 0.7, 0.85),
        (600, 150, 1.0, 0.9),
        (260, 190, 0.85, 1.1),
        (900, 175, 0.9, 0.8),
    ]
    colours = np.array(
        [
            (18, 16, 16),
            (60, 58, 62),
            (110, 84, 66),
            (150, 146, 150),
            (196, 170, 128),
            (232, 226, 212),
        ],
        dtype=float,
    )
    for cx, apex, left, right in peaks:
        slope = np.where(x < cx, left, right)
        surface = apex + np.sqrt((slope * (x - cx)) ** 2 + 20.0**2) - 20.0
        surface += 4.0 * (_profile(width, rng=rng, roughness=0.6) - 0.5)
        depth = yy - surface[None, :]
        inside = depth > 0
        edges = np.cumsum(rng.uniform(4.0, 22.0, 80))
        shades = colours[rng.integers(0, len(colours), 80)]
        band = np.minimum(np.searchsorted(edges, np.where(inside, depth, 0.0)), 79)
        strata = shades[band] + rng.normal(0.0, 4.0, (height, width, 1))
        strata[depth < 3.0] = colours[0]  # a dark crest line, as sand pictures show
        img[inside] = strata[inside]
    return _to_image(img)


def fig15_sun(*, rng: np.random.Generator, width: int = 1000, height: int = 700) -> Image.Image:
    """Fig. 15c background: purple-to-orange sunset with a large low sun and thin clouds."""
    img = _gradient(
        height,
        width,
        [
            (0, (58, 36, 98)),
            (140, (132, 58, 118)),
            (280, (222, 104, 88)),
            (420, (250, 162, 66)),
            (700, (252, 190, 110)),
        ],
    )
    yy, xx = np.mgrid[0:height, 0:width].astype(float) + 0.5
    img = _blend(
        img, (120, 50, 92), 0.5 * _clouds(height, width, rng=rng, count=6, y_range=(150, 330))
    )
    r = np.hypot(xx - 560.0, yy - 255.0)
    img = _blend(img, (255, 214, 120), 0.75 * np.exp(-np.maximum(r - 95.0, 0.0) / 110.0))
    return _to_image(_blend(img, (255, 240, 190), np.clip(96.0 - r, 0.0, 1.0)))


def fig16_desert(
    *, rng: np.random.Generator, width: int = 1000, height: int = 350, ss: int = 4
) -> Image.Image:
    """Stand-in for the desert photograph of Fig. 16a: dunes in perspective, lit gentle
    slopes and dark slip faces, fine ripples, hazy sky band at the top. Rows are
    rendered ``ss`` times over and averaged, so far dunes do not alias into moire."""
    horizon = 42.0
    yy, xx = np.mgrid[0 : height * ss, 0:width].astype(float) + 0.5
    yy /= ss
    rows = np.maximum(yy - horizon, 0.6)
    dist = 470.0 / rows  # ground distance, camera height 1
    lateral = (xx - 0.5 * width) / rows
    c = rng.uniform(0, 2 * np.pi, 3)
    wave = 0.35 * np.sin(1.1 * lateral + c[0]) + 0.15 * np.sin(2.9 * lateral + c[1])
    dwave = 0.35 * 1.1 * np.cos(1.1 * lateral + c[0]) + 0.15 * 2.9 * np.cos(2.9 * lateral + c[1])
    wavelength = 1.3
    frac = (dist / wavelength + wave) % 1.0
    rise = 0.7  # gentle windward side toward the viewer; the rest is the steep slip face
    dprofile = np.where(frac < rise, 2.0 / rise * (1.0 - frac / rise), -1.0 / (1.0 - rise))
    amp = 0.32 * (1.0 + 0.3 * np.sin(0.7 * lateral + c[2]))
    normal = np.stack(
        [-amp * dprofile * dwave, -amp * dprofile / wavelength, np.ones_like(amp)], -1
    )
    normal /= np.linalg.norm(normal, axis=-1, keepdims=True)
    light = np.array([-0.2, -0.65, 0.5])
    shade = 1.2 * np.clip(normal @ (light / np.linalg.norm(light)), 0.0, 1.0) + 0.2 * normal[..., 0]
    ripples = np.sin(2 * np.pi * (dist * 14.0 + 0.8 * np.sin(3.0 * lateral)))
    shade += 0.09 * ripples * np.clip(1.0 - dist / 2.8, 0.0, 1.0)
    shade = 0.65 + (shade - 0.65) * np.exp(-((dist / 16.0) ** 2))  # far dunes flatten into haze
    sand = np.stack(
        [
            np.interp(shade, [0.1, 0.35, 0.7, 1.05], v)
            for v in ([28, 120, 205, 250], [14, 62, 140, 215], [8, 28, 78, 160])
        ],
        axis=-1,
    )
    img = _blend(sand, (232, 210, 176), 1.0 - np.exp(-dist / 30.0))
    sky = _gradient(height * ss, width, [(0, (246, 240, 226)), (horizon * ss, (236, 218, 186))])
    img = np.where((yy < horizon)[..., None], sky, img)
    img = img.reshape(height, ss, width, 3).mean(axis=1)
    return _to_image(img + rng.normal(0.0, 2.0, (height, width, 1)))


def _camel(
    draw: ImageDraw.ImageDraw, foot: tuple[float, float], tall: float, *, facing: int, s: float
) -> None:
    """A dromedary silhouette standing at ``foot`` (ground point under its body), about
    ``tall`` px high, facing right (``facing = 1``) or left (``-1``); drawn at scale ``s``."""
    u = tall / 100.0

    def p(x: float, y: float) -> tuple[float, float]:
        return ((foot[0] + facing * x * u) * s, (foot[1] + y * u) * s)

    back = np.linspace(-37.0, 22.0, 30)
    top = -58.0 - 6.0 * (back + 37.0) / 59.0 - 28.0 * np.exp(-(((back + 4.0) / 16.0) ** 2))
    outline = [p(x, y) for x, y in zip(back, top, strict=True)] + [
        p(*q)
        for q in (
            (32, -60),
            (40, -61),
            (46, -70),
            (50, -82),
            (53, -92),  # neck, upper edge
            (57, -97),
            (65, -98),
            (72, -94),
            (76, -90),
            (74, -86),  # head and muzzle
            (66, -86),
            (60, -84),
            (57, -76),
            (54, -66),
            (49, -56),  # throat, lower edge
            (41, -49),
            (31, -45),
            (18, -43),
            (0, -42),
            (-18, -44),  # chest and belly
            (-30, -48),
            (-36, -53),  # rump
        )
    ]
    draw.polygon(outline, fill=0)
    draw.polygon([p(56, -96), p(57, -103), p(60, -96)], fill=0)  # ear
    draw.polygon([p(-36, -57), p(-40, -40), p(-37, -38), p(-34, -54)], fill=0)  # tail
    for hip, knee in ((-29, -2.5), (-16, 1.5), (16, 1.5), (28, -1.5)):  # thigh, knee, shin, pad
        draw.polygon(
            [
                p(hip - 5, -50),
                p(hip + 5, -50),
                p(hip + knee + 2.5, -25),
                p(hip + 2, -2),
                p(hip + 4.5, 0),
                p(hip - 4, 0),
                p(hip - 2, -2),
                p(hip + knee - 2.5, -25),
            ],
            fill=0,
        )


def _person(
    draw: ImageDraw.ImageDraw, foot: tuple[float, float], tall: float, *, facing: int, s: float
) -> None:
    """A walking human silhouette in a robe standing at ``foot``, ``tall`` px high."""
    u = tall / 100.0

    def p(x: float, y: float) -> tuple[float, float]:
        return ((foot[0] + facing * x * u) * s, (foot[1] + y * u) * s)

    (hx0, hy0), (hx1, hy1) = p(-8, -100), p(8, -84)
    draw.ellipse([min(hx0, hx1), hy0, max(hx0, hx1), hy1], fill=0)  # head
    draw.polygon([p(-3, -85), p(3, -85), p(3, -80), p(-3, -80)], fill=0)  # neck
    draw.polygon([p(-11, -81), p(11, -81), p(16, -35), p(-15, -35)], fill=0)  # robe
    draw.polygon([p(-8, -38), p(-1, -38), p(-12, -1), p(-20, -1)], fill=0)  # back leg
    draw.polygon([p(1, -38), p(9, -38), p(19, -1), p(11, -1)], fill=0)  # front leg
    draw.line(
        [p(9, -76), p(20, -56), p(30, -48)], fill=0, width=int(7 * u * s), joint="curve"
    )  # arm
    draw.line([p(31, -106), p(31, 0)], fill=0, width=max(1, int(3.5 * u * s)))  # staff


def fig16_figures(*, width: int = 1000, height: int = 700, s: int = 4) -> Image.Image:
    """Fig. 16b figure mask ("L", 0 = figure, 255 = none): three camels and two people
    standing in the band y = 540..700 (inside the final desert pile), drawn ``s`` times
    larger and thresholded down."""
    big = Image.new("L", (width * s, height * s), 255)
    draw = ImageDraw.Draw(big)
    _camel(draw, (170, 680), 106, facing=1, s=s)
    _person(draw, (282, 684), 60, facing=1, s=s)
    _camel(draw, (560, 662), 92, facing=-1, s=s)
    _person(draw, (455, 666), 54, facing=-1, s=s)
    _camel(draw, (820, 650), 80, facing=1, s=s)
    small = np.asarray(big.resize((width, height), Image.Resampling.BOX))
    mask = np.where(small < 128, 0, 255).astype(np.uint8)
    rows = np.flatnonzero((mask == 0).any(axis=1))
    assert 540 <= rows[0] and rows[-1] < 700, (rows[0], rows[-1])
    return Image.fromarray(mask, "L")


def fig17_moon(*, rng: np.random.Generator, width: int = 1000, height: int = 700) -> Image.Image:
    """Fig. 17b background: night-dusk sky, bright moon upper right with a halo, stars."""
    img = _gradient(
        height,
        width,
        [(0, (14, 20, 48)), (250, (36, 48, 96)), (430, (92, 96, 142)), (700, (120, 116, 150))],
    )
    yy, xx = np.mgrid[0:height, 0:width].astype(float) + 0.5
    stars = np.zeros((height, width))
    for _ in range(90):  # denser and brighter high in the sky
        x, y = rng.uniform(3, width - 3), 3 + 0.6 * height * rng.uniform(0, 1) ** 2
        i, j = int(y), int(x)
        py, px = yy[i - 3 : i + 4, j - 3 : j + 4], xx[i - 3 : i + 4, j - 3 : j + 4]
        glow = np.exp(-((px - x) ** 2 + (py - y) ** 2) / (2 * rng.uniform(0.5, 0.9) ** 2))
        stars[i - 3 : i + 4, j - 3 : j + 4] += rng.uniform(0.35, 1.0) * (1 - y / height) * glow
    img = _blend(img, (255, 252, 235), np.clip(stars, 0.0, 1.0))
    mx, my, radius = 805.0, 135.0, 48.0
    r = np.hypot(xx - mx, yy - my)
    img = _blend(img, (190, 200, 230), 0.55 * np.exp(-np.maximum(r - radius, 0.0) / 45.0))
    disc = np.clip(radius + 0.5 - r, 0.0, 1.0)
    face = np.full((height, width), 1.0)
    for _ in range(7):  # faint maria
        a, d = rng.uniform(0, 2 * np.pi), rng.uniform(0.25, 0.7) * radius
        cx, cy, cr = mx + d * np.cos(a), my + d * np.sin(a), rng.uniform(5, 11)
        face -= 0.07 * np.exp(-((xx - cx) ** 2 + (yy - cy) ** 2) / (2 * cr**2))
    moon = np.array([252.0, 250.0, 236.0]) * face[..., None]
    return _to_image(img * (1 - disc[..., None]) + moon * disc[..., None])


def main() -> None:
    """Rewrite every asset in ``assets/`` next to this script."""
    rng = np.random.default_rng(20180214)
    out = Path(__file__).resolve().parent / "assets"
    out.mkdir(exist_ok=True)
    _write_sketch(fig14_sketch(rng=rng), out / "fig14-sketch")
    _save(fig14_background(rng=rng), out / "fig14-background.png")
    source = fig15_source(rng=rng)
    _report_levels("fig15-source", source, 0.08)
    _save(source, out / "fig15-source.png")
    _write_sketch(fig15_sketch(rng=rng), out / "fig15-sketch")
    _save(fig15_sun(rng=rng), out / "fig15-sun.png")
    desert = fig16_desert(rng=rng)
    _report_levels("fig16-desert", desert, 0.05)
    _save(desert, out / "fig16-desert.png")
    _save(fig16_figures(), out / "fig16-figures.png")
    _save(fig17_moon(rng=rng), out / "fig17-moon.png")


if __name__ == "__main__":
    main()
