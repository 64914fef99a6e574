"""Compiled fuzzy skyhook: the exact Mamdani centroid of ``FuzzySkyhook.current_point``, sets and rules as data.

Same arithmetic as ``FuzzySkyhook.current_point`` (Python floats there, float64
here, the operations in the same order): per damper, clip the gained inputs
to the universes, find the two neighbouring peaks of each input (memberships
``1 - s`` and ``s``), fire the at most four rules (min), aggregate per output
set (max), and sum the closed-form area and moment of each interval between
neighbouring output peaks (derived in ``FuzzySkyhook._prepare_fast``).

Parameters (:func:`params`)::

    [n_v, n_vr, n_i, v_gain, vr_gain, out_gain, i_min, i_max,
     V peaks (n_v, m/s), V_r peaks (n_vr, m/s), I peaks (n_i, A),
     rule table (n_vr * n_v output-set indices, row V_r, column V)]

State: ``n_i`` values of scratch space (the activations of the output sets;
nothing is kept between ticks).
"""

from __future__ import annotations

import numpy as np

from hoist_kernels.parts import OBS_V, OBS_VR, law_kernel

_HEADER = 8


def params(v_peaks, vr_peaks, i_peaks, rules, v_gain: float, vr_gain: float, out_gain: float,
           i_min: float, i_max: float) -> np.ndarray:
    """The parameter array of :func:`fuzzy_skyhook` (layout in the module docstring)."""
    v_peaks, vr_peaks, i_peaks = (np.asarray(p, dtype=np.float64) for p in (v_peaks, vr_peaks, i_peaks))
    rules = np.asarray(rules)
    if rules.shape != (len(vr_peaks), len(v_peaks)):
        raise ValueError(f"fuzzy kernel: rule table has shape {rules.shape}: allowed ({len(vr_peaks)}, "
                         f"{len(v_peaks)}), rows V_r and columns V")
    head = [len(v_peaks), len(vr_peaks), len(i_peaks), v_gain, vr_gain, out_gain, i_min, i_max]
    return np.concatenate([np.array(head, dtype=np.float64), v_peaks, vr_peaks, i_peaks,
                           rules.astype(np.float64).ravel()])


@law_kernel
def fuzzy_skyhook(obs, params, state, command):
    n_v, n_r, n_i = int(params[0]), int(params[1]), int(params[2])
    gv, gr, go, i_min, i_max = params[3], params[4], params[5], params[6], params[7]
    vp = params[_HEADER:_HEADER + n_v]
    rp = params[_HEADER + n_v:_HEADER + n_v + n_r]
    ip = params[_HEADER + n_v + n_r:_HEADER + n_v + n_r + n_i]
    rules = params[_HEADER + n_v + n_r + n_i:]
    # The output sets' activations: scratch space in the state (one per set, see FuzzySkyhook.kernel),
    # so the law allocates nothing per tick.
    act = state if len(state) >= n_i else np.empty(n_i)
    for d in range(4):
        # Clip as Python's min(max(x, lo), hi) does.
        x = obs[OBS_V + d] * gv
        x = max(x, vp[0])
        x = min(x, vp[n_v - 1])
        y = obs[OBS_VR + d] * gr
        y = max(y, rp[0])
        y = min(y, rp[n_r - 1])
        # Segment: bisect_right(peaks, x) - 1, at most n - 2.
        iv = 0
        while iv < n_v - 2 and vp[iv + 1] <= x:
            iv += 1
        sv = (x - vp[iv]) / (vp[iv + 1] - vp[iv])
        ir = 0
        while ir < n_r - 2 and rp[ir + 1] <= y:
            ir += 1
        sr = (y - rp[ir]) / (rp[ir + 1] - rp[ir])
        act[:] = 0.0
        for a in range(2):
            i_v = iv + a
            mu_v = 1.0 - sv if a == 0 else sv
            if mu_v <= 0.0:
                continue
            for b in range(2):
                i_r = ir + b
                mu_r = 1.0 - sr if b == 0 else sr
                if mu_r <= 0.0:
                    continue
                w = min(mu_r, mu_v)
                o = int(rules[i_r * n_v + i_v])
                act[o] = max(act[o], w)
        area = 0.0
        moment = 0.0
        for j in range(n_i - 1):
            p = ip[j]
            length = ip[j + 1] - ip[j]
            a_ = act[j]
            b_ = act[j + 1]
            if a_ == 0.0 and b_ == 0.0:
                continue
            m = min(a_, b_, 0.5)
            tent = m - m * m
            fa, fb = a_ - 0.5 * a_ * a_, b_ - 0.5 * b_ * b_
            ma = 0.5 * a_ - 0.5 * a_ * a_ + a_ * a_ * a_ / 6.0
            mb = 0.5 * b_ - 0.5 * b_ * b_ + b_ * b_ * b_ / 6.0
            area_j = fa + fb - tent
            area += length * area_j
            moment += length * (p * area_j + length * (ma + fb - mb - 0.5 * tent))
        out = go * moment / area
        command[d] = i_min if out < i_min else min(out, i_max)
    return 0
