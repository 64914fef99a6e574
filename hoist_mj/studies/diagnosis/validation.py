"""The diagnosis validated on the MuJoCo prototype: drawn shafts, records cached by content, scores.

Each shaft (:mod:`hoist_mj.studies.diagnosis.shafts`) is run on the
prototype with its true plant, its controller and the realistic chain (the
20 ms damper lag, MEMS accelerometers, stroke sensors), and turned into a
record (:func:`hoist_mj.model.record.record_from_run`).  The diagnosis then
reads that record on the *nominal* plant (mass and roller stiffness off by
+-10 %), with strokes and with the accelerations only, and is scored against
the shaft's true faults (:mod:`hoist_mj.studies.diagnosis.scoring`).  The
estimator never sees a record from the analytic model it inverts.

Prototype runs are the expensive part (seconds each): each record is cached
under ``cache_dir`` keyed on the content of its inputs (the true config as
TOML, the controller, and the simulation code: ``hoist_mj/model``,
``hoist_mj/sim``, ``hoist_mj/kernels``, ``hoist_kernels`` (the compiled engine
realistic runs go through), ``controllers``, ``models``), so a rerun after a
change to the estimator reuses every record, and a change to the prototype
reruns them all.
"""

from __future__ import annotations

import functools
import hashlib
import json
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from hoist_mj.io_safe import write_json
from hoist_mj.model.config_io import config_to_toml
from hoist_mj.model.record import read_record, record_from_run, write_record
from hoist_mj.studies.diagnosis.shafts import LOCAL_KINDS, Shaft, ShaftSpec, draw_shaft

#: Folders whose source makes a record (the estimator's own code is not among them).
SIMULATION_SOURCES = (("hoist_mj/model", "*.py"), ("hoist_mj/sim", "*.py"), ("hoist_mj/kernels", "*.py"),
                      ("hoist_kernels", "*.py"), ("controllers", "*.py"), ("models", "*.xml"))
DEFAULT_CACHE = Path("out/diagnosis_cache")
#: Bumped when what a cached record holds changes (its columns, how they are made from a run).
RECORD_FORMAT = 1


@functools.lru_cache(maxsize=1)
def simulation_code_version() -> str:
    """Hash of the code a record depends on (see the module docstring)."""
    import hoist_mj

    root = Path(hoist_mj.__file__).resolve().parent.parent
    h = hashlib.sha256()
    for folder, pattern in SIMULATION_SOURCES:
        for p in sorted((root / folder).rglob(pattern)):
            h.update(p.relative_to(root).as_posix().encode())
            h.update(p.read_bytes())
    return h.hexdigest()[:12]


def record_key(shaft: Shaft) -> str:
    """The record's cache key (:func:`hoist_mj.studies.cache_key.content_key`): the true config, the controller
    and the simulation code (the shafts read no file)."""
    from hoist_mj.studies.cache_key import content_key

    return content_key({"config": config_to_toml(shaft.true), "controller": shaft.controller,
                        "code": simulation_code_version(), "record": RECORD_FORMAT}, ())


def shaft_record(shaft: Shaft, cache_dir: Path = DEFAULT_CACHE):
    """The shaft's record (prototype, realistic chain), from the cache or run now; and the run's meta."""
    from hoist_mj.sim import loop

    cache_dir = Path(cache_dir)
    key = record_key(shaft)
    csv, meta_path = cache_dir / f"{key}.csv", cache_dir / f"{key}.json"
    if csv.is_file() and meta_path.is_file():
        return read_record(csv), json.loads(meta_path.read_text())
    t0 = time.perf_counter()
    res = loop.run(shaft.true, shaft.controller, plant_kind="prototype")
    rec = record_from_run(res, shaft.true, source=f"shaft {shaft.seed}")
    write_record(csv, rec)
    meta = {"seed": shaft.seed, "controller": shaft.controller, "engine": res.meta["engine"],
            "wall_time_s": time.perf_counter() - t0, "events": res.meta["events"]}
    write_json(meta_path, meta)
    return read_record(csv), meta


def _mode_kwargs(mode: str) -> dict:
    return {"use_strokes": mode == "strokes"}


def _validate_shaft(seed: int, spec: ShaftSpec, cache_dir: Path, modes: tuple[str, ...]):
    """One shaft: its record (cached), its diagnosis in every mode; ``(info, {mode: row}, {mode: seconds})``."""
    from hoist_mj.studies.diagnosis.estimator import diagnose

    shaft = draw_shaft(seed, spec)
    rec, meta = shaft_record(shaft, cache_dir)
    info = {"seed": seed, "controller": shaft.controller, "truth": [f.as_table() for f in shaft.faults],
            "mass_factor": shaft.mass_factor,
            "k_r_factor": shaft.k_r_factor, "faults": len(shaft.faults),
            "speed_m_s": shaft.true.scenario.speed, "irregularity_rms_m": list(shaft.irregularity_rms),
            "contact_lost": bool(meta["events"]["contact_lost"]), "record_wall_time_s": meta["wall_time_s"]}
    rows, timing = {}, {}
    for mode in modes:
        t0 = time.perf_counter()
        d = diagnose(rec if mode == "strokes" else rec.without("strokes"), shaft.nominal, **_mode_kwargs(mode))
        timing[mode] = time.perf_counter() - t0
        rows[mode] = {"truth": shaft.faults, "found": d.faults, "seed": seed, "contact_lost": info["contact_lost"]}
        info[f"scale_{mode}"] = d.scale["r"]
        info[f"found_{mode}"] = [f.as_dict() for f in d.faults]
    return info, rows, timing


def run_validation(n_shafts: int, first_seed: int = 0, spec: ShaftSpec | None = None,
                   cache_dir: Path = DEFAULT_CACHE, modes: tuple[str, ...] = ("strokes", "accelerations"),
                   progress: Callable[[str], None] | None = None, workers: int = 1) -> dict:
    """Draw ``n_shafts`` shafts (seeds ``first_seed ...``), diagnose each record in every mode, score.

    ``workers`` > 1 runs the shafts in that many processes (the results are the same, in seed order).
    Returns ``{"shafts": [...], "modes": {mode: summary}, ...}`` (JSON-able; see ``scoring.summarise``).
    """
    from hoist_mj.studies.diagnosis.scoring import summarise

    spec = spec or ShaftSpec()
    per_mode: dict[str, list] = {m: [] for m in modes}
    shafts_info = []
    timing: dict[str, list] = {m: [] for m in modes}
    seeds = range(first_seed, first_seed + n_shafts)
    if workers > 1:
        from concurrent.futures import ProcessPoolExecutor

        pool = ProcessPoolExecutor(workers)
        results = pool.map(_validate_shaft, seeds, [spec] * n_shafts, [Path(cache_dir)] * n_shafts,
                           [modes] * n_shafts)
    else:
        pool = None
        results = (_validate_shaft(seed, spec, Path(cache_dir), modes) for seed in seeds)
    try:
        for info, rows, secs in results:
            for mode in modes:
                per_mode[mode].append(rows[mode])
                timing[mode].append(secs[mode])
            shafts_info.append(info)
            if progress:
                progress(f"shaft {info['seed']}: {info['controller']}, {info['faults']} faults")
    finally:
        if pool is not None:
            pool.shutdown(cancel_futures=True)
    out = {"n_shafts": n_shafts, "first_seed": first_seed, "spec": _spec_dict(spec), "shafts": shafts_info,
           "modes": {}, "simulation_code": simulation_code_version()}
    for mode in modes:
        rows = per_mode[mode]
        out["modes"][mode] = {
            "all": summarise(rows, mode == "strokes", LOCAL_KINDS),
            "no_contact_loss": summarise([r for r in rows if not r["contact_lost"]], mode == "strokes", LOCAL_KINDS),
            "at_least_5mm": summarise(target_population(rows), mode == "strokes", LOCAL_KINDS),
            "shapes_at_least_5mm": summarise(target_population(_without_gaps(rows)), mode == "strokes",
                                             LOCAL_KINDS),
            "diagnose_wall_time_s": {"mean": float(np.mean(timing[mode])), "max": float(np.max(timing[mode]))},
        }
    return out


def _without_gaps(rows: list[dict]) -> list[dict]:
    """Rows without the open joints, true and found (the steps, bumps, ramps and bends alone)."""
    return [{**r, "truth": [t for t in r["truth"] if t.kind != "gap"],
             "found": [f for f in r["found"] if f.kind != "gap"]} for r in rows]


#: Issue 17's targets hold for steps, bumps, ramps and bends of this size and more (m) ...
TARGET_SHAPE_SIZE = 0.005
#: ... and for open joints of this width and wider (m).
TARGET_GAP_WIDTH = 0.020


def target_population(rows: list[dict]) -> list[dict]:
    """Rows restricted to the target's population: true steps, bumps, ramps and bends of
    :data:`TARGET_SHAPE_SIZE` and more, gaps of :data:`TARGET_GAP_WIDTH` and more; a found fault matched to a
    smaller true fault, or unmatched and itself smaller (a gap: narrower), is left out rather than counted
    false (docs/diagnosis.md, "Scoring")."""
    from hoist_mj.studies.diagnosis.scoring import main_size, match

    def limit(kind):
        return TARGET_GAP_WIDTH if kind == "gap" else TARGET_SHAPE_SIZE

    out = []
    for r in rows:
        big = [t for t in r["truth"] if abs(main_size(t)) >= limit(t.kind)]
        m, _, false = match(list(r["truth"]), list(r["found"]), True)
        drop = {id(x.found) for x in m if abs(main_size(x.true)) < limit(x.true.kind)}
        drop |= {id(f) for f in false if abs(f.main_size) < limit(f.kind)}
        found = [f for f in r["found"] if id(f) not in drop]
        out.append({**r, "truth": big, "found": found})
    return out


def _spec_dict(spec: ShaftSpec) -> dict:
    import dataclasses

    return {f.name: getattr(spec, f.name) for f in dataclasses.fields(spec)}


# --------------------------------------------------------------------------- identify
#: The identify trips: 60 s of trapezoid cycle over three known faults (any shape kind, 5-15 mm), background
#: irregularity of 0-1 mm RMS the faults file does not list, the realistic chain, m and k_r off by +-10 %.
IDENTIFY_DURATION = 60.0


def draw_identify_trip(seed: int, spec: ShaftSpec | None = None) -> Shaft:
    """One identify trip (see ``IDENTIFY_DURATION``): a :class:`Shaft` whose ``faults`` are the known ones."""
    import dataclasses
    import math

    from hoist_mj.model.config_io import config_from_dict, config_to_dict

    spec = spec or ShaftSpec()
    rng = np.random.Generator(np.random.PCG64(10_000 + seed))
    speed = float(rng.uniform(6.0, 10.0))
    acc = float(rng.uniform(*spec.acceleration))
    # Travel for a 60 s cycle with a second of rest at the end.
    T = IDENTIFY_DURATION - 1.0
    travel = speed * (T - speed / acc)
    top = travel - 3.31 - 4.0
    kinds = [("step", "bump", "bend", "ramp")[int(rng.integers(4))] for _ in range(3)]
    places = np.sort(rng.uniform(15.0, top - 8.0, 3))
    faults = []
    for k, z in zip(kinds, places):
        size = float(rng.uniform(0.005, 0.015)) * (1 if rng.random() < 0.5 else -1)
        side = "A" if rng.random() < 0.5 else "B"
        table = {"kind": k, "side": side, "position": round(float(z), 3)}
        if k == "step":
            table["height"] = abs(size) if size > 0 else -min(abs(size), spec.step_away_max)
        elif k == "bump":
            table.update(height=size if size > 0 else -min(abs(size), spec.step_away_max), length=0.5)
        elif k == "bend":
            table.update(amplitude=size, length=3.0)
        else:
            table.update(height=size, length=1.0)
        faults.append(table)
    rms = [float(rng.uniform(*spec.irregularity_rms)) for _ in range(2)]
    background = [{"kind": "random", "side": s, "rms": r, "seed": int(rng.integers(0, 2**31 - 1)), "start": 10.0,
                   "end": top} for s, r in zip("AB", rms) if r > 0]
    controller = spec.controllers[int(rng.integers(len(spec.controllers)))]
    from hoist_mj.model.damper_dynamics import DamperDynamicsParams
    from hoist_mj.model.sensors import SensorParams

    lag, sens = DamperDynamicsParams.realistic(), SensorParams.realistic(seed=int(rng.integers(0, 2**31 - 1)))
    base = {"scenario": {"profile": "trapezoid", "speed": speed, "acceleration": acc, "deceleration": acc,
                         "travel": round(travel, 1), "duration": IDENTIFY_DURATION},
            "damper": {"time_constant_up": lag.time_constant_up, "time_constant_down": lag.time_constant_down},
            "sensors": {f.name: getattr(sens, f.name) for f in dataclasses.fields(sens)}, "faults": []}
    nominal = config_from_dict(base)
    mass_factor = 1.0 + (spec.mismatch if rng.random() < 0.5 else -spec.mismatch)
    k_r_factor = 1.0 + (spec.mismatch if rng.random() < 0.5 else -spec.mismatch)
    true_d = config_to_dict(nominal)
    true_d["hoist"]["m"] *= mass_factor
    true_d["hoist"]["k_r"] *= k_r_factor
    true_d["faults"] = faults + background
    true = config_from_dict(true_d)
    known = tuple(f for f in true.faults if f.kind != "random")
    assert math.isfinite(travel)
    return Shaft(seed=seed, true=true, nominal=nominal, controller=controller, faults=known,
                 mass_factor=mass_factor, k_r_factor=k_r_factor, irregularity_rms=tuple(rms))


def run_identify_validation(n_trips: int, first_seed: int = 0, cache_dir: Path = DEFAULT_CACHE,
                            progress: Callable[[str], None] | None = None) -> dict:
    """``identify`` (m, k_r) on ``n_trips`` prototype trips (:func:`draw_identify_trip`): errors per trip."""
    from hoist_mj.studies.diagnosis.identify import identify

    rows = []
    for seed in range(first_seed, first_seed + n_trips):
        trip = draw_identify_trip(seed)
        rec, meta = shaft_record(trip, cache_dir)
        t0 = time.perf_counter()
        out = identify(rec, trip.nominal, trip.faults, ("m", "k_r"))
        row = {"seed": seed, "controller": trip.controller, "mass_factor": trip.mass_factor,
               "k_r_factor": trip.k_r_factor, "irregularity_rms_m": list(trip.irregularity_rms),
               "wall_time_s": time.perf_counter() - t0, "contact_lost": bool(meta["events"]["contact_lost"])}
        for p in ("m", "k_r"):
            true = getattr(trip.true.hoist, p)
            v = out["params"][p]
            row[p] = {"value": v["value"], "true": true, "error": v["value"] / true - 1.0, "sigma": v["sigma"],
                      "method": v["method"]}
        rows.append(row)
        if progress:
            m, k = 100 * row["m"]["error"], 100 * row["k_r"]["error"]
            progress(f"identify trip {seed}: m {m:+.2f} %, k_r {k:+.2f} %")
    errs = {p: np.array([abs(r[p]["error"]) for r in rows]) for p in ("m", "k_r")}
    return {"trips": rows, "n": n_trips,
            "summary": {p: {"median_abs_error": float(np.median(e)), "max_abs_error": float(np.max(e)),
                            "within_3pct": float(np.mean(e <= 0.03))} for p, e in errs.items()}}
