"""The writers: a job's Result -> files in a folder, one per job, for the commands and ``report``."""

from biotac_calib.outputs.run_outputs import (
    Written,
    temperature_calibration,
    with_sections,
    write_lab_temperature,
    write_replay_outputs,
    write_replay_table,
    write_sweep_outputs,
    write_temperature_outputs,
)

__all__ = [
    "Written",
    "temperature_calibration",
    "with_sections",
    "write_lab_temperature",
    "write_replay_outputs",
    "write_replay_table",
    "write_sweep_outputs",
    "write_temperature_outputs",
]
