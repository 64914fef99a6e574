"""``hoist-mj diagnose`` (a measured trip in, the guide faults out), ``hoist-mj identify`` (known faults, the
plant out) and ``simulate --record`` (any run written as a record, docs/record.md)."""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from hoist_mj.errors import ParameterError, UserError
from hoist_mj.io_safe import check_out_dir, check_out_file, dumps, write_json, write_text

#: ``[scenario]`` keys that state a hoisting cycle: a record's ``position_m`` must then agree with it.
MOTION_KEYS = ("profile", "speed", "acceleration", "deceleration", "travel", "start_height")


# --------------------------------------------------------------------------- simulate --record
def add_record_argument(p) -> None:
    p.add_argument("--record", metavar="FILE.csv",
                   help="also write the run as a record (docs/record.md) through the config's [sensors] chain")


def record_path(args) -> Path | None:
    """The ``--record`` file, checked before the run."""
    if getattr(args, "record", None) is None:
        return None
    return check_out_file(args.record, "--record", (".csv",))


def write_run_record(path: Path | None, result, config) -> Path | None:
    """Write ``result`` as a record (``simulate --record``)."""
    if path is None:
        return None
    from hoist_mj.model.record import record_from_run, write_record

    return write_record(path, record_from_run(result, config, source=str(path)))


# --------------------------------------------------------------------------- shared
def _config_and_motion(config_path):
    """The config, and whether its file states a hoisting cycle (``MOTION_KEYS`` in ``[scenario]``)."""
    from hoist_mj.model.config_io import load_config, read_toml

    cfg = load_config(config_path)
    if config_path is None:
        return cfg, False
    data = read_toml(config_path, "config")
    scenario = data.get("scenario", {}) if isinstance(data.get("scenario", {}), dict) else {}
    return cfg, any(k in scenario for k in MOTION_KEYS)


def _dampers_arg(p) -> None:
    from hoist_mj.studies.diagnosis.channels import DAMPER_ASSUMPTIONS

    p.add_argument("--dampers", default=None, choices=tuple(DAMPER_ASSUMPTIONS),
                   help="how the dampers acted when the record has no current columns: none (no damper fitted, "
                        "the default), passive_off (held at 0 A), passive_on (held at 1 A)")


def _dampers(args, rec) -> tuple[str, list[str]]:
    """The damper assumption, and a warning when a record without currents is read on the default one."""
    if args.dampers is not None:
        return args.dampers, []
    if rec.has_currents:
        return "none", []
    return "none", [f"{rec.source}: no current columns and no --dampers: the dampers are taken as not fitted "
                    f"(--dampers none); if the hoist has MR dampers, give the current_1_A ... current_4_A columns "
                    f"or --dampers passive_off / passive_on, else the forces read from the strokes are wrong"]


def add_diagnose_arguments(p) -> None:
    p.add_argument("record", metavar="RECORD.csv", help="the trip's record (docs/record.md)")
    _dampers_arg(p)
    p.add_argument("--accelerations-only", action="store_true",
                   help="ignore the record's stroke columns (the guides' sides cannot then be told apart)")
    p.add_argument("--keep-k-r", action="store_true",
                   help="keep the config's tyre stiffness instead of reading it from the record")
    p.add_argument("--no-resimulate", action="store_true",
                   help="skip the re-simulation of the found faults (no fit to the record)")


def add_identify_arguments(p) -> None:
    p.add_argument("record", metavar="RECORD.csv", help="the trip's record (docs/record.md)")
    p.add_argument("--faults", metavar="FAULTS.toml", required=True,
                   help="the known faults: any config the project loads (only its faults are used)")
    p.add_argument("--params", default="m,k_r", metavar="P,Q",
                   help="the [hoist] parameters to fit (default m,k_r; allowed m, J, m_r, k_r, c_r, k_s, c_s)")
    _dampers_arg(p)


# --------------------------------------------------------------------------- diagnose
def cmd_diagnose(args) -> int:
    from hoist_mj.model.config_io import config_to_toml
    from hoist_mj.model.record import read_record
    from hoist_mj.studies.diagnosis import diagnose
    from hoist_mj.studies.diagnosis.resimulate import faults_config, fit_report, record_heights, resimulate
    from hoist_mj.studies.diagnosis.severity import maintenance_list, rate
    from hoist_mj.views.diagnosis_figure import diagnosis_figure

    cfg, motion_given = _config_and_motion(args.config)
    out = check_out_dir(args.out, "--out")
    t0 = time.perf_counter()
    rec = read_record(args.record, cfg.hoist, cfg.scenario, motion_given)
    dampers, damper_warnings = _dampers(args, rec)
    d = diagnose(rec, cfg, dampers=dampers, use_strokes=not args.accelerations_only,
                 calibrate=not args.keep_k_r)
    d.warnings = damper_warnings + list(d.warnings)
    heights = record_heights(rec, cfg)
    speeds = np.gradient(heights, rec.dt)
    d.faults = rate(d.faults, cfg, heights, speeds)
    k_r = None
    if d.has_strokes and d.scale.get("used"):
        k_r = cfg.hoist.k_r / d.scale["r"]
    fcfg, refused, motion_error = faults_config(rec, cfg, d.faults, k_r=k_r)
    fit, model = {}, None
    if not args.no_resimulate:
        _, model = resimulate(rec, fcfg, dampers=dampers)
        fit = fit_report(rec, model)
    wall = time.perf_counter() - t0
    header = _faults_header(args, rec, cfg, k_r, refused, motion_error)
    body = config_to_toml(fcfg)
    if not fcfg.faults:
        body = "faults = []  # nothing found: no fault (the project's default would be a step)\n\n" + body
    files = {"faults": write_text(out / "faults.toml", header + body),
             "profile": _write_profile(out / "profile.csv", d.profile),
             "figure": diagnosis_figure(out / "diagnosis.png", heights, cfg.hoist.l_h2, rec, model, d,
                                        title=f"hoist-mj diagnose {Path(args.record).name}")}
    doc = _diagnosis_doc(args, rec, cfg, d, k_r, refused, motion_error, fit, wall, files,
                         maintenance_list(d.faults), dampers)
    files["json"] = write_json(out / "diagnosis.json", doc)
    doc["files"]["json"] = str(files["json"])
    for w in doc["warnings"]:
        print(f"hoist-mj diagnose: warning: {w}", file=__import__("sys").stderr)
    if args.json:
        print(dumps(doc))
        return 0
    _print_diagnosis(doc)
    return 0


def _faults_header(args, rec, cfg, k_r, refused, motion_error) -> str:
    from hoist_mj import __version__

    lines = [f"# Guide faults found by hoist-mj diagnose ({__version__}) in {args.record}",
             f"# ({rec.n} samples at {rec.rate_hz:.6g} Hz, {'with' if rec.has_strokes else 'without'} strokes).",
             f"# The plant is {args.config or 'the built-in default'}'s"
             + (f", with the tyre stiffness read from the record (k_r = {k_r:.6g} N/m, config "
                f"{cfg.hoist.k_r:.6g} N/m)." if k_r is not None else "."),
             f"# The hoisting cycle is fitted to the record's motion (largest height error {motion_error:.3g} m).",
             "# Run it: hoist-mj simulate --config faults.toml"]
    if refused:
        lines.append(f"# Left out (they cannot coexist with the faults kept, see diagnosis.json): {len(refused)}")
    return "\n".join(lines) + "\n\n"


def _write_profile(path: Path, profile: dict) -> Path:
    cols = [("position_m", profile["position_m"]), ("centreline_m", profile["c"]),
            ("centreline_sigma_m", profile["c_sigma"])]
    if "guide_a" in profile:
        cols += [("guide_a_m", profile["guide_a"]), ("guide_b_m", profile["guide_b"]),
                 ("guide_sigma_m", profile["guide_sigma"])]
    lines = [",".join(c for c, _ in cols)]
    for row in zip(*(v for _, v in cols)):
        lines.append(",".join("" if not math.isfinite(x) else f"{x:.6g}" for x in row))
    return write_text(path, "\n".join(lines) + "\n")


def _diagnosis_doc(args, rec, cfg, d, k_r, refused, motion_error, fit, wall, files, maintenance, dampers) -> dict:
    return {
        "record": str(args.record), "samples": rec.n, "rate_hz": rec.rate_hz, "duration_s": rec.duration,
        "has_strokes": d.has_strokes, "has_currents": rec.has_currents, "dampers": dampers,
        "stretch_m": list(d.stretch),
        "plant": {"config": args.config, "k_r_config_n_per_m": cfg.hoist.k_r, "k_r_used_n_per_m": k_r or cfg.hoist.k_r,
                  "scale": d.scale},
        "faults": [f.as_dict() for f in d.faults],
        "maintenance": maintenance,
        "left_out_of_faults_toml": refused,
        "irregularity": d.irregularity,
        "fit_to_record": fit, "motion_fit_error_m": motion_error,
        "noise_m": d.noise, "warnings": list(d.warnings), "wall_time_s": wall,
        "files": {k: str(v) for k, v in files.items()},
    }


def _print_diagnosis(doc: dict) -> None:
    sides = "with strokes" if doc["has_strokes"] else "accelerations only (sides: A|B)"
    lo, hi = doc["stretch_m"]
    print(f"Diagnosis of {doc['record']}: {doc['samples']} samples at {doc['rate_hz']:.6g} Hz, {sides}; "
          f"guide {lo:.1f}-{hi:.1f} m")
    sc = doc["plant"]["scale"]
    if doc["has_strokes"] and sc.get("used"):
        print(f"  tyre stiffness read from the record: k_r = {doc['plant']['k_r_used_n_per_m']:.4g} N/m "
              f"(config {doc['plant']['k_r_config_n_per_m']:.4g}; scale {sc['r']:.4f} +- {sc['se']:.4f})")
    print(f"  {len(doc['faults'])} fault(s), worst first (peak without control, band):")
    print(f"    {'kind':5s} {'side':4s} {'position m':>10s} {'size mm':>8s} {'length m':>8s} {'conf':>5s} "
          f"{'peak m/s2':>9s}  band")
    by_pos = {(f["kind"], f["position_m"]): f for f in doc["faults"]}
    for m in doc["maintenance"]:
        f = by_pos[(m["kind"], m["position_m"])]
        length = f.get("length_m")
        print(f"    {m['kind']:5s} {m['side']:4s} {m['position_m']:10.3f} {1e3 * m['size_m']:+8.2f} "
              f"{'' if length is None else f'{length:8.2f}':>8s} {m['confidence']:5.2f} {m['peak_acc_m_s2']:9.3f}  "
              f"{m['band']}")
    if doc["fit_to_record"]:
        print("  fit of the re-simulation to the record (NRMSE): " + ", ".join(
            f"{k} {v['nrmse']:.3f}" for k, v in doc["fit_to_record"].items()))
    if doc["left_out_of_faults_toml"]:
        print(f"  {len(doc['left_out_of_faults_toml'])} fault(s) left out of faults.toml (see diagnosis.json)")
    print(f"Wrote {', '.join(Path(v).name for v in doc['files'].values())} in {Path(doc['files']['faults']).parent} "
          f"({doc['wall_time_s']:.1f} s)")


# --------------------------------------------------------------------------- identify
#: A fitted value whose 1-sigma uncertainty exceeds this fraction of it is reported as not determined.
UNDETERMINED = 0.25


def _undetermined(params: dict) -> list[str]:
    """A warning per parameter the record does not determine (its sigma over a quarter of its value, or
    stopped at the search bound)."""
    out = []
    for p, v in params.items():
        rel = v["sigma"] / abs(v["value"]) if v["value"] else math.inf
        if v["at_bound"] or not math.isfinite(rel) or rel > UNDETERMINED:
            why = "stopped at the search bound" if v["at_bound"] else f"1-sigma {100 * rel:.0f} % of the value"
            out.append(f"{p} = {v['value']:.6g} {v['unit']} is not determined by this record ({why}): fit fewer "
                       f"parameters, or give a record with more of the faults' passages (docs/diagnosis.md)")
    return out


def cmd_identify(args) -> int:
    from hoist_mj.model.config_io import config_to_toml, load_config
    from hoist_mj.model.record import read_record
    from hoist_mj.studies.diagnosis.identify import identify, parse_params

    params = parse_params(args.params)
    cfg, motion_given = _config_and_motion(args.config)
    try:
        known = load_config(args.faults)
    except UserError as exc:  # named as the option it came from (it said "config file")
        raise type(exc)(f"--faults: {exc}") from None
    if not known.faults:
        raise ParameterError(f"--faults {args.faults}: holds no fault: identify needs the known faults "
                             f"([[faults]] tables)")
    out = check_out_dir(args.out, "--out")
    rec = read_record(args.record, cfg.hoist, cfg.scenario, motion_given)
    dampers, damper_warnings = _dampers(args, rec)
    t0 = time.perf_counter()
    res = identify(rec, cfg, known.faults, params, dampers=dampers)
    wall = time.perf_counter() - t0
    header = (f"# The plant identified by hoist-mj identify from {args.record} with the faults of {args.faults}:\n"
              f"# fitted {', '.join(params)}; the rest as {args.config or 'the built-in default'}.\n"
              "# Run it: hoist-mj simulate --config identified.toml\n\n")
    files = {"config": write_text(out / "identified.toml", header + config_to_toml(res["config"]))}
    doc = {"record": str(args.record), "faults_file": str(args.faults), "config": args.config,
           "params": res["params"], "residual": res["residual"], "residual_start": res["residual_start"],
           "evaluations": res["evaluations"], "converged": res["converged"], "optimizer": res["message"],
           "motion_fit_error_m": res["motion_error_m"], "wall_time_s": wall,
           "warnings": damper_warnings + list(rec.warnings) + _undetermined(res["params"])}
    files["json"] = out / "identify.json"
    doc["files"] = {k: str(v) for k, v in files.items()}
    write_json(files["json"], doc)
    for w in doc["warnings"]:
        print(f"hoist-mj identify: warning: {w}", file=__import__("sys").stderr)
    if args.json:
        print(dumps(doc))
        return 0
    print(f"Identified from {args.record} ({rec.n} samples), faults of {args.faults}:")
    for p, v in res["params"].items():
        change = 100.0 * (v["value"] / v["start"] - 1.0)
        flag = "  (at the search bound)" if v["at_bound"] else ""
        print(f"  {p:4s} = {v['value']:.6g} +- {v['sigma']:.2g} {v['unit']}  (start {v['start']:.6g}, "
              f"{change:+.2f} %){flag}")
    print("  fit to the record (NRMSE), start -> fitted: " + ", ".join(
        f"{k} {res['residual_start'][k]['nrmse']:.3f} -> {v['nrmse']:.3f}" for k, v in res["residual"].items()))
    print(f"Wrote {out}/identified.toml, identify.json ({wall:.1f} s, {res['evaluations']} re-simulations)")
    return 0
