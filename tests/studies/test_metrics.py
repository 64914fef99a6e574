"""Table-5 metrics on synthetic signals, and the compare job's output."""

import json

import numpy as np
import pytest
from plants import one_row_config  # written for the one-row plant (tests/plants.py)

import controllers
from hoist_mj.model.config_io import with_overrides
from hoist_mj.model.guide import passage_time
from hoist_mj.sim import loop
from hoist_mj.studies.compare import compare
from hoist_mj.studies.metrics import acceleration_metrics, chatter, reductions, settling_time, summarize


def test_rms_mean_max_of_a_known_signal_over_the_post_passage_window():
    cfg = one_row_config()
    t = np.arange(8001) * 1e-3
    t0 = passage_time(cfg.hoist, cfg.scenario)
    after = t >= t0
    n = int(after.sum())
    # Before the passage a huge value that must be ignored; after it a sine of
    # amplitude 0.3 on an offset 0.05, with exactly 13 periods over the n
    # window samples, so its sample mean is 0 and its mean square 1/2 exactly.
    phase = 2 * np.pi * 13 * np.arange(n) / n
    a = np.full_like(t, 100.0)
    a[after] = 0.05 + 0.3 * np.sin(phase)
    m = acceleration_metrics(t, a, cfg)
    assert m["mean"] == pytest.approx(0.05, abs=1e-12)
    assert m["rms"] == pytest.approx(np.sqrt(0.05**2 + 0.3**2 / 2), rel=1e-12)
    assert m["max"] == pytest.approx(0.05 + 0.3 * np.sin(phase).max(), abs=1e-15)


def test_reductions_compare_magnitudes_like_table5():
    base = {"rms": 0.1682, "mean": -0.0120, "max": 0.3894}
    fuzzy = {"rms": 0.0886, "mean": 0.0093, "max": 0.2516}
    red = reductions(fuzzy, base)
    # The paper's printed reductions: -47.32 %, -22.50 %, -35.39 %.
    assert red["rms_reduction_pct"] == pytest.approx(47.32, abs=0.01)
    assert red["mean_reduction_pct"] == pytest.approx(22.50, abs=0.01)
    assert red["max_reduction_pct"] == pytest.approx(35.39, abs=0.01)


def test_settling_and_chatter_on_known_signals():
    cfg = one_row_config()
    t = np.arange(0, 8.0, 1e-3)
    t0 = passage_time(cfg.hoist, cfg.scenario)
    tau = 0.5
    x = np.where(t < t0, 0.0, np.exp(-(t - t0) / tau) * np.cos(2 * np.pi * 5 * (t - t0)))
    ts = settling_time(t, x, cfg)
    # The envelope falls below 2 % at tau ln 50 = 1.956 s; the last excursion beyond
    # the band is at a cosine peak before that, within one half period (0.1 s).
    assert 1.956 - 0.1 <= ts <= 1.956 + 1e-3
    cur = np.zeros((len(t), 4))
    cur[1::2] = 1.0  # switching fully every tick: total variation n - 1 A over the run
    np.testing.assert_allclose(chatter(t, cur), (len(t) - 1) / (t[-1] - t[0]), rtol=1e-12)


def test_same_controller_on_both_plants_gives_the_same_metrics():
    """Prototype and analytic model under the same controller: RMS, max and impact
    peak within 3 %.  The uncontrolled models agree to 0.24 % NRMSE in
    acceleration; closing the loop adds the on-off skyhook's sensitivity to the
    exact switching ticks (measured: 1.6 % on its impact peak).  The fuzzy
    skyhook at the paper's unit gains is close to on-off on this plant (V_r
    stays within its ZE/PVS sets): measured 3.5 % on its impact peak (0.3 % on
    models/plants/paper_fit.toml), so 4 % there; the tuned gains (2, 2, 1)
    measured 2.3 %."""
    cfg = with_overrides(one_row_config(), {"scenario.duration": 3.0})
    cases = [("passive_on", {}, 0.03), ("skyhook", {}, 0.03), ("fuzzy_skyhook", {}, 0.04),
             ("fuzzy_skyhook", {"v_gain": 2.0, "vr_gain": 2.0}, 0.03), ("pid", {}, 0.03)]
    for name, kwargs, impact_tol in cases:
        a = summarize(loop.run(cfg, controllers.make(name, cfg, **kwargs), plant_kind="analytic"), cfg)
        p = summarize(loop.run(cfg, controllers.make(name, cfg, **kwargs), plant_kind="prototype"), cfg)
        for key, tol in (("rms", 0.03), ("max", 0.03), ("impact_peak", impact_tol)):
            assert p[key] == pytest.approx(a[key], rel=tol), (name, kwargs, key)


@pytest.mark.slow
def test_compare_writes_summary_and_figures(tmp_path):
    from hoist_mj.views.compare_figures import write_figures

    cfg = with_overrides(one_row_config(), {"scenario.duration": 2.5})
    summary, results = compare(cfg, tmp_path, ["none", "passive_on", "fuzzy_skyhook"], plant_kind="analytic")
    write_figures(results, cfg, tmp_path)
    data = json.loads((tmp_path / "summary.json").read_text())
    rows = data["controllers"]
    assert set(rows) == {"none", "passive_on", "fuzzy_skyhook"}
    for row in rows.values():
        for key in ("rms", "mean", "max", "rms_reduction_pct", "mean_reduction_pct", "max_reduction_pct",
                    "peak_to_peak_displacement", "settling_time", "damper_energy", "peak_stroke", "chatter"):
            assert key in row
    assert rows["none"]["rms_reduction_pct"] == 0.0
    assert rows["fuzzy_skyhook"]["rms_reduction_pct"] > 0
    assert rows["fuzzy_skyhook"]["damper_energy"] > 0
    for f in ("fig18_displacement.png", "fig19_acceleration.png", "fig20_currents_fuzzy_skyhook.png",
              "none.npz", "fuzzy_skyhook.json"):
        assert (tmp_path / f).is_file()


def test_compare_is_deterministic(tmp_path):
    cfg = with_overrides(one_row_config(), {"scenario.duration": 2.0})
    a, _ = compare(cfg, None, ["none", "skyhook"], plant_kind="prototype")
    b, _ = compare(cfg, None, ["none", "skyhook"], plant_kind="prototype")
    for name in a["controllers"]:
        for key in ("rms", "mean", "max", "damper_energy"):
            assert a["controllers"][name][key] == b["controllers"][name][key]
