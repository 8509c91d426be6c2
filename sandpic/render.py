"""Turn a deposit into the picture of the window (Sec. 10).

Each grain paints the pixel that holds its final centre with its colour, later
releases on top. Pixels of the pile that no centre fell into (random packings
leave some) take the colour of the nearest painted pixel, so the pile renders
solid. Above the pile: ``rendering.background`` or ``rendering.background_image``
(Fig. 14g). A ``rendering.figure_mask`` draws figures in C1/C2 (Fig. 16);
``rendering.mirror`` stacks the pile band under its vertical flip (Fig. 18).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from PIL import Image
from scipy import ndimage

from sandpic.files import write_atomic
from sandpic.grains import Deposit, GrainField
from sandpic.scene import Scene

__all__ = ["render", "resolve_path", "save_png"]

#: Grey level below which a figure-mask pixel is a figure.
_FIGURE_GREY = 128


def resolve_path(scene: Scene, path: str | os.PathLike[str]) -> Path:
    """``path`` as written in the scene, relative to the scene file's folder.

    Examples
    --------
    >>> from pathlib import Path
    >>> from sandpic.scene import Scene
    >>> resolve_path(Scene(source=Path("/s/scene.toml")), Path("sky.png")).as_posix()
    '/s/sky.png'
    """
    path = Path(path)
    if path.is_absolute() or scene.source is None:
        return path
    return scene.source.parent / path


def _read_image(scene: Scene, path: Path, mode: str, key: str) -> NDArray[np.uint8]:
    """Image at ``path`` in Pillow ``mode``, resized to the window; ValueError if unreadable."""
    file = resolve_path(scene, path)
    size = (scene.window.width, scene.window.height)
    try:
        with Image.open(file) as image:
            converted = image.convert(mode)
    except (OSError, ValueError) as exc:
        raise ValueError(f"rendering.{key}: cannot read image {file}: {exc}") from exc
    if converted.size != size:
        converted = converted.resize(size, Image.Resampling.BILINEAR)
    return np.array(converted, dtype=np.uint8)


def background(scene: Scene) -> NDArray[np.uint8]:
    """Window-sized picture of what shows above the pile, shape (height, width, 3)."""
    rendering = scene.rendering
    if rendering.background_image is not None:
        return _read_image(scene, rendering.background_image, "RGB", "background_image")
    shape = (scene.window.height, scene.window.width, 3)
    return np.broadcast_to(np.asarray(rendering.background, np.uint8), shape).copy()


def _figure(scene: Scene) -> NDArray[np.bool_] | None:
    """Figure pixels of ``rendering.figure_mask`` (grey < 128), shape (height, width)."""
    if scene.rendering.figure_mask is None:
        return None
    grey = _read_image(scene, scene.rendering.figure_mask, "L", "figure_mask")
    return grey < _FIGURE_GREY


def _nearest_fill(
    index: NDArray[np.int16], source: NDArray[np.bool_], holes: NDArray[np.bool_]
) -> None:
    """Give each hole the value of ``index`` at its nearest ``source`` pixel (in place)."""
    if not holes.any() or not source.any():
        return
    nearest = ndimage.distance_transform_edt(~source, return_distances=False, return_indices=True)
    index[holes] = index[nearest[0][holes], nearest[1][holes]]


def render(
    scene: Scene, grains: GrainField, deposit: Deposit, *, rng: np.random.Generator
) -> NDArray[np.uint8]:
    """Picture of the window after the grains have settled.

    Parameters
    ----------
    scene : Scene
        Window, colours C1..C4 and ``rendering`` options.
    grains : GrainField
        Colour of every grain.
    deposit : Deposit
        Final positions, release order and pile surface of the same grains.
    rng : numpy.random.Generator
        Draws C1 or C2 for grains and pixels on the figure mask.

    Returns
    -------
    ndarray of uint8, shape (height, width, 3)
        RGB picture.

    Raises
    ------
    ValueError
        Grains and deposit of different lengths, or an unreadable image.

    Examples
    --------
    >>> import numpy as np
    >>> from sandpic.grains import Deposit, GrainField
    >>> from sandpic.scene import Scene, Window
    >>> scene = Scene(window=Window(width=3, height=2, init_height=1))
    >>> grains = GrainField(np.array([0.5]), np.array([0.5]), np.zeros(1, np.uint8),
    ...                     np.zeros(1, np.uint8), np.zeros(1, np.int16))
    >>> deposit = Deposit(np.array([1.5]), np.array([1.5]), np.full(1, 2, np.uint8),
    ...                   np.zeros(1, np.int64), np.array([0.0, 1.0, 0.0]), 1, 1, 0.0, "x")
    >>> render(scene, grains, deposit, rng=np.random.default_rng(0))[:, :, 0]
    array([[222, 222, 222],
           [222,  51, 222]], dtype=uint8)
    """
    width, height = scene.window.width, scene.window.height
    n = len(grains)
    if len(deposit) != n or deposit.surface.shape != (width,):
        raise ValueError(
            f"deposit has {len(deposit)} grains and surface {deposit.surface.shape}; "
            f"expected {n} grains and surface ({width},)"
        )
    p = scene.rendering.figure_p
    canvas = background(scene)
    picture = canvas.copy()
    figure = _figure(scene)
    col = np.clip(np.floor(deposit.x), 0, width - 1).astype(np.intp)
    row = np.clip(np.floor(deposit.y), 0, height - 1).astype(np.intp)
    colour = grains.colour.astype(np.int16)
    if figure is not None:
        on = figure[row, col]
        colour[on] = np.where(rng.random(int(on.sum())) < p, 0, 1)

    # Later releases on top: with repeated indices the last assignment wins.
    order = np.argsort(deposit.release_index, kind="stable")
    index = np.full((height, width), -1, dtype=np.int16)
    index[row[order], col[order]] = colour[order]
    painted = index >= 0

    # The pile: below the surface, or below the highest painted pixel of the column.
    top = np.where(painted.any(axis=0), painted.argmax(axis=0), height)
    rows = np.arange(height)[:, None]
    pile = ((height - rows - 0.5) < deposit.surface[None, :]) | (rows >= top[None, :])
    pile &= painted.any()
    holes = pile & ~painted
    if figure is None:
        _nearest_fill(index, painted, holes)
    else:
        _nearest_fill(index, painted & ~figure, holes & ~figure)
        figure_holes = holes & figure
        index[figure_holes] = np.where(rng.random(int(figure_holes.sum())) < p, 0, 1)
        # A hole off the figure with no grain off the figure at all.
        rest = pile & (index < 0)
        _nearest_fill(index, index >= 0, rest)
    palette = np.asarray(scene.colours, dtype=np.uint8)
    picture[pile] = palette[index[pile]]

    if scene.rendering.mirror and pile.any():
        band = picture[int(np.flatnonzero(pile.any(axis=1))[0]) :]
        stacked = np.vstack([band[::-1], band])[-height:]
        out = canvas
        out[height - stacked.shape[0] :] = stacked
        picture = out
    return picture


def save_png(picture: NDArray[np.uint8], path: str | os.PathLike[str]) -> Path:
    """Write an RGB picture as PNG, atomically (temporary name, then rename).

    Parameters
    ----------
    picture : ndarray of uint8, shape (height, width, 3)
    path : path-like
        Destination; missing parent folders are created.

    Returns
    -------
    Path
        The written file.
    """
    if picture.ndim != 3 or picture.shape[2] != 3 or picture.dtype != np.uint8:
        raise ValueError(
            f"picture must be uint8 of shape (height, width, 3), got {picture.dtype} "
            f"{picture.shape}"
        )
    image = Image.fromarray(np.ascontiguousarray(picture))
    return write_atomic(Path(path), lambda tmp: image.save(tmp, format="PNG"))
