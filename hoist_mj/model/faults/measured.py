"""A measured guide: offsets along the shaft from a CSV file, as a guide alignment survey gives them.

The file has a header ``position_m,offset_m`` and one row per survey point:
height up the shaft (m, strictly increasing) and the face offset into the
rollers (m).  Between points the face is straight (linear interpolation);
outside the surveyed range the face is on the line, so a first or last offset
other than zero is a step there.  A relative ``file`` is read from the folder
of the TOML file that names it.
"""

from __future__ import annotations

import csv
import hashlib
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hoist_mj.errors import InputFileError, ParameterError
from hoist_mj.model.faults.base import Fault
from hoist_mj.model.fields import value_error

HEADER = ("position_m", "offset_m")


def read_profile_csv(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Positions (m) and offsets (m) from a survey CSV; errors name the file and the line."""
    if path.is_dir():
        raise InputFileError(f"profile file {path}: is a folder; allowed a CSV file {','.join(HEADER)}")
    if not path.is_file():
        raise InputFileError(f"profile file {path}: no such file")
    try:
        # utf-8-sig: a leading byte-order mark (Excel's "CSV UTF-8") is not part of the header.
        text = path.read_text(encoding="utf-8-sig")
    except OSError as exc:
        raise InputFileError(f"profile file {path}: cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise ParameterError(f"{path}: not UTF-8 text (byte {exc.start}); allowed a CSV file saved as UTF-8") from None
    rows = list(csv.reader(text.splitlines()))
    if not rows or tuple(c.strip() for c in rows[0]) != HEADER:
        got = ",".join(rows[0]) if rows else "(empty file)"
        hint = (" (comma-separated: this file seems to use ';', as a spreadsheet set to a decimal comma saves "
                "it)" if rows and ";" in got else "")
        raise ParameterError(f"{path}, line 1: header {got!r} is invalid: allowed {','.join(HEADER)}{hint}")
    pos, off = [], []
    for line, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != 2:
            raise ParameterError(f"{path}, line {line}: {len(row)} columns, allowed 2 ({','.join(HEADER)})")
        try:
            z, y = float(row[0]), float(row[1])
        except ValueError:
            raise ParameterError(f"{path}, line {line}: {','.join(row)!r} is invalid: allowed two numbers "
                                 "(position in m, offset in m)") from None
        if not (math.isfinite(z) and math.isfinite(y)):
            raise ParameterError(f"{path}, line {line}: {','.join(row)!r} is invalid: allowed finite numbers")
        if pos and z <= pos[-1]:
            raise ParameterError(f"{path}, line {line}: position_m = {z!r} m is invalid: allowed a position "
                                 f"above the previous one ({pos[-1]!r} m); positions must increase")
        pos.append(z)
        off.append(y)
    if len(pos) < 2:
        raise ParameterError(f"{path}: {len(pos)} survey point(s), allowed at least 2")
    return np.array(pos), np.array(off)


@dataclass(frozen=True)
class MeasuredProfile(Fault):
    """A guide face from survey points (see the module docstring).

    Build it with :meth:`from_file`; ``file`` is kept as the resolved path and
    ``digest`` (SHA-256 of the points) makes two different files two different faults.
    """

    kind = "profile"
    distributed = True
    start_field = "file"

    file: str = field(default="", metadata={
        "unit": "-", "doc": "CSV file position_m,offset_m (relative: to the TOML file's folder)"})
    digest: str = field(default="", metadata={"unit": "-", "doc": "SHA-256 of the survey points (set on reading)",
                                               "toml": False})
    positions: tuple = field(default=(), repr=False, compare=False, hash=False,
                             metadata={"unit": "m", "doc": "survey heights", "toml": False})
    offsets: tuple = field(default=(), repr=False, compare=False, hash=False,
                           metadata={"unit": "m", "doc": "survey offsets", "toml": False})

    @classmethod
    def from_file(cls, file: str | Path, side: str = "A", base_dir: str | Path | None = None) -> MeasuredProfile:
        path = Path(file)
        if not path.is_absolute() and base_dir is not None:
            path = Path(base_dir) / path
        path = path.resolve()
        z, y = read_profile_csv(path)
        digest = hashlib.sha256(np.stack([z, y]).tobytes()).hexdigest()[:16]
        return cls(side=side, file=str(path), digest=digest, positions=tuple(z.tolist()), offsets=tuple(y.tolist()))

    def _check(self) -> None:
        if len(self.positions) < 2:
            raise value_error(self.label(), "file", self.file, "", "a CSV file with at least 2 survey points "
                              "(build the fault with MeasuredProfile.from_file)")

    def span(self):
        return self.positions[0], self.positions[-1]

    def offset(self, z, left=False):
        z = np.asarray(z, dtype=float)
        a, b = self.span()
        inside = (z > a) & (z <= b) if left else (z >= a) & (z < b)
        return np.where(inside, np.interp(z, self.positions, self.offsets), 0.0)

    def breaks(self):
        ends = []
        if self.offsets[0] != 0.0:
            ends.append(self.positions[0])
        if self.offsets[-1] != 0.0:
            ends.append(self.positions[-1])
        return tuple(ends)

    def exact_points(self):
        return tuple(self.positions)  # a straight face between them: its corners are these points

    def kinks(self):
        return (*self.breaks(), *self.positions)

    def event_length(self, R):
        """The shortest of its edges' arcs (a nonzero first or last offset is a step) and its segments (each a
        ramp: its length, or the arc over its rise if longer), among those that move the face by more than
        1 % of its largest offset."""
        y = np.asarray(self.offsets)
        z = np.asarray(self.positions)
        big = float(np.max(np.abs(y)))
        if big == 0.0:
            return None
        arc = lambda h: math.sqrt(max(2.0 * R * abs(h) - h * h, 0.0))  # noqa: E731
        rise = np.diff(y)
        events = [max(float(L), arc(h)) for L, h in zip(np.diff(z), rise) if abs(h) > 0.01 * big]
        events += [arc(h) for h in (y[0], y[-1]) if abs(h) > 0.01 * big]
        return min(events) if events else None

    def peak_offset(self):
        return float(np.max(np.abs(self.offsets)))

    def vertices(self, segment_length):
        z = np.asarray(self.positions)
        a, b = self.span()
        n = math.ceil((b - a) / segment_length) + 1
        # The survey's own points when they are sparser than the segment length (exact polyline).
        return z if len(z) <= n else np.linspace(a, b, n)

    def check_with(self, hoist) -> None:
        big = float(np.max(np.abs(self.offsets)))
        if big >= hoist.shoe_travel:
            raise value_error(self.label(), "file", self.file, "",
                              f"offsets below shoe_travel ({hoist.shoe_travel:g} m); the largest is {big:g} m")
