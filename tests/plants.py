"""Shared test fixtures: named plants for tests written around a specific plant's numbers, observations, and the
compiled engine's comparison with the Python engine.

Most mechanism tests (sweep plumbing, modes, events, sensitivity trends, the
prototype's geometry checks) were derived on the earlier default plant, the
fit to Table 5's no-control row (``models/plants/one_row_fit.toml``: shoes
symmetric about the centre of mass, the window at the passage).  They check
the mechanism, not the plant, so they keep that plant by name; the default
plant (the joint fit) has its own tests (tests/studies/test_calibration.py).
"""

import math
from pathlib import Path

import numpy as np

from controllers import Observation
from hoist_mj.model.config_io import load_config

ONE_ROW_FIT = Path(__file__).resolve().parents[1] / "models" / "plants" / "one_row_fit.toml"


def one_row_config():
    """The one-row fit (10 t, symmetric shoes, k_r 1.47e5 N/m, ...) on the default scenario."""
    return load_config(ONE_ROW_FIT)


#: Side signs of the four shoes: the container gets +f1 - f2 + f3 - f4 (docs/paper.md §2).
SIDE = np.array([1.0, -1.0, 1.0, -1.0])


def make_obs(acc=0.0, v=(0.0,) * 4, vr=(0.0,) * 4, deflection=(0.0,) * 4, deflection_rate=(0.0,) * 4, t=0.0):
    """An Observation with zeros where not given (SI: m/s^2, m/s, m, s)."""
    return Observation(t=t, acc=acc, v=v, vr=vr, deflection=deflection, deflection_rate=deflection_rate)


def assert_same_run(a, b, rel=1e-9):
    """Run ``a`` (compiled engine) records what run ``b`` (Python engine) records: every signal within ``rel`` of
    its largest magnitude (the issue's bound), the same events and the same meta."""
    assert a.meta["engine"] == "compiled" and b.meta["engine"] == "python"
    assert set(a.signals) == set(b.signals) and a.units == b.units
    for name, want in b.signals.items():
        got = a[name]
        assert got.shape == want.shape and got.dtype == want.dtype, name
        scale = np.abs(want).max()
        np.testing.assert_allclose(got, want, rtol=0, atol=rel * scale, err_msg=name)
    ea, eb = a.meta["events"], b.meta["events"]
    assert ea.keys() == eb.keys()
    for key, value in eb.items():
        if isinstance(value, float):
            assert math.isclose(ea[key], value, rel_tol=rel, abs_tol=1e-12), key
        else:
            assert ea[key] == value, key
    for key in ("controller", "actuator", "plant", "ticks", "control_period_s", "physics_substeps"):
        assert a.meta[key] == b.meta[key]
