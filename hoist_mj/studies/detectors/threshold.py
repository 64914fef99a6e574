"""The baseline: a threshold on the high-passed acceleration peaks, calibrated on ``train``.

Every paired candidate (:mod:`.events`: a jolt met by the upper pair, then by
the lower pair at the same height) whose peak exceeds ``k`` noise levels is
a fault.  Fitting on ``train`` chooses:

* ``k`` from :data:`K_GRID` and the merging distance from :data:`MERGE_GRID`
  (candidates closer than it to the one before are that fault's far end: a
  bend or a ramp jolts at both ends), the pair with the best F1
  (:mod:`.scoring`);
* the position offset: the median of (true - candidate) position over the
  matched pairs (a jolt starts where the roller first touches, before or
  after the fault's nominal start);
* the kind: the commonest kind in ``train`` (a threshold cannot tell kinds);
* the side: from the sign of the upper level's first jolt, the mapping the
  matched pairs vote for (a fault into guide A's rollers pushes the
  container towards B, +x);
* the size: ``|size| = exp(a) p2p^b v^c``, a least-squares fit in logs of the
  upper level's peak-to-peak acceleration ``p2p`` and the speed ``v``.
"""

from __future__ import annotations

from collections import Counter

import numpy as np

from hoist_mj.studies.detectors.base import MAIN_SIZE
from hoist_mj.studies.detectors.events import FEATURE_NAMES, Prepared, candidates, features
from hoist_mj.studies.detectors.scoring import Tally, match

K_GRID = (5.0, 6.0, 8.0, 10.0, 12.0, 15.0, 20.0, 30.0)
MERGE_GRID = (0.0, 1.0, 2.0, 3.0)  # m
_COL = {n: i for i, n in enumerate(FEATURE_NAMES)}


class ThresholdPeak:
    """Threshold on the peaks (module docstring); usable unfitted with ``k`` and plain defaults."""

    name = "threshold_peak"

    def __init__(self, k: float = 10.0, merge: float = 1.0):
        self.k = k
        self.merge = merge
        self.offset = 0.0
        self.kind = "step"
        self.positive_side = "A"
        self.size_coef = None  # (a, b, c) of the log fit

    def _found(self, prep: Prepared, k: float) -> tuple[list, np.ndarray]:
        cands = [c for c in candidates(prep, k) if c.paired]
        return cands, features(prep, cands) if cands else np.zeros((0, len(FEATURE_NAMES)))

    @staticmethod
    def _merged(cands: list, merge: float) -> list[int]:
        """Indices of the candidates kept: each farther than ``merge`` from the last one kept."""
        keep: list[int] = []
        for i, c in enumerate(cands):  # paired candidates come sorted by position
            if not keep or c.position - cands[keep[-1]].position >= merge:
                keep.append(i)
        return keep

    def fit(self, samples) -> ThresholdPeak:
        per_k: dict[float, list] = {k: [] for k in K_GRID}
        kinds: Counter = Counter()
        for record, labels in samples:
            prep = Prepared(record)
            kinds.update(f["kind"] for f in labels)
            km = (prep.z[-1] - prep.z[0]) / 1000.0
            for k in K_GRID:
                cands, feats = self._found(prep, k)
                per_k[k].append((labels, cands, feats, km))
        if kinds:
            self.kind = kinds.most_common(1)[0][0]

        def f1(k: float, merge: float) -> float:
            tally = Tally()
            for labels, cands, _, km in per_k[k]:
                tally.add(labels, [{"position": cands[i].position} for i in self._merged(cands, merge)], km)
            return tally.detection()["f1"] or 0.0

        self.k, self.merge = max(((k, m) for k in K_GRID for m in MERGE_GRID), key=lambda km: (f1(*km), km))
        offsets, votes, logs = [], Counter(), []
        for labels, cands_all, feats_all, _ in per_k[self.k]:
            keep = self._merged(cands_all, self.merge)
            cands, feats = [cands_all[i] for i in keep], feats_all[keep]
            for i, j in match(labels, [{"position": c.position} for c in cands]):
                t = labels[i]
                offsets.append(t["position"] - cands[j].position)
                sign = feats[j, _COL["top_sign"]]
                votes[(sign, t["side"])] += 1
                p2p, v = feats[j, _COL["top_p2p"]], feats[j, _COL["speed"]]
                if t["size"] and p2p > 0 and v > 0:
                    logs.append((np.log(abs(t["size"])), np.log(p2p), np.log(v)))
        if offsets:
            self.offset = float(np.median(offsets))
        if votes:
            self.positive_side = "A" if votes[(1.0, "A")] + votes[(-1.0, "B")] >= votes[(1.0, "B")] + \
                votes[(-1.0, "A")] else "B"
        if len(logs) >= 3:
            y, x1, x2 = np.array(logs).T
            design = np.column_stack([np.ones_like(x1), x1, x2])
            self.size_coef = tuple(np.linalg.lstsq(design, y, rcond=None)[0])
        return self

    def __call__(self, record) -> list[dict]:
        prep = Prepared(record)
        cands, feats = self._found(prep, self.k)
        keep = self._merged(cands, self.merge)
        cands, feats = [cands[i] for i in keep], feats[keep]
        out = []
        other = "B" if self.positive_side == "A" else "A"
        for c, f in zip(cands, feats):
            fault = {"kind": self.kind, "side": self.positive_side if f[_COL["top_sign"]] >= 0 else other,
                     "position": c.position + self.offset, "confidence": float(min(1.0, c.snr / (2.0 * self.k)))}
            p2p, v = f[_COL["top_p2p"]], f[_COL["speed"]]
            if self.size_coef is not None and p2p > 0 and v > 0:
                a, b, cc = self.size_coef
                fault[MAIN_SIZE[self.kind]] = float(np.exp(a + b * np.log(p2p) + cc * np.log(v)))
            out.append(fault)
        return out
