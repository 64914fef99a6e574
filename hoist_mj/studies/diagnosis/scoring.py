"""Scoring a detector against the true faults: matching, precision and recall, errors, detection limits.

Matching.  A found fault and a true one match when their spans, each widened by
``SLACK`` m, overlap; with strokes they must also be on the same guide (a found
side ``"A|B"`` matches either).  Pairs are taken greedily, nearest start first,
each fault at most once.  Recall counts true faults matched; precision counts
found faults matched.  Kind and side accuracy are over matched pairs; position
and size errors over matched pairs of the right kind (a kind's position is its
own start, so a bend taken for a ramp has no comparable position).  Without
strokes, sizes are compared in guide A's reading: a true fault of ``h`` on
guide B reads ``-h`` on A (the same record), except an open joint, whose width
has no side.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hoist_mj.studies.diagnosis.result import FoundFault
from hoist_mj.studies.diagnosis.templates import SIZE_FIELD

SLACK = 0.2
#: Size bands (m) of the main size field, per kind family.
SIZE_BANDS = {"default": ((0.003, 0.005), (0.005, 0.010), (0.010, 0.0201)),
              "gap": ((0.010, 0.020), (0.020, 0.0401))}
#: Finer bins (m) for the detection limits.
LIMIT_BINS = {"default": (0.003, 0.0035, 0.004, 0.005, 0.006, 0.008, 0.011, 0.015, 0.0201),
              "gap": (0.010, 0.015, 0.020, 0.025, 0.030, 0.0401)}


def main_size(fault) -> float:
    return float(getattr(fault, SIZE_FIELD[fault.kind]))


def span(kind: str, position: float, size: dict | float, length: float = 0.0) -> tuple[float, float]:
    if kind == "gap":
        return position, position + float(size)
    return position, position + length


def _true_span(f) -> tuple[float, float]:
    return f.span()


def _found_span(f: FoundFault) -> tuple[float, float]:
    if f.kind == "gap":
        return f.position, f.position + f.main_size
    return f.position, f.position + f.size.get("length", 0.0)


@dataclass
class Match:
    true: object
    found: FoundFault
    shaft: int = -1


def match(truth: list, found: list[FoundFault], strokes: bool) -> tuple[list[Match], list, list[FoundFault]]:
    """``(matches, unmatched true faults, unmatched found faults)`` (see the module docstring)."""
    pairs = []
    for i, t in enumerate(truth):
        a0, a1 = _true_span(t)
        for j, f in enumerate(found):
            if strokes and f.side != "A|B" and f.side != t.side:
                continue
            b0, b1 = _found_span(f)
            if b0 - SLACK <= a1 + SLACK and a0 - SLACK <= b1 + SLACK:
                pairs.append((abs(f.position - t.position), i, j))
    pairs.sort()
    used_t, used_f, out = set(), set(), []
    for _, i, j in pairs:
        if i in used_t or j in used_f:
            continue
        used_t.add(i)
        used_f.add(j)
        out.append(Match(truth[i], found[j]))
    missed = [t for i, t in enumerate(truth) if i not in used_t]
    false = [f for j, f in enumerate(found) if j not in used_f]
    return out, missed, false


def reading_on_a(true_fault, strokes: bool) -> float:
    """The true main size in the found fault's reading (accelerations only: guide A's)."""
    s = main_size(true_fault)
    if strokes or true_fault.kind == "gap" or true_fault.side == "A":
        return s
    return -s


def band_of(kind: str, size: float) -> str:
    bands = SIZE_BANDS["gap" if kind == "gap" else "default"]
    s = abs(size)
    for lo, hi in bands:
        if lo <= s < hi:
            return f"{lo * 1e3:g}-{min(hi, 0.04 if kind == 'gap' else 0.02) * 1e3:g} mm"
    return "other"


def summarise(results: list[dict], strokes: bool, kinds: tuple[str, ...]) -> dict:
    """Scores over shafts: ``results`` items have ``truth`` (faults), ``found`` (FoundFault list), ``seed``."""
    matches, missed, false = [], [], []
    for r in results:
        m, mi, fa = match(list(r["truth"]), list(r["found"]), strokes)
        for x in m:
            x.shaft = r["seed"]
        matches += m
        missed += mi
        false += fa
    n_true = len(matches) + len(missed)
    n_found = len(matches) + len(false)
    out = {"true_faults": n_true, "found_faults": n_found, "matched": len(matches),
           "recall": len(matches) / n_true if n_true else float("nan"),
           "precision": len(matches) / n_found if n_found else float("nan")}
    out.update(_errors(matches, strokes))
    per_kind = {}
    for k in kinds:
        mk = [x for x in matches if x.true.kind == k]
        mi = [t for t in missed if t.kind == k]
        fk = [x for x in matches if x.found.kind == k]
        fa = [f for f in false if f.kind == k]
        row = {"true": len(mk) + len(mi), "recall": len(mk) / (len(mk) + len(mi)) if mk or mi else float("nan"),
               "precision": len(fk) / (len(fk) + len(fa)) if fk or fa else float("nan"), "false": len(fa)}
        row.update(_errors(mk, strokes))
        bands: dict = {}
        for t in [x.true for x in mk] + mi:
            bands.setdefault(band_of(k, main_size(t)), [0, 0])[1] += 1
        for x in mk:
            bands[band_of(k, main_size(x.true))][0] += 1
        row["recall_by_band"] = {b: {"found": f, "true": n, "recall": f / n} for b, (f, n) in sorted(bands.items())}
        row["detection_limit_m"] = detection_limit(k, [main_size(x.true) for x in mk], [main_size(t) for t in mi])
        per_kind[k] = row
    out["per_kind"] = per_kind
    confusion: dict = {}
    for x in matches:
        confusion.setdefault(x.true.kind, {}).setdefault(x.found.kind, 0)
        confusion[x.true.kind][x.found.kind] += 1
    out["confusion"] = confusion
    out["false_found"] = [{"kind": f.kind, "side": f.side, "position_m": f.position, "size_m": f.main_size}
                          for f in false]
    return out


def _errors(matches: list[Match], strokes: bool) -> dict:
    if not matches:
        return {"kind_accuracy": float("nan"), "side_accuracy": float("nan"), "position_error_median_m": float("nan"),
                "position_error_p95_m": float("nan"), "size_error_median": float("nan"),
                "size_error_median_m": float("nan"), "n_kind_correct": 0}
    kind_ok = [x for x in matches if x.found.kind == x.true.kind]
    side = [x.found.side == x.true.side for x in matches if x.found.side in ("A", "B")]
    pos = np.array([abs(x.found.position - x.true.position) for x in kind_ok])
    rel, absl = [], []
    for x in kind_ok:
        t = reading_on_a(x.true, strokes)
        f = x.found.main_size
        absl.append(abs(f - t))
        rel.append(abs(f - t) / abs(t))
    return {"kind_accuracy": len(kind_ok) / len(matches),
            "side_accuracy": float(np.mean(side)) if side else float("nan"),
            "position_error_median_m": float(np.median(pos)) if pos.size else float("nan"),
            "position_error_p95_m": float(np.percentile(pos, 95)) if pos.size else float("nan"),
            "size_error_median": float(np.median(rel)) if rel else float("nan"),
            "size_error_median_m": float(np.median(absl)) if absl else float("nan"),
            "n_kind_correct": len(kind_ok)}


def detection_limit(kind: str, found_sizes: list[float], missed_sizes: list[float], target: float = 0.9):
    """Smallest bin edge (m) from which every bin of :data:`LIMIT_BINS` has a recall of at least ``target``
    (None if even the largest bin misses it; bins with no fault are skipped)."""
    edges = LIMIT_BINS["gap" if kind == "gap" else "default"]
    f = np.abs(np.asarray(found_sizes, dtype=float))
    m = np.abs(np.asarray(missed_sizes, dtype=float))
    recalls = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        nf = int(((f >= lo) & (f < hi)).sum())
        nm = int(((m >= lo) & (m < hi)).sum())
        recalls.append((lo, nf / (nf + nm) if nf + nm else None))
    limit = None
    for lo, rec in reversed(recalls):
        if rec is None:
            continue
        if rec >= target:
            limit = lo
        else:
            break
    return limit
