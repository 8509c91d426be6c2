"""The registries of models and engines: each entry loads, and reading them loads no physics."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import fields

import pytest

from sandpic.physics import ENGINES, MODELS
from sandpic.registry import ANY_ENGINE
from sandpic.scene import MODEL_DEFAULT, PAPER_DEFAULTS, Physics, parse_scene


@pytest.mark.parametrize("name", sorted(MODELS))
def test_every_model_loads_its_deposit_function(name: str) -> None:
    assert callable(MODELS[name].load())
    assert MODELS[name].name == name


@pytest.mark.parametrize("name", sorted(ENGINES))
def test_every_engine_names_a_class(name: str) -> None:
    spec = ENGINES[name]
    module, _, cls = spec.target.partition(":")
    assert spec.name == name and isinstance(getattr(__import__(module, fromlist=[cls]), cls), type)


@pytest.mark.parametrize("name", sorted(MODELS))
def test_every_model_has_a_cost_on_every_engine(name: str) -> None:
    model = MODELS[name]
    expected = set(ENGINES) if model.engine else {ANY_ENGINE}
    assert set(model.cost) == expected
    for engine in ENGINES:
        a, _ = model.cost_on(engine)
        assert a > 0


def test_a_model_may_set_only_the_keys_left_to_models() -> None:
    """Every key a model defaults is a :data:`MODEL_DEFAULT` field with a paper's value."""
    left = {f.name for f in fields(Physics) if f.default is MODEL_DEFAULT}
    assert left == set(PAPER_DEFAULTS)
    for model in MODELS.values():
        assert set(model.defaults) <= left, model.name
        for engine, own in model.engine_defaults.items():
            assert engine in ENGINES and set(own) <= left, (model.name, engine)


@pytest.mark.parametrize("engine", sorted(ENGINES))
@pytest.mark.parametrize("name", sorted(MODELS))
def test_a_scene_built_in_python_gets_the_defaults_of_one_read_from_a_file(
    name: str, engine: str
) -> None:
    from_file = parse_scene({"physics": {"model": name, "engine": engine}}).physics
    built = Physics(model=name, engine=engine)
    for key, paper in PAPER_DEFAULTS.items():
        expected = MODELS[name].defaults_on(engine).get(key, paper)
        assert getattr(from_file, key) == getattr(built, key) == expected, key


def test_three_layer_takes_its_iterations_from_its_engine() -> None:
    """30 on pymunk (deep heaps squeezed with fewer), 10 on numba (none squeezed at 10)."""
    on = {e: parse_scene({"physics": {"model": "three_layer", "engine": e}}) for e in ENGINES}
    assert {e: s.physics.iterations for e, s in on.items()} == {"pymunk": 30, "numba": 10}


def test_a_key_given_wins_over_the_model_default() -> None:
    raw = {"physics": {"model": "three_layer", "iterations": 12}}
    assert parse_scene(raw).physics.iterations == 12
    assert Physics(model="three_layer", iterations=12).iterations == 12


def test_engine_checks_apply_to_the_body_models_only() -> None:
    """pymunk needs 10 iterations at the largest step; the heightfield model has no solver."""
    raw = {"physics": {"iterations": 3, "engine": "pymunk"}}
    assert parse_scene({"physics": {**raw["physics"], "model": "heightfield"}}).physics
    with pytest.raises(ValueError, match=r"physics\.iterations: must be >= 10"):
        parse_scene({"physics": {**raw["physics"], "model": "full"}})


def test_an_unknown_engine_is_named() -> None:
    with pytest.raises(ValueError, match=r"physics\.engine: unknown engine 'havok' \(known: "):
        parse_scene({"physics": {"engine": "havok"}})


@pytest.mark.parametrize("module", ["sandpic.sweep.plan", "sandpic.scene", "sandpic"])
def test_planning_and_reading_scenes_load_no_physics(module: str) -> None:
    """Importing the planner (or scenes, or the package) loads no engine, scipy or render."""
    code = (
        f"import sys, {module}; "
        "print(sorted({m.split('.')[0] for m in sys.modules} & {'pymunk', 'scipy', 'numba'})"
        " + sorted(m for m in sys.modules if m.startswith(('sandpic.render', "
        "'sandpic.physics.engines.', 'sandpic.physics.bodies', 'sandpic.segment'))))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
