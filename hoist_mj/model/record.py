"""A measured trip: the record format (docs/record.md), read with every check, written, and made from a run.

A record is a CSV file with a header and one row per sample, SI units
throughout (docs/record.md has the full specification):

==================================  ======  =========  ================================================
column                              unit    required   meaning
==================================  ======  =========  ================================================
``time_s``                          s       yes        sample time, strictly increasing, uniform rate
``position_m``                      m       no         height of the container's centre of mass up
                                                       the shaft (the hoist's encoder); without it the
                                                       config's hoisting cycle gives it
``acc_top_m_s2``                    m/s^2   yes        container lateral acceleration at the upper
                                                       shoe level (+x from guide A to guide B)
``acc_bottom_m_s2``                 m/s^2   yes        the same at the lower shoe level
``stroke_1_m`` ... ``stroke_4_m``   m       no (all    buffer deflection of shoe i (+ in compression;
                                            four or    shoes 1, 3 on guide A, 2, 4 on guide B; 1, 2
                                            none)      the lower pair)
``current_1_A`` ... ``current_4_A`` A       no (all    the current the damper controller commanded
                                            four or    (0-1 A)
                                            none)
==================================  ======  =========  ================================================

Any rate of at least :data:`MIN_RATE_HZ`.  :func:`read_record` refuses a bad
record with one line naming the file, the column, the row and what is allowed
(:class:`hoist_mj.errors.ParameterError`), and returns the warnings of a record
it accepts but doubts (accelerations of an implausible magnitude: the wrong
unit).  :func:`record_from_run` turns any run of the project into exactly this
record, through the config's ``[sensors]`` chain (:mod:`hoist_mj.model.sensors`):
the shoe-level accelerometers and the stroke sensors a controller reads, with
the same noise stream, so a simulated trip and a measured one look alike.

This module is the one reader and writer of records: ``hoist-mj simulate
--record``, ``diagnose``, ``identify`` and dataset generators use it.
"""

from __future__ import annotations

import difflib
import io
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from hoist_mj.errors import InputFileError, ParameterError

TIME = "time_s"
POSITION = "position_m"
ACC_TOP = "acc_top_m_s2"
ACC_BOTTOM = "acc_bottom_m_s2"
STROKES = tuple(f"stroke_{i}_m" for i in range(1, 5))
CURRENTS = tuple(f"current_{i}_A" for i in range(1, 5))
#: Every column a record may have, in the order :func:`write_record` writes them.
COLUMNS = (TIME, POSITION, ACC_TOP, ACC_BOTTOM, *STROKES, *CURRENTS)
REQUIRED = (TIME, ACC_TOP, ACC_BOTTOM)
UNITS = {TIME: "s", POSITION: "m", ACC_TOP: "m/s^2", ACC_BOTTOM: "m/s^2", **{c: "m" for c in STROKES},
         **{c: "A" for c in CURRENTS}}

#: Lowest sampling rate accepted (Hz): below it a shoe crossing a joint at 6-12 m/s is a sample or two.
MIN_RATE_HZ = 200.0
#: Largest relative deviation of one sampling interval from the median interval.
RATE_JITTER = 0.05
#: Largest record accepted, in bytes and in samples (a 500 m trip at 1 kHz is ~70 000 samples, ~8 MB).
MAX_BYTES = 400_000_000
MAX_SAMPLES = 2_000_000
#: Peak |lateral acceleration| (m/s^2) beyond which a container record is doubted: 2 g, four times the
#: practitioners' "critical" band (0.5 g); a record in mm/s^2 or in cm/s^2 lands here.
ACC_IMPLAUSIBLE_HIGH = 2.0 * 9.80665
#: RMS |lateral acceleration| (m/s^2) below which a record from a moving container is doubted (a record
#: in g, or in km/s^2): a MEMS accelerometer's own noise at 1 kHz is ~0.02 m/s^2 RMS and a guided
#: container's ride is rarely below 0.005 m/s^2.
ACC_IMPLAUSIBLE_LOW = 5e-4
#: Largest |acceleration| (m/s^2) read at all: beyond it no unit makes a container's acceleration of it
#: (a record in mm/s^2 peaks near 1e3-1e4; 1e6 is a corrupt or mislabelled column).
ACC_ABSURD = 1.0e6
#: Fastest rise (m/s) a position_m column may show: the fastest mine hoists run at 18-20 m/s; a column in
#: mm or cm rises at thousands.
MAX_HOIST_SPEED = 50.0
#: Largest |position_m - the config's motion| (m) accepted when the config states a motion.
POSITION_TOLERANCE = 0.1
#: How far (m) a rising trip's position may fall back below its highest value so far (encoder jitter).
POSITION_JITTER = 0.005
#: Largest stroke magnitude (m) that can be a buffer deflection at all (the shoes' travel is 0.05 m by
#: default; checked against the config's when one is given).
STROKE_LIMIT = 0.2


@dataclass(frozen=True)
class Record:
    """One trip, sampled uniformly: SI arrays of length ``n`` (per-shoe arrays ``(n, 4)``)."""

    time: np.ndarray
    acc_top: np.ndarray
    acc_bottom: np.ndarray
    position: np.ndarray | None = None
    strokes: np.ndarray | None = None
    currents: np.ndarray | None = None
    #: Where the record came from (its file name), for messages.
    source: str = "record"
    #: Doubts about an accepted record (one line each).
    warnings: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        n = len(self.time)
        for name in ("acc_top", "acc_bottom", "position"):
            v = getattr(self, name)
            if v is not None and np.shape(v) != (n,):
                raise ParameterError(f"Record.{name}: shape {np.shape(v)}, allowed ({n},) like time")
        for name in ("strokes", "currents"):
            v = getattr(self, name)
            if v is not None and np.shape(v) != (n, 4):
                raise ParameterError(f"Record.{name}: shape {np.shape(v)}, allowed ({n}, 4): one column per shoe")

    @property
    def n(self) -> int:
        return len(self.time)

    @property
    def dt(self) -> float:
        """Sampling period (s): the median interval."""
        return float(np.median(np.diff(self.time))) if self.n > 1 else float("nan")

    @property
    def rate_hz(self) -> float:
        return 1.0 / self.dt

    @property
    def duration(self) -> float:
        return float(self.time[-1] - self.time[0]) if self.n else 0.0

    @property
    def has_strokes(self) -> bool:
        return self.strokes is not None

    @property
    def has_currents(self) -> bool:
        return self.currents is not None

    def without(self, *groups: str) -> Record:
        """This record with channel groups dropped: ``"strokes"``, ``"currents"``, ``"position"``."""
        allowed = ("strokes", "currents", "position")
        bad = [g for g in groups if g not in allowed]
        if bad:
            raise ParameterError(f"Record.without({bad[0]!r}): allowed {', '.join(allowed)}")
        return replace(self, **{g: None for g in groups})

    def columns(self) -> dict[str, np.ndarray]:
        """The record's columns by name, in file order (the ones it has)."""
        out = {TIME: self.time}
        if self.position is not None:
            out[POSITION] = self.position
        out[ACC_TOP], out[ACC_BOTTOM] = self.acc_top, self.acc_bottom
        for group, names in ((self.strokes, STROKES), (self.currents, CURRENTS)):
            if group is not None:
                out.update({c: group[:, i] for i, c in enumerate(names)})
        return out

    def slice(self, start: int, stop: int) -> Record:
        """Samples ``start:stop`` (a segment of the trip)."""
        def cut(v):
            return None if v is None else v[start:stop]
        return replace(self, time=self.time[start:stop], acc_top=self.acc_top[start:stop],
                       acc_bottom=self.acc_bottom[start:stop], position=cut(self.position),
                       strokes=cut(self.strokes), currents=cut(self.currents))


# --------------------------------------------------------------------------- reading
def _suggest(name: str) -> str:
    lower = {c.lower(): c for c in COLUMNS}
    close = difflib.get_close_matches(name.strip().strip('"').lower(), list(lower), n=1, cutoff=0.6)
    return f" (did you mean {lower[close[0]]!r}?)" if close else ""


def _header(line: str, where: str) -> list[str]:
    if line.lstrip().startswith("#"):
        raise ParameterError(f"{where}: the first line is a comment ({line.strip()[:40]!r}): allowed the header "
                             f"naming the columns as the first line, e.g. {TIME},{ACC_TOP},{ACC_BOTTOM}")
    names = [c.strip() for c in line.split(",")]
    if len(names) == 1:
        for sep, label in ((";", "semicolons"), ("\t", "tabs")):
            if sep in names[0]:
                raise ParameterError(f"{where}: the header is separated by {label}, not commas: allowed a CSV file "
                                     f"with ',' between values and '.' as the decimal point (docs/record.md)")
    if not any(names):
        raise ParameterError(f"{where}: the first line is empty: allowed a header naming the columns, e.g. "
                             f"{TIME},{ACC_TOP},{ACC_BOTTOM}")
    for i, c in enumerate(names):
        if not c:
            raise ParameterError(f"{where}: header column {i + 1} has no name: allowed {', '.join(COLUMNS)}")
    seen = set()
    for c in names:
        if c in seen:
            raise ParameterError(f"{where}: column {c!r} appears twice in the header")
        seen.add(c)
    unknown = [c for c in names if c not in COLUMNS]
    if unknown:
        c = unknown[0]
        raise ParameterError(f"{where}: unknown column {c!r}{_suggest(c)}; allowed {', '.join(COLUMNS)}")
    missing = [c for c in REQUIRED if c not in names]
    if missing:
        raise ParameterError(f"{where}: required column {missing[0]!r} is missing; a record needs "
                             f"{', '.join(REQUIRED)} (docs/record.md)")
    for group in (STROKES, CURRENTS):
        have = [c for c in group if c in names]
        if have and len(have) < 4:
            lack = [c for c in group if c not in names]
            raise ParameterError(f"{where}: column {lack[0]!r} is missing: {group[0][:-4]}* columns come as all "
                                 f"four shoes or none (has {', '.join(have)})")
    return names


def _locate_bad_cell(body: str, names: list[str], where: str, first_row: int) -> ParameterError:
    """The message for the first cell of ``body`` that is not a number (or a row of the wrong width)."""
    for r, line in enumerate(body.splitlines()):
        if not line.strip():
            return ParameterError(f"{where}: row {first_row + r} is empty: allowed one sample per row")
        cells = line.split(",")
        if len(cells) != len(names):
            return ParameterError(f"{where}: row {first_row + r} has {len(cells)} cells, the header "
                                  f"{len(names)}: allowed one value per column")
        for c, cell in zip(names, cells):
            text = cell.strip()
            if not text:
                return ParameterError(f"{where}: row {first_row + r}, column {c!r} is empty: allowed a number "
                                      f"in {UNITS[c]}")
            try:
                float(text)
            except ValueError:
                return ParameterError(f"{where}: row {first_row + r}, column {c!r} = {text[:40]!r} is not a "
                                      f"number: allowed a number in {UNITS[c]}")
    return ParameterError(f"{where}: cannot read the values as numbers")


def read_record(path: str | Path, hoist=None, scenario=None, motion_given: bool = False) -> Record:
    """Read and check a record file (see the module docstring); ``ParameterError`` names what is wrong.

    ``hoist`` (a :class:`hoist_mj.model.params.HoistParams`) adds the checks that need the plant: a
    record shorter than the shoe spacing, strokes beyond the shoes' travel.  ``scenario`` with
    ``motion_given`` (the config states a hoisting cycle) checks a ``position_m`` column against it.
    """
    where = str(path)
    if not where.strip():
        raise InputFileError("record file '': empty path; allowed a CSV file")
    p = Path(path)
    if p.is_dir():
        raise InputFileError(f"record file {where}: is a folder; allowed a CSV file")
    if not p.exists():
        raise InputFileError(f"record file {where}: no such file")
    try:
        size = p.stat().st_size
    except OSError as exc:
        raise InputFileError(f"record file {where}: cannot read: {exc.strerror or exc}") from None
    if size > MAX_BYTES:
        raise ParameterError(f"{where}: {size / 1e6:.0f} MB is too large: allowed records up to "
                             f"{MAX_BYTES / 1e6:.0f} MB ({MAX_SAMPLES:,} samples); split the trip or resample it")
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise InputFileError(f"record file {where}: cannot read: {exc.strerror or exc}") from None
    try:
        text = raw.decode("utf-8-sig")  # a spreadsheet's byte-order mark is skipped
    except UnicodeDecodeError as exc:
        raise ParameterError(f"{where}: not UTF-8 text (byte {exc.start}): allowed a CSV file of numbers") from None
    if not text.strip():
        raise ParameterError(f"{where}: the file is empty: allowed a CSV header and one row per sample "
                             f"(docs/record.md)")
    head, _, body = text.lstrip("\r\n").partition("\n")
    names = _header(head.rstrip("\r"), where)
    body = body.replace("\r", "")
    rows = body.count("\n") + (0 if body.endswith("\n") or not body else 1)
    if rows > MAX_SAMPLES:
        raise ParameterError(f"{where}: {rows:,} samples are too many: allowed up to {MAX_SAMPLES:,}; "
                             f"split the trip or resample it")
    if not body.strip():
        raise ParameterError(f"{where}: the header has no rows under it: allowed one row per sample")
    body = body.rstrip("\n")
    try:
        data = np.loadtxt(io.StringIO(body), delimiter=",", ndmin=2, dtype=float)
    except ValueError:
        raise _locate_bad_cell(body, names, where, 2) from None
    if data.shape[1] != len(names):
        raise _locate_bad_cell(body, names, where, 2)
    cols = {c: data[:, i] for i, c in enumerate(names)}
    for c, v in cols.items():
        bad = np.flatnonzero(~np.isfinite(v))
        if bad.size:
            raise ParameterError(f"{where}: row {bad[0] + 2}, column {c!r} is {float(v[bad[0]])}: allowed a finite "
                                 f"number in {UNITS[c]}")
    rec = Record(time=cols[TIME], acc_top=cols[ACC_TOP], acc_bottom=cols[ACC_BOTTOM],
                 position=cols.get(POSITION),
                 strokes=np.column_stack([cols[c] for c in STROKES]) if STROKES[0] in cols else None,
                 currents=np.column_stack([cols[c] for c in CURRENTS]) if CURRENTS[0] in cols else None,
                 source=where)
    warnings = check_record(rec, hoist, scenario, motion_given)
    return replace(rec, warnings=tuple(warnings))


def check_record(rec: Record, hoist=None, scenario=None, motion_given: bool = False) -> list[str]:
    """Refuse a record the diagnosis cannot use (``ParameterError``, one line); return its warnings.

    Rows in messages are the file's lines (the header is row 1, the first sample row 2)."""
    where = rec.source
    if rec.n < 3:
        raise ParameterError(f"{where}: {rec.n} sample(s): allowed a trip of many samples at >= "
                             f"{MIN_RATE_HZ:g} Hz")
    dt = np.diff(rec.time)
    bad = np.flatnonzero(dt <= 0)
    if bad.size:
        k = bad[0]
        raise ParameterError(f"{where}: {TIME} is not increasing at row {k + 3} ({float(rec.time[k + 1]):.9g} s after "
                             f"{float(rec.time[k]):.9g} s): allowed strictly increasing times")
    period = float(np.median(dt))
    rate = 1.0 / period
    if rate < MIN_RATE_HZ * (1 - 1e-9):
        hint = (f"; is {TIME} in seconds (not milliseconds)?" if 1000.0 * rate >= MIN_RATE_HZ else "")
        raise ParameterError(f"{where}: sampled at {rate:.4g} Hz: allowed a rate of at least {MIN_RATE_HZ:g} Hz "
                             f"(a guide joint passes in a few ms){hint}")
    jitter = np.abs(dt - period) / period
    if jitter.max() > RATE_JITTER:
        k = int(np.argmax(jitter))
        raise ParameterError(f"{where}: the sampling is not uniform: the interval at row {k + 3} is "
                             f"{dt[k]:.6g} s against {period:.6g} s (allowed within {100 * RATE_JITTER:g} %); "
                             f"resample the record to one rate")
    warnings = []
    for name, acc in ((ACC_TOP, rec.acc_top), (ACC_BOTTOM, rec.acc_bottom)):
        peak = float(np.max(np.abs(acc)))
        if peak > ACC_ABSURD:
            k = int(np.argmax(np.abs(acc)))
            raise ParameterError(f"{where}: row {k + 2}, column {name!r} = {float(acc[k]):.4g} m/s^2: allowed a "
                                 f"container's lateral acceleration in m/s^2 (below {ACC_ABSURD:g}; 2 g is already "
                                 f"implausible)")
        rms = float(np.std(acc))
        if peak > ACC_IMPLAUSIBLE_HIGH:
            warnings.append(f"{where}: {name} peaks at {peak:.4g} m/s^2 ({peak / 9.80665:.3g} g): implausible for a "
                            f"container's lateral acceleration; is the column in m/s^2 (not mm/s^2 or cm/s^2)?")
        elif rms < ACC_IMPLAUSIBLE_LOW and rec.duration > 1.0:
            warnings.append(f"{where}: {name} has an RMS of {rms:.3g} m/s^2: implausibly small for a moving "
                            f"container; is the column in m/s^2 (not in g)?")
    if rec.currents is not None:
        c = rec.currents
        out = np.flatnonzero((c < 0.0) | (c > 1.0))
        if out.size:
            k, j = divmod(int(out[0]), 4)
            raise ParameterError(f"{where}: row {k + 2}, column {CURRENTS[j]!r} = {float(c[k, j]):g} A: allowed a "
                                 f"damper current in [0, 1] A")
    if rec.strokes is not None:
        limit = STROKE_LIMIT if hoist is None else hoist.shoe_travel
        big = np.flatnonzero(np.abs(rec.strokes) >= limit)
        if big.size:
            k, j = divmod(int(big[0]), 4)
            raise ParameterError(f"{where}: row {k + 2}, column {STROKES[j]!r} = {float(rec.strokes[k, j]):g} m: "
                                 f"beyond the shoe's travel ({limit:g} m); allowed buffer deflections in metres")
        for j, name in enumerate(STROKES):
            if np.ptp(rec.strokes[:, j]) == 0.0:
                warnings.append(f"{where}: {name} is constant ({float(rec.strokes[0, j]):g} m over the whole "
                                f"record): a dead or unlogged stroke sensor? The guides' sides and the tyre "
                                f"stiffness read from the strokes are then wrong (diagnose --accelerations-only "
                                f"ignores them)")
    if rec.position is not None:
        back = np.flatnonzero(np.maximum.accumulate(rec.position) - rec.position > POSITION_JITTER)
        if back.size:
            k = back[0]
            raise ParameterError(f"{where}: {POSITION} goes down at row {k + 2} ({float(rec.position[k]):.6g} m after "
                                 f"{np.max(rec.position[:k]):.6g} m): allowed a rising trip (the project's hoisting "
                                 f"cycles rise), within {1e3 * POSITION_JITTER:g} mm of encoder jitter")
        # The speed over 0.1 s (an encoder's counts may come in steps of a few mm).
        w = min(max(1, round(0.1 / period)), rec.n - 1)
        rise = (rec.position[w:] - rec.position[:-w]) / (rec.time[w:] - rec.time[:-w])
        k = int(np.argmax(rise))
        if rise[k] > MAX_HOIST_SPEED:
            raise ParameterError(f"{where}: {POSITION} rises at {rise[k]:.4g} m/s at row {k + 2}: allowed a hoist's "
                                 f"speed (up to {MAX_HOIST_SPEED:g} m/s); is the column in metres (not mm or cm)?")
    if hoist is not None:
        positions = rec.position
        if positions is None and scenario is not None:
            from hoist_mj.model.motion import HoistCycle
            if rec.time[0] >= scenario.duration:
                raise ParameterError(f"{where}: {TIME} starts at {float(rec.time[0]):.6g} s, after the config's "
                                     f"hoisting cycle ends ({scenario.duration:g} s): without a {POSITION} column "
                                     f"the heights come from that cycle, so {TIME} must count from its start "
                                     f"(t = 0 s); give {POSITION} or shift {TIME}")
            positions = HoistCycle(scenario).height(rec.time)
        if positions is not None:
            spacing = hoist.l_h1 + hoist.l_h2
            travel = float(positions[-1] - positions[0])
            if travel < spacing:
                raise ParameterError(f"{where}: the container travels {travel:.3g} m: allowed a record longer "
                                     f"than the shoe spacing ({spacing:g} m, l_h1 + l_h2), so that both shoe "
                                     f"levels pass the same stretch of guide")
    if rec.position is not None and scenario is not None and motion_given:
        from hoist_mj.model.motion import HoistCycle
        expected = HoistCycle(scenario).height(rec.time)
        diff = np.abs(rec.position - expected)
        k = int(np.argmax(diff))
        if diff[k] > POSITION_TOLERANCE:
            raise ParameterError(f"{where}: {POSITION} disagrees with the config's hoisting cycle by "
                                 f"{diff[k]:.3g} m at t = {rec.time[k]:.4g} s ({rec.position[k]:.4g} m against "
                                 f"{expected[k]:.4g} m): allowed within {POSITION_TOLERANCE:g} m; drop the motion "
                                 f"from the config's [scenario] or the {POSITION} column")
    return warnings


# --------------------------------------------------------------------------- writing
#: How each column is written: time and position to 9 significant digits, accelerations to 6 (a micro-m/s^2
#: at 1 m/s^2), strokes to 0.1 micrometre, currents to 5 digits: finer than any sensor here resolves.
_FORMATS = {TIME: "{:.9g}", POSITION: "{:.9g}", ACC_TOP: "{:.6g}", ACC_BOTTOM: "{:.6g}",
            **{c: "{:.7f}" for c in STROKES}, **{c: "{:.5g}" for c in CURRENTS}}


def _format(v: np.ndarray, name: str) -> list[str]:
    fmt = _FORMATS[name]
    return [fmt.format(x) for x in v.tolist()]


def record_text(rec: Record) -> str:
    """The CSV text of ``rec`` (header, then one row per sample)."""
    cols = rec.columns()
    names = list(cols)
    texts = [_format(np.asarray(v, dtype=float), c) for c, v in cols.items()]
    lines = [",".join(names)]
    lines.extend(",".join(row) for row in zip(*texts))
    return "\n".join(lines) + "\n"


def write_record(path: str | Path, rec: Record) -> Path:
    """Write ``rec`` as a record file (atomically: never a truncated file under its final name)."""
    from hoist_mj.io_safe import write_text

    return write_text(path, record_text(rec))


# --------------------------------------------------------------------------- from a run
def shoe_noise(sensors, n: int) -> np.ndarray:
    """The ``(n, 9)`` standard normals the sensor chain draws for ``n`` ticks (its exact stream)."""
    from hoist_mj.model.sensors import N_CHANNELS

    return np.random.default_rng(sensors.seed).standard_normal((n, N_CHANNELS))


def record_from_run(result, config, source: str = "simulation") -> Record:
    """The record a trip's instruments would log, from a run of the project (``SimResult``) and its config.

    Through the config's ``[sensors]`` chain, exactly as :class:`hoist_mj.model.sensors.Sensors`
    gives them to a controller: the accelerometer at shoe 1 (lower level) and shoe 3 (upper level)
    reads the period's mean acceleration ``(V_k - V_(k-1))/T`` of the container at its shoe plus the
    bias and its own noise (channels 1 and 3 of the sensors' nine), each stroke sensor the buffer
    deflection plus its noise (channels 5-8); the same seed, so the same numbers the controller saw.
    ``position_m`` is the hoisting cycle's height (an encoder on the drive; the prototype's drive
    tracks it within a few micrometres).  Currents are the commanded ones, when the run had MR dampers.
    """
    from hoist_mj.model.motion import HoistCycle

    sc = config.scenario
    s = sc.sensors
    t = np.asarray(result["t"], dtype=float)
    n = len(t)
    T = sc.control_period
    v = np.asarray(result["container_v_at_shoe"], dtype=float)
    mean_acc = np.zeros((n, 4))
    mean_acc[1:] = np.diff(v, axis=0) / T
    noise = shoe_noise(s, n) if not s.ideal else np.zeros((n, 9))
    acc_bottom = mean_acc[:, 0] + s.acc_bias + s.acc_noise * noise[:, 1]
    acc_top = mean_acc[:, 2] + s.acc_bias + s.acc_noise * noise[:, 3]
    strokes = np.asarray(result["deflection"], dtype=float) + s.stroke_noise * noise[:, 5:9]
    currents = None
    if result.meta.get("actuator") == "mr_damper":
        currents = np.asarray(result["current"], dtype=float)
    position = HoistCycle(sc).height(t)
    return Record(time=t, acc_top=acc_top, acc_bottom=acc_bottom, position=position, strokes=strokes,
                  currents=currents, source=source)


def nrmse(measured: np.ndarray, model: np.ndarray) -> float:
    """RMS of ``model - measured`` over the RMS of ``measured`` about its mean (nan for a flat channel)."""
    measured = np.asarray(measured, dtype=float)
    spread = math.sqrt(float(np.mean((measured - measured.mean()) ** 2)))
    if spread == 0.0:
        return float("nan")
    return math.sqrt(float(np.mean((np.asarray(model, dtype=float) - measured) ** 2))) / spread
