"""Compatibility names: the synthetic scenarios as one module.

The code lives in one module per scenario (``coldstart``, ``probe``, ``grasp``, each with its
frozen parameters dataclass), ``streams`` (topics, the writer, ``Synthesis``, YAML), ``common``
(pieces the scenarios share) and ``synth`` (``synthesize``, the dispatch table). Importers
written against ``biotac_calib.sim.scenarios`` keep working through these re-exports.
"""

from __future__ import annotations

from biotac_calib.sim.coldstart import ColdstartParams, build_coldstart, coldstart
from biotac_calib.sim.common import (
    GRASP_COUPLING_PER_S,
    PROBE_COUPLING_PER_S,
    ROOM_C,
    ScenarioParams,
)
from biotac_calib.sim.grasp_scenario import GraspParams, build_grasp, grasp
from biotac_calib.sim.model import MODEL_VERSION
from biotac_calib.sim.probe import ProbeParams, ProbePlan, build_probe, probe
from biotac_calib.sim.synth import SCENARIO_TABLE, SCENARIOS, synthesize
from biotac_calib.sim.synth_recording import (
    APRILTAGS_ARRAY,
    BIOTAC,
    BIOTAC_ALL,
    CAMERA_FRAME,
    DEFAULT_RIG,
    FT_FRAME,
    RIG_TITLE,
    START_T_NS,
    SYNTH_FORMATS,
    TACTILE_TOPIC,
    TAG_TOPIC,
    TRUTH_DECIMALS,
    WRENCH_STAMPED,
    WRENCH_TOPIC,
    Synthesis,
    SynthResult,
    TagFrames,
    WrenchData,
    truth_yaml_text,
    write_synthesis,
)

__all__ = [
    "APRILTAGS_ARRAY",
    "BIOTAC",
    "BIOTAC_ALL",
    "CAMERA_FRAME",
    "DEFAULT_RIG",
    "FT_FRAME",
    "GRASP_COUPLING_PER_S",
    "MODEL_VERSION",
    "PROBE_COUPLING_PER_S",
    "RIG_TITLE",
    "ROOM_C",
    "SCENARIOS",
    "SCENARIO_TABLE",
    "START_T_NS",
    "SYNTH_FORMATS",
    "TACTILE_TOPIC",
    "TAG_TOPIC",
    "TRUTH_DECIMALS",
    "WRENCH_STAMPED",
    "WRENCH_TOPIC",
    "ColdstartParams",
    "GraspParams",
    "ProbeParams",
    "ProbePlan",
    "ScenarioParams",
    "SynthResult",
    "Synthesis",
    "TagFrames",
    "WrenchData",
    "build_coldstart",
    "build_grasp",
    "build_probe",
    "coldstart",
    "grasp",
    "probe",
    "synthesize",
    "truth_yaml_text",
    "write_synthesis",
]
