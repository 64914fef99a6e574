"""The dataset spec: a TOML file of the distributions every sample is drawn from, checked before anything runs.

Layout (``examples/dataset.toml`` is the documented default)::

    n = 2000                 # samples (--n overrides)
    seed = 0                 # --seed overrides
    shard_size = 20          # samples per Parquet shard: the unit of work and of --resume

    [segment]                # one sample = one trip segment on the prototype
    duration = 10.0          # s
    start_height = [20.0, 400.0]
    tail = 0.5               # s: the last fault is passed at least this long before the segment ends
    controller = { none = 1, passive_on = 1, fuzzy_skyhook = 1 }

    [motion]
    profile = { constant = 2, trapezoid = 1 }
    speed = [6.0, 12.0]

    [hoist]                  # any HoistParams field, a range or a value
    m = [10500.0, 13000.0]
    [sensors]                # SensorParams fields (not seed: drawn per sample)
    [damper]                 # DamperDynamicsParams fields

    [faults]
    count = [1, 4]           # faults per segment (integers, inclusive)
    spacing = 4.0            # m between two faults, on either guide
    side = { A = 1, B = 1 }
    [faults.step]            # one table per kind: its weight, its size fields, the share pointing away
    weight = 1
    height = [0.003, 0.02]   # m, magnitude
    away = 0.3

    [splits]
    train = 0.7
    validation = 0.15
    test = 0.15
    shift = 0.1              # share of all samples drawn from [shift] instead
    [shift]                  # dotted keys of this spec: values outside the ranges above
    "motion.speed" = [12.0, 15.0]

Value forms: a range ``[low, high]`` (drawn uniformly; ``low == high`` or a
plain number is a fixed value); a choice, a table of ``name = weight``
(weights >= 0, not all zero; a plain string is that one choice).  Everything
in SI units.  Every key is checked against the schema (:data:`SCHEMA`): an
unknown key, a misspelt one (the nearest allowed name is suggested), a NaN, a
range the quantity does not allow, weights summing to zero, fault sizes the
model cannot pass and faults that cannot fit in the shortest segment the spec
can draw are refused in one line naming the key, its value, its unit and what
is allowed.

Each ``[shift]`` range must lie outside the range of the same key above (it
may touch it), so the ``shift`` split measures how a detector generalises to
conditions it was not trained on.
"""

from __future__ import annotations

import dataclasses
import difflib
import hashlib
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hoist_mj.errors import ParameterError
from hoist_mj.io_safe import dumps
from hoist_mj.model.damper_dynamics import DamperDynamicsParams
from hoist_mj.model.faults import Bend, Bump, Gap, Ramp, Step
from hoist_mj.model.motion import HoistCycle
from hoist_mj.model.params import PROFILES, HoistParams, Scenario
from hoist_mj.model.sensors import VELOCITY_SOURCES, SensorParams, Sensors

#: Bumped when the files a spec produces change layout: part of every dataset's fingerprint.
FORMAT_VERSION = 2  # 2: records through hoist_mj.model.record (period-mean accelerations, no currents without dampers)
#: Largest ``n`` accepted: sample ids, shard lists and the disk estimate stay sane far below it.
MAX_SAMPLES = 10_000_000
#: Largest shard (samples): a shard is built in memory by one worker (~0.5 MB per 10 s sample).
MAX_SHARD_SIZE = 1000
#: m above the upper rollers at the segment's start before the first fault may begin.
START_MARGIN = 0.5
#: The labelled local fault kinds (distributed ones, random irregularity and surveys, are not labels).
FAULT_KINDS = {cls.kind: cls for cls in (Step, Bump, Gap, Bend, Ramp)}
#: Per kind: its size fields (the first is the one reported as ``size``) and the field giving its extent.
SIZE_FIELDS = {"step": ("height",), "bump": ("height", "length"), "gap": ("width",),
               "bend": ("amplitude", "length"), "ramp": ("height", "length")}
EXTENT_FIELD = {"step": None, "bump": "length", "gap": "width", "bend": "length", "ramp": "length"}
#: Kinds that can point away from the rollers (a negative offset); an open joint cannot.
SIGNED_KINDS = ("step", "bump", "bend", "ramp")
#: Kinds that leave the face displaced above them (their ``height`` adds to the face's offset).
DISPLACING_KINDS = ("step", "ramp")
#: Shortest faces the prototype reproduces today: it flattens bumps and bends shorter than about
#: 50 mm (its guide-face chords); a spec drawing below these lengths gets a warning.  The margin
#: (4x for bumps, 20x for bends) keeps the face well resolved until that is fixed.
PROTOTYPE_SHORTEST = {"bump": 0.2, "bend": 1.0}
SPLITS = ("train", "validation", "test")
ALL_SPLITS = (*SPLITS, "shift")


# --------------------------------------------------------------------------- the schema
@dataclass(frozen=True)
class Leaf:
    """One key of the spec: its form, unit, admissible values, default and meaning."""

    form: str  # "range", "int_range", "value", "int", "choice", "fraction", "weight"
    unit: str
    check: str  # "positive", "nonnegative", "any"
    doc: str
    default: Any = None  # None: required
    options: tuple = ()  # a choice's names

    def describe(self) -> str:
        what = {"range": "[low, high] or a number", "int_range": "[low, high] of integers or an integer",
                "value": "a number", "int": "an integer",
                "choice": f"a table of weights over {', '.join(self.options)} or one name",
                "fraction": "a number in [0, 1]", "weight": "a number >= 0"}[self.form]
        allowed = {"positive": " > 0", "nonnegative": " >= 0", "any": ""}[self.check]
        if self.form == "int":
            allowed = {"positive": " >= 1", "nonnegative": " >= 0", "any": ""}[self.check]
        return f"{what}{' (each' + allowed + ')' if allowed and self.form in ('range', 'int_range') else allowed}"


def _controllers() -> tuple[str, ...]:
    from controllers import NAMES

    return NAMES


def _from_fields(cls, skip=()) -> dict[str, Leaf]:
    out = {}
    default = cls.realistic() if hasattr(cls, "realistic") else cls()
    for f in dataclasses.fields(cls):
        if f.name in skip or "check" not in f.metadata:
            continue
        out[f.name] = Leaf("range", f.metadata["unit"], f.metadata["check"], f.metadata["doc"],
                           default=float(getattr(default, f.name)))
    return out


def _schema() -> dict[tuple[str, ...], Leaf]:
    s: dict[tuple[str, ...], Leaf] = {
        ("n",): Leaf("int", "-", "positive", "samples in the dataset (--n overrides)"),
        ("seed",): Leaf("int", "-", "nonnegative", "seed: sample i depends on (seed, i) only (--seed overrides)",
                        default=0),
        ("shard_size",): Leaf("int", "-", "positive", "samples per Parquet shard", default=20),
        ("segment", "duration"): Leaf("value", "s", "positive", "recorded time of each segment"),
        ("segment", "start_height"): Leaf("range", "m", "any", "height of the container's centre of mass at the "
                                          "segment's start", default=0.0),
        ("segment", "tail"): Leaf("value", "s", "nonnegative", "least time between the last roller leaving the "
                                  "last fault and the segment's end", default=0.5),
        ("segment", "controller"): Leaf("choice", "-", "any", "the damper controller running during the segment",
                                        options=_controllers()),
        ("motion", "profile"): Leaf("choice", "-", "any", "hoisting cycle: constant speed, or a trapezoid trip "
                                    "departing from rest at the segment's start", default={"constant": 1.0},
                                    options=PROFILES),
        ("motion", "speed"): Leaf("range", "m/s", "positive", "hoisting (cruise) speed"),
        ("motion", "acceleration"): Leaf("range", "m/s^2", "positive", "trapezoid: acceleration from rest",
                                         default=0.8),
        ("motion", "deceleration"): Leaf("range", "m/s^2", "positive", "trapezoid: deceleration to rest "
                                         "(default: the drawn acceleration)", default="acceleration"),
        ("motion", "travel"): Leaf("range", "m", "positive", "trapezoid: the trip's length from rest to rest (a "
                                   "trip longer than the segment covers is cut off in its cruise)", default=1000.0),
        ("faults", "count"): Leaf("int_range", "-", "nonnegative", "faults per segment"),
        ("faults", "spacing"): Leaf("value", "m", "nonnegative", "least distance between two faults (either guide)",
                                    default=1.0),
        ("faults", "side"): Leaf("choice", "-", "any", "guide carrying a fault", default={"A": 1.0, "B": 1.0},
                                 options=("A", "B")),
        ("splits", "train"): Leaf("fraction", "-", "any", "share of the in-range samples for training", default=0.7),
        ("splits", "validation"): Leaf("fraction", "-", "any", "share of the in-range samples for validation",
                                       default=0.15),
        ("splits", "test"): Leaf("fraction", "-", "any", "share of the in-range samples for testing", default=0.15),
        ("splits", "shift"): Leaf("fraction", "-", "any", "share of all samples drawn from [shift]", default=0.0),
    }
    for name, leaf in _from_fields(HoistParams).items():
        s[("hoist", name)] = dataclasses.replace(leaf, default=float(getattr(HoistParams(), name)))
    for name, leaf in _from_fields(SensorParams, skip=("seed",)).items():
        s[("sensors", name)] = leaf
    real = SensorParams.realistic()
    s[("sensors", "velocities")] = Leaf("choice", "-", "any", "velocities the controller sees: the plant's own "
                                        "or estimated from the sensors", default={real.velocities: 1.0},
                                        options=VELOCITY_SOURCES)
    for name, leaf in _from_fields(DamperDynamicsParams).items():
        s[("damper", name)] = leaf
    for kind, cls in FAULT_KINDS.items():
        meta = {f.name: f.metadata for f in dataclasses.fields(cls)}
        s[("faults", kind, "weight")] = Leaf("weight", "-", "nonnegative", f"relative frequency of {kind} faults",
                                             default=0.0)
        for fname in SIZE_FIELDS[kind]:
            doc = meta[fname]["doc"] + (" (magnitude; the sign comes from away)" if kind in SIGNED_KINDS
                                        and fname != "length" else "")
            s[("faults", kind, fname)] = Leaf("range", meta[fname]["unit"], "positive", doc)
        if kind in SIGNED_KINDS:
            s[("faults", kind, "away")] = Leaf("fraction", "-", "any", f"share of {kind} faults pointing away from "
                                               "the rollers (negative offset)", default=0.0)
    return s


SCHEMA = _schema()
SECTIONS = ("segment", "motion", "hoist", "sensors", "damper", "faults", "splits", "shift")
TOP_KEYS = ("n", "seed", "shard_size")


def dotted(path: tuple[str, ...]) -> str:
    return ".".join(path)


# --------------------------------------------------------------------------- parsing one value
def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _refuse(path: tuple[str, ...], value: Any, leaf: Leaf, why: str = "") -> ParameterError:
    unit = f" {leaf.unit}" if leaf.unit not in ("", "-") else ""
    return ParameterError(f"{dotted(path)} = {value!r}{unit} is invalid: {why + '; ' if why else ''}"
                          f"allowed {leaf.describe()}{unit if leaf.form in ('range', 'value') else ''}")


def _number_ok(x: float, check: str) -> bool:
    return math.isfinite(x) and {"positive": x > 0, "nonnegative": x >= 0, "any": True}[check]


def parse_value(path: tuple[str, ...], value: Any, leaf: Leaf) -> Any:
    """``value`` in its normal form (a range as ``[low, high]`` floats, a choice as ``{name: weight}``)."""
    if isinstance(leaf.default, str) and value == leaf.default:
        return value  # a key that names another (deceleration = "acceleration": the same draw)
    if leaf.form in ("range", "int_range"):
        pair = [value, value] if _is_number(value) else value
        if not (isinstance(pair, list) and len(pair) == 2 and all(_is_number(x) for x in pair)):
            raise _refuse(path, value, leaf)
        if leaf.form == "int_range":
            if not all(float(x).is_integer() for x in pair):
                raise _refuse(path, value, leaf, "not integers")
            pair = [int(x) for x in pair]
        else:
            pair = [float(x) for x in pair]
        if not all(_number_ok(float(x), leaf.check) for x in pair):
            raise _refuse(path, value, leaf)
        if pair[0] > pair[1]:
            raise _refuse(path, value, leaf, "low > high")
        return pair
    if leaf.form in ("value", "int", "fraction", "weight"):
        if not _is_number(value) or not _number_ok(float(value), leaf.check if leaf.form in ("value", "int")
                                                       else "nonnegative"):
            raise _refuse(path, value, leaf)
        if leaf.form == "fraction" and value > 1:
            raise _refuse(path, value, leaf)
        if leaf.form == "int":
            if not float(value).is_integer():
                raise _refuse(path, value, leaf, "not an integer")
            return int(value)
        return float(value)
    # a choice
    table = {value: 1.0} if isinstance(value, str) else value
    if not isinstance(table, dict) or not table:
        raise _refuse(path, value, leaf)
    unknown = [k for k in table if k not in leaf.options]
    if unknown:
        raise ParameterError(f"{dotted(path)}: unknown choice {unknown[0]!r}{_did_you_mean(unknown[0], leaf.options)}"
                             f"; allowed {', '.join(leaf.options)}")
    weights = {}
    for k in leaf.options:  # the schema's order: the draw does not depend on the file's order
        if k in table:
            w = table[k]
            if not _is_number(w) or not _number_ok(float(w), "nonnegative"):
                raise ParameterError(f"{dotted(path)}.{k} = {w!r} is invalid: allowed a weight, a number >= 0")
            weights[k] = float(w)
    total = sum(weights.values())
    if total <= 0:
        raise ParameterError(f"{dotted(path)} = {value!r}: the weights sum to zero; allowed weights >= 0 with a "
                             "positive sum")
    if not math.isfinite(total):  # the draw divides by the sum: inf would draw one name only
        raise ParameterError(f"{dotted(path)} = {value!r}: the weights sum to {total}; allowed "
                             "weights >= 0 with a finite positive sum (only their ratios matter)")
    return weights


def _did_you_mean(name: str, allowed) -> str:
    close = difflib.get_close_matches(str(name), list(allowed), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _default(path: tuple[str, ...], leaf: Leaf, values: dict) -> Any:
    d = leaf.default
    if isinstance(d, float | int) and not isinstance(d, bool) and leaf.form == "range":
        return [float(d), float(d)]
    if isinstance(d, dict):
        return dict(d)
    return d


# --------------------------------------------------------------------------- the spec
@dataclass(frozen=True)
class DatasetSpec:
    """A checked spec: every key of :data:`SCHEMA` in its normal form, plus the ``[shift]`` replacements.

    ``values`` maps a dotted key (``"motion.speed"``) to its value; ``shift``
    maps the keys ``[shift]`` replaces to their shifted values.  ``source``
    names the file (messages); ``warnings`` are printed by the command.
    """

    values: dict
    shift: dict
    source: str = "spec"
    warnings: tuple = field(default=(), compare=False)

    # -- access ----------------------------------------------------------
    @property
    def n(self) -> int:
        return self.values["n"]

    @property
    def seed(self) -> int:
        return self.values["seed"]

    @property
    def shard_size(self) -> int:
        return self.values["shard_size"]

    def resolved(self, shifted: bool) -> dict:
        """Every key's value for an in-range sample (``shifted=False``) or a ``shift`` sample."""
        return {**self.values, **self.shift} if shifted else dict(self.values)

    def kinds(self, shifted: bool = False) -> dict[str, float]:
        """Fault kind -> weight (kinds of weight 0 left out)."""
        v = self.resolved(shifted)
        return {k: v[f"faults.{k}.weight"] for k in FAULT_KINDS if v[f"faults.{k}.weight"] > 0}

    def with_overrides(self, n: int | None = None, seed: int | None = None) -> DatasetSpec:
        """The spec with ``--n`` / ``--seed`` from the command line, checked like the file's values."""
        values = dict(self.values)
        for key, value in (("n", n), ("seed", seed)):
            if value is not None:
                try:
                    values[key] = parse_value((key,), value, SCHEMA[(key,)])
                except ParameterError as exc:
                    raise ParameterError(f"--{exc}") from None
        out = dataclasses.replace(self, values=values)
        out._check_n()
        return out

    def as_dict(self) -> dict:
        """The normal form, nested like the file (``dataset.json`` and the card show it)."""
        nested: dict = {}
        for key, value in self.values.items():
            node = nested
            *head, last = key.split(".")
            for h in head:
                node = node.setdefault(h, {})
            node[last] = value
        nested["shift"] = dict(self.shift)
        return nested

    def fingerprint(self, code: str) -> str:
        """Hash of the normal form, the file format and the simulation ``code``: a folder's identity."""
        text = dumps({"spec": self.as_dict(), "format": FORMAT_VERSION, "code": code}, sort_keys=True,
                          separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def nominal(self) -> dict:
        """The centre of every range (and the heaviest choice): the plant a detector is told it watches."""
        out = {}
        for key, value in self.values.items():
            leaf = SCHEMA[tuple(key.split("."))]
            if value is None:  # a size field of a kind the spec does not draw
                continue
            if leaf.form == "range" and not isinstance(value, str):
                out[key] = 0.5 * (value[0] + value[1])
            elif leaf.form == "choice":
                out[key] = max(value, key=value.get)
            else:
                out[key] = value
        return out

    # -- checks ----------------------------------------------------------
    def _check_n(self) -> None:
        where = f"{self.source}: " if self.source else ""
        if self.n is not None and self.n > MAX_SAMPLES:
            raise ParameterError(f"{where}n = {self.n} is invalid: allowed an integer from 1 to {MAX_SAMPLES:,}")
        if self.shard_size > MAX_SHARD_SIZE:
            raise ParameterError(f"{where}shard_size = {self.shard_size} is invalid: allowed an integer from 1 to "
                                 f"{MAX_SHARD_SIZE} (a shard is built in one worker's memory)")


def _flatten(prefix: tuple[str, ...], table: dict, out: dict, where: str, leaf_paths: set) -> None:
    """Flatten nested tables to dotted paths, stopping at a schema leaf (a choice's table is its value)."""
    for k, v in table.items():
        path = (*prefix, *str(k).split("."))
        if path in leaf_paths:
            out[path] = v
        elif isinstance(v, dict):
            _flatten(path, v, out, where, leaf_paths)
        else:
            out[path] = v


def _unknown_key(path: tuple[str, ...], source: str, in_shift: bool = False) -> ParameterError:
    siblings = sorted({p[len(path) - 1] for p in SCHEMA if len(p) >= len(path) and p[:len(path) - 1] == path[:-1]})
    if path[:1] == ("faults",) and len(path) == 3 and path[1] not in FAULT_KINDS:
        return ParameterError(f"{source}: unknown fault kind {path[1]!r} in {'[shift] ' if in_shift else ''}[faults]"
                              f"{_did_you_mean(path[1], FAULT_KINDS)}; allowed {', '.join(FAULT_KINDS)} (random "
                              "irregularity and surveys are not labelled faults)")
    if not siblings and len(path) > 2:
        # A misspelt key whose value is a table (``controler = { none = 1 }``) flattens to a path under it: the
        # unknown name is the first one the schema does not know.
        known = max(k for k in range(1, len(path)) if any(p[:k] == path[:k] for p in SCHEMA))
        return _unknown_key(path[:known + 1], source, in_shift)
    section = f"[{dotted(path[:-1])}]" if len(path) > 1 else "the top level"
    if in_shift:
        section = f"[shift] ({section})"
    if not siblings:
        return ParameterError(f"{source}: unknown section [{path[0]}]{_did_you_mean(path[0], SECTIONS)}; allowed "
                              f"{', '.join(TOP_KEYS)}, [{'], ['.join(SECTIONS)}]")
    hint = " (drawn per sample from (seed, i))" if path == ("sensors", "seed") else ""
    return ParameterError(f"{source}: unknown key {path[-1]!r} in {section}{hint}"
                          f"{_did_you_mean(path[-1], siblings)}; allowed {', '.join(siblings)}")


def spec_from_dict(data: dict, source: str = "spec") -> DatasetSpec:
    """Check ``data`` (a parsed TOML spec) against :data:`SCHEMA`; raise ``ParameterError`` naming the first bad key."""
    if not isinstance(data, dict):
        raise ParameterError(f"{source}: a spec is a TOML table")
    for k, v in data.items():
        if k in SECTIONS and not isinstance(v, dict):
            raise ParameterError(f"{source}: [{k}] must be a table of key = value pairs, got {v!r}")
        if k not in SECTIONS and k not in TOP_KEYS:
            raise _unknown_key((k,), source)
    leaf_paths = set(SCHEMA)
    flat: dict[tuple[str, ...], Any] = {}
    _flatten((), {k: v for k, v in data.items() if k != "shift"}, flat, source, leaf_paths)
    for path in flat:
        if path not in SCHEMA:
            raise _unknown_key(path, source)
    values: dict[str, Any] = {}
    try:
        for path, leaf in SCHEMA.items():
            if flat.get(path) is not None:  # None: absent (the normal form's unused kinds)
                values[dotted(path)] = parse_value(path, flat[path], leaf)
            elif leaf.default is None and not (path[0] == "faults" and len(path) == 3):
                if path == ("n",):
                    values["n"] = None
                    continue
                raise ParameterError(f"{dotted(path)} is missing: allowed {leaf.describe()}"
                                     f"{' ' + leaf.unit if leaf.unit not in ('', '-') else ''} ({leaf.doc})")
            else:
                values[dotted(path)] = _default(path, leaf, values)
    except ParameterError as exc:
        raise ParameterError(f"{source}: {exc}") from None
    shift_flat: dict[tuple[str, ...], Any] = {}
    _flatten((), data.get("shift", {}), shift_flat, source, leaf_paths)
    shift = {}
    for path, value in shift_flat.items():
        if path not in SCHEMA:
            raise _unknown_key(path, source, in_shift=True)
        if path[0] in ("splits",) or path in (("n",), ("seed",), ("shard_size",), ("segment", "duration")):
            raise ParameterError(f"{source}: [shift] {dotted(path)}: cannot be shifted; allowed keys of [segment] "
                                 "(not duration), [motion], [hoist], [sensors], [damper], [faults]")
        try:
            shift[dotted(path)] = parse_value(("shift", *path), value, SCHEMA[path])
        except ParameterError as exc:
            raise ParameterError(f"{source}: {exc}") from None
    spec = DatasetSpec(values, shift, source)
    warnings = _check(spec)
    return dataclasses.replace(spec, warnings=tuple(warnings))


def load_spec(path: str | Path) -> DatasetSpec:
    """Read and check a spec file (see the module docstring)."""
    from hoist_mj.model.config_io import read_toml

    data = read_toml(path, "dataset spec")
    return spec_from_dict(data, source=str(path))


# --------------------------------------------------------------------------- cross-key checks
def _check(spec: DatasetSpec) -> list[str]:
    src = spec.source
    v = spec.values
    if v["n"] is not None:
        spec._check_n()
    fr = [v[f"splits.{s}"] for s in SPLITS]
    if abs(sum(fr) - 1.0) > 1e-9:
        raise ParameterError(f"{src}: splits train + validation + test = {sum(fr):g} is invalid: allowed shares "
                             "summing to 1 (shift is a share of all samples, apart)")
    if v["splits.shift"] >= 1.0:
        raise ParameterError(f"{src}: splits.shift = {v['splits.shift']!r} is invalid: allowed a share in [0, 1) "
                             "(the other splits need samples too)")
    if v["splits.shift"] > 0 and not spec.shift:
        raise ParameterError(f"{src}: splits.shift = {v['splits.shift']!r} needs a [shift] table saying what the "
                             "shift split changes (e.g. \"motion.speed\" = [12.0, 15.0])")
    if spec.shift and v["splits.shift"] == 0:
        raise ParameterError(f"{src}: a [shift] table with splits.shift = 0 is never drawn: set splits.shift > 0 "
                             "or remove [shift]")
    for key, value in spec.shift.items():
        leaf = SCHEMA[tuple(key.split("."))]
        base = v[key]
        if leaf.form in ("range", "int_range"):
            if value[0] < base[1] and value[1] > base[0] or value == base:
                raise ParameterError(f"{src}: [shift] {key} = {value} overlaps {key} = {base}: allowed a range "
                                     "outside it (touching at an end is fine)")
        elif value == base:
            raise ParameterError(f"{src}: [shift] {key} = {value!r} is the same as {key}: allowed another value")
    warnings: list[str] = []
    for shifted in (False, True) if spec.shift else (False,):
        label = "[shift] " if shifted else ""
        total = sum(spec.kinds(shifted).values())
        if not math.isfinite(total):
            raise ParameterError(f"{src}: {label}the fault kind weights sum to {total}: allowed weights >= 0 with "
                                 "a finite positive sum (only their ratios matter)")
        if not spec.kinds(shifted):
            if spec.resolved(shifted)["faults.count"][1] > 0:
                raise ParameterError(f"{src}: {label}the fault kind weights sum to zero: allowed at least one "
                                     f"[faults.KIND] with weight > 0 (KIND one of {', '.join(FAULT_KINDS)})")
        for kind in spec.kinds(shifted):
            for fname in SIZE_FIELDS[kind]:
                if spec.resolved(shifted).get(f"faults.{kind}.{fname}") is None:
                    leaf = SCHEMA[("faults", kind, fname)]
                    raise ParameterError(f"{src}: faults.{kind}.{fname} is missing: allowed [low, high] "
                                         f"{leaf.unit} ({leaf.doc})")
        _check_models(spec, shifted, label)
        warnings += _prototype_warnings(spec, shifted, label)
    return warnings


def _hoist_corners(vals: dict) -> list[HoistParams]:
    names = [p[1] for p in SCHEMA if p[0] == "hoist"]
    corners = []
    for end in (0, 1):
        kwargs = {n: vals[f"hoist.{n}"][end] for n in names}
        corners.append(HoistParams(**kwargs))
    return corners


def _check_models(spec: DatasetSpec, shifted: bool, label: str) -> None:
    """The extremes the spec can draw must make a valid plant, faults the rollers pass, and fit in the segment."""
    src = spec.source
    vals = spec.resolved(shifted)
    try:
        corners = _hoist_corners(vals)
        SensorParams(**{k.split(".")[1]: vals[k][1] for k in vals if k.startswith("sensors.")
                        and k != "sensors.velocities"}, velocities=max(vals["sensors.velocities"],
                                                                       key=vals["sensors.velocities"].get))
        DamperDynamicsParams(**{k.split(".")[1]: vals[k][1] for k in vals if k.startswith("damper.")})
    except ParameterError as exc:
        raise ParameterError(f"{src}: {label}the spec's extreme plant is invalid: {exc}") from None
    try:
        # The segment's duration against the control tick (the motion's own limits are the shortest segment's
        # check below), and the sensors sampled at that tick: a filter cut-off above the tick's Nyquist frequency
        # would fail every sample, not the spec.
        sc = segment_scenario("constant", vals["motion.speed"][1], vals["motion.acceleration"][1],
                              vals["motion.acceleration"][1], vals["motion.travel"][1], vals["segment.duration"],
                              start_height=vals["segment.start_height"][1])
        for end in (0, 1):
            Sensors(SensorParams(**{k.split(".")[1]: vals[k][end] for k in vals if k.startswith("sensors.")
                                    and k != "sensors.velocities"}), sc.control_period)
    except ParameterError as exc:
        raise ParameterError(f"{src}: {label}the spec's segment is invalid (segment.duration, [motion], [sensors]): "
                             f"{exc}") from None
    for kind in spec.kinds(shifted):
        cls = FAULT_KINDS[kind]
        biggest = {f: vals[f"faults.{kind}.{f}"][1] for f in SIZE_FIELDS[kind]}
        signs = (1.0, -1.0) if vals.get(f"faults.{kind}.away", 0.0) > 0 else (1.0,)
        for sign in signs:
            kwargs = {f: (sign * x if f != "length" and kind in SIGNED_KINDS else x) for f, x in biggest.items()}
            for hoist in corners:
                try:
                    cls(**kwargs).check_with(hoist)
                except ParameterError as exc:
                    raise ParameterError(f"{src}: {label}faults.{kind} can draw a fault the model cannot pass: "
                                         f"{exc}") from None
    # A face displaced by steps and ramps (at most the largest of their heights, draw.wander_limit) still
    # carries a bump or bend on top: the sum must leave the shoes off their end stops.
    kinds = spec.kinds(shifted)
    level = max((vals[f"faults.{k}.height"][1] for k in DISPLACING_KINDS if k in kinds), default=0.0)
    on_top = max([vals[f"faults.{k}.{SIZE_FIELDS[k][0]}"][1] for k in kinds if k not in DISPLACING_KINDS
                  and k != "gap"] + [level], default=0.0)
    travel = min(h.shoe_travel for h in corners)
    if level + on_top >= travel:
        raise ParameterError(f"{src}: {label}the faults can offset a face by up to {level + on_top:g} m (steps and "
                             f"ramps wander up to {level:g} m from the line, plus the largest size on top), allowed "
                             f"less than hoist.shoe_travel ({travel:g} m): the shoes would hit their end stops")
    count = vals["faults.count"][1]
    if count == 0:
        return
    duration, tail = vals["segment.duration"], vals["segment.tail"]
    if tail >= duration:
        raise ParameterError(f"{src}: segment.tail = {tail:g} s is invalid: allowed less than segment.duration "
                             f"({duration:g} s)")
    worst = min(covered_distance(profile, vals["motion.speed"][0], vals["motion.acceleration"][0],
                                 _deceleration_low(vals), vals["motion.travel"][0], duration, duration - tail)
                for profile in vals["motion.profile"] if vals["motion.profile"][profile] > 0)
    reach = max(h.l_h1 + h.l_h2 + 2.0 * h.roller_radius for h in corners) + START_MARGIN
    room = worst - reach
    extents = [vals[f"faults.{k}.{EXTENT_FIELD[k]}"][1] if EXTENT_FIELD[k] else 0.0 for k in spec.kinds(shifted)]
    need = count * max(extents) + (count - 1) * vals["faults.spacing"]
    if need > room:
        raise ParameterError(
            f"{src}: {label}the faults cannot fit in the segment: faults.count up to {count} of up to "
            f"{max(extents):g} m, {vals['faults.spacing']:g} m apart, need {need:g} m, and the shortest segment the "
            f"spec draws (speed {vals['motion.speed'][0]:g} m/s, duration {duration:g} s, tail {tail:g} s) leaves "
            f"{room:g} m between the rollers' start and end; allowed: a longer segment.duration, a higher "
            "motion.speed, fewer or shorter faults or a smaller faults.spacing")


def _deceleration_low(vals: dict) -> float:
    d = vals["motion.deceleration"]
    return vals["motion.acceleration"][0] if d == "acceleration" else d[0]


def _prototype_warnings(spec: DatasetSpec, shifted: bool, label: str) -> list[str]:
    vals = spec.resolved(shifted)
    out = []
    for kind, shortest in PROTOTYPE_SHORTEST.items():
        if shifted and f"faults.{kind}.length" not in spec.shift and kind in spec.kinds(False):
            continue  # said once, for the in-range samples
        if kind in spec.kinds(shifted) and vals[f"faults.{kind}.length"][0] < shortest:
            out.append(f"{label}faults.{kind}.length down to {vals[f'faults.{kind}.length'][0]:g} m: the prototype "
                       f"flattens {kind}s shorter than about 50 mm today; lengths of {shortest:g} m and more keep "
                       "the labels true to the simulated face")
    return out


# --------------------------------------------------------------------------- segments
def segment_scenario(profile: str, speed: float, acceleration: float, deceleration: float, travel: float,
                     duration: float, start_height: float = 0.0, **kw) -> Scenario:
    """The scenario of one segment (SI units: m/s, m/s^2, m, s; ``kw`` passed to :class:`Scenario`)."""
    return Scenario(speed=speed, duration=duration, profile=profile, acceleration=acceleration,
                    deceleration=deceleration, travel=travel, start_height=start_height, **kw)


def covered_distance(profile: str, speed: float, acceleration: float, deceleration: float, travel: float,
                     duration: float, t: float) -> float:
    """Distance (m) the centre of mass has risen by time ``t`` (s) of a segment of ``duration`` (s).

    It grows with the speed, the acceleration, the deceleration and the
    travel, so the spec's lowest values give its shortest segment.
    """
    sc = segment_scenario(profile, speed, acceleration, deceleration, travel, duration, faults=())
    return float(HoistCycle(sc).height(t)) - sc.start_height
