"""Guard 1 of issue 21: the two plants as each other's check, over every fault the schema accepts.

Hypothesis draws fault lists of every kind (step, bump, gap, bend, ramp, random, profile), of any size
and length the schema accepts (heights up to the shoe travel, lengths from 0.1 mm to 5 m, some under
the rollers at t = 0), on either guide, one to three at a time.  Each is either refused in one line that
names what is allowed, or run on the MuJoCo prototype (compiled engine) and the analytic model, whose
first-impact peaks must then agree:

    |P - A| <= 10 % of the larger + 1e-3 m/s^2

(measured over 300 draws: every compared pair within 4.2 %; a 3.4 mm x 3.2 mm bend, its crest 5 ticks
long, reads 8.6 % apart at 1 ms in a run of its own.  The floor, 1/500 of the default step's peak, is
where faults of micrometres compete with the plants' own residual motion: a 10 um ramp reads 2e-4 against
4e-4 m/s^2).  Where the plants differ by design the check says why instead:

* a **gap**: the prototype's 1 kg rim dips into the open joint and strikes its far edge; the analytic
  model has no rim mass (and for a gap narrower than a tick's travel sees no dip at all).  Believe the
  prototype (README, "What the prototype cannot resolve").  Only a finite peak is required.
* a **contact loss**: a roller lifts off (a large step away from the rollers), which the analytic
  model's bilateral roller spring cannot do; the run must say so in a warning.
* a fault **too short for the control tick** (its roller-path event lasts fewer ticks than its kind
  needs): both plants sample it once a tick, so their numbers depend on the tick; the run must say so in
  a warning (a shorter ``control_period`` resolves it, and then they agree: tests in
  test_faces_short_faults.py).

The examples are derandomised (the same 30 every run, ~30 s); ``HYPOTHESIS_FACES_EXAMPLES=200`` runs more.
"""

import dataclasses
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hoist_mj.errors import ParameterError
from hoist_mj.model.config_io import config_from_dict
from hoist_mj.model.faults import MeasuredProfile
from hoist_mj.model.params import Config, check_config
from hoist_mj.sim import loop
from hoist_mj.sim.events import run_warnings
from hoist_mj.studies.metrics import impact_peak

RTOL, ATOL = 0.10, 1e-3
EXAMPLES = int(os.environ.get("HYPOTHESIS_FACES_EXAMPLES", "30"))

side = st.sampled_from(["A", "B"])
sign = st.sampled_from([-1.0, 1.0])
height = st.builds(lambda s, e: s * 10.0 ** e, sign, st.floats(-5.0, np.log10(0.0499)))
length = st.builds(lambda e: 10.0 ** e, st.floats(-4.0, np.log10(5.0)))
position = st.sampled_from([8.5, 9.3, 2.0])  # 2 m: between the rollers at t = 0

step = st.fixed_dictionaries({"kind": st.just("step"), "side": side, "height": height, "position": position})
bump = st.fixed_dictionaries({"kind": st.just("bump"), "side": side, "height": height, "length": length,
                              "position": position})
bend = st.fixed_dictionaries({"kind": st.just("bend"), "side": side, "amplitude": height, "length": length,
                              "position": position})
ramp = st.fixed_dictionaries({"kind": st.just("ramp"), "side": side, "height": height, "length": length,
                              "position": position})
gap = st.fixed_dictionaries({"kind": st.just("gap"), "side": side, "position": position,
                             "width": st.builds(lambda e: 10.0 ** e, st.floats(-5.0, np.log10(0.299)))})


@st.composite
def random_guide(draw):
    lmin = 10.0 ** draw(st.floats(np.log10(0.005), np.log10(5.0)))
    start = draw(st.sampled_from([0.0, 8.5]))  # 0 m: under the rollers at t = 0
    return {"kind": "random", "side": draw(side), "rms": 10.0 ** draw(st.floats(-5.0, np.log10(0.0099))),
            "wavelength_min": lmin, "wavelength_max": lmin * 10.0 ** draw(st.floats(0.05, 2.0)),
            "exponent": draw(st.floats(-1.0, 5.0)), "seed": draw(st.integers(0, 1000)),
            "start": start, "end": start + 10.0 ** draw(st.floats(-1.0, 1.5))}


@st.composite
def survey(draw):
    n = draw(st.integers(2, 12))
    gaps = draw(st.lists(st.floats(1e-3, 1.0), min_size=n - 1, max_size=n - 1))
    z = np.concatenate([[draw(st.sampled_from([0.0, 8.5]))], np.cumsum(gaps)]) if n > 1 else np.zeros(1)
    z[1:] += z[0]
    y = draw(st.lists(st.floats(-0.02, 0.02), min_size=n, max_size=n))
    return {"kind": "profile", "side": draw(side), "positions": tuple(float(v) for v in z),
            "offsets": tuple(float(v) for v in y)}


faults = st.lists(st.one_of(step, bump, bend, ramp, gap, random_guide(), survey()), min_size=1, max_size=3)


def _config(tables) -> Config:
    profiles = [t for t in tables if t["kind"] == "profile"]
    others = [t for t in tables if t["kind"] != "profile"]
    cfg = config_from_dict({"faults": others or [{"kind": "step", "height": 0.0}], "scenario": {"duration": 1.0}})
    if not profiles:
        return cfg
    # A survey is a file in TOML; here its points go straight into the fault (the same object the file gives).
    extra = tuple(MeasuredProfile(side=t["side"], file="drawn.csv", digest=str(hash(t["positions"] + t["offsets"])),
                                  positions=t["positions"], offsets=t["offsets"]) for t in profiles)
    faults_ = (cfg.faults if others else ()) + extra
    out = Config(cfg.hoist, faults_, dataclasses.replace(cfg.scenario, faults=faults_))
    check_config(out)
    return out


@pytest.mark.slow
@settings(max_examples=EXAMPLES, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(faults)
def test_prototype_and_analytic_agree_on_the_first_impact_or_say_why(tables):
    try:
        cfg = _config(tables)
    except ParameterError as exc:  # refused: one line that says what is allowed
        msg = str(exc)
        assert "\n" not in msg and "allowed" in msg, msg
        return
    runs = {p: loop.run(cfg, "none", plant_kind=p) for p in ("prototype", "analytic")}
    proto, ana = runs["prototype"], runs["analytic"]
    P, A = (impact_peak(r["t"], r["acc"], cfg) for r in (proto, ana))
    assert np.isfinite(P) and np.isfinite(A)
    warnings = run_warnings(proto.meta)
    ev = proto.meta["events"]
    if any(f.kind == "gap" for f in cfg.faults):
        return  # by design: the prototype's rim strikes the far edge (see the module docstring)
    if ev["contact_lost"]:
        assert any(w.startswith("contact lost") for w in warnings)
        return
    if ev["face_unresolved"]:
        assert any(w.startswith("guide face unresolved") for w in warnings)
        return
    assert abs(P - A) <= RTOL * max(P, A) + ATOL, (P, A, cfg.faults)
