"""A learned detector: candidates at a low threshold, classified by gradient-boosted trees trained on ``train``.

Candidates and features: :mod:`.events` (``k = K_CANDIDATES`` noise levels,
so nearly every fault yields one; paired and unpaired; the 36 features of
:data:`hoist_mj.studies.detectors.events.FEATURE_NAMES`).  Training matches
each ``train`` record's candidates to its true faults (:func:`.scoring.match`)
and fits four scikit-learn ``HistGradientBoosting`` models (they take the
features' NaN, a level that never reaches the candidate, as it is; seeded, so
a fit is reproducible):

* ``kind``: none (no fault there: an echo, a ramp's far end, noise), step,
  bump, gap, bend or ramp, classes weighted to balance them;
* ``side``: A or B, on the matched candidates;
* ``size``: the fault's signed main size (``height``; ``width`` for a gap;
  ``amplitude`` for a bend; in mm for the fit), on the matched candidates;
* ``offset``: true minus candidate position (m), on the matched candidates.

Prediction keeps the candidates whose probability of "none" is below 1/2;
its confidence is 1 - P(none).  A bend or a ramp jolts at both ends: of two
kept candidates of one kind closer than that kind's extent (the 95th
percentile of its length in ``train``, at least ``DEDUPE_M``), the later
goes; of two of any kinds closer than ``DEDUPE_M``, the less confident.
"""

from __future__ import annotations

import numpy as np

from hoist_mj.studies.dataset.spec import FAULT_KINDS
from hoist_mj.studies.detectors.base import MAIN_SIZE
from hoist_mj.studies.detectors.events import FEATURE_NAMES, Prepared, candidates, features
from hoist_mj.studies.detectors.scoring import match

K_CANDIDATES = 5.0
DEDUPE_M = 1.0
NONE = "none"
SEED = 0


def _model(kind: str):
    from sklearn.ensemble import HistGradientBoostingClassifier, HistGradientBoostingRegressor

    common = {"max_iter": 200, "learning_rate": 0.08, "early_stopping": False, "random_state": SEED}
    if kind == "classifier":
        return HistGradientBoostingClassifier(class_weight="balanced", **common)
    return HistGradientBoostingRegressor(**common)


class _Constant:
    """A model of one class or value (a training split that holds only one)."""

    def __init__(self, value):
        self.value = value
        self.classes_ = np.array([value])

    def predict(self, X):
        return np.full(len(X), self.value, dtype=object if isinstance(self.value, str) else float)

    def predict_proba(self, X):
        return np.ones((len(X), 1))


class SklearnClassifier:
    """Candidates classified by gradient-boosted trees (module docstring)."""

    name = "sklearn_classifier"

    def __init__(self):
        self.models: dict = {}
        self.extent: dict[str, float] = {}

    def fit(self, samples) -> SklearnClassifier:
        from threadpoolctl import threadpool_limits

        # One thread: the trees are small, and OpenMP's threads fighting other work on a loaded machine
        # cost 30x the fit itself (measured here).
        with threadpool_limits(1):
            return self._fit_all(samples)

    def _fit_all(self, samples) -> SklearnClassifier:
        X, kinds, matched_rows, sides, sizes, offsets = [], [], [], [], [], []
        lengths: dict[str, list[float]] = {k: [] for k in FAULT_KINDS}
        for record, labels in samples:
            for f in labels:
                lengths[f["kind"]].append(f["end"] - f["position"])
            prep = Prepared(record)
            cands = candidates(prep, K_CANDIDATES)
            if not cands:
                continue
            F = features(prep, cands)
            hit = {j: i for i, j in match(labels, [{"position": c.position} for c in cands])}
            for j, c in enumerate(cands):
                X.append(F[j])
                if j in hit:
                    t = labels[hit[j]]
                    kinds.append(t["kind"])
                    matched_rows.append(len(X) - 1)
                    sides.append(t["side"])
                    sizes.append(1e3 * t["size"])
                    offsets.append(t["position"] - c.position)
                else:
                    kinds.append(NONE)
        X = np.array(X) if X else np.zeros((0, len(FEATURE_NAMES)))
        self.models["kind"] = self._fit(_model("classifier"), X, np.array(kinds, dtype=object), NONE)
        Xm = X[matched_rows] if matched_rows else np.zeros((0, len(FEATURE_NAMES)))
        self.models["side"] = self._fit(_model("classifier"), Xm, np.array(sides, dtype=object), "A")
        self.models["size"] = self._fit(_model("regressor"), Xm, np.array(sizes), 0.0)
        self.models["offset"] = self._fit(_model("regressor"), Xm, np.array(offsets), 0.0)
        self.training = {"candidates": len(X), "matched": len(matched_rows)}
        self.extent = {k: max(DEDUPE_M, float(np.percentile(v, 95))) for k, v in lengths.items() if v}
        return self

    @staticmethod
    def _fit(model, X, y, default):
        values = np.unique(y) if len(y) else np.array([])
        if len(values) < 2:
            return _Constant(values[0] if len(values) else default)
        return model.fit(X, y)

    def __call__(self, record) -> list[dict]:
        from threadpoolctl import threadpool_limits

        if not self.models:
            raise RuntimeError("sklearn_classifier: call fit(train samples) first")
        with threadpool_limits(1):
            return self._predict(record)

    def _predict(self, record) -> list[dict]:
        prep = Prepared(record)
        cands = candidates(prep, K_CANDIDATES)
        if not cands:
            return []
        F = features(prep, cands)
        km = self.models["kind"]
        proba = km.predict_proba(F)
        classes = list(km.classes_)
        p_none = proba[:, classes.index(NONE)] if NONE in classes else np.zeros(len(F))
        keep = np.flatnonzero(p_none < 0.5)
        if keep.size == 0:
            return []
        Fk = F[keep]
        fault_cols = [i for i, c in enumerate(classes) if c != NONE]
        kinds = [classes[fault_cols[int(np.argmax(proba[r, fault_cols]))]] for r in keep]
        sides = self.models["side"].predict(Fk)
        sizes = self.models["size"].predict(Fk) / 1e3
        offs = self.models["offset"].predict(Fk)
        out = []
        for n, r in enumerate(keep):
            kind = kinds[n] if kinds[n] in FAULT_KINDS else "step"
            out.append({"kind": kind, "side": str(sides[n]), "position": float(cands[r].position + offs[n]),
                        MAIN_SIZE[kind]: float(sizes[n]), "confidence": float(1.0 - p_none[r])})
        return _dedupe(out, self.extent)


def _dedupe(faults: list[dict], extent: dict[str, float]) -> list[dict]:
    starts: list[dict] = []
    for f in sorted(faults, key=lambda f: f["position"]):  # a fault's far end after its start: drop it
        reach = extent.get(f["kind"], DEDUPE_M)
        if not any(g["kind"] == f["kind"] and 0 <= f["position"] - g["position"] < reach for g in starts):
            starts.append(f)
    kept: list[dict] = []
    for f in sorted(starts, key=lambda f: -f["confidence"]):
        if all(abs(f["position"] - g["position"]) >= DEDUPE_M for g in kept):
            kept.append(f)
    return sorted(kept, key=lambda f: f["position"])
