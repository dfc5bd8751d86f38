"""The generic save / load of ``SavedRun``: which entries and meta keys each kind of field
becomes, what loads back, and the refusal of a run of another format version.

The result classes' own layouts (the bytes of today's run folders) are pinned by
``test_run_roundtrip.py``, ``test_results_protocol.py`` and the report's tests; here a small
class of every kind of field shows the rules themselves.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import numpy.typing as npt
import pytest

from biotac_calib.core.errors import RecordingError
from biotac_calib.core.saved_runs import (
    SavedRun,
    dataclass_from_arrays,
    fields_to_arrays,
    load_run,
    save_run,
    saved_as,
)
from biotac_calib.options import ReplayOptions

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Item:
    name: str = field(metadata=saved_as(key=True))
    values: FloatArray
    count: int
    scale: float = field(metadata=saved_as(array=True))


@dataclass(frozen=True)
class Step:
    step: str
    seconds: float = field(default=0.0, metadata={"saved": False})


@dataclass(frozen=True)
class Inner:
    grid: FloatArray
    label: str


@dataclass(frozen=True)
class Demo(SavedRun):
    KIND: ClassVar[str] = "demo"

    t_s: FloatArray
    maybe: FloatArray | None
    errors: dict[str, FloatArray] = field(metadata=saved_as(name="err", order="err_order"))
    inner: Inner
    items: dict[str, Item] = field(metadata=saved_as(name="item", meta="items", order="order"))
    window: tuple[int, int]
    labels: dict[str, str] = field(metadata=saved_as(keys_like="items"))
    steps: list[Step]
    coded: complex = field(metadata=saved_as(codec=(lambda z: [z.real, z.imag],
                                                    lambda v: complex(v[0], v[1]))))
    lookup: dict[str, Any] = field(default_factory=dict, metadata=saved_as(order="lookup_order"))
    notes: list[str] = field(default_factory=list)
    options: ReplayOptions = field(default_factory=ReplayOptions)
    cache: dict[str, Any] = field(default_factory=dict, metadata={"saved": False})


def _demo() -> Demo:
    return Demo(t_s=np.arange(3.0), maybe=None,
                errors={"zeta": np.ones(2), "alpha": np.zeros(2)},
                inner=Inner(grid=np.linspace(0, 1, 3), label="g"),
                items={"b": Item("b", np.ones(1), 1, 0.5), "a": Item("a", np.zeros(2), 2, 1.5)},
                window=(1, 2), labels={"x": "last", "a": "A", "b": "B"},
                steps=[Step("x", 3.0)], coded=1 + 2j,
                lookup={"z": 1, "a": 2}, notes=["n"], options=ReplayOptions(sensors=("ff",)),
                cache={"big": object()})


def test_each_kind_of_field_has_its_entries_and_meta_keys() -> None:
    arrays, meta = _demo().to_arrays()
    assert sorted(arrays) == ["err/alpha", "err/zeta", "inner/grid", "item/a/scale",
                              "item/a/values", "item/b/scale", "item/b/values", "t_s"]
    assert arrays["item/a/scale"].shape == ()  # a scalar kept as a 0-d array
    assert meta == {"err_order": ["zeta", "alpha"], "inner": {"label": "g"},
                    "items": {"b": {"count": 1}, "a": {"count": 2}}, "order": ["b", "a"],
                    "window": [1, 2], "labels": {"x": "last", "a": "A", "b": "B"},
                    "steps": [{"step": "x"}], "coded": [1.0, 2.0],
                    "lookup": {"z": 1, "a": 2}, "lookup_order": ["z", "a"], "notes": ["n"]}


def test_a_saved_run_loads_back_with_its_orders_and_types(tmp_path: Path) -> None:
    run = _demo()
    run.save(tmp_path / "a")
    again = Demo.load(tmp_path / "a")
    assert again.maybe is None and again.cache == {}
    assert list(again.errors) == ["zeta", "alpha"] and list(again.items) == ["b", "a"]
    assert list(again.lookup) == ["z", "a"]
    assert list(again.labels) == ["b", "a", "x"]  # like items, the others after them
    assert again.items["a"] == Item("a", again.items["a"].values, 2, 1.5)
    assert isinstance(again.items["a"].scale, float) and again.window == (1, 2)
    assert again.steps == [Step("x")] and again.coded == 1 + 2j
    assert again.options == run.options and again.inner.label == "g"
    np.testing.assert_array_equal(again.inner.grid, run.inner.grid)
    again.save(tmp_path / "b")
    for name in ("results.npz", "options.yaml"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()


def test_a_field_with_a_default_may_be_missing_and_a_required_one_may_not(tmp_path: Path) -> None:
    arrays, meta = _demo().to_arrays()
    del meta["notes"], meta["lookup"], meta["lookup_order"]
    save_run(tmp_path / "old", kind="demo", arrays=arrays, meta=meta, options={})
    old = Demo.load(tmp_path / "old")
    assert old.notes == [] and old.lookup == {}
    del arrays["item/a/values"]
    save_run(tmp_path / "bad", kind="demo", arrays=arrays, meta=meta, options={})
    with pytest.raises(RecordingError, match=r"damaged or from another version \(no entry "
                                             r"'item/a/values'\)"):
        Demo.load(tmp_path / "bad")


def test_a_nested_dataclass_rebuilds_from_its_entries_alone() -> None:
    item = Item("ff", np.arange(2.0), 3, 0.25)
    arrays, meta = fields_to_arrays(item)
    assert sorted(arrays) == ["scale", "values"] and meta == {"count": 3}
    back = dataclass_from_arrays(Item, arrays, meta, key="ff")
    assert back.name == "ff" and back.count == 3 and back.scale == 0.25


@dataclass(frozen=True)
class Versioned(SavedRun):
    KIND: ClassVar[str] = "sweep"
    FORMAT: ClassVar[int] = 2

    x: FloatArray
    options: ReplayOptions = field(default_factory=ReplayOptions)


def test_a_run_of_another_format_version_is_refused_in_one_line(tmp_path: Path) -> None:
    Versioned(x=np.zeros(2)).save(tmp_path / "new")
    _, meta, _ = load_run(tmp_path / "new", kind="sweep")
    assert meta["format"] == 2
    assert Versioned.load(tmp_path / "new").x.shape == (2,)
    save_run(tmp_path / "old", kind="sweep", arrays={"x": np.zeros(2)}, meta={}, options={})
    with pytest.raises(RecordingError) as caught:
        Versioned.load(tmp_path / "old")
    message = str(caught.value)
    assert message == (f"{tmp_path / 'old' / 'results.npz'} holds a sweep run of format "
                       "version 0; this version of biotac-calib reads format 2; re-run "
                       "`biotac-calib sweep-exponent` to write it again")


@dataclass(frozen=True)
class Unsaved(SavedRun):
    KIND: ClassVar[str] = "demo"

    big: dict[str, Any] = field(metadata={"saved": False})


def test_a_field_kept_in_memory_only_needs_a_default() -> None:
    with pytest.raises(RuntimeError, match=r"Unsaved.big is not saved, so it needs a default"):
        Unsaved(big={}).to_arrays()
