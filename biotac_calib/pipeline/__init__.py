"""The preprocessing pipeline of thesis fig. 3.6: temperature -> EMA -> normalization -> calibration.

Import the stage you need from its module, or the whole pipeline from here.
"""

from biotac_calib.options.pipeline_config import DEFAULT_CONFIG, PipelineConfig
from biotac_calib.pipeline.replay import ReplayResult, contact_intervals, replay, replay_all

__all__ = ["DEFAULT_CONFIG", "PipelineConfig", "ReplayResult", "contact_intervals", "replay", "replay_all"]
