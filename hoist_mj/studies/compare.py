"""Every controller on one scenario: the paper's Table 5, and more.

``compare(config, out_dir)`` runs each controller through the co-simulation
loop, writes each run (``<name>.npz`` + ``.json``) as soon as it finishes,
then ``summary.json``.  The figures (displacement, acceleration, currents: the
paper's Figs 18-20) are drawn from the results by
:func:`hoist_mj.views.compare_figures.write_figures`.
"""

from __future__ import annotations

from pathlib import Path

from controllers import NAMES
from hoist_mj.io_safe import write_json
from hoist_mj.model.config_io import config_to_dict
from hoist_mj.model.params import Config
from hoist_mj.sim import loop, plants
from hoist_mj.sim.events import event_names, run_warnings
from hoist_mj.sim.signals import SimResult
from hoist_mj.studies.metrics import PAPER_TABLE5, UNITS, pct_text, reductions, summarize, undefined_reductions_warning


def compare(config: Config, out_dir: Path | None = None, controllers=NAMES, plant_kind: str = "prototype",
            progress=None, on_result=None) -> tuple[dict, dict[str, SimResult]]:
    """Run ``controllers`` (names) on ``config``; return (summary, results by name).

    ``none`` always runs first: the reductions are relative to it.
    """
    names = ["none"] + [c for c in controllers if c != "none"]
    out = Path(out_dir) if out_dir is not None else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    plant = plants.make_plant(config, plant_kind)
    results: dict[str, SimResult] = {}
    table: dict[str, dict] = {}
    for i, name in enumerate(names):
        res = loop.run(config, name, plant,
                        progress=None if progress is None else (lambda k, n, i=i: progress(i * n + k, len(names) * n)))
        results[name] = res
        table[name] = summarize(res, config)
        table[name]["wall_time_s"] = res.meta["wall_time_s"]
        table[name]["warnings"] = run_warnings(res.meta)
        if out is not None:
            res.save(out / f"{name}.npz")
        if on_result is not None:
            on_result(name, res)
    base = table["none"]
    for name in names:
        table[name].update(reductions(table[name], base))
    undefined = undefined_reductions_warning(base)
    summary = {"controllers": table, "units": UNITS, "paper": PAPER_TABLE5, "plant": plant_kind,
               "config": config_to_dict(config),
               "warnings": [f"{name}: {w}" for name in names for w in table[name]["warnings"]]
               + ([undefined] if undefined else [])}
    if "none" in table:
        summary["residuals"] = residuals(summary)
    if out is not None:
        write_json(out / "summary.json", summary)
    return summary, results


def format_table(summary: dict) -> str:
    """Table 5 as text, the paper's figures alongside.

    A run whose events warn (contact lost, end stop hit, energy runaway) is
    marked ``!`` after its name, its events named in the last column.
    """
    rows = [f"{'controller':15s} {'RMS':>8s} {'(red.)':>8s} {'mean':>8s} {'(red.)':>8s} {'max':>8s} {'(red.)':>8s}"
            f" {'energy J':>9s} {'chatter A/s':>11s}  events"]
    marked = False
    for name, m in summary["controllers"].items():
        events = event_names(m.get("warnings", []))
        marked |= bool(events)
        label = f"{name} !" if events else name
        rows.append(f"{label:15s} {m['rms']:8.4f} {pct_text(m['rms_reduction_pct'])} {m['mean']:8.4f} "
                    f"{pct_text(m['mean_reduction_pct'])} {m['max']:8.4f} {pct_text(m['max_reduction_pct'])}"
                    f" {m.get('damper_energy', 0.0):9.1f} {m.get('chatter', 0.0):11.2f}  {', '.join(events) or '-'}")
    if marked:
        rows.append("! the run warns: its numbers describe a plant that lost contact, hit an end stop or ran away "
                    "(details on stderr and in summary.json 'warnings')")
    rows.append("paper (Table 5):")
    base = PAPER_TABLE5["none"]
    for name, p in PAPER_TABLE5.items():
        red = {k: 100 * (abs(base[k]) - abs(p[k])) / abs(base[k]) for k in ("rms", "mean", "max")}
        rows.append(f"{name:15s} {p['rms']:8.4f} {red['rms']:7.1f}% {p['mean']:8.4f} {red['mean']:7.1f}% "
                    f"{p['max']:8.4f} {red['max']:7.1f}%")
    res = residuals(summary)
    if res:
        rows.append("residuals against the paper (targets: RMS and max within 10 %, reductions within 5 points, "
                    "mean within 0.01 m/s^2 and of the paper's sign):")
        for name, r in res.items():
            rows.append(f"{name:15s} RMS {r['rms_pct']:+6.1f}%  max {r['max_pct']:+6.1f}%  mean {r['mean_diff']:+.4f}"
                        f"{'' if r['mean_sign_ok'] else ' (sign differs)'}"
                        + (f"  RMS red. {_points(r['rms_reduction_points'])}"
                           f"  max red. {_points(r['max_reduction_points'])}"
                           if name != "none" else ""))
    return "\n".join(rows)


def _points(value: float | None) -> str:
    return "  n/a" if value is None else f"{value:+5.1f} pt"


def residuals(summary: dict) -> dict:
    """Per Table 5 row we ran: RMS and max off by (%), mean off by (m/s^2) and its sign, reductions off by (points)."""
    out = {}
    base = PAPER_TABLE5["none"]
    for name, p in PAPER_TABLE5.items():
        m = summary["controllers"].get(name)
        if m is None:
            continue
        r = {"rms_pct": 100 * (m["rms"] / p["rms"] - 1), "max_pct": 100 * (m["max"] / p["max"] - 1),
             "mean_diff": m["mean"] - p["mean"], "mean_sign_ok": bool(m["mean"] * p["mean"] > 0)}
        if name != "none":
            for k in ("rms", "max"):
                ours = m[f"{k}_reduction_pct"]
                r[f"{k}_reduction_points"] = None if ours is None else ours - 100 * (base[k] - p[k]) / base[k]
        out[name] = r
    return out
