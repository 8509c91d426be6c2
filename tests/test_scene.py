"""Scene files: defaults, overrides, and one clear error per bad value."""

from __future__ import annotations

from pathlib import Path

import pytest
from PIL import Image

from sandpic.scene import PALETTES, SceneError, parse_scene
from sandpic.scene_file import apply_overrides, load_scene

SCENES = sorted((Path(__file__).parents[1] / "sweeps" / "scenes").glob("*.toml"))


def test_defaults_follow_the_paper() -> None:
    scene = parse_scene({})
    assert (scene.window.width, scene.window.height, scene.window.init_height) == (1000, 700, 350)
    assert scene.grains.density == (3.2, 3.2, 2.7, 2.7)
    assert scene.grains.fraction == (3 / 8, 3 / 8, 1 / 8, 1 / 8)
    assert scene.diameter_px() == pytest.approx((1.0, 1.0, 0.5, 0.5))
    assert (scene.physics.friction, scene.physics.restitution) == (0.4, 0.1)
    assert scene.colours == PALETTES["mountains"]
    (region,) = scene.regions
    assert (region.x0, region.x1, region.y0, region.y1) == (0, 1000, 0, 350)
    assert region.segmentation.eccentricity == (0.45, 0.65)
    assert region.segmentation.alpha == 0.3


def test_palettes_of_the_paper() -> None:
    assert PALETTES["sunset"] == ((10, 10, 10), (63, 63, 63), (198, 53, 59), (240, 182, 40))
    assert PALETTES["desert"][3] == (250, 140, 30)
    assert parse_scene({"colours": "desert"}).colours == PALETTES["desert"]


def test_regions_inherit_and_override() -> None:
    scene = parse_scene(
        {
            "segmentation": {"semi_major": [10, 20]},
            "regions": [
                {"y": [0, 100]},
                {"y": [100, 350], "segmentation": {"semi_major": [50, 60]}},
            ],
        }
    )
    assert [r.segmentation.semi_major for r in scene.regions] == [(10.0, 20.0), (50.0, 60.0)]
    assert scene.params["regions"][1]["segmentation"]["semi_major"] == [50.0, 60.0]


def test_overrides_reach_any_key() -> None:
    raw = apply_overrides(
        {"regions": [{}, {"y": [100, 350]}]},
        ["physics.friction=0.9", "regions.1.segmentation.semi_major=[5, 9]", "colours=sunset"],
        label="s.toml",
    )
    assert raw["physics"]["friction"] == 0.9
    assert raw["regions"][1]["segmentation"]["semi_major"] == [5, 9]
    assert raw["colours"] == "sunset"
    with pytest.raises(SceneError, match=r"s.toml: regions.7: no element 7"):
        apply_overrides({"regions": [{}]}, ["regions.7.x=[0, 1]"], label="s.toml")


@pytest.mark.parametrize(
    ("raw", "message"),
    [
        ({"physics": {"friction": -0.1}}, r"physics.friction: must be >= 0"),
        ({"physics": {"frixion": 0.1}}, r"physics.frixion: unknown key"),
        ({"physics": {"friction": "high"}}, r"physics.friction: must be a number"),
        ({"physics": {"friction": float("nan")}}, r"physics.friction: must be a finite number"),
        (
            {"physics": {"model": "magic"}},
            r"physics.model: unknown model 'magic'",
        ),
        ({"segmentation": {"eccentricity": [0.5, 1.0]}}, r"segmentation.eccentricity: must be < 1"),
        ({"segmentation": {"semi_major": [50, 10]}}, r"semi_major: must be \[low, high\]"),
        ({"window": {"width": 100.5}}, r"window.width: must be an integer"),
        ({"window": {"init_height": 800}}, r"window.init_height: must be < window.height"),
        ({"grains": {"fraction": [0.5, 0.5, 0.5, 0.5]}}, r"grains.fraction: must sum to 1"),
        ({"colours": "neon"}, r"colours: unknown palette 'neon'"),
        ({"rendering": {"mirror": 1}}, r"rendering.mirror: must be true or false"),
        ({"initialization": {"method": "halftone"}}, r"initialization.image: required"),
        ({"initialization": {"image": "nowhere.png"}}, r"initialization.image: file not found"),
        ({"regions": [{"y": [0, 200]}, {"y": [100, 350]}]}, r"regions.1: overlaps regions.0"),
        ({"regions": [{"x": [0, 2000]}]}, r"regions.0.x: must be whole pixels within 0..1000"),
        ({"seed": -3}, r"seed: must be >= 0"),
        ({"physics": {"step_fraction": 0.6}}, r"physics.step_fraction: must be <= 0.45"),
        (
            {"physics": {"model": "full", "iterations": 5, "engine": "pymunk"}},
            r"physics.iterations: must be >= 10 with physics.step_fraction = 0.45 on the pymunk "
            "engine, got 5",
        ),
        (
            {
                "physics": {
                    "model": "bcre",
                    "iterations": 4,
                    "step_fraction": 0.2,
                    "engine": "pymunk",
                }
            },
            r"must be >= 5 with .* = 0.2",
        ),
        ({"sead": 3}, r"sead: unknown key"),
    ],
)
def test_bad_values_name_the_key(raw: dict, message: str) -> None:
    with pytest.raises(SceneError, match=message) as info:
        parse_scene(raw, label="bad.toml", base=Path("/nonexistent"))
    text = str(info.value)
    assert text.startswith("bad.toml: ") and "\n" not in text


def test_unreadable_image_is_named(tmp_path: Path) -> None:
    (tmp_path / "broken.png").write_bytes(b"not a png at all")
    scene = tmp_path / "s.toml"
    scene.write_text('[initialization]\nmethod = "halftone"\nimage = "broken.png"\n')
    with pytest.raises(SceneError, match=r"s.toml: regions.0.initialization.image: cannot read"):
        load_scene(scene)


def test_relative_paths_resolve_against_the_scene_file(tmp_path: Path) -> None:
    Image.new("L", (10, 5), 128).save(tmp_path / "in.png")
    (tmp_path / "s.toml").write_text('[initialization]\nmethod = "halftone"\nimage = "in.png"\n')
    scene = load_scene(tmp_path / "s.toml")
    assert scene.regions[0].initialization.image == (tmp_path / "in.png").resolve()
    assert scene.source == tmp_path / "s.toml"


def test_bad_toml_is_one_line(tmp_path: Path) -> None:
    (tmp_path / "s.toml").write_text("[physics\nfriction = 0.4\n")
    with pytest.raises(SceneError, match=r"s.toml: not valid TOML") as info:
        load_scene(tmp_path / "s.toml")
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("path", SCENES, ids=[p.stem for p in SCENES])
def test_shipped_scenes_are_valid(path: Path) -> None:
    scene = load_scene(path)
    assert scene.regions and scene.params["seed"] == scene.seed


def test_fewer_iterations_are_accepted_with_a_smaller_step() -> None:
    assert parse_scene({"physics": {"iterations": 5, "step_fraction": 0.2}}).physics.iterations == 5


def test_three_layer_takes_its_own_defaults_unless_the_scene_sets_them() -> None:
    own = parse_scene({"physics": {"model": "three_layer", "engine": "pymunk"}}).physics
    assert (own.static_speed, own.iterations) == (1e-4, 30)
    paper = parse_scene({"physics": {"model": "full"}}).physics
    assert (paper.static_speed, paper.iterations) == (3e-5, 10)
    chosen = {"model": "three_layer", "static_speed": 3e-5, "iterations": 12}
    set_ = parse_scene({"physics": chosen}).physics
    assert (set_.static_speed, set_.iterations) == (3e-5, 12)
