"""Sweep cases: the grid file, the product of a grid and controllers, and each case's key (a hash of its inputs).

A :class:`Case` is a base configuration (nested dict, TOML layout), dotted-key
overrides (``{"scenario.speed": 6.0}``, see
:func:`hoist_mj.model.config_io.with_overrides`), a controller name and a
plant name.  Its :attr:`Case.key` hashes all of them, the record format and the
simulation's source code, so a result is reused (``resume``) only for the very
same inputs run by the very same code.

Grid files (:func:`load_grid`) are TOML::

    controllers = ["none", "fuzzy_skyhook", "pid"]
    plant = "prototype"            # optional, default prototype
    [grid]
    "scenario.speed" = [6.0, 9.0, 12.0]
    "fault.height" = [0.01, 0.02]

and the sweep runs the full product (grid keys in file order, then controllers).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hoist_mj.deprecation import renamed_keywords
from hoist_mj.errors import ParameterError
from hoist_mj.model.config_io import (
    check_override_key,
    config_to_dict,
    fault_indices,
    normalise_override,
    override_unit,
    parse_override_key,
    read_toml,
    resolve_file_value,
)
from hoist_mj.model.faults import KINDS
from hoist_mj.model.params import Config
from hoist_mj.sim.plants import PLANTS, check_plant
from hoist_mj.studies.cache_key import code_version, content_key, file_digests, files_read

#: Part of every case key: bump it when a record's content changes, so that
#: ``resume`` does not mix records of two formats in one table.
RECORD_VERSION = 2  # 2: status 'warning' and the record's 'warnings'


def check_key(key: str) -> None:
    """Refuse an override key that names no parameter (a typo, not a failing case): ``config_io``'s rule."""
    try:
        check_override_key(key)
    except ParameterError as exc:
        raise ParameterError(str(exc).replace("override key", "grid key", 1)) from None


def normalise(key: str, value: Any) -> Any:
    """``value`` as the config will hold it (9 -> 9.0 for a float field), so 9 and 9.0 are one case, one key."""
    return normalise_override(key, value)


def unit_of(key: str) -> str:
    """SI unit of the parameter a dotted key names (``"-"`` when it has none)."""
    return override_unit(key)


@dataclass(frozen=True)
class Case:
    """One run: ``base`` (nested config dict) + ``overrides`` + controller, on a plant.

    ``overrides`` is a tuple of ``(dotted key, value)`` pairs in grid order.
    ``key`` is a hash of all inputs: base included (resuming with another
    ``--config`` does not reuse old results) and the code (``code_version``).
    """

    base: dict
    overrides: tuple
    controller: str
    plant_kind: str = "prototype"
    code: str = dataclasses.field(default_factory=code_version)
    #: ``((path, SHA-256), ...)`` of the files the case reads, taken when the case is made.
    files: tuple = dataclasses.field(default=None, compare=False)

    def __post_init__(self) -> None:
        if self.files is None:
            object.__setattr__(self, "files", file_digests(files_read(self.base, self.overrides)))

    def __hash__(self) -> int:
        return hash(self.key)

    @property
    def plant(self) -> str:
        """Deprecated name of :attr:`plant_kind` (``plant`` is a plant object elsewhere)."""
        warnings.warn("Case.plant is deprecated, use Case.plant_kind", DeprecationWarning, stacklevel=2)
        return self.plant_kind

    @property
    def key(self) -> str:
        inputs = {"base": self.base, "overrides": sorted([k, v] for k, v in self.overrides),
                  "controller": self.controller, "plant": self.plant_kind, "record": RECORD_VERSION, "code": self.code}
        return content_key(inputs, self.files)

    def label(self) -> str:
        parts = [f"{k}={v!r}" for k, v in self.overrides] + [f"controller={self.controller}"]
        return ", ".join(parts)

    def point(self) -> tuple:
        """The grid point (override values) without the controller."""
        return tuple(v for _, v in self.overrides)


def field_names(kind: str) -> list[str]:
    """The TOML fields of fault kind ``kind``."""
    return [f.name for f in dataclasses.fields(KINDS[kind]) if f.metadata.get("toml", True)]


@renamed_keywords(plant="plant_kind")
def make_cases(base: Config, grid: dict[str, Sequence], controllers: Sequence[str],
               plant_kind: str = "prototype") -> list[Case]:
    """The full product of ``grid`` (dotted key -> values, in order) and ``controllers``."""
    check_plant(plant_kind)
    if not controllers:
        raise ParameterError("controllers = [] is invalid: allowed a non-empty list of controller names")
    check_controllers(controllers)  # unknown or repeated names, before the grid's own checks
    keys = list(grid)
    for k in keys:
        check_key(k)
        values = grid[k]
        if isinstance(values, str | bytes) or not isinstance(values, Sequence) or len(values) == 0:
            raise ParameterError(f"grid key {k!r} = {values!r} is invalid: allowed a non-empty list of values")
        bad = [v for v in values if isinstance(v, float) and not math.isfinite(v)]
        if bad:  # no parameter takes one, and a record would hold it as null: refuse it, named, now
            raise ParameterError(f"grid key {k!r} = {list(values)!r} is invalid: {bad[0]!r} is not a finite number")
    base_dict = config_to_dict(base)
    for k in keys:  # a grid key naming a fault (or a field) the config lacks fails every case: refuse it now
        section, index, name = parse_override_key(k)
        if section != "faults":
            continue
        if index >= len(base_dict["faults"]):
            raise ParameterError(f"grid key {k!r} is invalid: {fault_indices(len(base_dict['faults']))}")
        kind = base_dict["faults"][index]["kind"]
        kind_varied = any(parse_override_key(other)[1:] == (index, "kind") for other in keys)
        if name != "kind" and not kind_varied and name not in field_names(kind):
            raise ParameterError(f"grid key {k!r} is invalid: faults[{index}] is a {kind} fault, which has no "
                                 f"{name!r}; allowed: {', '.join(field_names(kind))} (or vary faults.{index}.kind)")
    cases = []
    for combo in itertools.product(*(grid[k] for k in keys)):
        ov = tuple((k, normalise(k, v)) for k, v in zip(keys, combo, strict=True))
        for c in controllers:
            cases.append(Case(base_dict, ov, c, plant_kind))
    keys_seen = [c.key for c in cases]
    if len(set(keys_seen)) != len(keys_seen):
        raise ParameterError("the grid has repeated values: each case must be unique (check the [grid] lists)")
    return cases


def load_grid(path: str | Path) -> tuple[dict[str, list], list[str], str | None]:
    """Read a grid TOML: ``([grid] as dotted key -> list, controllers, plant or None)``.

    ``[grid]`` keys may be quoted dotted names (``"scenario.speed" = [...]``)
    or TOML dotted keys (``scenario.speed = [...]``, which TOML nests); both
    give the same grid.  ``controllers`` may sit at the top or in ``[grid]``.
    """
    path = Path(path)
    data = read_toml(path, "grid")
    base_dir = path.resolve().parent
    unknown = sorted(set(data) - {"grid", "controllers", "plant"})
    if unknown:
        raise ParameterError(f"{path}: unknown top-level key(s) {', '.join(map(repr, unknown))}; "
                             "allowed: [grid], controllers, plant")
    table = dict(data.get("grid", {}))
    controllers = data.get("controllers", table.pop("controllers", None))
    if "controllers" in table:
        table.pop("controllers")
    if controllers is None:
        raise ParameterError(f"{path}: no controllers = [...] list (e.g. controllers = [\"none\", \"fuzzy_skyhook\"])")
    if isinstance(controllers, str) or not isinstance(controllers, list) or not controllers:
        raise ParameterError(f"{path}: controllers = {controllers!r} is invalid: allowed a non-empty list of names")

    grid: dict[str, list] = {}

    def flatten(prefix: str, obj: dict) -> None:
        for k, v in obj.items():
            dotted = f"{prefix}.{k}" if prefix else k
            if isinstance(v, dict):
                flatten(dotted, v)
            else:
                check_key(dotted)
                if not isinstance(v, list) or not v:
                    raise ParameterError(f"{path}: grid key {dotted!r} = {v!r} is invalid: allowed a non-empty list")
                if dotted.rpartition(".")[2] == "file":  # the one path rule: from the grid file's folder
                    v = [resolve_file_value(f, base_dir) for f in v]
                    missing = [f for f in v if not (isinstance(f, str) and Path(f).is_file())]
                    if missing:
                        raise ParameterError(f"{path}: grid key {dotted!r}: {missing[0]!r} is not a file; allowed "
                                             f"CSV files, a relative name read from {base_dir}")
                grid[dotted] = v

    flatten("", table)
    plant_kind = data.get("plant")
    if plant_kind is not None and plant_kind not in PLANTS:
        raise ParameterError(f"{path}: plant = {plant_kind!r} is invalid: allowed one of {PLANTS}")
    return grid, list(controllers), plant_kind


def check_controllers(names: Iterable[str]) -> None:
    """Refuse an unknown controller name before any case runs (the controller registry's one check)."""
    from controllers import check_names

    check_names(names)
