"""Configs as TOML files: read (UTF-8), write, and apply dotted-key overrides.

TOML layout (every key optional, missing keys take the defaults)::

    [hoist]        # HoistParams field names
    m = 10000.0
    [scenario]     # Scenario field names (the faults have their own tables)
    speed = 9.0
    profile = "constant"   # or "trapezoid" with acceleration, deceleration, travel

    [[faults]]     # any number, each with its kind (hoist_mj.model.faults.KINDS)
    kind = "step"
    side = "A"
    position = 8.5
    height = 0.02

A single ``[fault]`` table (today's layout) is one fault, a step unless it
names another ``kind``; a file has either ``[fault]`` or ``[[faults]]``, and
neither means the default step.

One path rule for every TOML (configs, benchmark scenario files, sweep grids):
a relative ``file`` is read from the folder of the TOML file that names it,
never from the current folder (:func:`resolve_file_value`, :func:`resolve_files`).

Override keys (sweeps, :func:`with_overrides`): ``"hoist.m"``,
``"scenario.speed"``, ``"faults.0.height"`` (fault by index) and
``"fault.height"`` (the first fault, the only one of a ``[fault]`` file).
"""

from __future__ import annotations

import copy
import dataclasses
import re
import tomllib
from pathlib import Path
from typing import Any

from hoist_mj.errors import InputFileError, ParameterError, UserError
from hoist_mj.model.damper_dynamics import DamperDynamicsParams
from hoist_mj.model.faults import KINDS, fault_from_table, fault_to_table, field_type
from hoist_mj.model.params import Config, HoistParams, Scenario, check_config
from hoist_mj.model.sensors import SensorParams

#: TOML section -> the parameter class it fills (the one copy: sweeps read it too); faults are
#: ``[fault]`` (one) or ``[[faults]]`` (many), read by :mod:`hoist_mj.model.faults`.
SECTIONS = {"hoist": HoistParams, "scenario": Scenario, "damper": DamperDynamicsParams, "sensors": SensorParams}
#: The sections that are a field of the scenario (``Scenario.damper``, ``Scenario.sensors``).
_IN_SCENARIO = ("damper", "sensors")
#: Fields of the scenario that other tables fill, never keys of [scenario] itself.
_NESTED = ("faults", *_IN_SCENARIO)
_ALLOWED = ("[hoist]", "[scenario]", "[fault]", "[[faults]]", "[damper]", "[sensors]")


def coerce_value(cls: type, name: str, value: Any) -> Any:
    """``value`` for field ``name`` of ``cls`` as TOML would mean it: 9 for a float field is 9.0.

    TOML writes 9 for 9.0; without this, 9 and 9.0 would be two values (two
    sweep cases).  Anything else is returned as given (the parameter objects
    validate it).
    """
    default = next(f for f in dataclasses.fields(cls) if f.name == name).default
    if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    return value


def scalar_fields(cls: type) -> list[str]:
    """The keys a TOML table of ``cls`` may hold (its fields, less the ones other tables fill)."""
    return [f.name for f in dataclasses.fields(cls) if f.name not in _NESTED]


def _from_table(cls: type, table: dict, section: str) -> Any:
    names = set(scalar_fields(cls))
    unknown = sorted(set(table) - names)
    if unknown:
        raise ParameterError(
            f"unknown key(s) {', '.join(repr(k) for k in unknown)} in [{section}]; "
            f"allowed: {', '.join(sorted(names))}"
        )
    return cls(**{key: coerce_value(cls, key, value) for key, value in table.items()})


def _fault_tables(data: dict) -> list[tuple[str, dict]]:
    if "fault" in data and "faults" in data:
        raise ParameterError("a config has either one [fault] table or a [[faults]] array, not both")
    if "faults" in data:
        tables = data["faults"]
        if not isinstance(tables, list) or not all(isinstance(t, dict) for t in tables):
            raise ParameterError("faults must be an array of tables: [[faults]] with kind = ... in each")
        return [(f"faults[{i}]", t) for i, t in enumerate(tables)]
    table = data.get("fault", {})
    if not isinstance(table, dict):
        raise ParameterError("[fault] must be a table of key = value pairs")
    return [("[fault]", table)]


def resolve_file_value(value: Any, base_dir: str | Path | None) -> Any:
    """A ``file`` value as the path it means: relative to ``base_dir`` (the naming TOML's folder), absolute.

    Anything but a non-empty string is returned as given (the fault's own check refuses it).
    """
    if not isinstance(value, str) or not value.strip() or base_dir is None:
        return value
    path = Path(value).expanduser()
    return str((path if path.is_absolute() else Path(base_dir) / path).resolve())


def resolve_files(data: dict, base_dir: str | Path | None) -> dict:
    """A copy of ``data`` (config sections, TOML layout) with each fault table's ``file`` resolved
    against ``base_dir`` (:func:`resolve_file_value`)."""
    out = dict(data)
    if isinstance(out.get("fault"), dict) and "file" in out["fault"]:
        out["fault"] = {**out["fault"], "file": resolve_file_value(out["fault"]["file"], base_dir)}
    if isinstance(out.get("faults"), list):
        out["faults"] = [{**t, "file": resolve_file_value(t["file"], base_dir)} if isinstance(t, dict) and "file" in t
                         else t for t in out["faults"]]
    return out


def merge_sections(base: dict, over: dict) -> dict:
    """``over`` (a dict in the TOML layout) applied over ``base``: nested tables merged, everything else replaced.

    Neither argument is changed; the result shares nothing with them.
    """
    out = copy.deepcopy(base)
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merge_sections(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def config_from_dict(data: dict, base_dir: str | Path | None = None) -> Config:
    """Build a :class:`Config` from a nested dict shaped like the TOML file.

    ``base_dir``: the folder relative file names in fault tables are read from.
    """
    unknown = sorted(set(data) - {*SECTIONS, "fault", "faults"})
    if unknown:
        raise ParameterError(
            f"unknown section(s) {', '.join(repr(k) for k in unknown)}; allowed: {', '.join(_ALLOWED)}")
    for section in SECTIONS:
        if not isinstance(data.get(section, {}), dict):
            raise ParameterError(f"[{section}] must be a table of key = value pairs")
    hoist = _from_table(HoistParams, data.get("hoist", {}), "hoist")
    faults = tuple(fault_from_table(t, where, base_dir) for where, t in _fault_tables(data))
    scenario = _from_table(Scenario, dict(data.get("scenario", {})), "scenario")
    nested = {name: _from_table(SECTIONS[name], data.get(name, {}), name) for name in _IN_SCENARIO}
    scenario = dataclasses.replace(scenario, faults=faults, **nested)
    cfg = Config(hoist, faults, scenario)
    check_config(cfg)
    return cfg


def load_config(path: str | Path | None = None) -> Config:
    """Load a TOML file into (hoist, faults, scenario); ``None`` gives the defaults.

    Raises :class:`hoist_mj.errors.InputFileError` (a ``FileNotFoundError``-like
    ``OSError``) for a missing or unreadable file and ``ParameterError`` (a
    ``ValueError``) for a malformed file, an unknown key or an invalid value;
    every message starts with the file's name.
    """
    if path is None:
        return config_from_dict({})
    data = read_toml(path, "config")
    try:
        return config_from_dict(data, base_dir=Path(path).resolve().parent)
    except UserError as exc:  # a bad value, or a file it names (a profile): say which TOML named it
        raise type(exc)(f"{path}: {exc}") from None


def read_toml(path: str | Path, what: str = "TOML") -> dict:
    """Parse a TOML file read as UTF-8 (a leading byte-order mark is skipped), whatever the locale.

    A missing file, a folder, an unreadable file, text that is not UTF-8 or bad
    TOML syntax gets a one-line message naming the file.
    """
    if not str(path).strip():
        raise InputFileError(f"{what} file {str(path)!r}: empty path; allowed a TOML file")
    path = Path(path)
    if path.is_dir():
        raise InputFileError(f"{what} file {path}: is a folder; allowed a TOML file")
    if not path.exists():
        raise InputFileError(f"{what} file {path}: no such file")
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise InputFileError(f"{what} file {path}: cannot read: {exc.strerror or exc}") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ParameterError(f"{path}: not UTF-8 text (byte {exc.start}: {raw[exc.start:exc.start + 1]!r}); "
                             f"allowed a TOML file saved as UTF-8") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{path}: not valid TOML: {exc}") from None


def default_config() -> Config:
    """The reference hoist on the default scenario."""
    return load_config(None)


def _toml_value(value: Any) -> str:
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _section_objects(cfg: Config) -> list[tuple[str, Any]]:
    """(TOML section, parameter object) of ``cfg``, in file order."""
    sc = cfg.scenario
    return [("hoist", cfg.hoist), ("scenario", sc), ("damper", sc.damper), ("sensors", sc.sensors)]


def config_to_toml(cfg: Config) -> str:
    """Write the config as TOML that :func:`load_config` reads back (faults as ``[[faults]]``)."""
    lines = []
    for section, obj in _section_objects(cfg):
        lines.append(f"[{section}]")
        for f in dataclasses.fields(obj):
            if f.name in _NESTED:
                continue
            unit = f.metadata.get("unit", "-")
            lines.append(f"{f.name} = {_toml_value(getattr(obj, f.name))}  # {unit}: {f.metadata.get('doc', '')}")
        lines.append("")
    for fault in cfg.faults:
        lines.append("[[faults]]")
        meta = {f.name: f.metadata for f in dataclasses.fields(fault)}
        for key, value in fault_to_table(fault).items():
            m = meta.get(key, {})
            note = f"  # {m.get('unit', '-')}: {m.get('doc', '')}" if m else ""
            lines.append(f"{key} = {_toml_value(value)}{note}")
        lines.append("")
    return "\n".join(lines)


def save_config(cfg: Config, path: str | Path) -> None:
    """Write ``cfg`` as TOML (UTF-8) to ``path``, atomically."""
    from hoist_mj.io_safe import write_text

    write_text(path, config_to_toml(cfg))


_FAULT_KEY = re.compile(r"^faults\.(\d+)\.(\w+)$")


def parse_override_key(key: str) -> tuple[str, int | None, str]:
    """``(section, fault index or None, field)`` of an override key; refuses a malformed key.

    ``"hoist.m"`` -> ``("hoist", None, "m")``; ``"faults.2.height"`` -> ``("faults", 2, "height")``;
    ``"fault.height"`` -> ``("faults", 0, "height")`` (the first fault).
    """
    m = _FAULT_KEY.match(key)
    if m:
        return "faults", int(m.group(1)), m.group(2)
    section, _, name = key.partition(".")
    if section == "fault" and name and "." not in name:
        return "faults", 0, name
    if section in SECTIONS and name and "." not in name:
        names = scalar_fields(SECTIONS[section])
        if name not in names:
            raise ParameterError(f"override key {key!r} is invalid: [{section}] has no field {name!r}; "
                                 f"allowed: {', '.join(names)}")
        return section, None, name
    raise ParameterError(f"override key {key!r} is invalid: allowed 'hoist.<field>', 'scenario.<field>', "
                         "'damper.<field>', 'sensors.<field>', "
                         "'faults.<index>.<field>' or 'fault.<field>' (the first fault), e.g. 'hoist.m', "
                         "'scenario.speed', 'faults.0.height'")


def check_override_key(key: str) -> None:
    """Refuse an override key that can name no parameter (a typo), before any config is at hand."""
    section, _, name = parse_override_key(key)
    if section == "faults" and name != "kind" and field_type(name) is None:
        fields = sorted({f.name for cls in KINDS.values() for f in dataclasses.fields(cls)
                         if f.metadata.get("toml", True)})
        raise ParameterError(f"override key {key!r} is invalid: no fault kind has a field {name!r}; "
                             f"allowed: kind, {', '.join(fields)}")


def normalise_override(key: str, value: Any) -> Any:
    """TOML writes 9 for 9.0: make float fields floats, so that 9 and 9.0 are one value."""
    section, _, name = parse_override_key(key)
    if section == "faults":
        kind = field_type(name)
    else:
        kind = type(next(f.default for f in dataclasses.fields(SECTIONS[section]) if f.name == name))
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    return value


def override_unit(key: str) -> str:
    """Unit of the parameter an override key names (``"-"`` when it has none)."""
    section, _, name = parse_override_key(key)
    classes = KINDS.values() if section == "faults" else (SECTIONS[section],)
    for cls in classes:
        for f in dataclasses.fields(cls):
            if f.name == name:
                return f.metadata.get("unit", "-")
    return "-"


def with_overrides(cfg: Config, overrides: dict[str, Any]) -> Config:
    """Return ``cfg`` with dotted-key overrides (``{"hoist.m": 12000.0, "faults.1.height": 0.01}``) applied.

    Validation runs again on the new objects.
    """
    data = config_to_dict(cfg)
    for key, value in overrides.items():
        section, index, name = parse_override_key(key)
        if section == "faults":
            if index >= len(data["faults"]):
                raise ParameterError(f"override key {key!r} is invalid: {fault_indices(len(data['faults']))}")
            data["faults"][index][name] = value
        else:
            data[section][name] = value
    return config_from_dict(data)


def fault_indices(n: int) -> str:
    """What fault indices a config of ``n`` faults allows, for messages."""
    if n == 0:
        return "the config has no fault (allowed: add one, [fault] or [[faults]], to vary it)"
    return f"the config has {n} fault(s), allowed {'index 0' if n == 1 else f'indices 0-{n - 1}'}"


def config_to_dict(cfg: Config) -> dict:
    """Nested dict (TOML layout, faults as a list of tables) of a :class:`Config`."""
    out = {}
    for section, obj in _section_objects(cfg):
        out[section] = {name: getattr(obj, name) for name in scalar_fields(type(obj))}
    out["faults"] = [fault_to_table(f) for f in cfg.faults]
    return out
