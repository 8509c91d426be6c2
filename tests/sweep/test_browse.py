"""Records, filters, sorting and id prefixes over a real results folder."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

from sandpic.scene import SceneError
from sandpic.sweep.browse import find_run, open_results, parse_filter, records, select
from sandpic.sweep.store import Store


def test_records_hold_values_status_and_metrics(results: Store) -> None:
    rows = records(open_results(results.dataset))  # the dataset file names its folder
    assert [r["status"] for r in rows] == ["done", "done", "done", "failed"]
    assert rows[3]["error"] == "RuntimeError: boom" and rows[3]["wall_time"] is None
    assert rows[0]["physics.friction"] == 0.2 and rows[0]["seed"] == 1
    assert rows[0]["grains"] == 1200 and rows[0]["model"] == "heightfield"


def test_filters_and_sorting(results: Store) -> None:
    rows = records(results)
    keys = list(rows[0])
    high = select(rows, [parse_filter("physics.friction=0.5..", keys)])
    assert [r["physics.friction"] for r in high] == [0.9, 0.9]
    one = select(rows, [parse_filter("physics.friction=0.9", keys), parse_filter("seed=1", keys)])
    assert len(one) == 1 and one[0]["seed"] == 1
    assert [r["status"] for r in select(rows, [parse_filter("status=failed", keys)])] == ["failed"]
    ordered = select(rows, [], "wall_time", reverse=True)
    times = [r["wall_time"] for r in ordered[:3]]
    assert times == sorted(times, reverse=True) and ordered[3]["wall_time"] is None
    with pytest.raises(SceneError, match="unknown key 'frction'"):
        parse_filter("frction=1", keys)
    with pytest.raises(SceneError, match="a range needs numbers"):
        parse_filter("seed=a..b", keys)


def test_find_run_by_prefix(results: Store) -> None:
    full = records(results)[0]["id"]
    store, found = find_run(full[:6], [results.root])
    assert found == full and store.root == results.root
    with pytest.raises(SceneError, match="unknown run id"):
        find_run("ffffffffffffffff"[: len(full)], [results.root])
    with pytest.raises(SceneError, match="not a run id"):
        find_run("../x", [results.root])
    twin = full[:15] + ("0" if full[15] != "0" else "1")  # shares 15 digits with it
    shutil.copy(results.run_path(full), results.run_path(twin))
    with pytest.raises(SceneError, match=f"ambiguous prefix: {min(full, twin)}, {max(full, twin)}"):
        find_run(full[:15], [results.root])
    assert find_run(full, [results.root])[1] == full  # a whole id is never ambiguous


@pytest.mark.parametrize(
    "where",
    [
        "physics.friction=0.5..",
        "physics.friction=0.9",
        "physics.friction=..0.5",
        "seed=1",
        "status=failed",
        "status=done",
        "wall_time=0..",
        "grains=1200",
        "grains=1100..1300",
        "model=heightfield",
    ],
)
def test_columns_filter_as_records_do(results: Store, where: str) -> None:
    """The records' column filters (axes through the plan's index, metrics as arrays)
    keep exactly the records that testing each record keeps."""
    every = records(results)
    made = list(every)  # plain records: each one tested
    f = parse_filter(where, every.keys(), rows=every)
    assert f == parse_filter(where, every.keys(), rows=made)
    by_column = select(every, [f], "wall_time")
    assert by_column == select(made, [f], "wall_time")
    assert by_column  # every one of these keeps a run


def test_records_index_and_slice_as_a_list_does(results: Store) -> None:
    every = records(results)
    made = list(every)
    assert len(every) == len(made) == 4
    assert every[-1] == made[-1] and every[1:3] == made[1:3]
    with pytest.raises(IndexError):
        every[4]


def _records_from_plan_json(store: Store) -> list[dict]:
    """Every record, each run's values as plan.json has them (no dataset index)."""
    fresh = Store(store.root)
    fresh.dataset = store.root / "no-such.h5"  # so the plan comes from plan.json
    return list(records(fresh))


def test_browse_reads_the_plan_from_the_index_not_plan_json(results: Store) -> None:
    """While plan.json is the file the dataset was made from (inode, size, modification
    time), browsing takes the plan's axes and runs from the dataset's index: plan.json
    overwritten in place with as many bytes of nothing, its time set back, is not read."""
    expected = _records_from_plan_json(results)
    plan = results.plan_file
    st = plan.stat()
    text = plan.read_text()
    plan.write_text(" " * len(text))
    os.utime(plan, ns=(st.st_atime_ns, st.st_mtime_ns))
    assert list(records(Store(results.root))) == expected
    plan.write_text(text)  # a new modification time: plan.json is read again
    os.utime(plan, ns=(st.st_atime_ns, st.st_mtime_ns + 10**9))
    assert list(records(Store(results.root))) == expected
    plan.write_text(" " * len(text))
    with pytest.raises(SceneError, match=r"plan\.json: unreadable"):
        records(Store(results.root))


def test_a_sweep_with_set_zip_and_sampled_axes_browses_the_same_either_way(
    tmp_path: Path,
) -> None:
    from sandpic.sweep.plan import plan_sweep
    from sandpic.sweep.spec import load_sweep
    from tests.sweep.conftest import TINY

    (tmp_path / "tiny.toml").write_text(TINY)
    (tmp_path / "s.toml").write_text(
        'scene = "tiny.toml"\n[set]\n"physics.restitution" = 0.2\n'
        '[grid]\nseed = [1, 2]\n[zip.pair]\n"physics.friction" = [0.3, 0.6]\n'
        '"physics.packing" = [0.7, 0.8]\n'
        '[sample]\nmethod = "random"\ncount = 3\nseed = 5\n'
        '[sample.ranges]\n"physics.static_angle_deg" = [20.0, 40.0]\n'
    )
    plan = plan_sweep(load_sweep(tmp_path / "s.toml"))
    store = Store(tmp_path / "out")
    store.write_plan(plan)
    store.write_dataset()  # no run stored: every one missing
    from_index = list(records(Store(store.root)))
    assert from_index == _records_from_plan_json(store)
    assert [r["physics.restitution"] for r in from_index] == [0.2] * len(plan.runs)
    assert [r["seed"] for r in from_index] == [r.values["seed"] for r in plan.runs]
    assert {r["status"] for r in from_index} == {"missing"}
