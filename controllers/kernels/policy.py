"""Compiled MLP policy (``controllers.policy.Policy`` from a file): the network of the policy file, in numba.

Per tick: ``x_j = (obs_j - offset_j) * scale_j`` for the inputs the network
reads (scale not 0; the others never enter, so the acceleration the tick
leaves NaN when the law does not read it stays out), then per layer
``y = W x + b`` (summed over the inputs in order), the activation between
layers (tanh or relu), and the output map to currents (``squash``:
``(tanh(y) + 1) / 2``; ``clip``: ``min(max(y, 0), 1)``).  The Python
``MLP.__call__`` computes the same with numpy's matrix products, so the two
agree to rounding (~1e-16 A), not bit for bit.

Parameters (:func:`params`)::

    [n_layers, activation (0 tanh, 1 relu), output (0 squash, 1 clip), n_used,
     used input indices (n_used), their offsets (n_used), their scales (n_used),
     then per layer: n_out, n_in, W (n_out x n_in, row-major), b (n_out)]

The first layer's ``W`` keeps only the used inputs' columns.  State: scratch
for two layers' activations (no memory between ticks: the law is stateless).
"""

from __future__ import annotations

import math

import numpy as np

from controllers.kernels import law_kernel

_TANH, _RELU = 0.0, 1.0
_SQUASH, _CLIP = 0.0, 1.0


def params(net) -> tuple[np.ndarray, int]:
    """``(parameter array, scratch size)`` of :func:`policy` for a ``controllers.policy.MLP``."""
    used = net.used
    head = [float(len(net.weights)), _TANH if net.activation == "tanh" else _RELU,
            _SQUASH if net.output == "squash" else _CLIP, float(len(used))]
    parts = [np.array(head), used.astype(np.float64), net.obs_offset[used], net.obs_scale[used]]
    widest = len(used)
    for i, (w, b) in enumerate(zip(net.weights, net.biases)):
        w = w[:, used] if i == 0 else w
        parts += [np.array([float(w.shape[0]), float(w.shape[1])]), w.ravel(), b]
        widest = max(widest, w.shape[0])
    return np.concatenate(parts), 2 * widest


@law_kernel
def policy(obs, params, state, command):
    n_layers, act, out, n_used = int(params[0]), params[1], params[2], int(params[3])
    half = state.shape[0] // 2
    x = state[:half]
    y = state[half:]
    p = 4
    for j in range(n_used):
        i = int(params[p + j])
        x[j] = (obs[i] - params[p + n_used + j]) * params[p + 2 * n_used + j]
    p += 3 * n_used
    n_in = n_used
    for layer in range(n_layers):
        n_out, n_w = int(params[p]), int(params[p + 1])
        p += 2
        b = p + n_out * n_w
        for r in range(n_out):
            s = 0.0
            row = p + r * n_w
            for c in range(n_in):
                s += params[row + c] * x[c]
            s += params[b + r]
            if layer < n_layers - 1:
                s = math.tanh(s) if act == _TANH else (s if s > 0.0 else 0.0)
            y[r] = s
        p = b + n_out
        for r in range(n_out):
            x[r] = y[r]
        n_in = n_out
    for i in range(4):
        s = x[i]
        if out == _SQUASH:
            command[i] = 0.5 * (math.tanh(s) + 1.0)
        else:
            command[i] = min(max(s, 0.0), 1.0)
    return 0
