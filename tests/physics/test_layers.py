"""Algorithm 2's layer rules (:mod:`sandpic.physics.layers`) on hand-built columns.

Heights are px above the floor, column ``j`` spans ``[j, j + 1)``; a grain at the centre
of column ``j`` sees its neighbours' ``H_s`` one px to each side, so on a straight slope of
``s`` px per px through the column centres its slope angle is ``atan(s)``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sandpic.physics.layers import fixed_mask, raise_to, slope_angle, static_mask

ALPHA = math.radians(30.0)  # the paper's static_angle_deg
SLOW, FAST = 0.001, 0.01  # px per step, either side of the threshold
THRESHOLD = 0.0024  # the default static speed, px per step (world.stepping)


def one(value: float) -> np.ndarray:
    return np.array([value])


def static(x: float, y: float, speed: float, h_static) -> bool:
    """Whether a grain at ``(x, y)`` moving at ``speed`` joins the static layer."""
    mask = static_mask(
        one(x), one(y), one(speed), np.asarray(h_static, float), threshold=THRESHOLD, alpha=ALPHA
    )
    return bool(mask[0])


def slope(angle_deg: float, width: int = 8) -> np.ndarray:
    """``H_s`` rising to the right at ``angle_deg`` through the column centres."""
    return math.tan(math.radians(angle_deg)) * (np.arange(width) + 0.5)


@pytest.mark.parametrize(
    ("angle_deg", "joins"), [(0.0, True), (20.0, True), (29.0, True), (31.0, False), (45.0, False)]
)
def test_a_slow_grain_joins_the_static_layer_only_on_a_slope_gentler_than_alpha(
    angle_deg: float, joins: bool
) -> None:
    """A slow grain on a straight slope through the column centres (angle ``atan(s)``)
    becomes static below ``static_angle_deg`` (30 degrees) and stays dynamic above it."""
    h = slope(angle_deg)
    j = 4
    assert math.degrees(slope_angle(one(j + 0.5), one(h[j]), h)[0]) == pytest.approx(angle_deg)
    assert static(j + 0.5, h[j], SLOW, h) is joins


@pytest.mark.parametrize(("speed", "joins"), [(0.0, True), (SLOW, True), (FAST, False)])
def test_only_a_grain_slower_than_the_threshold_joins_on_a_flat(speed: float, joins: bool) -> None:
    """On flat ground (slope 0) the speed decides: a grain at or above the static speed
    stays dynamic."""
    h = np.full(8, 3.0)
    assert static(4.5, 3.0, speed, h) is joins
    assert not static(4.5, 3.0, THRESHOLD, h)  # strictly slower than the threshold


@pytest.mark.parametrize(("rise", "joins"), [(1.0, True), (2.0, False)])
def test_the_slope_angle_is_the_mean_of_the_two_sides(rise: float, joins: bool) -> None:
    """``theta = (theta1 + theta2) / 2``: flat on the left, a rise of 1 px to the right
    (45 degrees on that side) averages to 22.5 and joins; a rise of 2 (63.4) to 31.7 and
    does not. Using either side alone, or the larger, would decide otherwise."""
    h = np.array([3.0, 3.0, 3.0, 3.0 + rise, 3.0 + rise])
    expected = math.degrees(math.atan(rise)) / 2.0
    assert math.degrees(slope_angle(one(2.5), one(3.0), h)[0]) == pytest.approx(expected)
    assert static(2.5, 3.0, SLOW, h) is joins


def test_the_slope_is_measured_from_the_grain_not_the_column_centre() -> None:
    """``theta1`` runs from the grain to the next column's centre, ``theta2`` from the
    previous column's centre to the grain: off the centre the two distances differ."""
    h = np.array([0.0, 0.0, 2.0])
    x, y = 1.25, 1.0  # 1.25 px from the right centre (2.5), 0.75 px from the left (0.5)
    expected = (math.atan(1.0 / 1.25) + math.atan(1.0 / 0.75)) / 2.0
    assert slope_angle(one(x), one(y), h)[0] == pytest.approx(expected)


@pytest.mark.parametrize(
    ("x", "y", "h_static", "joins"),
    [
        # column 0, the right neighbour 1 px up (45 degrees), the left missing: flat at the
        # grain's height -> 22.5 degrees. Column 0's own H_s (0) far below the grain plays no
        # part: read as the left neighbour it would make (45 + 78.7) / 2 = 61.9 degrees.
        (0.5, 5.0, [0.0, 6.0, 6.0, 6.0], True),
        # column 0, the right neighbour 2 px up: (63.4 + 0) / 2 = 31.7 degrees
        (0.5, 5.0, [5.0, 7.0, 7.0, 7.0], False),
        # last column, the left neighbour 1 px down, the right missing: 22.5 degrees; the
        # column's own H_s (20) far above plays no part (read as the right: (86.2 + 45) / 2)
        (3.5, 5.0, [4.0, 4.0, 4.0, 20.0], True),
        # last column, the left neighbour 2.75 px down: (70 + 0) / 2 = 35 degrees. The missing
        # neighbour taken as the bare floor (0) would make it (70 - 78.7) / 2 = -4.3: static.
        (3.5, 5.0, [2.25, 2.25, 2.25, 5.0], False),
    ],
    ids=["left wall, gentle", "left wall, steep", "right wall, gentle", "right wall, steep"],
)
def test_at_a_wall_the_missing_neighbour_is_flat_ground_at_the_grains_height(
    x: float, y: float, h_static: list[float], joins: bool
) -> None:
    """In column 0 and column ``width - 1`` the neighbour beyond the wall is ground at the
    grain's own height (that side's angle is 0), whatever ``H_s`` holds at the wall."""
    h = np.asarray(h_static)
    j = int(x)
    inner = h[1] - y if j == 0 else y - h[-2]
    assert slope_angle(one(x), one(y), h)[0] == pytest.approx(math.atan(inner) / 2.0)
    assert static(x, y, SLOW, h) is joins


@pytest.mark.parametrize(
    ("angle_deg", "joins"), [(0.0, True), (20.0, True), (29.0, True), (31.0, False), (45.0, False)]
)
def test_a_slope_falling_to_the_right_decides_as_its_mirror_image(
    angle_deg: float, joins: bool
) -> None:
    """The slope rule is its own mirror image: on a slope falling to the right the angle is
    negative, and a slow grain there stays dynamic on the steep slopes as it does on the
    rising ones (Algorithm 2 as printed, comparing the signed angle, made it static on every
    falling slope)."""
    h = slope(angle_deg)[::-1].copy()
    x = 8 - 3.5  # column 4's centre, the mirror of column 3's in a window 8 px wide
    assert math.degrees(slope_angle(one(x), one(h[4]), h)[0]) == pytest.approx(-angle_deg)
    assert static(x, h[4], SLOW, h) is joins


def test_in_a_pit_and_on_a_crest_the_two_sides_cancel() -> None:
    """A grain between two higher neighbours (a pit) and between two lower ones (a crest)
    at 45 degrees each way: ``theta1`` and ``theta2`` cancel, so a slow grain turns static."""
    pit, crest = np.array([1.0, 0.0, 1.0]), np.array([0.0, 1.0, 0.0])
    assert slope_angle(one(1.5), one(0.0), pit)[0] == pytest.approx(0.0)
    assert slope_angle(one(1.5), one(1.0), crest)[0] == pytest.approx(0.0)
    assert static(1.5, 0.0, SLOW, pit) and static(1.5, 1.0, SLOW, crest)


THICKNESS = 2.0


def fixed(y: float, h_static: float, h_fixed: float, *, thickness: float = THICKNESS) -> bool:
    """Whether a static grain at height ``y`` in column 1 of three joins the fixed layer,
    ``H_s`` and ``H_f`` given for that column (its neighbours hold other values)."""
    hs = np.array([50.0, h_static, 50.0])
    hf = np.array([0.0, h_fixed, 0.0])
    return bool(fixed_mask(one(1.5), one(y), hs, hf, thickness=thickness)[0])


@pytest.mark.parametrize(
    ("y", "h_static", "h_fixed", "joins"),
    [
        (2.0, 10.0, 0.0, True),  # both rules hold: 10 - 0 > 2 and 2 < 10 - 2
        (9.0, 10.0, 0.0, False),  # thick enough, but the grain lies within 2 px of H_s
        (8.0, 10.0, 0.0, False),  # at exactly H_s - thickness: not under it
        (2.0, 10.0, 8.5, False),  # under H_s - 2, but the static layer is 1.5 px thick
        (2.0, 10.0, 8.0, False),  # exactly 2 px thick: not thicker
        (7.9, 10.0, 7.9, True),  # just over 2 px thick, just under H_s - 2
    ],
    ids=[
        "both rules",
        "thick, near the top",
        "thick, at H_s - thickness",
        "deep, thin layer",
        "deep, layer exactly thickness",
        "both, just",
    ],
)
def test_a_static_grain_is_fixed_only_when_the_layer_is_thick_and_it_lies_deep(
    y: float, h_static: float, h_fixed: float, joins: bool
) -> None:
    """Algorithm 2, lines 13-21: ``H_s - H_f > thickness`` and ``y < H_s - thickness``,
    both strict, each failing on its own in one case, read in the grain's own column."""
    assert fixed(y, h_static, h_fixed) is joins


def test_the_fixed_rule_reads_the_grains_own_column() -> None:
    """Column ``floor(x)``: a grain at x = 1.9 is in column 1, whose static layer is thin,
    though column 2 beside it is thick (the paper's ``floor(x + 0.5)`` on pixel-centred
    columns would read column 2)."""
    hs, hf = np.array([10.0, 10.0, 10.0]), np.array([0.0, 9.0, 0.0])
    x = np.array([0.9, 1.9, 2.1])
    assert fixed_mask(x, np.full(3, 2.0), hs, hf, thickness=THICKNESS).tolist() == [
        True,
        False,
        True,
    ]


def test_raise_to_keeps_the_highest_grain_of_each_column_and_never_lowers() -> None:
    """``H[j] = max(H[j], y)`` over every grain, two in one column included (a buffered
    ``h[j] = np.maximum(h[j], y)`` would keep the last one, not the highest)."""
    h = np.array([4.0, 0.0, 0.0, 0.0])
    raise_to(h, np.array([0.5, 1.2, 1.7, 2.5, 3.99]), np.array([1.0, 6.0, 3.0, 2.0, 0.5]))
    assert h.tolist() == [4.0, 6.0, 2.0, 0.5]
