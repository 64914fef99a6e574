"""Fuzzy skyhook (docs/paper.md §6): Mamdani, 9 + 9 triangular input sets, 7 output sets, 81 rules.

Inputs: ``V`` (m/s), the container's lateral velocity at the shoe, and ``V_r``
(m/s), container − shoe velocity; output: the damper current ``I`` (A).  Each
input is multiplied by its gain before fuzzification and clipped to its
universe (as scikit-fuzzy does); the defuzzified current is multiplied by the
output gain and clipped to [0, 1] A.  AND is min, implication min,
aggregation max, defuzzification centroid.

The system is defined once, below, by the peaks of its sets.  Every set is a
triangle whose feet are the neighbouring peaks (the outermost sets are
half-triangles, their peak on the universe edge), so the memberships of each
variable sum to one.  Two evaluators read those definitions:

* :meth:`FuzzySkyhook.current_skfuzzy`: scikit-fuzzy's
  ``ControlSystemSimulation`` (tens of ms per evaluation: the reference, for
  tests and benchmarks);
* :meth:`FuzzySkyhook.current`: numpy-vectorized, for the control loop.  It
  computes the centroid exactly, with no grid: between two neighbouring
  output peaks only those two sets are non-zero, and the area and moment of
  ``max(min(α, 1 - s), min(β, s))`` over the interval have closed forms in the
  cut levels α, β (derived in ``_prepare_fast``), so area and moment of the
  whole output are one small matrix product.

scikit-fuzzy works on discrete universes.  Its input memberships are linear
interpolation of the sampled triangles, exact when the vertices are grid
points; its output adds the points where each set is cut (exact) but not the
points where two neighbouring cut sets cross, which costs it an error of order
``step**2``.  The universes below put every vertex on the grid and use a
0.001 A output step, so scikit-fuzzy's own answer is within ~1e-5 A of the
exact centroid (tests/controllers/test_controllers.py measures the two against each other).
"""

from __future__ import annotations

import bisect

import numpy as np

from .base import CURRENT_MAX, CURRENT_MIN, Controller, Observation, check_positive

INPUT_LABELS = ("NB", "NM", "NS", "NVS", "ZE", "PVS", "PS", "PM", "PB")
OUTPUT_LABELS = ("PA", "PB", "PC", "PD", "PE", "PF", "PG")

#: Peaks of the input sets (m/s) and of the output sets (A), docs/paper.md §6.
V_PEAKS = (-0.1, -0.075, -0.05, -0.025, 0.0, 0.025, 0.05, 0.075, 0.1)
VR_PEAKS = (-0.2, -0.15, -0.1, -0.05, 0.0, 0.05, 0.1, 0.15, 0.2)
I_PEAKS = (0.0, 0.15, 0.3, 0.55, 0.7, 0.85, 1.0)

#: Universe grid steps for scikit-fuzzy: each divides every peak spacing, so all
#: vertices are grid points (checked in ``_universe``).
V_STEP = 0.0025  # m/s, 81 points
VR_STEP = 0.005  # m/s, 81 points
I_STEP = 0.001  # A, 1001 points

#: This project's tuned input/output gains (v_gain, vr_gain, out_gain), see :class:`FuzzySkyhook`.
TUNED_GAINS = (2.0, 2.0, 1.0)

#: Table 4: rows V_r, columns V, both NB ... PB.
RULE_TABLE = """
V_r\\V  NB NM NS NVS ZE PVS PS PM PB
NB     PD PC PB PA  PA PA  PA PA PA
NM     PE PD PC PB  PA PA  PA PA PA
NS     PF PE PD PC  PA PA  PA PA PA
NVS    PG PF PE PD  PA PA  PA PA PA
ZE     PG PG PG PG  PA PG  PG PG PG
PVS    PA PA PA PA  PA PD  PE PF PG
PS     PA PA PA PA  PA PC  PD PE PF
PM     PA PA PA PA  PA PB  PC PD PE
PB     PA PA PA PA  PA PA  PB PC PD
"""


def parse_rule_table(text: str = RULE_TABLE) -> np.ndarray:
    """Table 4 as a (9, 9) array of output-set indices, ``[i_vr, i_v]``."""
    lines = [ln.split() for ln in text.strip().splitlines()]
    header, rows = lines[0][1:], lines[1:]
    if tuple(header) != INPUT_LABELS or tuple(r[0] for r in rows) != INPUT_LABELS:
        raise ValueError(f"rule table must have rows and columns {INPUT_LABELS}")
    out = np.empty((len(INPUT_LABELS), len(INPUT_LABELS)), dtype=int)
    for i, row in enumerate(rows):
        if len(row) != len(INPUT_LABELS) + 1:
            raise ValueError(f"rule table row {row[0]} has {len(row) - 1} entries: need {len(INPUT_LABELS)}")
        for j, label in enumerate(row[1:]):
            if label not in OUTPUT_LABELS:
                raise ValueError(f"rule table entry {label!r} (row {row[0]}): allowed {OUTPUT_LABELS}")
            out[i, j] = OUTPUT_LABELS.index(label)
    return out


def triangles(peaks) -> np.ndarray:
    """(n, 3) triangle vertices ``(a, b, c)``: peak ``b``, feet at the neighbouring peaks."""
    p = np.asarray(peaks, dtype=float)
    if np.any(np.diff(p) <= 0):
        raise ValueError(f"set peaks must increase strictly: got {tuple(p)}")
    left = np.concatenate([p[:1], p[:-1]])
    right = np.concatenate([p[1:], p[-1:]])
    return np.stack([left, p, right], axis=1)


def _segment(x: float, peaks) -> tuple[int, float]:
    """Index k and position s in [0, 1] of ``x`` between peaks k and k + 1 (x within the peaks)."""
    k = min(bisect.bisect_right(peaks, x) - 1, len(peaks) - 2)
    return k, (x - peaks[k]) / (peaks[k + 1] - peaks[k])


def _universe(peaks, step: float) -> np.ndarray:
    """Grid from the first to the last peak with every peak on it (else ``ValueError``)."""
    lo, hi = peaks[0], peaks[-1]
    n = int(round((hi - lo) / step)) + 1
    grid = np.linspace(lo, hi, n)
    k = (np.asarray(peaks) - lo) / step
    if np.max(np.abs(k - np.round(k))) > 1e-9:
        raise ValueError(f"universe step {step} does not put every vertex {tuple(peaks)} on the grid")
    return grid


class FuzzySkyhook(Controller):
    """Fuzzy skyhook controller.

    Parameters
    ----------
    v_gain : float
        Input gain on ``V`` (dimensionless, > 0), applied before fuzzification.
    vr_gain : float
        Input gain on ``V_r`` (dimensionless, > 0).
    out_gain : float
        Output gain on the defuzzified current (dimensionless, > 0); the
        result is clipped to [0, 1] A.
    config : hoist_mj.model.params.Config, optional
        Accepted for a uniform registry; the law needs no plant parameter.

    Default gains ``v_gain = vr_gain = out_gain = 1``: the paper's controller.
    The source paper (Section V-A) gives the universes of V (±0.1 m/s), V_r
    (±0.2 m/s) and I (0-1 A) and says an input scaling gain precedes
    fuzzification and an output scaling gain follows defuzzification, but
    gives no value for either; a gain it does not state is read as 1, so the
    universes are used as printed.

    This project's tuned variant is ``FuzzySkyhook(v_gain=2, vr_gain=2,
    out_gain=1)`` (:data:`TUNED_GAINS`), reached by arguments.  Its source: the
    rule base is a fuzzy ``I ∝ V / V_r``; what matters is where typical signals
    land in the universes.  On the earlier default plant (the one-row fit,
    ``models/plants/one_row_fit.toml``) the analytic model with the damper
    fitted gives, per shoe, 95th-percentile ``|V|`` of 0.04-0.07 m/s and
    ``|V_r|`` of 0.007-0.03 m/s: with unit gains V_r lives in the ZE/PVS sets
    and the law is close to on-off skyhook.  A sweep of ``v_gain`` in
    {0.5 ... 4} x ``vr_gain`` in {1 ... 16} on that model (RMS of the
    acceleration after the fault) was flat near its optimum: (2, 2) gave
    -68.9 % against no damper, the best point -69.6 % (``scripts/tune_gains.py``).
    ``out_gain = 1`` keeps the output universe as the damper's 0-1 A.
    """

    name = "fuzzy_skyhook"

    def __init__(self, v_gain: float = 1.0, vr_gain: float = 1.0, out_gain: float = 1.0, config=None):
        self._in_gain = np.ones((2, 1))  # (v_gain, vr_gain) as the fast path uses them
        self.v_gain = v_gain
        self.vr_gain = vr_gain
        self.out_gain = out_gain
        self.v_sets = triangles(V_PEAKS)
        self.vr_sets = triangles(VR_PEAKS)
        self.i_sets = triangles(I_PEAKS)
        self.rules = parse_rule_table()
        if not (np.allclose(self.i_sets[1:, 0], self.i_sets[:-1, 1])
                and np.allclose(self.i_sets[:-1, 2], self.i_sets[1:, 1])):
            raise ValueError("the exact centroid needs output sets whose feet are the neighbouring peaks")
        self._prepare_fast()
        self._rules_list = self.rules.tolist()
        self._intervals = list(zip(I_PEAKS[:-1], np.diff(I_PEAKS).tolist()))
        self._sim = None

    # Gains are properties so that tuning them on a live instance is checked and
    # reaches the fast path's cached gain vector.
    @property
    def v_gain(self) -> float:
        return float(self._in_gain[0, 0])

    @v_gain.setter
    def v_gain(self, value: float) -> None:
        self._set_input_gain(0, "v_gain", value)

    @property
    def vr_gain(self) -> float:
        return float(self._in_gain[1, 0])

    @vr_gain.setter
    def vr_gain(self, value: float) -> None:
        self._set_input_gain(1, "vr_gain", value)

    def _set_input_gain(self, row: int, name: str, value: float) -> None:
        self._in_gain[row, 0] = check_positive("FuzzySkyhook", name, value, "(dimensionless)")
        # Python floats for the per-tick path (numpy scalars are ~10x slower there).
        self._gains_py = (float(self._in_gain[0, 0]), float(self._in_gain[1, 0]))

    @property
    def out_gain(self) -> float:
        return self._out_gain

    @out_gain.setter
    def out_gain(self, value: float) -> None:
        self._out_gain = float(check_positive("FuzzySkyhook", "out_gain", value, "(dimensionless)"))

    # ------------------------------------------------------------- fast path
    def _prepare_fast(self) -> None:
        """Constants of the fast evaluator, derived from the set definitions."""
        # Input triangles: rise = 1 + (x - b)/(b - a), fall = 1 + (b - x)/(c - b); a
        # shoulder (a == b or b == c) gets slope 0 on its open side.  Both inputs
        # are evaluated in one pass, as x * slope + offset over (input, rise/fall, set).
        in_sets = np.stack([self.v_sets, self.vr_sets])  # (2, 9, 3)
        a, b, c = in_sets[..., 0], in_sets[..., 1], in_sets[..., 2]
        inv_rise = np.divide(1.0, b - a, out=np.zeros_like(b), where=b > a)
        inv_fall = np.divide(1.0, c - b, out=np.zeros_like(b), where=c > b)
        self._in_slope = np.stack([inv_rise, -inv_fall], axis=1)[:, None]  # (2, 1, 2, 9)
        self._in_offset = np.stack([1.0 - b * inv_rise, 1.0 + b * inv_fall], axis=1)[:, None]
        self._in_lo = np.array([[self.v_sets[0, 1]], [self.vr_sets[0, 1]]])
        self._in_hi = np.array([[self.v_sets[-1, 1]], [self.vr_sets[-1, 1]]])
        # Rules grouped by output set, for a max-reduction per set.
        flat = self.rules.ravel()  # index [i_vr * 9 + i_v]
        self._rule_order = np.argsort(flat, kind="stable")
        counts = np.bincount(flat, minlength=len(OUTPUT_LABELS))
        if np.any(counts == 0):
            raise ValueError(f"every output set needs a rule: {OUTPUT_LABELS} have {tuple(counts)} rules")
        self._rule_starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
        # Exact centroid.  Interval k between output peaks p_k and p_k+1 (length
        # L_k), coordinate s in [0, 1]; cut levels alpha = act_k, beta = act_k+1.
        # The aggregated membership there is g = max(A, B) with A = min(alpha, 1-s)
        # and B = min(beta, s), and max(A, B) = A + B - min(A, B), where
        # min(A, B) = min(m, s, 1-s) with m = min(alpha, beta, 1/2) (a clipped tent,
        # area T = m - m^2, symmetric about s = 1/2).  Over s in [0, 1]:
        #   area(A) = F(alpha) = alpha - alpha^2/2,
        #   moment(A) = M(alpha) = alpha/2 - alpha^2/2 + alpha^3/6,
        #   area(B) = F(beta), moment(B) = F(beta) - M(beta) (B is A mirrored),
        # so area_k = F(alpha) + F(beta) - T and s-moment_k = M(alpha) + F(beta) - M(beta) - T/2,
        # and in amperes area = sum L_k area_k, moment = sum L_k (p_k area_k + L_k s-moment_k).
        # Everything is linear in the features [act, act^2, act^3, m, m^2]:
        # one matrix W maps them to (area, moment).
        p = self.i_sets[:, 1]
        length = np.diff(p)
        n_out, n_int = len(p), len(length)
        f_poly, m_poly, t_poly = np.array([1.0, -0.5, 0.0]), np.array([0.5, -0.5, 1.0 / 6.0]), np.array([1.0, -1.0])
        w = np.zeros((3 * n_out + 2 * n_int, 2))

        def add(term: int, poly: np.ndarray, area_coef: float, moment_coef: float) -> None:
            for power, coef in enumerate(poly):
                w[power * n_out + term] += coef * np.array([area_coef, moment_coef])

        for k in range(n_int):
            lk, pk = length[k], p[k]
            add(k, f_poly, lk, lk * pk)  # F(alpha)
            add(k, m_poly, 0.0, lk * lk)  # M(alpha)
            add(k + 1, f_poly, lk, lk * pk + lk * lk)  # F(beta)
            add(k + 1, m_poly, 0.0, -lk * lk)  # -M(beta)
            for power, coef in enumerate(t_poly):  # -T
                w[3 * n_out + power * n_int + k] -= coef * np.array([lk, lk * pk + 0.5 * lk * lk])
        self._centroid_w = w

    def defuzzified(self, v, vr) -> np.ndarray:
        """Exact centroid (A), before the output gain, of gained inputs already within the universes.

        ``v``, ``vr``: 1-D arrays of the same length (m/s, after the gains).
        """
        return self._centroid(np.stack([np.asarray(v, dtype=float), np.asarray(vr, dtype=float)]))

    def _centroid(self, x: np.ndarray) -> np.ndarray:
        # x: (2, n) gained, clipped inputs.  Memberships (2, n, 9): min of rise and fall.
        mu = (x[:, :, None, None] * self._in_slope + self._in_offset).min(axis=2)
        np.maximum(mu, 0.0, out=mu)
        n = x.shape[1]
        strength = np.minimum(mu[1][:, :, None], mu[0][:, None, :]).reshape(n, -1)  # [i_vr, i_v]
        act = np.maximum.reduceat(strength[:, self._rule_order], self._rule_starts, axis=1)  # (n, 7)
        m = np.minimum(np.minimum(act[:, :-1], act[:, 1:]), 0.5)
        act2 = act * act
        features = np.concatenate([act, act2, act2 * act, m, m * m], axis=1)
        area, moment = (features @ self._centroid_w).T
        return moment / area

    def current(self, v, vr):
        """Damper current (A) for container velocity ``v`` and relative velocity ``vr`` (m/s).

        Vectorized over arrays of the same shape; a float for scalar inputs.
        Gains are applied, inputs clipped to the universes, the output gain
        applied and the result clipped to [0, 1] A.
        """
        v_arr = np.asarray(v, dtype=float)
        vr_arr = np.asarray(vr, dtype=float)
        if v_arr.shape != vr_arr.shape:
            raise ValueError(f"FuzzySkyhook.current: v has shape {v_arr.shape} and vr {vr_arr.shape}: "
                             "allowed the same shape")
        # np.minimum/np.maximum rather than np.clip: same result, a fraction of the call overhead.
        x = np.stack([v_arr.ravel(), vr_arr.ravel()])
        x *= self._in_gain
        np.maximum(x, self._in_lo, out=x)
        np.minimum(x, self._in_hi, out=x)
        out = self._centroid(x)
        out *= self._out_gain
        np.maximum(out, CURRENT_MIN, out=out)
        np.minimum(out, CURRENT_MAX, out=out)
        return out.item() if v_arr.ndim == 0 else out.reshape(v_arr.shape)

    def current_point(self, v: float, vr: float) -> float:
        """:meth:`current` for one damper in plain Python: the per-tick path.

        numpy's per-call overhead dominates on four points (~50 µs a tick);
        this walks only what can fire.  Inside the universes each input lies
        between two neighbouring peaks with memberships (1 - s, s), so at most
        four rules fire; the centroid is the same closed form as the vectorized
        path (see ``_prepare_fast``), summed over the intervals that carry
        activation.  The tests hold it to the vectorized evaluator.
        """
        gv, gr = self._gains_py  # Python floats: numpy scalars would make every operation ~10x slower
        iv, sv = _segment(min(max(v * gv, V_PEAKS[0]), V_PEAKS[-1]), V_PEAKS)
        ir, sr = _segment(min(max(vr * gr, VR_PEAKS[0]), VR_PEAKS[-1]), VR_PEAKS)
        rules = self._rules_list
        act = [0.0] * len(I_PEAKS)
        for i_v, mu_v in ((iv, 1.0 - sv), (iv + 1, sv)):
            if mu_v <= 0.0:
                continue
            for i_r, mu_r in ((ir, 1.0 - sr), (ir + 1, sr)):
                if mu_r <= 0.0:
                    continue
                w = mu_v if mu_v < mu_r else mu_r
                o = rules[i_r][i_v]
                if w > act[o]:
                    act[o] = w
        area = moment = 0.0
        for j, (p, length) in enumerate(self._intervals):
            a, b = act[j], act[j + 1]
            if a == 0.0 and b == 0.0:
                continue
            m = min(a, b, 0.5)
            tent = m - m * m
            fa, fb = a - 0.5 * a * a, b - 0.5 * b * b
            ma = 0.5 * a - 0.5 * a * a + a * a * a / 6.0
            mb = 0.5 * b - 0.5 * b * b + b * b * b / 6.0
            area_j = fa + fb - tent
            area += length * area_j
            moment += length * (p * area_j + length * (ma + fb - mb - 0.5 * tent))
        out = self._out_gain * moment / area
        return CURRENT_MIN if out < CURRENT_MIN else CURRENT_MAX if out > CURRENT_MAX else float(out)

    def __call__(self, obs: Observation) -> np.ndarray:
        v, vr = obs.v.tolist(), obs.vr.tolist()
        point = self.current_point
        return np.array([point(v[0], vr[0]), point(v[1], vr[1]), point(v[2], vr[2]), point(v[3], vr[3])])

    def kernel(self):
        """The compiled law (``controllers.kernels.fuzzy_skyhook``) with this object's gains, sets and rules.

        ``None`` when the sets are not neighbour-footed triangles (the layout
        the exact evaluator assumes) or a subclass changed the law.
        """
        if not self.kernel_matches(FuzzySkyhook):
            return None
        sets = (self.v_sets, self.vr_sets, self.i_sets)
        # The description is rebuilt only when something it is built from changed (a run reuses it:
        # the engine copies its arrays); the key is every input's content.
        key = (self.v_gain, self.vr_gain, self.out_gain, self.rules.tobytes(), *(s.tobytes() for s in sets))
        cached = getattr(self, "_kernel_cache", None)
        if cached is not None and cached[0] == key:
            return cached[1]
        if not all(np.array_equal(s, triangles(s[:, 1])) for s in sets):
            return None
        from controllers.kernels import fuzzy_skyhook as fk
        from hoist_kernels.parts import LawKernel

        params = fk.params(self.v_sets[:, 1], self.vr_sets[:, 1], self.i_sets[:, 1], self.rules, self.v_gain,
                           self.vr_gain, self.out_gain, CURRENT_MIN, CURRENT_MAX)
        # The state is the kernel's scratch space for the output sets' activations.
        spec = LawKernel(fk.fuzzy_skyhook, params=params, state=np.zeros(len(self.i_sets)))
        self._kernel_cache = (key, spec)
        return spec

    # ---------------------------------------------------- scikit-fuzzy path
    def control_system(self):
        """The same system as a ``skfuzzy.control.ControlSystem`` (built from the same sets)."""
        import skfuzzy as fuzz
        from skfuzzy import control as ctrl

        v = ctrl.Antecedent(_universe(V_PEAKS, V_STEP), "V")
        vr = ctrl.Antecedent(_universe(VR_PEAKS, VR_STEP), "V_r")
        current = ctrl.Consequent(_universe(I_PEAKS, I_STEP), "I", defuzzify_method="centroid")
        for var, sets, labels in ((v, self.v_sets, INPUT_LABELS), (vr, self.vr_sets, INPUT_LABELS),
                                  (current, self.i_sets, OUTPUT_LABELS)):
            for label, abc in zip(labels, sets):
                var[label] = fuzz.trimf(var.universe, list(abc))
        rules = [ctrl.Rule(vr[INPUT_LABELS[i]] & v[INPUT_LABELS[j]], current[OUTPUT_LABELS[self.rules[i, j]]])
                 for i in range(len(INPUT_LABELS)) for j in range(len(INPUT_LABELS))]
        return ctrl.ControlSystem(rules)

    def simulation(self):
        """A cached ``ControlSystemSimulation`` of :meth:`control_system` (inputs clipped to bounds)."""
        if self._sim is None:
            from skfuzzy import control as ctrl

            self._sim = ctrl.ControlSystemSimulation(self.control_system(), clip_to_bounds=True)
        return self._sim

    def current_skfuzzy(self, v, vr):
        """:meth:`current` computed by scikit-fuzzy, one point at a time (slow: ~40 ms each)."""
        v_arr = np.asarray(v, dtype=float)
        vr_arr = np.asarray(vr, dtype=float)
        if v_arr.shape != vr_arr.shape:
            raise ValueError(f"FuzzySkyhook.current_skfuzzy: v has shape {v_arr.shape} and vr "
                             f"{vr_arr.shape}: allowed the same shape")
        sim = self.simulation()
        out = np.empty(v_arr.size)
        for k, (vk, vrk) in enumerate(zip(v_arr.ravel(), vr_arr.ravel())):
            # scikit-fuzzy clips the gained inputs to the universes itself.
            sim.input["V"] = self.v_gain * vk
            sim.input["V_r"] = self.vr_gain * vrk
            sim.compute()
            out[k] = sim.output["I"]
        out = np.clip(self.out_gain * out, CURRENT_MIN, CURRENT_MAX)
        return out.item() if v_arr.ndim == 0 else out.reshape(v_arr.shape)

    def __repr__(self) -> str:
        return f"FuzzySkyhook(v_gain={self.v_gain:g}, vr_gain={self.vr_gain:g}, out_gain={self.out_gain:g})"
