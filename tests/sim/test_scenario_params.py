"""Scenario parameters: validation naming the field, defaults in one place, the dispatch table."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from biotac_calib.core.errors import OptionError, UsageError
from biotac_calib.sim import builtin, scenarios
from biotac_calib.sim.coldstart import ColdstartParams, build_coldstart, coldstart
from biotac_calib.sim.common import ScenarioParams
from biotac_calib.sim.grasp_scenario import GraspParams, build_grasp
from biotac_calib.sim.probe import ProbeParams, probe
from biotac_calib.sim.synth import SCENARIO_TABLE, SCENARIOS, scenario_params, synthesize
from biotac_calib.sim.synth_recording import Synthesis, truth_yaml_text


def test_scenario_argument_errors(tmp_path: Path) -> None:
    with pytest.raises(UsageError):
        synthesize("nope", tmp_path / "x.bag")
    with pytest.raises(UsageError):
        coldstart(tmp_path / "x.bag", fmt="zip")
    with pytest.raises(UsageError):
        coldstart(tmp_path / "x.bag", minutes=-1)
    with pytest.raises(UsageError):
        probe(tmp_path / "x.bag", presses=0)
    with pytest.raises(UsageError):
        synthesize("probe", tmp_path / "x.bag", minutes=3)
    with pytest.raises(UsageError):
        coldstart(tmp_path / "x.bag", unplugged=("xx",))
    assert list(tmp_path.iterdir()) == []


BAD: list[tuple[type[ScenarioParams], str, Any]] = [
    (ColdstartParams, "seed", -1),
    (ColdstartParams, "seed", 1.5),
    (ColdstartParams, "seed", True),
    (ColdstartParams, "unplugged", ("toe",)),
    (ColdstartParams, "unplugged", "rf"),
    (ColdstartParams, "minutes", 0),
    (ColdstartParams, "minutes", 600.5),
    (ColdstartParams, "minutes", float("nan")),
    (ColdstartParams, "minutes", float("inf")),
    (ColdstartParams, "minutes", "3"),
    (ColdstartParams, "rate_hz", 0.5),
    (ColdstartParams, "rate_hz", 1001),
    (ProbeParams, "seed", -3),
    (ProbeParams, "presses", 0),
    (ProbeParams, "presses", 5001),
    (ProbeParams, "presses", 2.5),
    (ProbeParams, "presses", True),
    (ProbeParams, "sensor", "toe"),
    (ProbeParams, "rate_hz", 0),
    (ProbeParams, "wrench_rate_hz", float("nan")),
    (ProbeParams, "tag_rate_hz", -30.0),
    (ProbeParams, "on_before_s", -1.0),
    (ProbeParams, "on_before_s", float("inf")),
    (ProbeParams, "tag_noise_m", -0.001),
    (ProbeParams, "tag_noise_deg", 90.0),
    (ProbeParams, "tag_dropout", 1.0),
    (ProbeParams, "tag_dropout", -0.1),
    (ProbeParams, "ft_noise_n", -0.004),
    (GraspParams, "grasps", 0),
    (GraspParams, "grasps", 1001),
    (GraspParams, "unplugged", ("ff",)),
    (GraspParams, "unplugged", ("mf", "th")),
    (GraspParams, "rate_hz", 2000.0),
    (GraspParams, "on_before_s", float("nan")),
]


@pytest.mark.parametrize(("cls", "name", "value"), BAD,
                         ids=[f"{c.__name__}-{n}-{v!r}" for c, n, v in BAD])
def test_bad_value_raises_option_error_naming_the_field(cls: type[ScenarioParams], name: str,
                                                        value: Any) -> None:
    with pytest.raises(OptionError) as err:
        cls(**{name: value})
    assert err.value.parameter == name
    assert str(err.value).startswith(f"`{name}` ")
    assert "--" not in str(err.value)  # library messages never name a flag


def test_probed_sensor_must_be_plugged() -> None:
    with pytest.raises(OptionError) as err:
        ProbeParams(sensor="rf", unplugged=("rf",))
    assert err.value.parameter == "sensor"
    assert ProbeParams(sensor="rf", unplugged=("ff",)).sensor == "rf"


def test_edge_values_are_accepted() -> None:
    ColdstartParams(minutes=600, rate_hz=1)
    ColdstartParams(minutes=0.001, rate_hz=1000.0)
    ProbeParams(presses=1, tag_noise_m=0.0, tag_noise_deg=0.0, tag_dropout=0.0, ft_noise_n=0.0,
                on_before_s=0.0)
    GraspParams(grasps=1000, on_before_s=0)


def test_params_are_frozen_keyword_only_and_hold_unplugged_as_a_tuple() -> None:
    p = GraspParams(seed=2, unplugged=["lf", "rf"])
    assert p.unplugged == ("lf", "rf")
    assert hash(p) == hash(GraspParams(seed=2, unplugged=("lf", "rf")))
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.seed = 3  # type: ignore[misc]
    with pytest.raises(TypeError):
        ColdstartParams(1)  # type: ignore[call-arg]
    with pytest.raises(TypeError):
        ProbeParams(pressses=3)  # type: ignore[call-arg]


def test_dispatch_table_covers_the_scenarios() -> None:
    assert tuple(SCENARIO_TABLE) == SCENARIOS
    assert set(builtin.SAMPLE_KINDS) == set(SCENARIOS)
    for name, entry in SCENARIO_TABLE.items():
        assert issubclass(entry.params, ScenarioParams)
        field_names = {f.name for f in dataclasses.fields(entry.params)}
        assert entry.size_field in field_names
        assert entry.size_option in ("minutes", "presses")
        assert set(builtin.SAMPLE_SPECS[name]) <= field_names
    small: dict[str, ScenarioParams] = {
        "coldstart": ColdstartParams(minutes=0.02),
        "probe": ProbeParams(presses=1),
        "grasp": GraspParams(grasps=1),
    }
    for name, entry in SCENARIO_TABLE.items():
        syn = entry.build(small[name])
        assert isinstance(syn, Synthesis) and syn.scenario == name
        assert syn.truth["scenario"] == name


def test_synthesize_defaults_are_the_dataclass_defaults() -> None:
    assert scenario_params("coldstart") == ColdstartParams()
    assert scenario_params("probe") == ProbeParams()
    assert scenario_params("grasp") == GraspParams()
    assert ColdstartParams().minutes == 45.0 and ProbeParams().presses == 200
    assert GraspParams().grasps == 12
    assert scenario_params("coldstart", seed=4, minutes=2.0, unplugged=["rf"]) == ColdstartParams(
        seed=4, minutes=2.0, unplugged=("rf",))
    assert scenario_params("probe", presses=7) == ProbeParams(presses=7)
    assert scenario_params("grasp", seed=1, presses=3) == GraspParams(seed=1, grasps=3)


def test_synthesize_names_its_own_arguments(tmp_path: Path) -> None:
    with pytest.raises(OptionError) as err:
        synthesize("grasp", tmp_path / "g.bag", presses=0)
    assert err.value.parameter == "presses" and "(grasps)" in str(err.value)
    with pytest.raises(OptionError) as err:
        synthesize("coldstart", tmp_path / "c.bag", presses=3)
    assert err.value.parameter == "presses" and "`minutes`" in str(err.value)
    with pytest.raises(OptionError) as err:
        synthesize("grasp", tmp_path / "g.bag", minutes=1.0)
    assert err.value.parameter == "minutes" and "`presses`" in str(err.value)
    assert list(tmp_path.iterdir()) == []


def test_builder_takes_params_or_fields_alike() -> None:
    def same(a: Synthesis, b: Synthesis) -> bool:
        return (truth_yaml_text(a.truth) == truth_yaml_text(b.truth)
                and all(np.array_equal(a.counts[s].electrodes, b.counts[s].electrodes)
                        for s in a.counts))

    base = build_coldstart(ColdstartParams(seed=3, minutes=0.02))
    assert same(base, build_coldstart(seed=3, minutes=0.02))
    # fields replace those of the given parameters
    assert same(base, build_coldstart(ColdstartParams(seed=9, minutes=0.02), seed=3))
    g = build_grasp(GraspParams(seed=1, grasps=1))
    assert same(g, build_grasp(seed=1, grasps=1))


def test_old_module_reexports_the_public_names() -> None:
    from biotac_calib.sim import coldstart as cold_module
    from biotac_calib.sim import grasp_scenario as grasp_module
    from biotac_calib.sim import probe as probe_module
    from biotac_calib.sim import synth
    from biotac_calib.sim import synth_recording as streams

    for name in scenarios.__all__:
        assert hasattr(scenarios, name), name
    assert scenarios.probe is probe_module.probe and scenarios.build_probe is probe_module.build_probe
    assert scenarios.ProbePlan is probe_module.ProbePlan
    assert scenarios.coldstart is cold_module.coldstart and scenarios.grasp is grasp_module.grasp
    assert scenarios.synthesize is synth.synthesize and scenarios.SCENARIOS == SCENARIOS
    assert scenarios.write_synthesis is streams.write_synthesis
    assert scenarios.START_T_NS == streams.START_T_NS and scenarios.SYNTH_FORMATS == ("bag", "mcap")
