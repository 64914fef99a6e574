"""Benchmark: the fast fuzzy-skyhook evaluator against scikit-fuzzy, side by side in one run.

Both evaluate the same system (``controllers.fuzzy_skyhook.FuzzySkyhook`` at its
default gains) on the same inputs: random (V, V_r) pairs drawn so that about a
third of each coordinate lies beyond its universe.  scikit-fuzzy's
``ControlSystemSimulation`` is called once per point, as a loop would (its
cache cannot help: no input repeats).  The fast evaluator is timed two ways:
one point per call, and four points per call (one per shoe, as the control
loop calls it each tick; per-evaluation time = call time / 4).  The headline
``fuzzy_speedup_vs_skfuzzy`` uses the one-point call, the conservative one.

Usage: ``python scripts/bench_fuzzy.py [--n-skfuzzy N]``; ``measure()`` returns
the numbers as a dict for ``scripts/bench.py``.
"""

from __future__ import annotations

import argparse
import json
import time
import warnings

import numpy as np

from controllers.fuzzy_skyhook import V_PEAKS, VR_PEAKS, FuzzySkyhook


def _inputs(ctrl: FuzzySkyhook, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    v = rng.uniform(-1.5, 1.5, n) * V_PEAKS[-1] / ctrl.v_gain
    vr = rng.uniform(-1.5, 1.5, n) * VR_PEAKS[-1] / ctrl.vr_gain
    return v, vr


def _best_of(fn, repeats: int) -> float:
    """Best wall time (s) of ``repeats`` runs of ``fn`` (the least disturbed by other load)."""
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def measure(n_skfuzzy: int = 60, n_fast: int = 2000, seed: int = 0) -> dict:
    """Time both evaluators on the same inputs and compare their answers.

    Parameters
    ----------
    n_skfuzzy : points evaluated by scikit-fuzzy (each ~50 ms).
    n_fast : points evaluated by the fast path per timing run (same first
        ``n_skfuzzy`` points, then more from the same distribution).
    seed : random seed of the inputs.

    Returns
    -------
    dict with ``fuzzy_speedup_vs_skfuzzy`` (skfuzzy s/eval over fast s/eval,
    one point per call), ``fuzzy_speedup_vs_skfuzzy_loop`` (same, fast path at
    four points per call), ``skfuzzy_eval_s``, ``fast_eval_s``,
    ``fast_eval_loop_s`` (per evaluation), ``fast_call4_s`` (per call of four),
    ``max_abs_diff_A`` (largest |fast - skfuzzy| over the common points) and
    the point counts.
    """
    ctrl = FuzzySkyhook()
    v, vr = _inputs(ctrl, max(n_fast, n_skfuzzy), seed)
    vs, vrs = v[:n_skfuzzy], vr[:n_skfuzzy]

    with warnings.catch_warnings():
        # scikit-fuzzy 0.5 trips a numpy deprecation on every evaluation.
        warnings.simplefilter("ignore", DeprecationWarning)
        ctrl.current_skfuzzy(vs[:1], vrs[:1])  # build the system outside the timing
        ref = np.empty(n_skfuzzy)
        t0 = time.perf_counter()
        for k in range(n_skfuzzy):
            ref[k] = ctrl.current_skfuzzy(vs[k], vrs[k])
        skfuzzy_eval = (time.perf_counter() - t0) / n_skfuzzy

    fast_ref = np.array([ctrl.current(a, b) for a, b in zip(vs, vrs)])
    max_diff = float(np.max(np.abs(fast_ref - ref)))

    pairs = list(zip(v.tolist(), vr.tolist()))
    fast_eval = _best_of(lambda: [ctrl.current(a, b) for a, b in pairs], 5) / len(pairs)
    n4 = (len(v) // 4) * 4
    blocks = [(v[i:i + 4], vr[i:i + 4]) for i in range(0, n4, 4)]
    fast_call4 = _best_of(lambda: [ctrl.current(a, b) for a, b in blocks], 5) / len(blocks)
    fast_eval_loop = fast_call4 / 4
    # The per-tick path of the co-simulation (plain Python, one damper per call).
    point_eval = _best_of(lambda: [ctrl.current_point(a, b) for a, b in pairs], 5) / len(pairs)
    point_ref = np.array([ctrl.current_point(a, b) for a, b in zip(vs.tolist(), vrs.tolist())])
    max_diff = max(max_diff, float(np.max(np.abs(point_ref - ref))))

    return {
        "fuzzy_speedup_vs_skfuzzy_point": skfuzzy_eval / point_eval,
        "fast_point_eval_s": point_eval,
        "fuzzy_speedup_vs_skfuzzy": skfuzzy_eval / fast_eval,
        "fuzzy_speedup_vs_skfuzzy_loop": skfuzzy_eval / fast_eval_loop,
        "skfuzzy_eval_s": skfuzzy_eval,
        "fast_eval_s": fast_eval,
        "fast_eval_loop_s": fast_eval_loop,
        "fast_call4_s": fast_call4,
        "max_abs_diff_A": max_diff,
        "n_skfuzzy": n_skfuzzy,
        "n_fast": len(pairs),
    }


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n-skfuzzy", type=int, default=60, help="points for scikit-fuzzy (~50 ms each)")
    parser.add_argument("--json", action="store_true", help="print one JSON object only")
    args = parser.parse_args(argv)
    r = measure(n_skfuzzy=args.n_skfuzzy)
    if args.json:
        print(json.dumps(r))
        return
    print(f"scikit-fuzzy ControlSystemSimulation: {r['skfuzzy_eval_s'] * 1e3:9.2f} ms / evaluation "
          f"({r['n_skfuzzy']} points)")
    print(f"fast evaluator, 1 point per call:     {r['fast_eval_s'] * 1e6:9.2f} us / evaluation")
    print(f"fast evaluator, 4 points per call:    {r['fast_eval_loop_s'] * 1e6:9.2f} us / evaluation "
          f"({r['fast_call4_s'] * 1e6:.2f} us / call)")
    print(f"per-tick point evaluator (loop path): {r['fast_point_eval_s'] * 1e6:9.2f} us / evaluation "
          f"(speedup {r['fuzzy_speedup_vs_skfuzzy_point']:.0f} x)")
    print(f"speedup (1 point per call):           {r['fuzzy_speedup_vs_skfuzzy']:9.0f} x   (target >= 1000 x)")
    print(f"speedup (4 points per call):          {r['fuzzy_speedup_vs_skfuzzy_loop']:9.0f} x")
    print(f"max |I_fast - I_skfuzzy|:             {r['max_abs_diff_A']:9.2e} A   (required < 1e-3 A)")


if __name__ == "__main__":
    main()
