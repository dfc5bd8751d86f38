"""The calibration file (``calibration.yaml``, format ``biotac-calib/1``).

Layout::

    format: biotac-calib/1
    provenance: {tool, version, command_line, inputs: [{name, size, sha256}], time_window_ns,
                 utc, sections, history: [earlier provenance entries]}
    sensors:
      ff:
        temperature: {alpha: [19 floats], ...}
        contact: {...}            # written by other commands, kept as is

Sections are generic mappings; only the ones this module knows (``temperature``) are checked
beyond that. Saving merges into an existing file section by section, so every command keeps
what the others wrote. Keys are sorted and floats written with 9 significant digits, so the
same calibration gives the same bytes.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from biotac_calib.core.errors import CalibrationFileError
from biotac_calib.core.yamlio import dump_yaml, load_yaml, to_plain, yaml_error_text
from biotac_calib.ingest.recording import FINGERS

FORMAT = "biotac-calib/1"
"""The only format this version reads and writes."""
SIGNIFICANT_DIGITS = 9
LAB_FINGERS: tuple[str, ...] = FINGERS
"""Row order of the lab runtime's ``temperature_calibration.yaml`` (the Shadow hand's fingers)."""
_ELECTRODE_COUNTS = (19, 24)


@dataclass(frozen=True)
class Calibration:
    """A calibration: sections per sensor plus the provenance of the last write.

    Attributes:
        format: Always ``biotac-calib/1``.
        sensors: ``{sensor_id: {section_name: section}}``; sections are plain YAML data.
        provenance: Where the file came from (see ``make_provenance``); empty if never saved.
    """

    format: str = FORMAT
    sensors: dict[str, dict[str, Any]] = field(default_factory=dict)
    provenance: dict[str, Any] = field(default_factory=dict)

    def with_section(self, sensor_id: str, name: str, value: Any) -> Calibration:
        """A copy with ``sensors[sensor_id][name] = value`` (other sections unchanged)."""
        if not sensor_id or not isinstance(sensor_id, str):
            raise ValueError("sensor_id must be a non-empty string")
        if not name or not isinstance(name, str):
            raise ValueError("section name must be a non-empty string")
        value = _plain(value)
        _check_section(name, value, where=f"sensors.{sensor_id}.{name}")
        sensors = {sid: dict(sections) for sid, sections in self.sensors.items()}
        sensors.setdefault(sensor_id, {})[name] = value
        return replace(self, sensors=sensors)

    def section(self, sensor_id: str, name: str) -> Any | None:
        """``sensors[sensor_id][name]`` or None."""
        return self.sensors.get(sensor_id, {}).get(name)


def _plain(value: Any) -> Any:
    """Numpy values and tuples as plain Python data, floats rounded to fixed precision."""
    return to_plain(value, float_digits=SIGNIFICANT_DIGITS)


SECTION_CHECKS: dict[str, str] = {}
"""Validators of the sections other rooms write: section name -> ``"module:function"``, each
``function(value, *, where: str) -> None`` raising ``CalibrationFileError`` naming ``where`` and
the bad key. Imported only when a file has that section."""
SECTION_CHECKS["contact"] = "biotac_calib.calibration.sections.contact_section:check_contact_section"
SECTION_CHECKS["pdc"] = "biotac_calib.calibration.sections.pdc_section:check_pdc_section"
SECTION_CHECKS["electrodes"] = "biotac_calib.calibration.sections.electrodes_section:check_electrodes_section"
SECTION_CHECKS["learned"] = "biotac_calib.calibration.sections.learned_section:check_learned_section"


def _check_section(name: str, value: Any, *, where: str) -> None:
    if name in SECTION_CHECKS:
        import importlib

        module, func = SECTION_CHECKS[name].split(":")
        getattr(importlib.import_module(module), func)(value, where=where)
        return
    if name == "temperature":
        if not isinstance(value, Mapping) or "alpha" not in value:
            raise CalibrationFileError(f"{where} must be a mapping with an 'alpha' list")
        _alpha_array(value["alpha"], where=f"{where}.alpha")


def _alpha_array(raw: Any, *, where: str) -> npt.NDArray[np.float64]:
    if not isinstance(raw, list) or not all(
        isinstance(v, (int, float)) and not isinstance(v, bool) for v in raw
    ):
        raise CalibrationFileError(f"{where} must be a list of numbers")
    a = np.asarray(raw, dtype=np.float64)
    if a.shape[0] not in _ELECTRODE_COUNTS:
        raise CalibrationFileError(f"{where} has {a.shape[0]} values, expected 19 (or 24)")
    if not np.all(np.isfinite(a)):
        raise CalibrationFileError(f"{where} holds NaN or infinite values")
    return a


def _validate(data: Any, path: Path) -> Calibration:
    if not isinstance(data, Mapping):
        raise CalibrationFileError(f"{path} is not a biotac-calib calibration file (no mapping)")
    fmt = data.get("format")
    if fmt != FORMAT:
        got = "no format key" if fmt is None else f"format {fmt!r}"
        raise CalibrationFileError(
            f"{path} has {got}, expected {FORMAT!r}; write it with biotac-calib "
            "(e.g. fit-temperature -o FILE)"
        )
    sensors = data.get("sensors") or {}
    if not isinstance(sensors, Mapping):
        raise CalibrationFileError(f"{path}: 'sensors' must be a mapping of sensor ids")
    out: dict[str, dict[str, Any]] = {}
    for sid, sections in sensors.items():
        if not isinstance(sections, Mapping):
            raise CalibrationFileError(f"{path}: sensors.{sid} must be a mapping of sections")
        for name, value in sections.items():
            _check_section(str(name), value, where=f"{path}: sensors.{sid}.{name}")
        out[str(sid)] = {str(k): v for k, v in sections.items()}
    prov = data.get("provenance") or {}
    if not isinstance(prov, Mapping):
        raise CalibrationFileError(f"{path}: 'provenance' must be a mapping")
    return Calibration(format=FORMAT, sensors=out, provenance=dict(prov))


def load_calibration(path: str | Path) -> Calibration:
    """Read and validate a calibration file.

    Raises:
        CalibrationFileError: Missing, unreadable, not YAML, unknown format, bad sections.
    """
    import yaml

    p = Path(path)
    if p.is_dir():
        raise CalibrationFileError(
            f"{p} is a folder; give the calibration file, e.g. {p / 'calibration.yaml'}")
    if not p.exists():
        raise CalibrationFileError(f"calibration file {p} does not exist; make one with fit-temperature")
    if not p.is_file():  # a device or a FIFO: reading it would never end or block
        raise CalibrationFileError(f"calibration file {p} is not a regular file; give a "
                                   "calibration file")
    try:
        text = p.read_text(encoding="utf-8")
        data = load_yaml(text)
    except (OSError, UnicodeDecodeError) as exc:
        raise CalibrationFileError(f"cannot read calibration file {p}: {exc}") from None
    except yaml.YAMLError as exc:
        raise CalibrationFileError(f"calibration file {p}{yaml_error_text(exc)}") from None
    try:
        return _validate(data, p)
    except CalibrationFileError as exc:
        raise CalibrationFileError(_with_line(str(exc), p, text)) from None


def _with_line(message: str, path: Path, text: str) -> str:
    """``message`` with the line of the key it names (``<path>: sensors.ff.pdc.samples ...``)
    in the file, when the message names one and the file has it."""
    import re

    import yaml

    m = re.match(rf"{re.escape(str(path))}: ((?:[\w-]+\.)*[\w-]+)", message)
    if m is None or "(line " in message:
        return message
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError:
        return message
    line = None
    for key in m.group(1).split("."):
        if not isinstance(node, yaml.MappingNode):
            break
        hit = next(((k, v) for k, v in node.value if str(k.value) == key), None)
        if hit is None:
            break
        line, node = hit[0].start_mark.line + 1, hit[1]
    if line is None:
        return message
    head, sep, tail = message.partition(m.group(1))
    return f"{head}{sep} (line {line}){tail}"


def _dump(data: Any) -> str:
    return dump_yaml(data, float_digits=SIGNIFICANT_DIGITS, width=100)


def save_calibration(cal: Calibration, path: str | Path, *, provenance: Mapping[str, Any]) -> None:
    """Write ``cal`` to ``path`` atomically, merged into the file already there.

    Sections of the existing file that ``cal`` does not have are kept; sections ``cal`` has
    replace the file's. ``provenance`` becomes the file's provenance, with the names of the
    sections this write changed (``sections``) and the earlier entries under ``history``.

    Raises:
        CalibrationFileError: The existing file is not a valid calibration (left untouched).
    """
    from biotac_calib.core.files import atomic_write_text

    p = Path(path)
    old = load_calibration(p) if p.exists() else Calibration()
    sensors = {sid: dict(sections) for sid, sections in old.sensors.items()}
    changed: list[str] = []
    for sid, sections in cal.sensors.items():
        for name, value in sections.items():
            value = _plain(value)
            if sensors.get(sid, {}).get(name) != value:
                changed.append(f"{sid}.{name}")
            sensors.setdefault(sid, {})[name] = value
    prov = dict(_plain(dict(provenance)))
    prov["sections"] = sorted(changed)
    history = []
    if old.provenance:
        earlier = dict(old.provenance)
        history = list(earlier.pop("history", []) or [])
        history = [*history, earlier][-20:]
    if history:
        prov["history"] = history
    doc = {"format": FORMAT, "provenance": prov, "sensors": sensors}
    atomic_write_text(p, "# biotac-calib calibration (format biotac-calib/1)\n" + _dump(doc))


def _file_digest(path: Path) -> tuple[int, str]:
    h = hashlib.sha256()
    with path.open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return path.stat().st_size, h.hexdigest()


def input_record(path: Path) -> dict[str, Any]:
    """Name, size and sha256 of an input file, or of a bag folder (all its files).

    A folder's size is the sum of its files' sizes; its sha256 is taken over the sorted
    relative paths and each file's own sha256.
    """
    p = Path(path)
    if p.is_dir():
        h = hashlib.sha256()
        total = 0
        for f in sorted(x for x in p.rglob("*") if x.is_file()):
            size, digest = _file_digest(f)
            total += size
            h.update(f"{f.relative_to(p).as_posix()}\0{digest}\n".encode())
        return {"name": p.name, "size": total, "sha256": h.hexdigest(), "folder": True}
    if not p.is_file():
        raise CalibrationFileError(f"input {p} " + ("is not a regular file; give a recording "
                                                   "file or bag folder" if p.exists()
                                                   else "does not exist"))
    size, digest = _file_digest(p)
    return {"name": p.name, "size": size, "sha256": digest}


def _utc_now() -> str:
    """Now in UTC, or ``$SOURCE_DATE_EPOCH`` (reproducible-builds convention) when set, so a
    rerun on the same inputs can give byte-identical files."""
    epoch = os.environ.get("SOURCE_DATE_EPOCH")
    now = (_dt.datetime.fromtimestamp(int(epoch), _dt.timezone.utc) if epoch and epoch.isdigit()
           else _dt.datetime.now(_dt.timezone.utc))
    return now.strftime("%Y-%m-%dT%H:%M:%SZ")


def make_provenance(
    *,
    command_line: Sequence[str],
    inputs: Sequence[Path],
    time_window_ns: tuple[int, int] | None = None,
    options: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """Provenance of a calibration write.

    Args:
        command_line: The command as run (the tool's name and its arguments).
        inputs: Every file the command read: recordings or bag folders, rig and calibration
            files.
        time_window_ns: First and last sample time used (ns), if known.
        options: The job's resolved options (every default included), so a run can be
            repeated.

    Returns:
        ``{tool, version, command_line, inputs: [{name, size, sha256}], time_window_ns, utc,
        options}``.
    """
    from biotac_calib import __version__

    prov: dict[str, Any] = {
        "tool": "biotac-calib",
        "version": __version__,
        "command_line": [str(a) for a in command_line],
        "inputs": [input_record(Path(p)) for p in inputs],
        "utc": _utc_now(),
    }
    if time_window_ns is not None:
        prov["time_window_ns"] = [int(time_window_ns[0]), int(time_window_ns[1])]
    if options is not None:
        prov["options"] = dict(options)
    return prov


def check_calibration_target(path: Path, *, folder: Path | None = None,
                             names: tuple[str, str] = ("calibration", "output")) -> None:
    """Before the slow part of a command: ``folder`` (if given) can be created, ``path`` can
    be written, and a file already there is a calibration (the output merges into it).

    Args:
        path: The calibration file to write.
        folder: The command's output folder.
        names: How messages name ``path`` and ``folder``.
    """
    from biotac_calib.core.files import check_file_target, check_folder_target

    if folder is not None:
        check_folder_target(folder, option=names[1])
    check_file_target(path, option=names[0], example="calibration.yaml")
    if path.exists():
        load_calibration(path)


WRITERS = {"temperature": "fit-temperature", "contact": "sweep-exponent",
           "electrodes": "fit-electrodes", "pdc": "fit-pdc", "learned": "fit-learned"}
"""The command that writes each section."""


def require_section(cal: Calibration, sensor_id: str, name: str, *,
                    source: str = "the calibration file") -> Any:
    """``sensors.<sensor_id>.<name>``, or a one-line error naming the command that writes it.

    Raises:
        CalibrationFileError: The section is missing.
    """
    section = cal.section(sensor_id, name)
    if section is None:
        writer = WRITERS.get(name, "the command that fits it")
        raise CalibrationFileError(
            f"{source} has no {name} section for sensor {sensor_id}; write it with biotac-calib "
            f"{writer} (sensors with one: "
            f"{', '.join(s for s in cal.sensors if cal.section(s, name) is not None) or 'none'})")
    return section


def alpha_for(cal: Calibration, sensor_id: str) -> npt.NDArray[np.float64] | None:
    """The temperature coefficients of ``sensor_id`` (float64 vector) or None."""
    section = cal.section(sensor_id, "temperature")
    if section is None:
        return None
    return _alpha_array(section["alpha"], where=f"sensors.{sensor_id}.temperature.alpha")


NO_TEMPERATURE = ("the temperature stage passes the data through (run fit-temperature on this "
                  "hand's cold start and pass the file with `calibration`)")
"""What a command says for sensors it processes without temperature alphas: the same words
whether no file was given or the file has no temperature section."""


def _section_electrodes(name: str, value: Any) -> int | None:
    """How many electrodes a section was made for (None: it does not say)."""
    if not isinstance(value, Mapping):
        return None
    key = {"temperature": "alpha", "pdc": "newtons_per_count", "electrodes": "calibrated"}.get(name)
    if key is not None and isinstance(value.get(key), list):
        return len(value[key])
    return None


def check_electrode_counts(cal: Calibration, sensor_id: str, n_electrodes: int, *,
                           source: str = "the calibration file") -> None:
    """Refuse a section of ``sensor_id`` made for another electrode count (a BioTac SP's 24
    against a BioTac's 19).

    Raises:
        CalibrationFileError: Naming the section and both counts.
    """
    for name, value in sorted(cal.sensors.get(sensor_id, {}).items()):
        n = _section_electrodes(name, value)
        if n is not None and n != n_electrodes:
            raise CalibrationFileError(
                f"{source}: the {name} section of sensor {sensor_id} is for {n} electrodes, "
                f"but the recording's {sensor_id} has {n_electrodes}; fit it again on this "
                "sensor")


def temperature_alphas(cal: Calibration | None, electrodes: Mapping[str, int], *,
                       source: str = "the calibration file", subject: str = "the recording has"
                       ) -> tuple[dict[str, npt.NDArray[np.float64] | None], list[str]]:
    """The one rule for the temperature stage of a calibration given to any command.

    Args:
        cal: The calibration given (None: none).
        electrodes: The sensors the command processes -> their electrode counts.
        source: How messages name the file.
        subject: How messages introduce ``electrodes``' sensors.

    Returns:
        The alpha per sensor (None: passed through) and the notes to show: a file without
        any temperature section behaves exactly as no file (same alphas, same note), and
        sensors missing from a file that has some are named.

    Raises:
        CalibrationFileError: The file has temperature sections, but for other sensors only
            (another hand: both lists named), or a section of these sensors is for another
            electrode count.
    """
    ids = list(electrodes)
    fitted = sorted(sid for sid in (cal.sensors if cal else {}) if cal and
                    cal.section(sid, "temperature") is not None)
    if cal is not None:
        for sid in ids:
            check_electrode_counts(cal, sid, electrodes[sid], source=source)
    if cal is None or not fitted:
        return ({sid: None for sid in ids},
                [f"no temperature alpha for {', '.join(ids)}: {NO_TEMPERATURE}"] if ids else [])
    if ids and not set(ids) & set(fitted):
        raise CalibrationFileError(
            f"{source} has temperature coefficients for sensors {', '.join(fitted)}, but "
            f"{subject} {', '.join(ids)}: it is another hand's file; fit this hand's with "
            "fit-temperature on its cold start")
    alphas = {sid: alpha_for(cal, sid) for sid in ids}
    missing = [sid for sid, a in alphas.items() if a is None]
    return alphas, ([f"no temperature alpha for {', '.join(missing)} in {source}: "
                     f"{NO_TEMPERATURE}"] if missing else [])


def lab_prefix(cal: Calibration) -> str:
    """Id prefix of the hand (``""`` or ``lh_``) whose fingers have temperature fits.

    Raises:
        CalibrationFileError: No Shadow hand finger (ff mf rf lf th) has one.
    """
    fitted = [sid for sid in cal.sensors if cal.section(sid, "temperature")]
    for prefix in ("", "lh_"):
        if any(prefix + f in fitted for f in LAB_FINGERS):
            return prefix
    raise CalibrationFileError(
        f"no Shadow hand finger (ff mf rf lf th) among the fitted sensors "
        f"({', '.join(fitted) or 'none'}); the lab file holds one hand's five fingers"
    )


def export_lab_temperature(
    cal: Calibration, folder: str | Path, *, prefix: str = ""
) -> tuple[Path, list[str]]:
    """Write the lab runtime's ``temperature_calibration.yaml`` (key ``temperature_calibration``).

    Five rows of 19 alphas in finger order ff, mf, rf, lf, th (ids ``prefix + finger``, e.g.
    ``lh_`` for a left hand). Fingers without a fit get a row of zeros (no compensation) and
    are named in a comment at the top of the file and in the return value.

    Returns:
        (path written, fingers written as zeros).

    Raises:
        CalibrationFileError: No finger has a 19-electrode temperature fit.
    """
    from biotac_calib.core.files import atomic_write_text

    rows: list[list[float]] = []
    missing: list[str] = []
    for finger in LAB_FINGERS:
        a = alpha_for(cal, prefix + finger)
        if a is None or a.shape[0] != 19:
            rows.append([0.0] * 19)
            missing.append(finger)
        else:
            rows.append([float(v) for v in a])
    if len(missing) == len(LAB_FINGERS):
        have = ", ".join(cal.sensors) or "none"
        raise CalibrationFileError(
            f"no finger {prefix}ff..{prefix}th has a 19-electrode temperature fit (sensors: "
            f"{have}); the lab file is for a Shadow hand's BioTacs"
        )
    header = "# temperature_calibration: alpha per finger (ff mf rf lf th) and electrode (1..19)\n"
    if missing:
        header += f"# no fit for {', '.join(missing)}: rows of zeros (no compensation)\n"
    path = Path(folder) / "temperature_calibration.yaml"
    atomic_write_text(path, header + _dump({"temperature_calibration": rows}))
    return path, missing
