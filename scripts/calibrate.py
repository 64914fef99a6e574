"""Joint calibration of the hoist against the paper's Table 5 and Fig 8 (one command, seeded).

Fits the unknown plant parameters (``hoist_mj.studies.calibration.PARAMETERS``: the
container's mass, pitch inertia and centre-of-mass height, the shoe mass, the
roller and buffer stiffness and damping) together with the window reading
(when the last shoe "had passed through" the fault) and the guide that
carries the step, on the analytic plant, with the paper-faithful controllers
(``fuzzy_skyhook`` at gains (1, 1, 1); ``pid`` with the Simulink block's
filtered derivative).  Search: scipy's differential evolution (global,
seeded, deterministic), each generation evaluated as one batch
(``hoist_mj.sim.batch_analytic``).  Then, at the optimum: every residual, the
Jacobian of the scaled residuals and its singular values, one-parameter
slices of the objective, and the Table 5 items at window offsets
0/17/25/50/75/100 ms.

Run:  python scripts/calibrate.py [--config FILE] [--seed 1] [--popsize 10] [--maxiter 60] [--refine 12]
          [--out out/calibration] [--write models/plants/paper_fit.toml] [--explore 512]

Writes ``<out>/calibration.json`` (everything above) and, with ``--write``, the
fitted plant as a config file (every [hoist] number written out).  The
one-row fit (the earlier defaults) is scored on the same items with
``--score-only --config models/plants/one_row_fit.toml``.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

# One process on a shared machine: no BLAS thread pools (and identical sums run to run).
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402  (after the thread settings above)
import scipy.optimize  # noqa: E402
from tqdm import tqdm  # noqa: E402

from hoist_mj.io_safe import write_json, write_text  # noqa: E402
from hoist_mj.params import config_to_dict, load_config, with_overrides  # noqa: E402
from hoist_mj.studies import calibration as C  # noqa: E402

#: Window offsets (s) of the table that shows how every Table 5 item moves with the reading.
OFFSET_TABLE = (0.0, 0.0167, 0.025, 0.05, 0.075, 0.1)
SIDES = ("A", "B")


def to_values(z: np.ndarray) -> dict:
    """Search coordinates (log for log-scaled parameters) to parameter values."""
    return {p.name: float(math.exp(x) if p.log else x) for p, x in zip(C.PARAMETERS, z)}


def to_coords(values: dict) -> np.ndarray:
    return np.array([math.log(values[p.name]) if p.log else values[p.name] for p in C.PARAMETERS])


def bounds() -> list[tuple[float, float]]:
    return [(math.log(p.low), math.log(p.high)) if p.log else (p.low, p.high) for p in C.PARAMETERS]


#: Half-width (s) of the band of window offsets the fit must hold over: the objective is the
#: mean over (offset - WINDOW_BAND, offset, offset + WINDOW_BAND), so no fit rests on a
#: reading a few ms wide (the max after passage jumps as ringing peaks enter or leave the window).
WINDOW_BAND = 0.005


def evaluate(base, values_list: list[dict], sides=SIDES, offsets=None) -> list[dict]:
    """Score candidates: per candidate the better side at its own window offset.

    ``objective`` is the mean of :func:`hoist_mj.studies.calibration.objective` over the
    offset band (see ``WINDOW_BAND``); ``residuals``, ``items`` and ``met`` are at
    the offset itself.  ``offsets``: extra offsets whose items are kept in ``by_offset``.
    """
    # Runs with the step on guide A; guide B is its mirror image (calibration.candidate_items).
    base_a = base if base.fault.side == "A" else with_overrides(base, {"fault.side": "A"})
    configs = [C.candidate_config(base_a, v) for v in values_list]
    runs = C.table5_runs(configs)
    elast = C.fig8_elasticities(configs)
    unloading = np.max([base.hoist.preload - runs[n].min_roller_force for n in C.TABLE5_CONTROLLERS], axis=0)
    out = []
    for b, (v, cfg) in enumerate(zip(values_list, configs)):
        off = float(v["window_offset"])
        band = [max(0.0, off - WINDOW_BAND), off, off + WINDOW_BAND]
        offs = list(dict.fromkeys(band + [float(o) for o in (offsets or [])]))
        acc = {n: runs[n].acc[b] for n in C.TABLE5_CONTROLLERS}
        best = None
        for s in sides:
            per_off = C.candidate_items(runs["none"].t, acc, cfg, offs, s)
            objs = [C.objective(C.residuals(per_off[o], elast[b], float(unloading[b]))) for o in band]
            it = per_off[off]
            r = C.residuals(it, elast[b], float(unloading[b]))
            cand = {"values": v, "side": s, "items": it, "residuals": r, "objective": float(np.mean(objs)),
                    "objective_band": objs, "elasticities": elast[b], "unloading": float(unloading[b]),
                    "met": C.targets_met(it, elast[b]), "by_offset": per_off}
            if best is None or cand["objective"] < best["objective"]:
                best = cand
        out.append(best)
    return out


def refine(base, values: dict, iterations: int, bar=None) -> tuple[dict, float, list[float]]:
    """Batched pattern search from ``values``: all 2 D coordinate neighbours per step, halving on no gain.

    Starts at steps of 0.05 in ln p (2.5 % of the range for linear parameters),
    clipped to the bounds.  Returns (values, objective, objective per iteration).
    """
    lo, hi = np.array(bounds()).T
    step = np.array([0.05 if p.log else 0.025 * (p.high - p.low) for p in C.PARAMETERS])
    z = to_coords(values)
    f = evaluate(base, [values])[0]["objective"]
    trace = [f]
    for _ in range(iterations):
        cands = []
        for i in range(len(z)):
            for sgn in (+1, -1):
                zz = z.copy()
                zz[i] = min(max(zz[i] + sgn * step[i], lo[i]), hi[i])
                cands.append(zz)
        scored = evaluate(base, [to_values(c) for c in cands])
        k = int(np.argmin([s["objective"] for s in scored]))
        if scored[k]["objective"] < f:
            z, f = cands[k], scored[k]["objective"]
        else:
            step = step / 2
        trace.append(f)
        if bar is not None:
            bar.update(1)
            bar.set_postfix(best=f"{f:.3g}")
    return to_values(z), f, trace


def search(base, seed: int, popsize: int, maxiter: int, refine_iterations: int) -> tuple[dict, list[dict]]:
    """Differential evolution (global), then a batched pattern search from its best point (local)."""
    history: list[dict] = []
    best = {"objective": math.inf}
    bar = tqdm(total=maxiter + 1 + refine_iterations, desc="calibration (generations)", unit="gen")

    def func(Z: np.ndarray) -> np.ndarray:
        nonlocal best
        values = [to_values(z) for z in Z.T]
        scored = evaluate(base, values)
        for s in scored:
            if s["objective"] < best["objective"]:
                best = s
        history.append({"evaluations": Z.shape[1], "best_objective": best["objective"]})
        bar.update(1)
        bar.set_postfix(best=f"{best['objective']:.3g}")
        return np.array([s["objective"] for s in scored])

    res = scipy.optimize.differential_evolution(
        func, bounds(), seed=seed, popsize=popsize, maxiter=maxiter, tol=0.0, atol=0.0, polish=False,
        vectorized=True, updating="deferred", init="latinhypercube", mutation=(0.5, 1.0), recombination=0.7)
    values, f, trace = refine(base, to_values(res.x), refine_iterations, bar)
    bar.close()
    return {"de_x": res.x.tolist(), "de_objective": float(res.fun), "de_nfev": int(res.nfev), "de_nit": int(res.nit),
            "x": to_coords(values).tolist(), "objective": f, "refine_trace": trace,
            "candidates": sum(h["evaluations"] for h in history) + 1
            + 2 * len(C.PARAMETERS) * refine_iterations}, history


def explore(base, n: int, seed: int) -> dict:
    """Random plants over the bounds (scrambled Sobol, seeded): how often the paper's patterns occur.

    Per Fig 8 parameter, the share of plants whose elasticity has the paper's sign;
    how the shoe-mass and damping signs go together; and how often the three means
    show the paper's pattern (fuzzy of the other sign than no control, PID of the
    same), over every plant and window offset of ``OFFSET_TABLE`` (step on guide A),
    and among the plants near the paper's no-control RMS (+-10 %) and fuzzy RMS
    reduction (+-10 pp).
    """
    from scipy.stats import qmc

    lo, hi = np.array(bounds()).T
    values = [to_values(lo + u * (hi - lo)) for u in qmc.Sobol(len(C.PARAMETERS), seed=seed).random(n)]
    configs = [C.candidate_config(base, v) for v in values]
    runs = C.table5_runs(configs)
    elast = C.fig8_elasticities(configs)
    items = C.table5_items(runs, configs, OFFSET_TABLE, "A")
    E = {k: np.array([e[k] for e in elast]) for k in C.FIG8}
    pos = {k: C.FIG8[k][1] * E[k] > C.FLAT_ELASTICITY for k in E}
    pattern = near = near_pattern = 0
    for it in items:
        for row in it.values():
            sn, sf, sp = (np.sign(row[c]["mean"]) for c in C.TABLE5_CONTROLLERS)
            hit = bool(sf != sn and sp == sn)
            pattern += hit
            if (abs(row["none"]["rms"] / C.PAPER_TABLE5["none"]["rms"] - 1) < 0.1
                    and abs(row["reductions"]["fuzzy_skyhook"]["rms"] - 47.32) < 10):
                near += 1
                near_pattern += hit
    return {"plants": n, "seed": seed, "offsets": list(OFFSET_TABLE),
            "share_with_paper_sign": {k: float(v.mean()) for k, v in pos.items()},
            "m_r_and_c_s": int(np.sum(pos["m_r"] & pos["c_s"])), "m_r_and_c_r": int(np.sum(pos["m_r"] & pos["c_r"])),
            "m_r_c_r_c_s": int(np.sum(pos["m_r"] & pos["c_r"] & pos["c_s"])),
            "count_with_paper_sign": {k: int(v.sum()) for k, v in pos.items()},
            "all_signs": int(np.sum(np.all([pos[k] for k in pos], axis=0))),
            "corr_E_m_r_E_c_s": float(np.corrcoef(E["m_r"], E["c_s"])[0, 1]),
            "corr_E_m_r_E_c_r": float(np.corrcoef(E["m_r"], E["c_r"])[0, 1]),
            "mean_pattern": pattern, "cases": n * len(OFFSET_TABLE),
            "near_table5_cases": near, "near_table5_mean_pattern": near_pattern}


def rounded(values: dict) -> dict:
    """3 significant figures (the window offset to 0.1 ms): the numbers a config file carries."""
    out = {k: float(f"{v:.3g}") for k, v in values.items() if k != "window_offset"}
    out["window_offset"] = round(values["window_offset"], 4)
    return out


def jacobian(base, values: dict, side: str, rel_step: float = 0.01) -> dict:
    """Central-difference Jacobian of the scaled residuals in the search coordinates, and its SVD.

    Log parameters step by ``rel_step`` in ln p; linear ones by ``rel_step`` of their range.
    """
    z0 = to_coords(values)
    steps = np.array([rel_step if p.log else rel_step * (p.high - p.low) for p in C.PARAMETERS])
    cands = []
    for i in range(len(z0)):
        for sgn in (+1, -1):
            z = z0.copy()
            z[i] += sgn * steps[i]
            cands.append(to_values(z))
    scored = evaluate(base, cands, sides=(side,))
    keys = list(scored[0]["residuals"])
    J = np.empty((len(keys), len(z0)))
    for i in range(len(z0)):
        rp, rm = scored[2 * i]["residuals"], scored[2 * i + 1]["residuals"]
        J[:, i] = [(rp[k] - rm[k]) / (2 * steps[i]) for k in keys]
    active = np.any(J != 0, axis=1)
    sv = np.linalg.svd(J[active], compute_uv=False)
    _, _, vt = np.linalg.svd(J[active])
    return {"residual_keys": keys, "parameters": list(C.NAMES), "jacobian": J.tolist(), "singular_values": sv.tolist(),
            "condition_number": float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf,
            "weakest_direction": dict(zip(C.NAMES, vt[-1].tolist())),
            "rank_1e-3": int(np.sum(sv > 1e-3 * sv[0]))}


def slices(base, values: dict, side: str, n: int = 9, span: float = 0.5) -> dict:
    """Objective along each parameter (others fixed), over ``±span`` in ln p or ``±span/2`` of the range."""
    z0 = to_coords(values)
    cands, index = [], []
    for i, p in enumerate(C.PARAMETERS):
        lo, hi = (z0[i] - span, z0[i] + span) if p.log else (z0[i] - span * 0.5 * (p.high - p.low),
                                                              z0[i] + span * 0.5 * (p.high - p.low))
        lo, hi = max(lo, math.log(p.low) if p.log else p.low), min(hi, math.log(p.high) if p.log else p.high)
        for x in np.unique(np.append(np.linspace(lo, hi, n), z0[i])):  # the optimum itself too
            z = z0.copy()
            z[i] = x
            cands.append(to_values(z))
            index.append(p.name)
    scored = evaluate(base, cands, sides=(side,))
    out: dict = {}
    for name, v, s in zip(index, cands, scored):
        e = out.setdefault(name, {"values": [], "objective": [], "n_met": [], "residuals": [], "elasticities": []})
        e["values"].append(v[name])
        e["objective"].append(s["objective"])
        e["n_met"].append(int(sum(s["met"].values())))
        e["residuals"].append(s["residuals"])
        e["elasticities"].append(s["elasticities"])
    return out


def write_plant(base, values: dict, side: str, preload: float, path: Path, header: str) -> None:
    """The fitted plant as a config file: every [hoist] field, the fault, the scenario."""
    cfg = with_overrides(C.candidate_config(base, values), {"hoist.preload": preload, "fault.side": side,
                                                           "scenario.window_delay": values["window_offset"]})
    data = config_to_dict(cfg)
    lines = [f"# {line}" if line else "#" for line in header.splitlines()] + [""]
    from hoist_mj.model.params import HoistParams, Scenario
    sections = {"hoist": (HoistParams, data["hoist"]), "fault": (type(cfg.fault), data["faults"][0]),
                "scenario": (Scenario, data["scenario"])}
    for section, (cls, table) in sections.items():
        lines.append(f"[{section}]")
        for key, value in table.items():
            meta = cls.__dataclass_fields__[key].metadata
            # 6 significant figures: J = (J/m) m and l_h2 = span - l_h1 carry float noise otherwise.
            text = f'"{value}"' if isinstance(value, str) else repr(float(f"{float(value):.6g}"))
            lines.append(f"{key} = {text}  # {meta.get('unit', '-')}: {meta.get('doc', '')}")
        lines.append("")
    write_text(path, "\n".join(lines))
    load_config(path)  # it must read back


def report_rows(scored: dict) -> list[dict]:
    """Item, paper, fit, scaled residual, target met: the table of docs/calibration.md."""
    from hoist_mj.studies.metrics import PAPER_TABLE5
    it, r, met = scored["items"], scored["residuals"], scored["met"]
    rows = []
    base = PAPER_TABLE5["none"]
    for name in C.TABLE5_CONTROLLERS:
        for k in ("rms", "mean", "max"):
            rows.append({"item": f"{name} {k}", "paper": PAPER_TABLE5[name][k], "fit": it[name][k],
                         "residual": r[f"{name}.{k}"], "met": met[f"{name}.{k}"]})
        if name != "none":
            for k in ("rms", "max"):
                paper_red = 100.0 * (base[k] - PAPER_TABLE5[name][k]) / base[k]
                rows.append({"item": f"{name} {k} reduction (%)", "paper": paper_red,
                             "fit": it["reductions"][name][k], "residual": r[f"{name}.{k}_reduction"],
                             "met": met[f"{name}.{k}_reduction"]})
    return rows


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", help="TOML file for everything not fitted (default: built-in defaults)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--popsize", type=int, default=10, help="differential evolution: population per parameter")
    ap.add_argument("--maxiter", type=int, default=60, help="differential evolution: generations")
    ap.add_argument("--refine", type=int, default=12, help="pattern-search iterations after the evolution")
    ap.add_argument("--out", default="out/calibration")
    ap.add_argument("--write", help="write the fitted plant to this config file")
    ap.add_argument("--explore", type=int, default=0, metavar="N",
                    help="also score N random plants (Sobol) for how often the paper's patterns occur")
    ap.add_argument("--explore-seed", type=int, default=2)
    ap.add_argument("--score-only", action="store_true",
                    help="no search: score --config's own plant (its side and window delay) on every item")
    args = ap.parse_args(argv)
    base = load_config(args.config)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    if args.score_only:
        values = C.hoist_values(base)  # its window offset: the config's scenario.window_delay
        result = {"mode": "score-only", "config": config_to_dict(base)}
        search_info, history = None, []
    else:
        search_info, history = search(base, args.seed, args.popsize, args.maxiter, args.refine)
        values = rounded(to_values(np.array(search_info["x"])))
        result = {"mode": "search", "seed": args.seed, "popsize": args.popsize, "maxiter": args.maxiter,
                  "refine": args.refine,
                  "search": search_info, "history": history}
    final = evaluate(base, [values], offsets=[values["window_offset"], *OFFSET_TABLE])[0]
    side = final["side"] if not args.score_only else base.fault.side
    if args.score_only:  # the config's own side: no choice made here
        final = evaluate(base, [values], sides=(side,), offsets=[values["window_offset"], *OFFSET_TABLE])[0]
    preload = C.required_preload(final["unloading"])
    preload = float(math.ceil(preload / 500.0) * 500.0)
    result.update({"values": values, "side": side, "preload": preload, "objective": final["objective"],
                   "residuals": final["residuals"], "met": final["met"], "items": final["items"],
                   "elasticities": final["elasticities"], "unloading": final["unloading"],
                   "rows": report_rows(final),
                   "by_offset": {f"{k:.4f}": v for k, v in final["by_offset"].items()}})
    print("identifiability: Jacobian and slices ...", file=sys.stderr)
    result["jacobian"] = jacobian(base, values, side)
    result["slices"] = slices(base, values, side)
    if args.explore:
        print(f"exploring {args.explore} random plants ...", file=sys.stderr)
        result["explore"] = explore(base, args.explore, args.explore_seed)
    result["wall_time_s"] = time.perf_counter() - t0
    write_json(out / "calibration.json", result, indent=1)
    if args.write:
        header = (f"Plant from scripts/calibrate.py (seed {args.seed}, popsize {args.popsize}, maxiter "
                  f"{args.maxiter}).\nObjective {final['objective']:.4g}; window offset "
                  f"{values['window_offset'] * 1e3:.1f} ms after the last roller centre leaves the step's envelope.\n"
                  "See docs/calibration.md.")
        write_plant(base, values, side, preload, Path(args.write), header)
    _print_summary(result)
    return result


def _print_summary(result: dict) -> None:
    print(f"values: {result['values']}  side {result['side']}  preload {result['preload']:.0f} N")
    print(f"objective {result['objective']:.4g}")
    for row in result["rows"]:
        print(f"  {row['item']:32s} paper {row['paper']:+9.4f}  fit {row['fit']:+9.4f}  "
              f"residual {row['residual']:+6.2f}  {'met' if row['met'] else 'MISSED'}")
    e = result["elasticities"]
    print("  Fig 8 elasticities: " + ", ".join(f"{k} {v:+.3f}" for k, v in e.items()))
    fig8 = {k: v for k, v in result["met"].items() if k.startswith("fig8")}
    print("  Fig 8 met: " + ", ".join(f"{k.split('.')[-1]} {'yes' if v else 'NO'}" for k, v in fig8.items()))
    print(f"  targets met: {sum(result['met'].values())} of {len(result['met'])}")
    print(f"  Jacobian singular values: {np.round(result['jacobian']['singular_values'], 3).tolist()}")


if __name__ == "__main__":
    main()
