"""Sketch files and sketch-guided ellipses (Sec. 5.2): exact formulas on hand-made sketches."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from sandpic.scene import Initialization, Region, Segmentation
from sandpic.segment.geometry import ellipse_distance, ellipse_tangent
from sandpic.segment.sketch import (
    INSERT_DELTA_DEG,
    Sketch,
    find_intersections,
    load_sketch,
    parse_sketch,
    sketch_ellipses,
)

SEG = Segmentation(method="sketch", semi_major=(15.0, 30.0))
REGION = Region(0, 200, 0, 70, Initialization(), SEG)


def _sketch(ridges: list[list[list[float]]], arcs: list[list[list[float]]]) -> Sketch:
    return parse_sketch({"ridges": ridges, "arcs": arcs})


# --- file format -------------------------------------------------------------------------


def test_load_round_trip(tmp_path: Path) -> None:
    data = {"ridges": [[[50, 70], [60, 30], [55, 0]]], "arcs": [[[40, 40], [70, 35.5]]]}
    path = tmp_path / "s.json"
    path.write_text(json.dumps(data))
    s = load_sketch(path)
    assert len(s.ridges) == 1 and len(s.arcs) == 1
    assert s.ridges[0].dtype == np.float64 and s.ridges[0].shape == (3, 2)
    assert s.arcs[0].tolist() == [[40.0, 40.0], [70.0, 35.5]]


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ([1, 2], "expected a JSON object"),
        ({"ridges": []}, "missing key 'arcs'"),
        ({"ridges": [], "arcs": [], "ridge": []}, "unknown key 'ridge'"),
        ({"ridges": {}, "arcs": []}, "ridges must be a list"),
        ({"ridges": [[[0, 0]]], "arcs": []}, r"ridges\[0\]: expected a list of at least two"),
        ({"ridges": [], "arcs": [[[0, 0], [1, "2"]]]}, r"arcs\[0\]\[1\]: expected \[x, y\]"),
        ({"ridges": [], "arcs": [[[0, 0], [1, 2, 3]]]}, r"arcs\[0\]\[1\]"),
        ({"ridges": [], "arcs": [[[0, 0], [True, 2]]]}, r"arcs\[0\]\[1\]"),
        ({"ridges": [], "arcs": [[[0, 0], [float("nan"), 2]]]}, r"arcs\[0\]\[1\]"),
    ],
)
def test_bad_structure_names_what_is_wrong(data: object, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        parse_sketch(data, source="s.json")


def test_bad_files_raise_value_error_naming_the_file(tmp_path: Path) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text('{"ridges": [\n  [[0, 0], [1, 1]],\n')
    with pytest.raises(ValueError, match=r"bad\.json: invalid JSON at line 3"):
        load_sketch(bad)
    with pytest.raises(ValueError, match=r"missing\.json: cannot read sketch"):
        load_sketch(tmp_path / "missing.json")
    wrong = tmp_path / "wrong.json"
    wrong.write_text('{"ridges": [], "arcs": 3}')
    with pytest.raises(ValueError, match=r"wrong\.json: arcs must be a list"):
        load_sketch(wrong)


# --- intersections -----------------------------------------------------------------------


def test_intersections_of_every_arc_with_every_ridge() -> None:
    s = _sketch(
        ridges=[[[50, 70], [50, 0]], [[100, 70], [150, 20], [150, 0]]],
        arcs=[[[0, 60], [200, 60]], [[40, 10], [60, 10]], [[0, 5], [10, 5]]],
    )
    i = find_intersections(s)
    assert i.arc.tolist() == [0, 0, 1]
    assert i.ridge.tolist() == [0, 1, 0]
    np.testing.assert_allclose(np.c_[i.x, i.y], [[50, 60], [110, 60], [50, 10]])


def test_shared_vertices_and_end_points_count_once_and_parallel_never() -> None:
    s = _sketch(
        ridges=[[[50, 70], [50, 40], [50, 0]], [[80, 70], [80, 0]]],
        arcs=[
            [[40, 30], [50, 40], [60, 30]],  # touches ridge 0 at a vertex of both polylines
            [[70, 20], [80, 20]],  # ends on ridge 1
            [[80, 60], [80, 50]],  # collinear with ridge 1: no crossing
        ],
    )
    i = find_intersections(s)
    assert i.arc.tolist() == [0, 1]
    np.testing.assert_allclose(np.c_[i.x, i.y], [[50, 40], [80, 20]])
    assert len(find_intersections(_sketch([], [[[0, 0], [1, 1]]]))) == 0


def test_an_arc_crossing_a_ridge_three_times_gives_three_points_in_arc_order() -> None:
    s = _sketch(ridges=[[[20, 70], [80, 10]]], arcs=[[[10, 40], [50, 60], [60, 20], [70, 40]]])
    i = find_intersections(s)
    np.testing.assert_allclose(i.x + i.y, 90.0)  # all on the ridge x + y = 90
    np.testing.assert_allclose(i.x, [10 + 80 / 3, 50 + 20 / 3, 60 + 10 / 3])


# --- placement formulas ------------------------------------------------------------------


def test_main_ellipses_follow_the_formulas_exactly() -> None:
    # ridges 0 and 1 reach the bottom quarter (y >= 52.5), ridge 2 does not: A_m = 200 / 2
    s = _sketch(
        ridges=[[[50, 70], [50, 0]], [[150, 69], [150, 0]], [[100, 40], [100, 0]]],
        arcs=[[[0, 60], [200, 60]], [[40, 30], [60, 30]], [[140, 6], [160, 6]]],
    )
    lay = sketch_ellipses(s, REGION, SEG, rng=np.random.default_rng(1))
    pts = np.c_[lay.points.x, lay.points.y]
    np.testing.assert_allclose(pts, [[50, 60], [150, 60], [50, 30], [150, 6]])
    assert lay.n_main == 4
    main = lay.shapes
    a = np.maximum(0.5 * 100.0 - 0.3 * (70.0 - pts[:, 1]), 20.0)
    np.testing.assert_allclose(main.a[:4], a, rtol=1e-15)
    assert main.a[:4].tolist()[:3] == pytest.approx([47.0, 47.0, 38.0])
    assert main.a[3] == pytest.approx(30.8)
    e = np.sqrt(1 - (main.b[:4] / main.a[:4]) ** 2)
    assert ((e >= 0.45 - 1e-12) & (e <= 0.65 + 1e-12)).all()
    np.testing.assert_allclose(main.cx[:4], pts[:, 0])
    np.testing.assert_allclose(main.cy[:4], pts[:, 1] + main.b[:4])  # top touches P
    np.testing.assert_allclose(main.cy[:4] - main.b[:4], pts[:, 1])
    assert (main.angle[:4] == 0).all()


def test_semi_major_is_clamped_and_a_m_defaults_to_the_width() -> None:
    # no ridge reaches the bottom quarter: A_m = region width
    s = _sketch(ridges=[[[100, 40], [100, 0]]], arcs=[[[90, 30], [110, 30]]])
    lay = sketch_ellipses(s, REGION, SEG, rng=np.random.default_rng(0))
    assert lay.shapes.a[0] == pytest.approx(0.5 * 200 - 0.3 * 40)
    steep = replace(SEG, alpha=3.0, min_semi_major=12.5)
    lay = sketch_ellipses(s, REGION, steep, rng=np.random.default_rng(0))
    assert lay.shapes.a[0] == 12.5


def test_intersections_outside_the_region_place_no_ellipse() -> None:
    region = Region(0, 100, 20, 70, Initialization(), SEG)
    s = _sketch(
        ridges=[[[50, 70], [50, 0]], [[150, 70], [150, 0]]],
        arcs=[[[0, 60], [200, 60]], [[40, 10], [60, 10]]],
    )
    lay = sketch_ellipses(s, region, SEG, rng=np.random.default_rng(0))
    assert lay.n_main == 1
    assert (lay.points.x[0], lay.points.y[0]) == (50.0, 60.0)


# --- inserted narrow ellipses ------------------------------------------------------------

# four ridges in the bottom quarter: A_m = 50, a = 25 with alpha 0; e = 0.6: b = 20, 1.2 b = 24
GAP_SEG = replace(SEG, alpha=0.0, eccentricity=(0.6, 0.6))
B = 25.0 * np.sqrt(1 - 0.36)


def _gap_sketch(gaps: list[float]) -> Sketch:
    ridges = [[[x, 70.0], [x, 0.0]] for x in (25.0, 75.0, 125.0, 175.0)]
    arcs = []
    for k, gap in enumerate(gaps):
        x = 25.0 + 50.0 * k
        arcs += [[[x - 5, 65.0], [x + 5, 65.0]], [[x - 5, 65.0 - gap], [x + 5, 65.0 - gap]]]
    return _sketch(ridges, arcs)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_two_ellipses_are_inserted_exactly_when_the_gap_exceeds_1_2_b(seed: int) -> None:
    gaps = [1.2 * B - 0.01, 1.2 * B + 0.01, 1.2 * B + 20.0, 5.0]
    lay = sketch_ellipses(_gap_sketch(gaps), REGION, GAP_SEG, rng=np.random.default_rng(seed))
    assert lay.n_main == 8
    np.testing.assert_allclose(lay.shapes.b[:8], B)
    lower = lay.inserted_on
    assert lay.n_inserted == 4
    # the lower intersections (y = 65) of ridges 1 and 2
    assert sorted(lay.points.x[lower].tolist()) == [75.0, 75.0, 125.0, 125.0]
    assert (lay.points.y[lower] == 65.0).all()


def test_inserted_ellipses_sit_on_the_lower_one_along_its_tangent() -> None:
    gaps = [30.0, 40.0, 30.0, 35.0]
    lay = sketch_ellipses(_gap_sketch(gaps), REGION, GAP_SEG, rng=np.random.default_rng(7))
    s, n = lay.shapes, lay.n_main
    ins = slice(n, n + lay.n_inserted)
    assert lay.n_inserted == 8
    on = lay.inserted_on
    cx, cy, a, b = s.cx[on], s.cy[on], s.a[on], s.b[on]
    qx, qy = s.cx[ins], s.cy[ins]
    np.testing.assert_allclose(ellipse_distance(qx, qy, cx, cy, a, b), 1.0, rtol=1e-12)
    np.testing.assert_allclose(s.a[ins], 0.6 * a, rtol=1e-15)
    e = np.sqrt(1 - (s.b[ins] / s.a[ins]) ** 2)
    assert ((e >= 0.96 - 1e-9) & (e <= 0.98 + 1e-9)).all()
    # left then right of the lower ellipse's top, 30-60 degrees of parameter from it
    theta = np.arctan2((qy - cy) / b, (qx - cx) / a)
    delta = np.rad2deg(np.abs(theta + np.pi / 2))
    assert ((delta >= INSERT_DELTA_DEG[0] - 1e-9) & (delta <= INSERT_DELTA_DEG[1] + 1e-9)).all()
    assert (qx[0::2] < cx[0::2]).all() and (qx[1::2] > cx[1::2]).all()
    assert (qy < cy).all()
    tx, ty = ellipse_tangent(a, b, 0.0, theta)
    cross = np.cos(s.angle[ins]) * ty - np.sin(s.angle[ins]) * tx
    np.testing.assert_allclose(cross / np.hypot(tx, ty), 0.0, atol=1e-12)
    assert (np.abs(s.angle[ins]) <= np.pi / 2).all()
    # the upper-left one slopes up to the right (negative angle, y down), the other down
    assert (s.angle[ins][0::2] < 0).all() and (s.angle[ins][1::2] > 0).all()


def test_no_grain_is_left_out_and_sketch_ellipses_come_first() -> None:
    s = _gap_sketch([30.0, 10.0, 40.0, 30.0])
    lay = sketch_ellipses(s, REGION, SEG, rng=np.random.default_rng(3))
    first = lay.n_main + lay.n_inserted
    assert len(lay.shapes) > first
    assert (lay.shapes.angle[first:] == 0).all()
    assert ((lay.shapes.a[first:] >= 15) & (lay.shapes.a[first:] <= 30)).all()
    j, i = np.mgrid[0:70, 0:200]
    x, y = i.ravel() + 0.5, j.ravel() + 0.5
    sh = lay.shapes
    d = ellipse_distance(x[:, None], y[:, None], sh.cx, sh.cy, sh.a, sh.b, sh.angle)
    assert (d <= 1.0).any(axis=1).all()


def test_same_seed_same_layout() -> None:
    s = _gap_sketch([30.0, 10.0, 40.0, 30.0])
    one = sketch_ellipses(s, REGION, SEG, rng=np.random.default_rng(3)).shapes
    two = sketch_ellipses(s, REGION, SEG, rng=np.random.default_rng(3)).shapes
    for name in ("cx", "cy", "a", "b", "angle"):
        assert getattr(one, name).tobytes() == getattr(two, name).tobytes()
