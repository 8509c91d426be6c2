"""Sand in water (sandpic.physics.settling): each class sinks at its own speed."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from sandpic.physics.engines import ENGINES, make_engine
from sandpic.physics.release import Flights
from sandpic.physics.settling import settling_speed, sinking
from sandpic.physics.units import stepping
from sandpic.pipeline import run_scene
from sandpic.scene import parse_scene, scene_tree
from sandpic.sweep.plan import run_id

#: One segmentation cell of all four classes mixed (3 x 2 px tessellation cells of two
#: classes each), 1,200 grains poured once.
CELL: dict[str, Any] = {
    "seed": 1,
    "window": {"width": 60, "height": 60, "init_height": 20},
    "initialization": {
        "tessellation": "uniform",
        "cell_width": [3, 3],
        "cell_height": [2, 2],
        "dominant": 0.5,
    },
    "segmentation": {"semi_major": [200, 200]},
}


def _scene(**physics: Any) -> Any:
    return parse_scene({**CELL, "physics": physics})


def test_the_law_of_ferguson_and_church() -> None:
    # Stokes' law for a fine grain: w = R g D^2 / (18 nu)
    d, rho_s, rho_f, mu, g = 0.01, 2.65, 1.0, 1.0, 9.81
    stokes = (rho_s - rho_f) / rho_f * g * (d * 1e-3) ** 2 / (18 * 1e-6)
    assert settling_speed(d, rho_s, rho_f, mu, g) == pytest.approx(stokes, rel=0.01)
    # bigger and denser grains sink faster; a thicker fluid slows them
    base = settling_speed(0.2, 2.7, 0.998, 1.002, 9.81)
    assert settling_speed(0.4, 2.7, 0.998, 1.002, 9.81) > base
    assert settling_speed(0.2, 3.2, 0.998, 1.002, 9.81) > base
    assert settling_speed(0.2, 2.7, 0.998, 5.0, 9.81) < base
    # a coarse sand grain: the quadratic drag term matters (below Stokes' speed)
    stokes_coarse = 1.7 * 9.81 * (1e-3) ** 2 / (18 * 1e-6)
    assert settling_speed(1.0, 2.7, 1.0, 1.0, 9.81) < 0.5 * stokes_coarse


def test_the_fastest_class_keeps_the_step_limit() -> None:
    scene = _scene(settling="water")
    steps = stepping(scene)
    sink = sinking(scene, steps)
    assert sink is not None
    assert sink.terminal.max() == steps.terminal and sink.terminal[0] == steps.terminal
    assert sink.gravity[0] == steps.gravity
    assert sink.terminal[2] / sink.terminal[0] == pytest.approx(0.263, abs=0.002)
    buoyant = 1 - 0.998 / np.array([3.2, 2.7])
    assert sink.gravity[2] / sink.gravity[0] == pytest.approx(buoyant[1] / buoyant[0])
    assert sinking(_scene(), steps) is None
    thick = sinking(_scene(settling="water", fluid_viscosity=10.0), steps)
    # in a thick fluid drag goes as the speed (Stokes), w ~ R D^2: the ratio nears
    # (1.705 / 2.206) * (0.1 / 0.2)^2 = 0.193; in water drag slows the coarse grains more
    assert thick is not None
    assert 0.193 < thick.terminal[2] / thick.terminal[0] < 0.21


def test_uniform_is_the_scene_without_the_key() -> None:
    plain, uniform, water = _scene(), _scene(settling="uniform"), _scene(settling="water")
    assert "settling" not in scene_tree(uniform)["physics"]
    assert run_id(plain) == run_id(uniform) != run_id(water)
    assert run_id(_scene(settling="water", fluid_density=1.0)) != run_id(water)


@pytest.mark.parametrize(
    ("physics", "message"),
    [
        ({"settling": "air"}, "physics.settling: unknown settling law 'air'"),
        ({"fluid_density": 1.0}, 'physics.fluid_density: only with physics.settling = "water"'),
        ({"settling": "water", "fluid_viscosity": 0}, "physics.fluid_viscosity: must be > 0"),
    ],
)
def test_bad_settling_keys_are_refused_naming_the_key(physics: dict, message: str) -> None:
    with pytest.raises(ValueError, match=f"^<scene>: {message}"):
        _scene(**physics)


def test_a_fluid_denser_than_the_grains_is_refused() -> None:
    with pytest.raises(ValueError, match=r"physics\.fluid_density: 3 g/cm3 is not below"):
        run_scene(_scene(settling="water", fluid_density=3.0))


@pytest.mark.parametrize("engine", sorted(ENGINES))
def test_a_lone_grain_sinks_at_its_class_speed(engine: str) -> None:
    scene = _scene(settling="water", engine=engine)
    steps = stepping(scene)
    sink = sinking(scene, steps)
    assert sink is not None
    cls = np.array([0, 2])
    radius = np.asarray(scene.diameter_px())[cls] / 2
    mass = np.asarray(scene.grains.density)[cls] * np.pi * radius**2
    fall = (sink.terminal[cls], sink.gravity[cls])
    e = make_engine(scene, steps, radius, mass, fall=fall, engine=engine)
    e.add(np.array([0, 1]), np.array([15.0, 45.0]), np.array([1.0, 1.0]), np.zeros(2), np.zeros(2))
    e.step(3)
    *_, vy3 = e.state()
    assert vy3 == pytest.approx(3 * sink.gravity[cls], rel=1e-9)  # accelerating, own G
    e.step(400)
    _, _, y, _, vy = e.state()
    assert vy == pytest.approx(sink.terminal[cls], rel=1e-9)  # each at its own speed
    assert y[1] < y[0]  # the fine grain has fallen less far


def test_a_flight_of_each_class_is_that_class_flying_alone() -> None:
    scene = _scene(settling="water")
    sink = sinking(scene, stepping(scene))
    assert sink is not None
    cls = np.array([0, 2, 3])
    radius = np.asarray(scene.diameter_px())[cls] / 2
    both = Flights(sink.gravity[cls], sink.terminal[cls], 60, 0.1, radius)
    both.launch(np.arange(3), np.array([15.0, 30.0, 45.0]), np.ones(3), np.zeros(3), 0)
    bx, by, bvy, _ = both.at(250)
    for k, c in enumerate(cls.tolist()):
        alone = Flights(float(sink.gravity[c]), float(sink.terminal[c]), 60, 0.1, radius)
        alone.launch(np.array([k]), bx[k : k + 1], np.ones(1), np.zeros(1), 0)
        _, ay, avy, _ = alone.at(250)
        assert by[k] == ay[0] and bvy[k] == avy[0]
    assert bvy[1] == sink.terminal[2] < bvy[0] == sink.terminal[0]


def _fine_profile(model: str, settling: str, engine: str = "numba") -> tuple[np.ndarray, int]:
    """Share of fine grains (S3, S4) in each fifth of the pile's height, bottom up, and
    the solver's steps."""
    result = run_scene(_scene(model=model, settling=settling, engine=engine))
    height = CELL["window"]["height"] - result.deposit.y
    fine = result.grains.cls >= 2
    edges = np.quantile(height, np.linspace(0, 1, 6))
    fifth = np.clip(np.searchsorted(edges, height, side="right") - 1, 0, 4)
    return np.array([fine[fifth == k].mean() for k in range(5)]), result.deposit.steps


@pytest.mark.parametrize(
    ("model", "engine"),
    [
        ("heightfield", "numba"),
        ("surface_flow", "numba"),
        ("full", "numba"),
        ("three_layer", "numba"),
        ("bcre", "pymunk"),
    ],
)
def test_fine_grains_cap_the_layer_in_water_and_not_otherwise(model: str, engine: str) -> None:
    water, water_steps = _fine_profile(model, "water", engine)
    uniform, uniform_steps = _fine_profile(model, "uniform", engine)
    assert water[4] > 0.7 and water[0] < 0.25, water
    # surface_flow's rolling layer already sorts by size a little (0.31 here)
    assert water[4] - water[0] > (uniform[4] - uniform[0]) + 0.4, (water, uniform)
    if model not in ("heightfield", "surface_flow"):  # the fines take longer to fall
        assert water_steps > 1.3 * uniform_steps


def test_the_plan_counts_the_longer_fall_of_the_body_models() -> None:
    from sandpic.sweep.cost import (
        SECONDS_PER_GRAIN_OTHER,
        SECONDS_PER_RUN,
        WATER_COST,
        estimate_seconds,
    )

    scene = _scene(model="full")
    rest = SECONDS_PER_RUN + scene.window.width * scene.window.init_height * SECONDS_PER_GRAIN_OTHER
    uniform = estimate_seconds(scene) - rest
    water = estimate_seconds(_scene(model="full", settling="water")) - rest
    assert water == pytest.approx(WATER_COST * uniform)
    flat = _scene(model="heightfield")
    assert estimate_seconds(flat) == estimate_seconds(_scene(model="heightfield", settling="water"))
