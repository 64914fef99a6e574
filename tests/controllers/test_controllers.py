"""Tests of the damper controllers (controllers/), each against something independent.

Skyhook and PID signs are checked against the linear model's own deflection
map (hoist_mj.model.statespace), fuzzy corner cases against Table 4 read by hand
and triangle centroids computed by hand, the fast fuzzy evaluator against
scikit-fuzzy and against a brute-force fine-grid Mamdani written here, PID
against a hand-computed error sequence, and the inverse-model path against
the forward damper model.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from plants import SIDE, make_obs, one_row_config

import controllers
from controllers import Observation
from controllers.fuzzy_skyhook import I_PEAKS, INPUT_LABELS, V_PEAKS, VR_PEAKS, FuzzySkyhook
from controllers.pid import PIDSemiActive
from hoist_mj.model import mr_damper
from hoist_mj.model.config_io import default_config
from hoist_mj.model.params import Scenario
from hoist_mj.model.statespace import container_point_matrix, deflection_matrix
from hoist_mj.sim.plant import PlantReadings


@pytest.fixture(scope="module")
def config():
    return default_config()


@pytest.fixture(scope="module")
def unit_fuzzy():
    """Gains of 1, so a test input lands where it is written in the universes."""
    return FuzzySkyhook(v_gain=1.0, vr_gain=1.0, out_gain=1.0)


def consistent_state(rng, hoist, n=1):
    """Random generalised velocities and the observation fields they imply, via S and G of the linear model."""
    qd = rng.normal(0.0, 0.03, size=(n, 6))
    S, G = deflection_matrix(hoist), container_point_matrix(hoist)
    v = qd @ G.T
    vr = v - qd[:, 2:]
    return qd, v, vr, qd @ S.T


# ----------------------------------------------------------------- Observation
def test_observation_converts_and_is_frozen():
    obs = make_obs(acc=1, v=[1, 2, 3, 4])
    assert obs.v.dtype == float and obs.v.shape == (4,) and isinstance(obs.acc, float)
    with pytest.raises(dataclasses.FrozenInstanceError):
        obs.acc = 2.0


@pytest.mark.parametrize("field, value, match", [
    ("v", np.zeros(3), r"Observation\.v has shape \(3,\)"),
    ("deflection", np.zeros((4, 1)), r"Observation\.deflection has shape"),
    ("vr", [0.0, np.nan, 0.0, 0.0], r"Observation\.vr .* m/s is invalid"),
    ("deflection_rate", [0.0, 0.0, -np.inf, 0.0], r"Observation\.deflection_rate .* m/s is invalid"),
    ("acc", np.inf, r"Observation\.acc = inf m/s\^2 is invalid"),
    ("t", np.nan, r"Observation\.t = nan s is invalid"),
])
def test_observation_rejects_bad_fields(field, value, match):
    # The cheap finiteness check multiplies by zero: numpy warns on 0 * inf just before the error.
    with pytest.raises(ValueError, match=match), np.errstate(invalid="ignore"):
        make_obs(**{field: value})


def test_observation_from_readings_relative_velocity():
    z = np.zeros(4)
    r = PlantReadings(t=0.5, x_c=0.0, theta=0.0, v_c=0.0, omega=0.0, acc=0.2, shoe_x=z,
                      shoe_v=np.array([0.01, 0.02, 0.03, 0.04]), deflection=np.array([1e-3, 2e-3, 3e-3, 4e-3]),
                      deflection_rate=np.array([-0.1, 0.1, -0.2, 0.2]),
                      container_v_at_shoe=np.array([0.05, 0.05, -0.05, -0.05]), roller_force=z,
                      tyre_force=z, drive_force=0.0)
    obs = Observation.from_readings(r)
    np.testing.assert_allclose(obs.vr, [0.04, 0.03, -0.08, -0.09], rtol=0, atol=1e-15)  # container minus shoe
    np.testing.assert_array_equal(obs.v, r.container_v_at_shoe)
    assert (obs.t, obs.acc) == (0.5, 0.2)


def test_user_controller_in_a_few_lines():
    class Groundhook(controllers.Controller):
        name = "groundhook"

        def __call__(self, obs):
            return np.where((obs.v - obs.vr) * obs.vr < 0, 1.0, 0.0)

    ctrl = Groundhook()
    ctrl.reset()  # inherited no-op
    assert ctrl.actuator == "mr_damper"
    np.testing.assert_array_equal(ctrl(make_obs(v=[0.0, 0.0, 0.1, 0.1], vr=[0.1, -0.1, 0.05, 0.2])), [1, 1, 0, 1])
    with pytest.raises(NotImplementedError, match="must implement __call__"):
        controllers.Controller()(make_obs())


# -------------------------------------------------------------------- registry
def test_registry_names():
    assert controllers.NAMES == ("none", "passive_off", "passive_on", "skyhook", "groundhook", "hybrid",
                                 "fuzzy_skyhook", "pid", "clipped_optimal", "policy", "active_skyhook")


#: The laws that return currents (A) for MR dampers.
CURRENT_LAWS = [n for n in controllers.NAMES if n not in controllers.IDEAL_FORCE_NAMES]


@pytest.mark.parametrize("name", CURRENT_LAWS)
def test_registry_makes_each_controller(name, config):
    ctrl = controllers.make(name, config)
    assert isinstance(ctrl, controllers.Controller)
    assert ctrl.name == name
    assert ctrl.actuator == ("none" if name == "none" else "mr_damper")
    rng = np.random.default_rng(1)
    for _ in range(20):
        obs = make_obs(acc=rng.normal(0, 0.3), v=rng.normal(0, 0.05, 4), vr=rng.normal(0, 0.05, 4),
                       deflection=rng.normal(0, 0.005, 4), deflection_rate=rng.normal(0, 0.05, 4))
        out = ctrl(obs)
        assert isinstance(out, np.ndarray) and out.shape == (4,) and out.dtype == float
        assert np.all((out >= 0.0) & (out <= 1.0))


def test_registry_unknown_name_lists_allowed():
    with pytest.raises(ValueError) as err:
        controllers.make("lqr")
    msg = str(err.value)
    assert "'lqr'" in msg and all(n in msg for n in controllers.NAMES)


def test_registry_bad_argument():
    with pytest.raises(ValueError, match="controller 'pid': bad arguments"):
        controllers.make("pid", k_p=1.0)
    with pytest.raises(ValueError, match=r"FuzzySkyhook\.vr_gain = -1.0"):
        controllers.make("fuzzy_skyhook", vr_gain=-1.0)


@pytest.mark.parametrize("name", controllers.NAMES)
def test_controllers_deterministic_and_reset(name, config):
    rng = np.random.default_rng(2)
    seq = [make_obs(acc=rng.normal(0, 0.3), v=rng.normal(0, 0.05, 4), vr=rng.normal(0, 0.05, 4),
                    deflection=rng.normal(0, 0.005, 4), deflection_rate=rng.normal(0, 0.05, 4), t=k * 1e-3)
           for k in range(30)]
    a, b = controllers.make(name, config), controllers.make(name, config)
    first = np.array([a(o) for o in seq])
    np.testing.assert_array_equal(first, [b(o) for o in seq])
    a.reset()
    np.testing.assert_array_equal(first, [a(o) for o in seq])


# ----------------------------------------------------------- passive / skyhook
def test_passive_currents():
    obs = make_obs(v=[0.1] * 4, vr=[0.1] * 4)
    np.testing.assert_array_equal(controllers.make("passive_off")(obs), np.zeros(4))
    np.testing.assert_array_equal(controllers.make("passive_on")(obs), np.ones(4))
    with pytest.raises(ValueError, match=r"ConstantCurrent\.current = 1.5 A"):
        controllers.ConstantCurrent(1.5)


@pytest.mark.parametrize("v, vr, on", [
    (0.02, 0.01, True), (-0.02, -0.01, True),   # same sign: damp
    (0.02, -0.01, False), (-0.02, 0.01, False),  # opposite: a damper would push the container along
    (0.0, 0.01, False), (0.02, 0.0, False),    # product zero counts as off
])
def test_skyhook_sign_cases_same_on_every_shoe(v, vr, on):
    out = controllers.make("skyhook")(make_obs(v=[v] * 4, vr=[vr] * 4))
    np.testing.assert_array_equal(out, np.full(4, 1.0 if on else 0.0))


def test_skyhook_on_means_damper_takes_power_from_container(config):
    # Independent of the skyhook module's own sign reasoning: stroke rates come
    # from the linear model's deflection map S, the force on the container from
    # -S^T f, and the power damper i puts into the container is (side_i f_i) V_i.
    # Where skyhook switches on, a damper at 1 A must draw power from the
    # container's motion at that shoe; where it switches off, a damper (at any
    # current) would have fed power in, so switching it off is right.
    rng = np.random.default_rng(3)
    S = deflection_matrix(config.hoist)
    np.testing.assert_array_equal(-S[:, 0], SIDE)
    qd, v, vr, ddelta = consistent_state(rng, config.hoist, n=400)
    keep = np.all(np.abs(vr) > 0.005, axis=1)  # where the tanh term dominates the offset f0
    sky = controllers.make("skyhook")
    checked = 0
    for vk, vrk, dk in zip(v[keep], vr[keep], ddelta[keep]):
        on = sky(make_obs(v=vk, vr=vrk)) == 1.0
        power_full = SIDE * mr_damper.force(0.0, dk, np.ones(4)) * vk
        power_low = SIDE * mr_damper.force(0.0, dk, np.zeros(4)) * vk
        assert np.all(power_full[on] < 0)
        assert np.all(power_low[~on] > 0)
        checked += on.sum()
    assert checked > 100  # enough 'on' cases actually tested


# ----------------------------------------------------------------------- fuzzy
# Triangle centroids (a + b + c)/3 of the output sets, by hand from the peaks
# 0, 0.15, 0.3, 0.55, 0.7, 0.85, 1 (edge sets are half-triangles).
FULL_SET_CENTROID = {"PA": 0.15 / 3, "PB": 0.45 / 3, "PC": 1.0 / 3, "PD": 1.55 / 3,
                     "PE": 2.1 / 3, "PF": 2.55 / 3, "PG": 2.85 / 3}
PEAK = dict(zip(INPUT_LABELS, range(9)))

# (V set, V_r set, output set), read off Table 4 (rows V_r, columns V) by hand.
TABLE4_CELLS = [
    ("NB", "NB", "PD"), ("NVS", "NB", "PA"), ("NB", "NVS", "PG"), ("PB", "ZE", "PG"),
    ("ZE", "ZE", "PA"), ("ZE", "PB", "PA"), ("PVS", "PVS", "PD"), ("PS", "PVS", "PE"),
    ("PVS", "PM", "PB"), ("NS", "NB", "PB"), ("NM", "NS", "PE"), ("PM", "PB", "PC"),
    ("PB", "PS", "PF"),
]


def _cell_inputs(v_set, vr_set):
    return V_PEAKS[PEAK[v_set]], VR_PEAKS[PEAK[vr_set]]


@pytest.mark.parametrize("v_set, vr_set, out_set", TABLE4_CELLS)
def test_fuzzy_single_rule_gives_set_centroid(unit_fuzzy, v_set, vr_set, out_set):
    # Both inputs at a set peak: exactly one rule fires, at strength 1, and the
    # output is that set's full triangle.  Exact closed form: 1e-12 A.
    v, vr = _cell_inputs(v_set, vr_set)
    assert unit_fuzzy.current(v, vr) == pytest.approx(FULL_SET_CENTROID[out_set], abs=1e-12)


@pytest.mark.parametrize("v, vr, expected", [
    # V halfway PS..PM, V_r ZE: two rules, both PG, at 0.5.  PG cut at 0.5:
    # ramp 0.85..0.925 (area 0.01875, centroid 0.9) + plateau 0.925..1 (area
    # 0.0375, centroid 0.9625) -> 0.052969 / 0.05625.
    (0.0625, 0.0, (0.01875 * 0.9 + 0.0375 * 0.9625) / 0.05625),
    # V halfway NVS..ZE, V_r ZE: PG at 0.5 and PA at 0.5, mirror images about 0.5 A.
    (-0.0125, 0.0, 0.5),
    # Far beyond the universes: clipped to the edge (PB, NB -> PA; PB, ZE -> PG).
    (5.0, -3.0, FULL_SET_CENTROID["PA"]),
    (5.0, 0.0, FULL_SET_CENTROID["PG"]),
    (-5.0, -5.0, FULL_SET_CENTROID["PD"]),
])
def test_fuzzy_hand_cases(unit_fuzzy, v, vr, expected):
    assert unit_fuzzy.current(v, vr) == pytest.approx(expected, abs=1e-12)


def test_fuzzy_default_gains_are_the_papers_and_tuned_variant_is_reachable():
    from controllers.fuzzy_skyhook import TUNED_GAINS

    # The paper gives no gains: the default uses its universes as printed (gains 1).
    default = controllers.make("fuzzy_skyhook")
    assert (default.v_gain, default.vr_gain, default.out_gain) == (1.0, 1.0, 1.0)
    # The tuned variant keeps its old behaviour: (2, 2, 1) maps V = 0.03125 m/s,
    # V_r = 0 onto the hand case V = 0.0625 (halfway PS..PM), V_r = ZE of
    # test_fuzzy_hand_cases: two PG rules at 0.5.
    assert TUNED_GAINS == (2.0, 2.0, 1.0)
    tuned = controllers.make("fuzzy_skyhook", v_gain=2.0, vr_gain=2.0, out_gain=1.0)
    hand = (0.01875 * 0.9 + 0.0375 * 0.9625) / 0.05625
    assert tuned.current(0.03125, 0.0) == pytest.approx(hand, abs=1e-12)
    assert default.current(0.0625, 0.0) == pytest.approx(hand, abs=1e-12)
    assert default.current(0.03125, 0.0) != pytest.approx(hand, abs=1e-3)  # the two really differ


def test_fuzzy_gains():
    rng = np.random.default_rng(4)
    v, vr = rng.uniform(-0.1, 0.1, 50), rng.uniform(-0.2, 0.2, 50)
    base = FuzzySkyhook(v_gain=1.0, vr_gain=1.0, out_gain=1.0)
    gained = FuzzySkyhook(v_gain=2.5, vr_gain=0.4, out_gain=1.0)
    # Input gains multiply V and V_r before fuzzification.
    np.testing.assert_allclose(gained.current(v, vr), base.current(2.5 * v, 0.4 * vr), atol=1e-14)
    # The output gain multiplies after defuzzification; the result is clipped to [0, 1].
    half = FuzzySkyhook(v_gain=1.0, vr_gain=1.0, out_gain=0.5)
    np.testing.assert_allclose(half.current(v, vr), 0.5 * base.current(v, vr), atol=1e-14)
    double = FuzzySkyhook(v_gain=1.0, vr_gain=1.0, out_gain=2.0)
    np.testing.assert_allclose(double.current(v, vr), np.minimum(2.0 * base.current(v, vr), 1.0), atol=1e-14)
    # Gains set on a live instance take effect (and are checked).
    base.v_gain = 2.5
    base.vr_gain = 0.4
    np.testing.assert_array_equal(base.current(v, vr), gained.current(v, vr))
    with pytest.raises(ValueError, match=r"FuzzySkyhook\.v_gain = 0.0 \(dimensionless\) is invalid"):
        base.v_gain = 0.0


def test_fuzzy_shapes(unit_fuzzy):
    assert isinstance(unit_fuzzy.current(0.01, 0.02), float)
    assert unit_fuzzy.current(np.zeros((2, 3)), np.zeros((2, 3))).shape == (2, 3)
    with pytest.raises(ValueError, match="same shape"):
        unit_fuzzy.current(np.zeros(4), np.zeros(3))


def _brute_force_mamdani(v, vr, n_grid=200_001):
    """Independent Mamdani evaluation (min, min, max, centroid) on a fine output grid.

    Written from docs/paper.md §6 without the module's code: interpolated
    triangles between neighbouring peaks, Table 4 typed again below.
    """
    table = """PD PC PB PA PA PA PA PA PA
               PE PD PC PB PA PA PA PA PA
               PF PE PD PC PA PA PA PA PA
               PG PF PE PD PA PA PA PA PA
               PG PG PG PG PA PG PG PG PG
               PA PA PA PA PA PD PE PF PG
               PA PA PA PA PA PC PD PE PF
               PA PA PA PA PA PB PC PD PE
               PA PA PA PA PA PA PB PC PD"""
    rules = [["PA PB PC PD PE PF PG".split().index(x) for x in row.split()] for row in table.splitlines()]

    def mf(x, peaks, k):
        return np.interp(x, peaks, np.eye(len(peaks))[k])  # triangle, clipped outside the universe

    grid = np.linspace(0.0, 1.0, n_grid)
    out_mf = np.array([mf(grid, I_PEAKS, k) for k in range(7)])
    result = np.empty(len(v))
    for n, (vn, vrn) in enumerate(zip(v, vr)):
        act = np.zeros(7)
        for i in range(9):
            for j in range(9):
                w = min(mf(vrn, VR_PEAKS, i), mf(vn, V_PEAKS, j))
                act[rules[i][j]] = max(act[rules[i][j]], w)
        agg = np.max(np.minimum(act[:, None], out_mf), axis=0)
        result[n] = np.trapezoid(agg * grid, grid) / np.trapezoid(agg, grid)
    return result


@pytest.mark.slow
def test_fuzzy_fast_matches_brute_force(unit_fuzzy):
    # A 200,001-point trapezoid centroid misses kinks between grid points by
    # O(step^2) ~ 1e-10 A; 1e-8 A leaves room for that and nothing more.
    rng = np.random.default_rng(5)
    v = rng.uniform(-0.15, 0.15, 300)
    vr = rng.uniform(-0.3, 0.3, 300)
    np.testing.assert_allclose(unit_fuzzy.current(v, vr), _brute_force_mamdani(v, vr), rtol=0, atol=1e-8)


@pytest.fixture(scope="module")
def skfuzzy_points():
    """Random points in and beyond the universes (for the default gains), plus every peak pair and edges."""
    rng = np.random.default_rng(6)
    ctrl = FuzzySkyhook()  # default gains: the system the loop runs
    v_edge, vr_edge = V_PEAKS[-1] / ctrl.v_gain, VR_PEAKS[-1] / ctrl.vr_gain
    # 1.5 x the edge: about a third of each coordinate falls beyond the universe.
    v = rng.uniform(-1.5, 1.5, 200) * v_edge
    vr = rng.uniform(-1.5, 1.5, 200) * vr_edge
    pv, pvr = np.meshgrid(np.array(V_PEAKS) / ctrl.v_gain, np.array(VR_PEAKS) / ctrl.vr_gain)
    edges_v = np.array([1, -1, 1, -1, 3, -3, 0]) * v_edge
    edges_vr = np.array([1, -1, -1, 1, 0, 3, -3]) * vr_edge
    v = np.concatenate([v, pv.ravel(), edges_v])
    vr = np.concatenate([vr, pvr.ravel(), edges_vr])
    return ctrl, v, vr, ctrl.current_skfuzzy(v, vr)


@pytest.mark.slow
def test_fuzzy_fast_matches_skfuzzy(skfuzzy_points):
    # The issue asks for 1e-3 A.  We hold it to 1e-4 A: scikit-fuzzy's only
    # approximation here (all vertices on its grid, cut points added) is missing
    # the crossing of two neighbouring cut sets between points of its 0.001 A
    # output grid, O(step^2) ~ 1e-6 A; a difference of 1e-4 A would be a real
    # disagreement between the two systems, not resolution.
    ctrl, v, vr, reference = skfuzzy_points
    fast = ctrl.current(v, vr)
    beyond = (np.abs(v * ctrl.v_gain) > V_PEAKS[-1]) | (np.abs(vr * ctrl.vr_gain) > VR_PEAKS[-1])
    assert beyond.sum() > 100 and (~beyond).sum() > 100  # both regions really sampled
    assert np.max(np.abs(fast - reference)) < 1e-4


@pytest.mark.slow
@pytest.mark.parametrize("v_set, vr_set, out_set", TABLE4_CELLS[:5])
def test_fuzzy_skfuzzy_single_rule(unit_fuzzy, v_set, vr_set, out_set):
    # scikit-fuzzy on the same corner cases: a full triangle with vertices on
    # its grid is integrated exactly (piecewise-linear centroid): 1e-9 A.
    v, vr = _cell_inputs(v_set, vr_set)
    assert unit_fuzzy.current_skfuzzy(v, vr) == pytest.approx(FULL_SET_CENTROID[out_set], abs=1e-9)


# ------------------------------------------------------------------------- PID
def test_pid_raw_backward_variant_known_error_sequence():
    # The earlier controller (raw derivative, backward-Euler integral), still reachable by arguments.
    # Hand computation, T = 1 ms, K_p = 4200, K_i = 28200, K_d = 50, no clamp reached:
    #   e = 0.1:  z = 1e-4, de = 0 (first tick)  u = -(420 + 2.82)            = -422.82
    #   e = 0.3:  z = 4e-4, de = 200             u = -(1260 + 11.28 + 10000)   = -11271.28
    #   e = -0.2: z = 2e-4, de = -500            u = -(-840 + 5.64 - 25000)    = 25834.36
    pid = PIDSemiActive(control_period=1e-3, integral_limit=1e9, filter_coefficient=None,
                        discretization="backward_euler")
    for e, u in [(0.1, -422.82), (0.3, -11271.28), (-0.2, 25834.36)]:
        pid(make_obs(acc=e, deflection_rate=[-0.01, 0.01, -0.01, 0.01]))
        assert pid.u == pytest.approx(u, rel=1e-12)
        np.testing.assert_allclose(pid.desired_force, SIDE * u, rtol=1e-12)
    pid.reset()
    pid(make_obs(acc=0.1))
    assert pid.u == pytest.approx(-422.82, rel=1e-12)  # no memory of the earlier run


def test_pid_default_is_the_simulink_block():
    pid = PIDSemiActive()
    assert (pid.kp, pid.ki, pid.kd) == (4200.0, 28200.0, 50.0)
    assert pid.filter_coefficient == 100.0 and pid.discretization == "zoh"
    assert "filter_coefficient=100" in repr(pid) and "'zoh'" in repr(pid)


# Discrete transfer functions of the derivative filter N s / (s + N) and of the
# integrator 1 / s, computed independently by scipy.signal.cont2discrete (matrix
# exponential for 'zoh', the generalised bilinear map for the two Euler rules).
_SCIPY_METHOD = {"zoh": "zoh", "forward_euler": "euler", "backward_euler": "backward_diff"}


def _drive(pid, errors):
    out = []
    for e in errors:
        pid(make_obs(acc=float(e)))
        out.append(pid.u)
    return -np.array(out)


@pytest.mark.parametrize("discretization", ["zoh", "forward_euler", "backward_euler"])
@pytest.mark.parametrize("n_filter, period", [(100.0, 1e-3), (400.0, 2e-3)])
def test_pid_derivative_filter_is_the_discretised_transfer_function(discretization, n_filter, period):
    import scipy.signal

    if discretization == "forward_euler" and n_filter * period >= 2:
        pytest.skip("forward Euler is unstable there (refused, tested below)")
    num, den, _ = scipy.signal.cont2discrete(([n_filter, 0.0], [1.0, n_filter]), period,
                                             method=_SCIPY_METHOD[discretization])
    rng = np.random.default_rng(12)
    errors = rng.normal(0.0, 0.3, 400)
    pid = PIDSemiActive(kp=0.0, ki=0.0, kd=1.0, control_period=period, filter_coefficient=n_filter,
                        discretization=discretization)
    # Same linear recursion evaluated two ways; only round-off on outputs of ~N * 0.3: 1e-9 relative.
    np.testing.assert_allclose(_drive(pid, errors), scipy.signal.lfilter(num.ravel(), den, errors),
                               rtol=1e-9, atol=1e-9 * n_filter)


def test_pid_zoh_filter_step_response_is_the_sampled_continuous_response():
    # A held unit step into D N s / (s + N) gives D N exp(-N t) in continuous time;
    # the ZOH discretisation reproduces it exactly at the samples t_k = k T.
    n_filter, period = 100.0, 1e-3
    pid = PIDSemiActive(kp=0.0, ki=0.0, kd=2.0, control_period=period)
    t = np.arange(60) * period
    np.testing.assert_allclose(_drive(pid, np.ones(60)), 2.0 * n_filter * np.exp(-n_filter * t), rtol=1e-12)


@pytest.mark.parametrize("discretization", ["zoh", "forward_euler", "backward_euler"])
def test_pid_integrator_is_the_discretised_integrator(discretization):
    import scipy.signal

    period = 1e-3
    num, den, _ = scipy.signal.cont2discrete(([1.0], [1.0, 0.0]), period, method=_SCIPY_METHOD[discretization])
    errors = np.random.default_rng(13).normal(0.0, 0.3, 300)
    pid = PIDSemiActive(kp=0.0, ki=1.0, kd=0.0, control_period=period, integral_limit=1e9,
                        discretization=discretization)
    np.testing.assert_allclose(_drive(pid, errors), scipy.signal.lfilter(num.ravel(), den, errors),
                               rtol=1e-9, atol=1e-15)


def test_pid_raw_derivative_is_the_limit_of_the_backward_euler_filter():
    # (e_k - e_(k-1)) / T is the backward-Euler filter as N -> infinity: at N = 1e9 1/s the two
    # differ by O(1 / (N T)) = 1e-6 relative.
    errors = np.random.default_rng(14).normal(0.0, 0.3, 200)
    errors[0] = 0.0  # the raw difference has no previous sample on the first tick; the filter starts at 0
    raw = PIDSemiActive(kp=0.0, ki=0.0, kd=1.0, filter_coefficient=None, discretization="backward_euler")
    sharp = PIDSemiActive(kp=0.0, ki=0.0, kd=1.0, filter_coefficient=1e9, discretization="backward_euler")
    np.testing.assert_allclose(_drive(raw, errors), _drive(sharp, errors), rtol=1e-5, atol=1e-3)


def test_pid_anti_windup_clamps_integral_term():
    pid = PIDSemiActive(kp=4200.0, ki=28200.0, kd=0.0, control_period=1e-3, integral_limit=1000.0)
    for _ in range(200):  # unclamped, the integral term would reach 28200 * 0.2 = 5640 N
        pid(make_obs(acc=1.0))
    assert pid.ki * pid.integral == pytest.approx(1000.0, rel=1e-12)
    assert pid.u == pytest.approx(-(4200.0 + 1000.0), rel=1e-12)
    pid(make_obs(acc=-1.0))  # unwinds at once from the clamp, not from 5640 N
    assert pid.ki * pid.integral == pytest.approx(1000.0 - 28.2, rel=1e-12)


def test_pid_default_integral_limit_is_damper_capacity():
    # Default clamp: the largest force the damper gives at 1 A at zero stroke and +-0.2 m/s.
    f = mr_damper.force(0.0, np.array([-0.2, 0.2]), 1.0)
    assert PIDSemiActive().integral_limit == pytest.approx(np.max(np.abs(f)), rel=1e-12)


def test_pid_control_period_from_config(config):
    cfg = config._replace(scenario=dataclasses.replace(config.scenario, control_period=0.002, physics_timestep=0.001))
    pid = controllers.make("pid", cfg)
    assert pid.control_period == 0.002
    assert PIDSemiActive().control_period == Scenario().control_period
    a = np.exp(-100.0 * 0.002)  # the filter pole at T = 2 ms
    pid(make_obs(acc=0.0))
    pid(make_obs(acc=0.1))
    # States at t_k have not seen e_k: z = 0, filter state 0, so de = N * 0.1 = 10 m/s^3.
    assert pid.u == pytest.approx(-(420.0 + 0.0 + 50 * 10.0), rel=1e-12)
    pid(make_obs(acc=0.1))
    # z = 0.1 * 0.002 = 2e-4 m/s; filter state (1 - a) * 0.1, so de = N * 0.1 * a.
    assert pid.u == pytest.approx(-(420.0 + 28200 * 2e-4 + 50 * 10.0 * a), rel=1e-12)


def test_pid_force_opposes_acceleration(config):
    # Positive acceleration -> every damper asked to push the container in -x.
    # Container force of damper forces f is (-S^T f)[x_c] from the linear model.
    pid = PIDSemiActive()
    pid(make_obs(acc=0.2))
    container_force = (-deflection_matrix(config.hoist).T @ pid.desired_force)[0]
    assert pid.u < 0
    assert container_force == pytest.approx(4 * pid.u, rel=1e-12)
    # ...and no net moment on a container with l_h1 = l_h2 (the one-row plant, tests/plants.py).
    sym = one_row_config().hoist
    assert sym.l_h1 == sym.l_h2
    assert (-deflection_matrix(sym).T @ pid.desired_force)[1] == pytest.approx(0.0, abs=1e-9)


def test_pid_inverse_model_path_reaches_desired_force():
    # acc = 0.05 m/s^2 on the first tick: u = -(210 + 0 + 50 * 100 * 0.05) = -460 N (the
    # filtered derivative's first sample is N e), so the dampers are asked for
    # (-460, +460, -460, +460) N.  Stroke rates chosen so each damper moves the way
    # that force requires.
    delta = np.array([1e-3, -1e-3, 2e-3, 0.0])
    rate = np.array([-0.02, 0.02, -0.01, 0.01])
    pid = PIDSemiActive()
    current = pid(make_obs(acc=0.05, deflection=delta, deflection_rate=rate))
    lo, hi = mr_damper.force_range(delta, rate)
    assert np.all((lo < pid.desired_force) & (pid.desired_force < hi))  # precondition: reachable
    # Closed-form inverse: only round-off, on forces of ~200 N: 1e-6 N.
    np.testing.assert_allclose(mr_damper.force(delta, rate, current), pid.desired_force, atol=1e-6)


def test_pid_unreachable_force_saturates():
    # A huge acceleration asks for ~-4e5 N on side A, +4e5 N on side B.  Shoes 1, 2
    # move the way that force points (the damper gives its most, at 1 A); shoes
    # 3, 4 move against it (the damper can only resist, so the least, 0 A).
    rate = np.array([-0.03, 0.03, 0.03, -0.03])
    pid = PIDSemiActive()
    current = pid(make_obs(acc=100.0, deflection_rate=rate))
    lo, hi = mr_damper.force_range(np.zeros(4), rate)
    assert np.all((pid.desired_force < lo) | (pid.desired_force > hi))  # precondition: unreachable
    np.testing.assert_array_equal(current, [1.0, 1.0, 0.0, 0.0])
    f = mr_damper.force(np.zeros(4), rate, current)
    nearest = np.where(np.abs(lo - pid.desired_force) < np.abs(hi - pid.desired_force), lo, hi)
    np.testing.assert_allclose(f, nearest, atol=1e-9)


@pytest.mark.parametrize("kwargs, match", [
    ({"kp": -1.0}, r"PIDSemiActive\.kp = -1.0 N/\(m/s\^2\) is invalid"),
    ({"control_period": 0.0}, r"PIDSemiActive\.control_period = 0.0 s is invalid"),
    ({"integral_limit": np.nan}, r"PIDSemiActive\.integral_limit = nan N is invalid"),
    ({"filter_coefficient": -5.0}, r"PIDSemiActive\.filter_coefficient = -5.0 1/s is invalid: allowed a finite"),
    ({"filter_coefficient": np.inf}, r"PIDSemiActive\.filter_coefficient = inf 1/s is invalid"),
    ({"discretization": "tustin"},
     r"PIDSemiActive\.discretization = 'tustin' is invalid: allowed one of zoh, forward_euler, backward_euler"),
    ({"filter_coefficient": 2500.0, "discretization": "forward_euler"},
     r"filter_coefficient = 2500 1/s is invalid with discretization 'forward_euler' .* N \* control_period < 2"),
])
def test_pid_rejects_bad_parameters(kwargs, match):
    with pytest.raises(ValueError, match=match):
        PIDSemiActive(**kwargs)


def test_per_tick_point_evaluator_equals_vectorized_evaluator():
    """The plain-Python path the loop uses is the same closed form as ``current``:
    only round-off may separate them (1e-12 A)."""
    from controllers.fuzzy_skyhook import FuzzySkyhook

    rng = np.random.default_rng(11)
    v = rng.uniform(-0.2, 0.2, 3000)
    vr = rng.uniform(-0.4, 0.4, 3000)
    v[:6], vr[:6] = [0.0, 0.05, -0.1, 0.1, 0.0125, 0.3], [0.0, 0.1, -0.2, 0.2, -0.025, -0.5]
    for gains in ((1.0, 1.0, 1.0), (2.0, 2.0, 1.0), (6.0, 4.0, 1.2)):
        f = FuzzySkyhook(*gains)
        point = np.array([f.current_point(a, b) for a, b in zip(v.tolist(), vr.tolist())])
        np.testing.assert_allclose(point, f.current(v, vr), rtol=0, atol=1e-12)
