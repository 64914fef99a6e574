"""Scoring a detector's faults against the labels: one-to-one matching, then the leaderboard's figures of merit.

Matching (per sample).  A predicted fault may match a true one when its
position lies within ``MATCH_TOLERANCE`` of the true fault's stretch
(``[position - tol, end + tol]``; a step's stretch is its edge); among those,
predictions and truths are paired one to one minimising the sum of
``|predicted position - true position|`` (the Hungarian algorithm,
``scipy.optimize.linear_sum_assignment``).  Paired: true positives; predictions
left over: false alarms; truths left over: misses.  Kind and side do not
enter the matching: they are scored on the pairs.

Figures of merit (per split):

* ``precision`` = TP / (TP + FP), ``recall`` = TP / (TP + FN), ``f1`` their
  harmonic mean;
* ``position_error_median_m``, ``position_error_p95_m``: of ``|predicted -
  true position|`` over the pairs (m);
* ``size_error_median``: the median of ``|predicted - true size| / |true
  size|`` over the pairs whose prediction gives its kind's main size
  (``height``; ``width`` for a gap; ``amplitude`` for a bend; signed, so a
  size of the wrong sign counts as an error above 100 %);
* ``kind_accuracy``, ``side_accuracy``: shares of the pairs with the true kind,
  the true side (``"A|B"`` is not the true side);
* ``false_alarms_per_km``: FP per km of shaft the split's records cover.
"""

from __future__ import annotations

import math
from collections import Counter

import numpy as np
from scipy.optimize import linear_sum_assignment

from hoist_mj.studies.dataset.spec import FAULT_KINDS
from hoist_mj.studies.detectors.base import main_size

MATCH_TOLERANCE = 0.5  # m
#: Size bins per kind for the recall-against-size figure: the fault's |main size| (m).
SIZE_BINS = 4


def match(truths: list[dict], preds: list[dict], tol: float = MATCH_TOLERANCE) -> list[tuple[int, int]]:
    """``(truth index, prediction index)`` pairs (module docstring)."""
    if not truths or not preds:
        return []
    big = 1e9
    cost = np.full((len(truths), len(preds)), big)
    for i, t in enumerate(truths):
        lo, hi = t["position"] - tol, t["end"] + tol
        for j, p in enumerate(preds):
            if lo <= p["position"] <= hi:
                cost[i, j] = abs(p["position"] - t["position"])
    rows, cols = linear_sum_assignment(cost)
    return [(int(i), int(j)) for i, j in zip(rows, cols) if cost[i, j] < big]


class Tally:
    """A detector's pairs, false alarms and misses over one split, and the shaft covered (km)."""

    def __init__(self):
        self.pairs: list[tuple[dict, dict]] = []
        self.false_alarms: list[dict] = []
        self.misses: list[dict] = []
        self.km = 0.0
        self.samples = 0

    def add(self, truths: list[dict], preds: list[dict], km: float) -> None:
        pairs = match(truths, preds)
        self.pairs += [(truths[i], preds[j]) for i, j in pairs]
        hit_t, hit_p = {i for i, _ in pairs}, {j for _, j in pairs}
        self.misses += [t for i, t in enumerate(truths) if i not in hit_t]
        self.false_alarms += [p for j, p in enumerate(preds) if j not in hit_p]
        self.km += km
        self.samples += 1

    def detection(self) -> dict:
        """Counts, precision, recall and F1 alone (what matching on position decides)."""
        tp, fp, fn = len(self.pairs), len(self.false_alarms), len(self.misses)
        precision = tp / (tp + fp) if tp + fp else None
        recall = tp / (tp + fn) if tp + fn else None
        f1 = (2 * precision * recall / (precision + recall) if precision and recall else 0.0) \
            if precision is not None and recall is not None else None
        return {"tp": tp, "fp": fp, "fn": fn, "precision": precision, "recall": recall, "f1": f1}

    def scores(self) -> dict:
        d = self.detection()
        tp, fp, fn, precision, recall, f1 = (d[k] for k in ("tp", "fp", "fn", "precision", "recall", "f1"))
        pos = np.array([abs(p["position"] - t["position"]) for t, p in self.pairs])
        size = np.array([abs(main_size(p) - t["size"]) / abs(t["size"]) for t, p in self.pairs
                         if main_size(p) is not None and t["size"]])
        return {"samples": self.samples, "true_faults": tp + fn, "predicted": tp + fp, "tp": tp, "fp": fp, "fn": fn,
                "precision": precision, "recall": recall, "f1": f1,
                "position_error_median_m": float(np.median(pos)) if pos.size else None,
                "position_error_p95_m": float(np.percentile(pos, 95)) if pos.size else None,
                "size_error_median": float(np.median(size)) if size.size else None,
                "kind_accuracy": _share(t["kind"] == p["kind"] for t, p in self.pairs),
                "side_accuracy": _share(t["side"] == p["side"] for t, p in self.pairs),
                "false_alarms_per_km": fp / self.km if self.km > 0 else None,
                "recall_per_kind": self.recall_per_kind(), "confusion": self.confusion()}

    def recall_per_kind(self) -> dict:
        found = Counter(t["kind"] for t, _ in self.pairs)
        total = found + Counter(t["kind"] for t in self.misses)
        return {k: (found[k] / total[k] if total[k] else None) for k in FAULT_KINDS}

    def confusion(self) -> dict:
        """``{true kind: {predicted kind: count, "missed": count}}`` plus ``"false alarm": {predicted kind: count}``."""
        out = {k: {**{q: 0 for q in FAULT_KINDS}, "missed": 0} for k in FAULT_KINDS}
        for t, p in self.pairs:
            out[t["kind"]][p["kind"]] += 1
        for t in self.misses:
            out[t["kind"]]["missed"] += 1
        out["false alarm"] = {q: 0 for q in FAULT_KINDS}
        for p in self.false_alarms:
            out["false alarm"][p["kind"]] += 1
        return out

    def recall_by_size(self, edges: dict[str, np.ndarray]) -> dict:
        """Per kind, per size bin (``edges[kind]``, m): ``{"centre_m", "faults", "recall"}``."""
        found = [(t, True) for t, _ in self.pairs] + [(t, False) for t in self.misses]
        out = {}
        for kind, e in edges.items():
            rows = []
            for lo, hi in zip(e[:-1], e[1:]):
                hits = [ok for t, ok in found if t["kind"] == kind and lo <= abs(t["size"]) <= hi]
                rows.append({"centre_m": 0.5 * (lo + hi), "low_m": float(lo), "high_m": float(hi),
                             "faults": len(hits), "recall": (sum(hits) / len(hits)) if hits else None})
            out[kind] = rows
        return out


def _share(flags) -> float | None:
    flags = list(flags)
    return sum(flags) / len(flags) if flags else None


def size_edges(labels: list[dict]) -> dict[str, np.ndarray]:
    """Per kind present, ``SIZE_BINS`` equal bins of |main size| between its smallest and largest (m)."""
    out = {}
    for kind in FAULT_KINDS:
        sizes = [abs(f["size"]) for f in labels if f["kind"] == kind and math.isfinite(f["size"])]
        if sizes:
            lo, hi = min(sizes), max(sizes)
            out[kind] = np.linspace(lo, hi if hi > lo else lo * 1.001 + 1e-9, SIZE_BINS + 1)
    return out
