"""The controller benchmark: every law tuned with one budget on training shafts, then scored on held-out ones.

Fair comparisons of semi-active strategies optimise every strategy for the same
objective before comparing them (e.g. Koulocheris et al., IOP Conf. Ser.:
Mater. Sci. Eng. 252, 012022, 2017; Poussot-Vassal et al., 2012).  Here:

* every registered controller's free parameters (``controllers.tuning_space``)
  are tuned by one optimizer, optuna's TPE sampler seeded per controller, with
  the same number of trials (``budget``), on the *training* scenarios;
* each tuned law is then run on the *held-out* scenarios, which the tuning never
  saw, and scored there;
* the objective (lower is better, 1 = no control) of one run on one scenario is
  ``W_RMS * rms / rms_none + W_MAX * peak / peak_none``, with ``rms`` the RMS and
  ``peak`` the largest |acceleration| after the last shoe has passed the last
  fault (the window of Table 5), both normalised by the uncontrolled run on the
  same scenario; a law's score is the mean over the scenarios.  Damper energy
  and current chatter are reported beside it, not folded in.

Trials are deterministic and resumable: the sampler is seeded, every evaluated
(controller, parameters, scenario) is stored in ``cases/`` under a key hashing
its inputs, and a rerun replays the same study, taking finished evaluations
from the store instead of simulating them again.
"""

from __future__ import annotations

import copy
import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hoist_mj.deprecation import renamed_keywords
from hoist_mj.errors import ParameterError, UserError
from hoist_mj.model.config_io import config_from_dict, config_to_dict, merge_sections, read_toml, resolve_files

#: Weights of the objective: RMS and peak acceleration, each normalised by no control.
W_RMS = 0.5
W_MAX = 0.5
OBJECTIVE = (f"mean over scenarios of {W_RMS:g} * rms / rms_none + {W_MAX:g} * peak / peak_none "
             "(container lateral acceleration after the last shoe passes the last fault; peak = max |a|; "
             "lower is better, 1 = no control)")
#: The baseline every score is normalised by.
BASELINE = "none"
#: Roles of a scenario in a scenario file.
ROLES = ("train", "heldout")
#: The leaderboards: the hardware every law is tuned and scored on (:func:`hardware`).
LEADERBOARDS = ("ideal", "realistic")


@dataclass(frozen=True)
class ScenarioSet:
    """Named scenarios (config dicts in the TOML layout) for training and for held-out scoring."""

    train: dict[str, dict]
    heldout: dict[str, dict]
    source: str = "built-in"


#: The config sections a leaderboard sets for every scenario (its hardware): never the scenario's own.
HARDWARE = ("damper", "sensors")


def load_scenarios(path: str | Path | None, base: dict | None = None) -> ScenarioSet:
    """Read a scenario file (``None``: the default set shipped in ``examples/benchmark.toml``).

    The file holds one table per scenario under ``[train.NAME]`` or
    ``[heldout.NAME]``; each holds config sections as inline tables, e.g.
    ``hoist = { m = 13000.0 }``, ``faults = [ { kind = "bend", ... } ]`` or the
    single-fault form ``fault = { height = 0.01 }`` (either replaces the base's
    faults), applied over ``base`` (a config dict; default: the built-in
    defaults).  A relative ``file`` is read from the scenario file's folder.
    Every scenario is checked here, so a bad one is refused, named, before any
    run: its values, that its run lasts past the window after the last fault,
    and that its faults excite the plant (a zero baseline scores nothing).
    """
    from hoist_mj.sim.events import fault_energy_scale
    from hoist_mj.studies.metrics import check_window

    if path is None:
        path = Path(__file__).resolve().parents[2] / "examples" / "benchmark.toml"
    data = read_toml(path, "scenario")
    folder = Path(path).resolve().parent
    unknown = sorted(set(data) - set(ROLES))
    if unknown:
        raise ParameterError(f"{path}: unknown table(s) {', '.join(repr(k) for k in unknown)}: allowed "
                             f"[train.NAME] and [heldout.NAME]")
    base = config_to_dict(config_from_dict({})) if base is None else base
    sets = {}
    for role in ROLES:
        table = data.get(role, {})
        if not isinstance(table, dict) or not table:
            raise ParameterError(f"{path}: [{role}] needs at least one scenario table, e.g. [{role}.default]")
        sets[role] = {}
        for name, scen in table.items():
            where = f"{path}: scenario [{role}.{name}]"
            if not isinstance(scen, dict):
                raise ParameterError(f"{where} must be a table of config sections")
            scen = resolve_files(scen, folder)
            merged = merge_sections({k: v for k, v in base.items() if not ({"fault", "faults"} & set(scen) and
                                                                  k in ("fault", "faults"))}, scen)
            try:
                cfg = config_from_dict(merged)
                check_window(cfg)
            except (UserError, ValueError, TypeError) as exc:
                raise type(exc)(f"{where}: {exc}") if isinstance(exc, UserError) else ParameterError(
                    f"{where}: {exc}") from None
            if fault_energy_scale(cfg) <= 0.0:
                raise ParameterError(f"{where}: its faults inject no energy (no fault, or faults of zero size): "
                                     "the uncontrolled run is at rest and a score against it is undefined; "
                                     "allowed a scenario with a fault of non-zero size")
            sets[role][name] = config_to_dict(cfg)  # whole and normalised: files resolved, faults as a list
    overlap = sorted(set(sets["train"]) & set(sets["heldout"]))
    if overlap:
        raise ParameterError(f"{path}: scenario name(s) {', '.join(overlap)} both in [train] and [heldout]: "
                             "a held-out scenario must be one the tuning never saw")
    return ScenarioSet(sets["train"], sets["heldout"], str(path))


def hardware(label: str) -> dict:
    """The ``[damper]`` and ``[sensors]`` sections, every field, of leaderboard ``label``.

    ``"ideal"``: the paper's assumptions, the defaults (the damper follows its
    command within the tick; the controller reads the true states).
    ``"realistic"``: the damper's effective current lags its command by 20 ms
    (Dyke et al. 1996, eta = 50 1/s) and MEMS accelerometers with estimated
    velocities (:meth:`hoist_mj.model.sensors.SensorParams.realistic`).
    Complete sections, so a scenario's or ``--config``'s own are replaced, never mixed in.
    """
    import dataclasses

    from hoist_mj.model.damper_dynamics import DamperDynamicsParams
    from hoist_mj.model.sensors import SensorParams

    if label not in LEADERBOARDS:
        raise ParameterError(f"leaderboard {label!r} is invalid: allowed one of {', '.join(LEADERBOARDS)}")
    lag, sens = ((DamperDynamicsParams(), SensorParams()) if label == "ideal" else
                 (DamperDynamicsParams.realistic(), SensorParams.realistic()))
    return {section: {f.name: getattr(obj, f.name) for f in dataclasses.fields(obj)}
            for section, obj in zip(HARDWARE, (lag, sens), strict=True)}


def describe_hardware(realism: dict) -> str:
    """One line naming every hardware value a leaderboard ran under, with units."""
    import dataclasses

    from hoist_mj.model.config_io import SECTIONS

    parts = []
    for section, values in realism.items():
        units = {f.name: f.metadata.get("unit", "-") for f in dataclasses.fields(SECTIONS[section])}
        items = ", ".join(f"{k} = {v:g}{'' if units.get(k, '-') == '-' else ' ' + units[k]}"
                          if isinstance(v, float) else f"{k} = {v}" for k, v in values.items())
        parts.append(f"[{section}] {items}")
    return "; ".join(parts)


def hardware_given(path: str | Path | None, base_config) -> list[str]:
    """Where the user set ``[damper]`` or ``[sensors]`` (``--config``, a scenario): each leaderboard
    replaces them with its own hardware, and the command says so."""
    from hoist_mj.model.damper_dynamics import DamperDynamicsParams
    from hoist_mj.model.sensors import SensorParams

    out = []
    sc = base_config.scenario
    if sc.damper != DamperDynamicsParams() or sc.sensors != SensorParams():
        out.append("--config")
    if path is not None:
        data = read_toml(path, "scenario")
        for role in ROLES:
            for name, scen in (data.get(role) or {}).items():
                if isinstance(scen, dict) and set(HARDWARE) & set(scen):
                    out.append(f"[{role}.{name}]")
    return out


# ------------------------------------------------------------ one evaluation
@dataclass(frozen=True)
class Evaluation:
    """One run to evaluate: a controller with parameters on one scenario (config dict) and plant."""

    controller: str
    params: tuple[tuple[str, float], ...]
    scenario: str
    config: dict
    plant: str = "prototype"

    @property
    def key(self) -> str:
        """The cache key: every input, the code and the content of every file the run reads
        (:mod:`hoist_mj.studies.cache_key`, the sweep's rule)."""
        from hoist_mj.studies.cache_key import code_version, content_key, file_digests, files_read

        inputs = [self.controller, [list(p) for p in self.params], self.config, self.plant, code_version()]
        return content_key(inputs, file_digests(files_read(self.config)))


def evaluate(ev: Evaluation) -> dict:
    """Run ``ev`` and return its metrics (SI; JSON-able): rms, max, peak, energy, chatter, events."""
    import controllers
    from hoist_mj.sim import loop
    from hoist_mj.studies.metrics import summarize, window_mask

    cfg = config_from_dict(ev.config)
    ctrl = controllers.make(ev.controller, cfg, **dict(ev.params))
    res = loop.run(cfg, ctrl, plant_kind=ev.plant)
    m = summarize(res, cfg)
    acc = res["acc"][window_mask(res.t, cfg)]
    return {"rms": m["rms"], "max": m["max"], "peak": float(np.max(np.abs(acc))),
            "damper_energy": m.get("damper_energy", 0.0), "chatter": m.get("chatter", 0.0),
            "warnings": _event_warnings(res.meta.get("events", {}))}


def _event_warnings(events: dict) -> list[str]:
    out = []
    if events.get("contact_lost"):
        out.append("contact lost")
    if events.get("end_stop_hit"):
        out.append("end stop hit")
    if events.get("energy_runaway"):
        out.append("energy runaway")
    return out


def score(metrics: dict, baseline: dict) -> float | None:
    """The objective of one run against the uncontrolled run on the same scenario (1 = no control).

    ``None`` (undefined) when the uncontrolled run is at rest (:data:`hoist_mj.studies.metrics.ZERO_BASELINE`):
    :func:`load_scenarios` refuses such scenarios, so this is the guard of last resort.
    """
    from hoist_mj.studies.metrics import ZERO_BASELINE

    if min(abs(baseline["rms"]), abs(baseline["peak"])) < ZERO_BASELINE:
        return None
    return W_RMS * metrics["rms"] / baseline["rms"] + W_MAX * metrics["peak"] / baseline["peak"]


def _mean(values) -> float | None:
    """Mean of the defined values (``None``: none is)."""
    defined = [v for v in values if v is not None]
    return float(np.mean(defined)) if defined else None


# ------------------------------------------------------------ the store
class Store:
    """Finished evaluations by key, one JSON file each under ``out/cases`` (written atomically)."""

    def __init__(self, out: Path):
        from hoist_mj.io_safe import remove_dead_temporaries_in

        self.dir = Path(out) / "cases"
        self.dir.mkdir(parents=True, exist_ok=True)
        remove_dead_temporaries_in(self.dir)  # of writers that died (a live run's are kept)

    def get(self, key: str) -> dict | None:
        path = self.dir / f"{key}.json"
        if not path.is_file():
            return None
        try:
            return json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return None  # a damaged record is recomputed

    def put(self, key: str, value: dict) -> None:
        from hoist_mj.io_safe import write_json

        write_json(self.dir / f"{key}.json", value)


# ------------------------------------------------------------ the runner
MapFn = Callable[[Callable[[Evaluation], dict], list[Evaluation]], list[dict]]


def serial_map(fn, items):
    return [fn(x) for x in items]


@dataclass
class Runner:
    """Evaluates batches of runs through ``map_fn`` (serial, a process pool or Dask), caching each in ``store``."""

    store: Store
    map_fn: MapFn = serial_map
    evaluated: int = 0
    reused: int = 0
    progress: Callable[[int], None] | None = None

    def run(self, evs: list[Evaluation]) -> list[dict]:
        out: list[dict | None] = [self.store.get(ev.key) for ev in evs]
        todo = [i for i, r in enumerate(out) if r is None]
        self.reused += len(evs) - len(todo)
        if todo:
            results = self.map_fn(evaluate, [evs[i] for i in todo])
            for i, r in zip(todo, results):
                self.store.put(evs[i].key, r)
                out[i] = r
            self.evaluated += len(todo)
        if self.progress is not None:
            self.progress(len(evs))
        return out  # type: ignore[return-value]


# ------------------------------------------------------------ tuning
@dataclass
class Tuned:
    controller: str
    tuned_params: dict[str, float]
    default_params: dict[str, float]
    trials: int
    train_score: float
    history: list[float] = field(default_factory=list)


def _params_tuple(params: dict[str, float]) -> tuple[tuple[str, float], ...]:
    return tuple(sorted((k, float(v)) for k, v in params.items()))


def train_score(runner: Runner, name: str, params: dict, scenarios: dict[str, dict], baselines: dict[str, dict],
                plant: str) -> float:
    evs = [Evaluation(name, _params_tuple(params), s, cfg, plant) for s, cfg in scenarios.items()]
    res = runner.run(evs)
    value = _mean([score(r, baselines[s]) for r, s in zip(res, scenarios)])
    return float("inf") if value is None else value


def tuner_seed(seed: int, name: str) -> int:
    """The tuner's seed for controller ``name`` under the benchmark's ``seed`` (0 to 2**32 - 1).

    Drawn from both (numpy's ``SeedSequence`` over the seed and the name's bytes), so a law's
    tuning does not depend on which other laws run or in what order: registering a new law
    leaves every other row as it was.
    """
    import numpy as np

    return int(np.random.SeedSequence([int(seed), *name.encode()]).generate_state(1)[0])


def tune(runner: Runner, name: str, space: dict, budget: int, scenarios: dict[str, dict],
         baselines: dict[str, dict], plant: str, seed: int) -> Tuned:
    """Tune ``name``'s parameters in ``space`` ({param: (low, high, "log" | "linear", default)}) with ``budget`` trials.

    A law with nothing to tune is scored once at its defaults.  The defaults are
    always the first trial, so tuning can only match or improve on them.
    """
    import optuna

    if not space:
        s = train_score(runner, name, {}, scenarios, baselines, plant)
        return Tuned(name, {}, {}, 1, s, [s])
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    sampler = optuna.samplers.TPESampler(seed=seed, n_startup_trials=min(10, max(1, budget // 3)))
    study = optuna.create_study(direction="minimize", sampler=sampler)
    defaults = {p: float(spec[3]) for p, spec in space.items()}
    study.enqueue_trial(defaults)
    history = []
    for _ in range(budget):
        trial = study.ask()
        params = {p: trial.suggest_float(p, spec[0], spec[1], log=(spec[2] == "log")) for p, spec in space.items()}
        value = train_score(runner, name, params, scenarios, baselines, plant)
        if not math.isfinite(value):
            value = float("inf")
        study.tell(trial, value)
        history.append(value)
    best = study.best_trial
    return Tuned(name, {k: float(v) for k, v in best.params.items()}, defaults, budget, float(best.value), history)


# ------------------------------------------------------------ the benchmark
def _baselines(runner: Runner, scenarios: dict[str, dict], plant: str) -> dict[str, dict]:
    res = runner.run([Evaluation(BASELINE, (), s, cfg, plant) for s, cfg in scenarios.items()])
    return dict(zip(scenarios, res))


@renamed_keywords(plant="plant_kind")
def run_benchmark(names: list[str], scenarios: ScenarioSet, budget: int, out: Path, *,
                  plant_kind: str = "prototype",
                  map_fn: MapFn = serial_map, seed: int = 0, realism: dict | None = None,
                  progress: Callable[[int], None] | None = None, label: str = "ideal") -> dict:
    """Tune and score every controller in ``names``; write and return the leaderboard dict.

    ``realism``: the ``[damper]`` and ``[sensors]`` sections that replace every
    scenario's (default: :func:`hardware` of ``label``); the board records them.
    """
    import controllers
    from hoist_mj.studies.metrics import reduction_pct

    out = Path(out)
    store = Store(out)
    runner = Runner(store, map_fn, progress=progress)
    realism = hardware(label) if realism is None else realism
    train = {k: {**v, **copy.deepcopy(realism)} for k, v in scenarios.train.items()}  # sections replaced whole
    held = {k: {**v, **copy.deepcopy(realism)} for k, v in scenarios.heldout.items()}
    base_train, base_held = _baselines(runner, train, plant_kind), _baselines(runner, held, plant_kind)
    board: dict[str, Any] = {"objective": OBJECTIVE, "budget": budget, "plant": plant_kind, "leaderboard": label,
                             "scenarios": {"train": sorted(train), "heldout": sorted(held),
                                           "source": scenarios.source},
                             "realism": realism, "hardware": describe_hardware(realism), "controllers": {}}
    for name in names:
        space = controllers.tuning_space(name, config_from_dict(next(iter(train.values()))))
        t = tune(runner, name, space, budget, train, base_train, plant_kind, tuner_seed(seed, name))
        params = _params_tuple(t.tuned_params)
        res = runner.run([Evaluation(name, params, s, cfg, plant_kind) for s, cfg in held.items()])
        heldout = {}
        for s, r in zip(held, res):
            heldout[s] = {"score": score(r, base_held[s]), "rms": r["rms"], "max": r["max"], "peak": r["peak"],
                          "damper_energy": r["damper_energy"], "chatter": r["chatter"], "warnings": r["warnings"],
                          "rms_reduction_pct": reduction_pct(r["rms"], base_held[s]["rms"]),
                          "peak_reduction_pct": reduction_pct(r["peak"], base_held[s]["peak"]), "plant": plant_kind}
        board["controllers"][name] = {
            "tuned_params": t.tuned_params, "default_params": t.default_params, "trials": t.trials,
            "train_score": t.train_score, "heldout": heldout,
            "heldout_mean": _mean([h["score"] for h in heldout.values()]),
        }
    board["evaluations"] = {"run": runner.evaluated, "reused": runner.reused}
    return board
