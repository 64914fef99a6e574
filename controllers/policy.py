"""A learned policy as a control law: an MLP from an ``.npz`` file (no torch needed), or any Python callable.

The file (:data:`FORMAT`) holds a multilayer perceptron from the 18 values of
an :class:`controllers.Observation` (the layout of the compiled laws and of the
Gymnasium environment, ``hoist_mj.envs.semi_active.OBSERVATION_FIELDS``: ``t``,
``acc``, then four each of ``v``, ``vr``, ``deflection``, ``deflection_rate``,
SI) to the four damper currents (A):

=================  =============  ===============================================================
key                shape / kind   meaning
=================  =============  ===============================================================
``format``         str            :data:`FORMAT`
``obs_offset``     (18,)          observation normalisation: ``x = (obs - obs_offset) * obs_scale``
``obs_scale``      (18,)          (same units as 1 / obs); a 0 drops that input (e.g. ``t``)
``weight_0`` ...   (out, in)      layer ``l``'s weights, ``y = weight_l @ x + bias_l``
``bias_0`` ...     (out,)         layer ``l``'s biases
``activation``     str            between layers: ``"tanh"`` or ``"relu"``
``output``         str            from the last layer's 4 outputs ``y`` to currents:
                                  ``"squash"``: ``I = (tanh(y) + 1) / 2`` (a SAC actor's mean);
                                  ``"clip"``: ``I = min(max(y, 0), 1)`` (a PPO actor's mean,
                                  clipped to the action box as the agent clips it)
=================  =============  ===============================================================

The first layer takes 18 inputs, the last gives 4; every value is finite.
A file that breaks any of this is refused when loaded, naming the file and
the key.  ``scripts/train_policy.py`` writes such files from a
Stable-Baselines3 model.

The law is stateless and deterministic (the policy's mean action).  From a
file it has a compiled kernel (``controllers.kernels.policy``), so it runs on
the fast engine; given a callable (``fn(obs_array) -> currents``) it runs on
the Python engine, which checks the currents as it checks any law's.

``controllers.make("policy", config)`` loads the shipped policy trained for
the config's hardware: ``models/policies/ideal.npz`` when its damper lag and
sensors are ideal, ``models/policies/realistic.npz`` otherwise (how the
benchmark runs it on each leaderboard, with nothing to tune);
``controllers.make("policy", config, file=PATH)`` loads another.
"""

from __future__ import annotations

import math
import zipfile
from pathlib import Path

import numpy as np

from hoist_mj.errors import InputFileError, ParameterError

from .base import N_SHOES, Controller, Observation

FORMAT = "hoist-mj-mlp-policy-1"
N_INPUTS = 18
ACTIVATIONS = ("tanh", "relu")
OUTPUTS = ("squash", "clip")
#: The shipped policies, by the hardware they were trained on.
POLICY_DIR = Path(__file__).resolve().parents[1] / "models" / "policies"
SHIPPED = {"ideal": POLICY_DIR / "ideal.npz", "realistic": POLICY_DIR / "realistic.npz"}


def observation_vector(obs: Observation) -> np.ndarray:
    """The 18 values of ``obs`` in the policy's (and the compiled laws') order."""
    out = np.empty(N_INPUTS)
    out[0], out[1] = obs.t, obs.acc
    out[2:6] = obs.v
    out[6:10] = obs.vr
    out[10:14] = obs.deflection
    out[14:18] = obs.deflection_rate
    return out


class MLP:
    """The network of a policy file (see the module docstring), evaluated in numpy."""

    def __init__(self, obs_offset, obs_scale, weights, biases, activation: str = "tanh", output: str = "squash",
                 source: str = "<arrays>"):
        self.source = source

        def bad(what: str) -> ParameterError:
            return ParameterError(f"policy {source}: {what}")

        if activation not in ACTIVATIONS:
            raise bad(f"activation = {activation!r} is invalid: allowed one of {', '.join(ACTIVATIONS)}")
        if output not in OUTPUTS:
            raise bad(f"output = {output!r} is invalid: allowed one of {', '.join(OUTPUTS)}")
        arrays = {"obs_offset": obs_offset, "obs_scale": obs_scale}
        arrays.update({f"weight_{i}": w for i, w in enumerate(weights)})
        arrays.update({f"bias_{i}": b for i, b in enumerate(biases)})
        clean = {}
        for key, value in arrays.items():
            try:
                arr = np.array(value, dtype=np.float64)
            except (TypeError, ValueError):
                raise bad(f"{key} is not an array of numbers") from None
            if not np.all(np.isfinite(arr)):
                raise bad(f"{key} holds non-finite values (NaN or inf): allowed finite numbers")
            clean[key] = arr
        if len(weights) != len(biases) or not weights:
            raise bad(f"{len(weights)} weight and {len(biases)} bias arrays: allowed one of each per layer, "
                      "at least one layer")
        for key in ("obs_offset", "obs_scale"):
            if clean[key].shape != (N_INPUTS,):
                raise bad(f"{key} has shape {clean[key].shape}: allowed ({N_INPUTS},), one value per observation")
        n_in = N_INPUTS
        for i in range(len(weights)):
            w, b = clean[f"weight_{i}"], clean[f"bias_{i}"]
            if w.ndim != 2 or w.shape[1] != n_in:
                raise bad(f"weight_{i} has shape {w.shape}: allowed (n, {n_in}) (the previous layer gives {n_in})")
            if b.shape != (w.shape[0],):
                raise bad(f"bias_{i} has shape {b.shape}: allowed ({w.shape[0]},), one per row of weight_{i}")
            n_in = w.shape[0]
        if n_in != N_SHOES:
            raise bad(f"the last layer gives {n_in} outputs: allowed {N_SHOES}, one current per damper")
        self.obs_offset, self.obs_scale = clean["obs_offset"], clean["obs_scale"]
        self.weights = [clean[f"weight_{i}"] for i in range(len(weights))]
        self.biases = [clean[f"bias_{i}"] for i in range(len(biases))]
        self.activation, self.output = activation, output
        #: The inputs the network reads (scale not 0); the others never enter, whatever their value.
        self.used = np.flatnonzero(self.obs_scale)
        self._w0 = np.ascontiguousarray(self.weights[0][:, self.used])

    @property
    def reads_acc(self) -> bool:
        """Whether the acceleration (input 1) enters the network."""
        return bool(self.obs_scale[1] != 0.0)

    @classmethod
    def load(cls, path) -> MLP:
        """Read a policy file; a missing, unreadable or malformed one is refused naming the file and the key."""
        path = Path(path)
        if not path.is_file():
            raise InputFileError(f"policy file {str(path)!r} not found (an .npz written by scripts/train_policy.py)")
        try:
            # Our own handle: np.load leaves its own open when the archive is broken.
            with open(path, "rb") as fh, np.load(fh, allow_pickle=False) as data:
                files = dict(data.items())
        except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
            raise ParameterError(f"policy {path}: not a readable .npz file ({type(exc).__name__}: {exc})") from None
        fmt = str(files.get("format", ""))
        if fmt != FORMAT:
            raise ParameterError(f"policy {path}: format = {fmt!r} is invalid: allowed {FORMAT!r}")
        missing = [k for k in ("obs_offset", "obs_scale", "weight_0", "bias_0", "activation", "output")
                   if k not in files]
        if missing:
            raise ParameterError(f"policy {path}: missing key(s) {', '.join(missing)}")
        n = 0
        while f"weight_{n}" in files:
            n += 1
        return cls(files["obs_offset"], files["obs_scale"], [files[f"weight_{i}"] for i in range(n)],
                   [files.get(f"bias_{i}", np.zeros(0)) for i in range(n)], str(files["activation"]),
                   str(files["output"]), source=str(path))

    def save(self, path, **extra: str) -> None:
        """Write the policy file (atomically); ``extra`` string entries are stored beside the arrays."""
        import io

        from hoist_mj.io_safe import write_bytes

        arrays = {"format": np.array(FORMAT), "obs_offset": self.obs_offset, "obs_scale": self.obs_scale,
                  "activation": np.array(self.activation), "output": np.array(self.output)}
        for i, (w, b) in enumerate(zip(self.weights, self.biases)):
            arrays[f"weight_{i}"], arrays[f"bias_{i}"] = w, b
        arrays.update({k: np.array(str(v)) for k, v in extra.items()})
        buf = io.BytesIO()
        np.savez(buf, **arrays)
        write_bytes(Path(path), buf.getvalue())

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """Currents (A, (4,)) for the observation array ``obs`` (18 values).

        The same arithmetic as the compiled kernel, in the same order, so the two agree to the
        last bit: each sum runs over the inputs left to right (``cumsum``, never BLAS's blocked
        sums), then adds the bias; ``tanh`` is the C library's (``math.tanh``), as numba calls it.
        """
        u = self.used
        x = (obs[u] - self.obs_offset[u]) * self.obs_scale[u]
        last = len(self.weights) - 1
        for i, (w, b) in enumerate(zip(self.weights, self.biases)):
            w = self._w0 if i == 0 else w
            y = (np.cumsum(w * x, axis=1)[:, -1] if w.shape[1] else np.zeros(w.shape[0])) + b
            if i < last:
                y = np.array([math.tanh(v) for v in y.tolist()]) if self.activation == "tanh" else np.where(
                    y > 0.0, y, 0.0)
            x = y
        if self.output == "squash":
            return np.array([0.5 * (math.tanh(v) + 1.0) for v in x.tolist()])
        return np.array([min(max(v, 0.0), 1.0) for v in x.tolist()])


def shipped_file(config=None) -> Path:
    """The shipped policy for ``config``'s hardware (ideal when its damper lag and sensors are ideal)."""
    sc = None if config is None else config.scenario
    ideal = sc is None or (sc.damper.ideal and sc.sensors.ideal)
    return SHIPPED["ideal" if ideal else "realistic"]


class Policy(Controller):
    """A learned policy: an MLP policy file, or a Python callable.

    Parameters
    ----------
    config : hoist_mj.model.params.Config, optional
        Chooses the shipped file when neither ``file`` nor ``fn`` is given (:func:`shipped_file`).
    file : str or Path, optional
        A policy file (the module docstring's format).
    fn : callable, optional
        ``fn(obs) -> currents``: ``obs`` the 18-value observation array (float64), the result four
        currents in A.  Runs on the Python engine only.
    """

    name = "policy"

    def __init__(self, config=None, file=None, fn=None):
        if fn is not None and file is not None:
            raise ParameterError("Policy: give file (a policy .npz) or fn (a callable), not both")
        if fn is not None and not callable(fn):
            raise ParameterError(f"Policy.fn = {fn!r} is invalid: allowed a callable obs (18,) -> currents (A, (4,))")
        self.fn = fn
        self.file = None if fn is not None else Path(file if file is not None else shipped_file(config))
        self.net = None if fn is not None else MLP.load(self.file)

    def __call__(self, obs: Observation) -> np.ndarray:
        x = observation_vector(obs)
        if self.fn is not None:
            return self.fn(x)
        return self.net(x)

    def kernel(self):
        """The compiled MLP (``controllers.kernels.policy``); ``None`` for a callable or a subclass."""
        if self.fn is not None or not self.kernel_matches(Policy):
            return None
        from controllers.kernels import LawKernel
        from controllers.kernels import policy as k

        params, scratch = k.params(self.net)
        return LawKernel(k.policy, params=params, state=np.zeros(scratch), reads_acc=self.net.reads_acc)

    def __repr__(self) -> str:
        what = f"fn={self.fn!r}" if self.fn is not None else f"file={str(self.file)!r}"
        return f"Policy({what})"
