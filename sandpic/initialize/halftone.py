"""Initialization by halftoning (Sec. 4.2): a grey picture becomes four grain classes.

The input picture is converted to grey scale, resized to its region and dithered by
Floyd-Steinberg error diffusion to a few evenly spaced grey levels; level ``k``
(0 = darkest) gives class S(k+1) and colour C(k+1) (see :func:`sandpic.initialize.initialize`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from PIL import Image, ImageOps, UnidentifiedImageError

__all__ = ["halftone", "load_gray"]


def load_gray(path: Path, *, size: tuple[int, int]) -> NDArray[np.uint8]:
    """Read a picture as grey scale, resized to ``size``.

    Parameters
    ----------
    path : Path
        Any picture Pillow reads. EXIF orientation (photographs) is applied;
        an alpha channel is ignored.
    size : (int, int)
        ``(width, height)`` in pixels (Pillow's order). Lanczos resampling
        is used when the picture has another size.

    Returns
    -------
    gray : ndarray of uint8, shape (height, width)
        ITU-R 601 luma (Pillow's ``"L"`` conversion), 0 = black.

    Raises
    ------
    ValueError
        If the file is missing or is not a picture, or ``size`` is not positive.
    """
    width, height = size
    if width < 1 or height < 1:
        raise ValueError(f"image size must be positive, got {width} x {height}")
    try:
        with Image.open(path) as opened:
            image = ImageOps.exif_transpose(opened).convert("L")
    except (OSError, UnidentifiedImageError) as error:
        raise ValueError(f"cannot read image {path}: {error}") from error
    if image.size != (width, height):
        image = image.resize((width, height), Image.Resampling.LANCZOS)
    return np.asarray(image, dtype=np.uint8).copy()


def halftone(gray: NDArray[np.uint8], *, levels: int = 4) -> NDArray[np.uint8]:
    """Floyd-Steinberg error diffusion of a grey picture to ``levels`` grey levels.

    The grey levels are ``round(k * 255 / (levels - 1))``, ``k = 0 .. levels - 1``
    (exact for 2, 4, 6, 16 levels). The dithered picture keeps the mean grey of
    the input to about one grey level: Pillow divides the diffused error by 16
    in integers, and error reaching the right and bottom edges is dropped.

    What is whose: we build the palette of grey levels and an RGB copy of the
    picture (Pillow dithers only RGB input to a palette; a grey ``"L"`` picture
    would be copied unchanged), Pillow's C code does the error diffusion with the
    paper's 7/16, 3/16, 5/16, 1/16 mask, scanning top down and left to right
    (``Image.quantize(palette=..., dither=FLOYDSTEINBERG)``), and its palette
    indices are the levels we return. About 5 ms for 1000 x 350.

    Parameters
    ----------
    gray : ndarray of uint8, shape (h, w)
        Grey picture, 0 = black.
    levels : int
        Number of grey levels, 2 to 256.

    Returns
    -------
    level : ndarray of uint8, shape (h, w)
        Level index 0 .. levels - 1 per pixel, 0 = darkest.

    Examples
    --------
    >>> import numpy as np
    >>> level = halftone(np.full((4, 6), 128, dtype=np.uint8))
    >>> sorted(np.unique(level).tolist())
    [1, 2]
    >>> halftone(np.zeros((2, 3), dtype=np.uint8)).tolist()
    [[0, 0, 0], [0, 0, 0]]
    """
    gray = np.asarray(gray)
    if gray.ndim != 2 or gray.dtype != np.uint8 or gray.size == 0:
        raise ValueError(
            f"gray must be a non-empty 2-D uint8 array, got shape {gray.shape} dtype {gray.dtype}"
        )
    if not 2 <= levels <= 256:
        raise ValueError(f"levels must be between 2 and 256, got {levels}")
    grey_levels = np.round(np.arange(levels) * (255 / (levels - 1))).astype(np.uint8)
    palette = Image.new("P", (1, 1))
    palette.putpalette(np.repeat(grey_levels, 3).tobytes())
    rgb = Image.fromarray(gray).convert("RGB")
    dithered = rgb.quantize(palette=palette, dither=Image.Dither.FLOYDSTEINBERG)
    return np.asarray(dithered, dtype=np.uint8).copy()
