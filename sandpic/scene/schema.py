"""The schema of a scene: a frozen dataclass per table of a scene file, with its defaults.

:class:`Scene` holds the parts; every default is a dataclass field's, so there is one place
that says what a default is. Lengths are window pixels unless a key says ``_mm``
(1 px = ``window.mm_per_px`` mm, 0.2 by default: a 200 x 140 mm frame).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sandpic.registry import MODELS

__all__ = [
    "MODEL_DEFAULT",
    "PALETTES",
    "PAPER_DEFAULTS",
    "RGB",
    "GrainClasses",
    "Initialization",
    "PatternRow",
    "Physics",
    "Range",
    "Region",
    "Rendering",
    "Scene",
    "SceneError",
    "Segmentation",
    "Window",
]

RGB = tuple[int, int, int]
Range = tuple[float, float]

#: Named colour sets C1..C4 of the paper's figures (Sec. 10).
PALETTES: dict[str, tuple[RGB, RGB, RGB, RGB]] = {
    "mountains": ((51, 55, 56), (98, 102, 105), (90, 190, 120), (190, 198, 200)),
    "sunset": ((10, 10, 10), (63, 63, 63), (198, 53, 59), (240, 182, 40)),
    "desert": ((26, 12, 10), (100, 30, 10), (200, 100, 20), (250, 140, 30)),
}


class SceneError(ValueError):
    """A scene file or override is invalid; the message is one line for the user."""


@dataclass(frozen=True)
class Window:
    """Working window (Sec. 4.1): the initialization region is its top ``init_height`` rows."""

    width: int = 1000
    height: int = 700
    init_height: int = 350
    mm_per_px: float = 0.2


@dataclass(frozen=True)
class GrainClasses:
    """The four grain classes S1..S4 (Sec. 4.1), and where in its pixel a grain starts:
    ``jitter`` of the pixel's width around its centre, across at random (1: anywhere
    across the pixel; 0: at the centre, every grain of a pixel column on one vertical
    line; :func:`sandpic.initialize.initialize`)."""

    density: tuple[float, float, float, float] = (3.2, 3.2, 2.7, 2.7)
    diameter_mm: tuple[float, float, float, float] = (0.2, 0.2, 0.1, 0.1)
    fraction: tuple[float, float, float, float] = (3 / 8, 3 / 8, 1 / 8, 1 / 8)
    jitter: float = 1.0


@dataclass(frozen=True)
class Initialization:
    """How a region's grains get their classes and colours (Sec. 4.2-4.4).

    ``method = "tessellation"``: rectangles (``tessellation`` = ``"uniform"``,
    ``"rows"`` with heights growing from ``cell_height[0]`` at the top to
    ``cell_height[1]`` at the bottom and widths drawn from ``cell_width``, or
    ``"strips"``: full-width rows of heights drawn from ``cell_height``), each
    filled by Algorithm 1 with dominant-colour probability ``dominant``.
    ``method = "halftone"``: ``image`` in grey scale, Floyd-Steinberg to 4 levels,
    darkest level to S1/C1.
    """

    method: str = "tessellation"
    tessellation: str = "rows"
    cell_width: Range = (30.0, 90.0)
    cell_height: Range = (8.0, 30.0)
    dominant: float = 0.8
    image: Path | None = None
    invert: bool = False


@dataclass(frozen=True)
class PatternRow:
    """One row of a regular pattern (Sec. 10): a unit of two ellipses repeated along x."""

    semi_major: Range = (40.0, 25.0)
    eccentricity: Range = (0.6, 0.8)


@dataclass(frozen=True)
class Segmentation:
    """How a region is cut into ellipse cells (Sec. 5, 9, 10).

    ``method = "ellipses"``: random ellipses with semi-major axis in ``semi_major``
    and eccentricity in ``eccentricity`` until the region is covered.
    ``method = "sketch"``: ellipses placed under the sketch's arcs (Sec. 5.2),
    the rest of the region covered as for ``"ellipses"``.
    ``method = "pattern"``: rows of two-ellipse units (``rows``, cycled bottom-up),
    optionally separated by rectangles ``separator`` px thick.
    """

    method: str = "ellipses"
    semi_major: Range = (60.0, 140.0)
    eccentricity: Range = (0.45, 0.65)
    sketch: Path | None = None
    alpha: float = 0.3
    min_semi_major: float = 20.0
    insert_gap: float = 1.2
    insert_scale: float = 0.6
    insert_eccentricity: Range = (0.96, 0.98)
    rows: tuple[PatternRow, ...] = (PatternRow(),)
    separator: float = 0.0


@dataclass(frozen=True)
class Region:
    """A rectangle of the initialization region with its own initialization and cells
    (the paper's Fig. 17: mountains and clouds). Bounds are window pixels, end exclusive."""

    x0: int
    x1: int
    y0: int
    y1: int
    initialization: Initialization
    segmentation: Segmentation


class _ModelDefault:
    def __repr__(self) -> str:
        return "<the model's default>"


#: Default of a physics key that its model may set (``Model.defaults`` of
#: :data:`sandpic.physics.MODELS`); a model that does not takes :data:`PAPER_DEFAULTS`.
MODEL_DEFAULT: Any = _ModelDefault()
#: The paper's values of the keys whose default a model may set: the static threshold
#: 3e-5 m/s (Sec. 8.1) and 10 solver iterations.
PAPER_DEFAULTS: dict[str, Any] = {"iterations": 10, "static_speed": 3e-5}


@dataclass(frozen=True)
class Physics:
    """Deposit model and contact parameters (Sec. 7, 8).

    ``heightfield`` (the fast model) piles grains at the angle of repose
    ``repose_deg``; when that is unset it is ``atan(friction)`` (Coulomb).

    The body models (``full``, ``bcre``, ``three_layer``; :mod:`sandpic.physics.bodies`)
    step their grains in the engine ``engine`` (:mod:`sandpic.physics.engines`) and use
    the rest: solver ``iterations``; ``step_seconds``, the real time a step stands
    for (the paper's PhysX step); ``step_fraction``, the largest displacement per
    step as a fraction of the smallest diameter (it sets the terminal speed, see
    :mod:`sandpic.physics.units`); ``terminal_fall_mm``, how far a grain falls from rest
    before it sinks at the terminal speed (it sets gravity per step); ``release_rate``,
    grains released per step; Algorithm 2 every ``cycle`` steps with the static threshold
    ``static_speed`` (m/s), the slope limit ``static_angle_deg`` (the paper's alpha =
    pi/6) and the static layer's thickness ``static_thickness_mm``; ``settle_steps``, the
    most steps spent settling after the last landing, and ``rest_fraction``, the share of
    the grains that may still move when the run ends (a few always jitter).

    Those steps are base steps: ``substeps`` (None: 1, the default; body models only)
    cuts each into that many solver steps at the same physics, so that the step refines
    the numerics alone. The grains fall as fast in mm/s, are released as many a second,
    and Algorithm 2 runs as often in seconds (:func:`sandpic.physics.units.stepping`,
    ``docs/physics.md``). The engines' other numerics: ``overlap_fix``, the fraction of an
    overlap beyond the ``slop`` (a fraction of the smallest diameter) pushed apart a
    solver step (None: :data:`~sandpic.physics.engines.OVERLAP_FIX` and
    :data:`~sandpic.physics.engines.SLOP`).

    ``settling`` (:mod:`sandpic.physics.settling`): ``"uniform"`` (None, the default: every
    class sinks at one terminal speed) or ``"water"`` (each class at its own, through a
    fluid of density ``fluid_density`` and viscosity ``fluid_viscosity``, water at 20 C when
    left out), in every model.

    ``sleep`` (``three_layer`` on numba): a grain made static sleeps in the solver
    instead of being stepped, immovable, and wakes (dynamic again) when a grain touching it
    moves at the static speed or faster (:meth:`NumbaEngine.sleep
    <sandpic.physics.engines.numba.NumbaEngine.sleep>`).

    ``bodies_in_flight`` (``bcre``): a released grain is a body in the solver from its
    release, as in ``full``, instead of a flight in closed form that passes through the
    others and enters the solver just above the pile (``docs/physics.md``: the flights make
    the study's pattern some 4 degrees too steep; bodies in the air cost about twice the
    time).

    ``rolling_resistance`` (body models on numba): the grains rotate, as discs, and a
    contact resists their rolling over each other with a torque of at most this times the
    contact's effective radius times its normal force (None, the default: the grains do
    not rotate; :func:`~sandpic.physics.engines.numba._solve_strip`).

    ``static_speed`` and ``iterations`` left out (in a scene file, or here) take the
    model's own defaults on its engine (``Model.defaults_on``), else
    :data:`PAPER_DEFAULTS`: the paper's 3e-5 m/s and 10 iterations, but 1e-4 m/s for
    ``three_layer``, with 30 iterations on pymunk.

    Examples
    --------
    >>> Physics(model="three_layer").iterations, Physics(model="full").iterations
    (10, 10)
    >>> Physics(model="three_layer", engine="pymunk").iterations
    30
    """

    model: str = "heightfield"
    engine: str = "numba"
    friction: float = 0.4
    restitution: float = 0.1
    gravity: float = 9.81
    outlet_width_mm: float = 15.0
    repose_deg: float | None = None
    packing: float = 0.8
    iterations: int = MODEL_DEFAULT
    step_seconds: float = 0.016
    step_fraction: float = 0.45
    terminal_fall_mm: float = 2.0
    release_rate: int = 64
    cycle: int = 40
    static_speed: float = MODEL_DEFAULT
    static_angle_deg: float = 30.0
    static_thickness_mm: float = 2.0
    settle_steps: int = 4000
    rest_fraction: float = 1e-4
    substeps: int | None = None  # None: 1 (left out, or 1); see substep_count
    overlap_fix: float | None = None  # None: engines.OVERLAP_FIX (left out, or that)
    slop: float | None = None  # None: engines.SLOP (left out, or that)
    settling: str | None = None  # None: "uniform" (left out, or named)
    fluid_density: float | None = None  # "water": g/cm^3, None for water at 20 C
    fluid_viscosity: float | None = None  # "water": dynamic, mPa s, None for water at 20 C
    sleep: bool | None = None  # None: False (left out, or false); three_layer on numba
    bodies_in_flight: bool | None = None  # None: False (left out, or false); bcre only
    rolling_resistance: float | None = None  # None: the grains do not rotate; numba only

    @property
    def substep_count(self) -> int:
        """Solver steps a base step (``substeps``, 1 when left out)."""
        return self.substeps or 1

    def __post_init__(self) -> None:
        own = MODELS[self.model].defaults_on(self.engine) if self.model in MODELS else {}
        for name, paper in PAPER_DEFAULTS.items():
            if getattr(self, name) is MODEL_DEFAULT:
                object.__setattr__(self, name, own.get(name, paper))


@dataclass(frozen=True)
class Rendering:
    """How the deposit becomes a picture (Sec. 10).

    ``background``: colour of the emptied window; ``background_image`` replaces
    it above the pile (Fig. 14g). ``figure_mask``: a picture of the window's size
    whose dark pixels are figures; grains there take C1 (p ``figure_p``) or C2
    (Fig. 16). ``mirror``: stack the pile band under its vertical mirror image (Fig. 18).
    ``frame_cycles``: record a frame of the window every this many cycles while the
    grains fall (0: none; :mod:`sandpic.frames`).
    """

    background: RGB = (222, 228, 232)
    background_image: Path | None = None
    figure_mask: Path | None = None
    figure_p: float = 0.7
    mirror: bool = False
    frame_cycles: int = 0


@dataclass(frozen=True)
class Scene:
    """A validated, fully resolved scene.

    ``source`` is the scene file (relative paths in it are resolved against its
    folder); ``params`` is the resolved parameter tree as plain TOML values, the
    canonical form that run ids will hash.
    """

    seed: int = 0
    window: Window = Window()
    grains: GrainClasses = GrainClasses()
    colours: tuple[RGB, RGB, RGB, RGB] = PALETTES["mountains"]
    regions: tuple[Region, ...] = ()
    physics: Physics = Physics()
    rendering: Rendering = Rendering()
    flips: int | None = None  # None: one flip (``flips`` left out, or 1); see flip_count
    source: Path | None = None
    params: dict[str, Any] = field(default_factory=dict, compare=False)

    @property
    def flip_count(self) -> int:
        """How many times the frame is turned over (:mod:`sandpic.flip`): 1 or more."""
        return self.flips or 1

    def diameter_px(self) -> tuple[float, float, float, float]:
        """Grain diameters S1..S4 in window pixels."""
        d = tuple(mm / self.window.mm_per_px for mm in self.grains.diameter_mm)
        return (d[0], d[1], d[2], d[3])
