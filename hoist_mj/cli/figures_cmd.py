"""``hoist-mj figures``: regenerate every figure that matches one of the paper's, plus ours, with a gallery.

``make_all(config, out)`` runs what each figure needs (the analytic model, the
validation, the sensitivity study, the damper checks, the controller
comparison) into sub-folders of ``out``, draws each study's figures from its
result (:mod:`hoist_mj.views`) and writes ``out/README.md``: one section per
figure, naming the paper's figure it corresponds to.  It lives here, above the
studies and the views, because it runs the one and calls the other.
"""

from __future__ import annotations

from pathlib import Path

from hoist_mj.io_safe import write_text
from hoist_mj.model.params import Config
from hoist_mj.sim.analytic import simulate
from hoist_mj.studies.compare import compare
from hoist_mj.views import compare_figures, damper_report, plots


def _gallery_entries(compare_names) -> list[tuple[str, str, str]]:
    """(paper figure, our file relative to the output folder, caption), in the paper's order."""
    entries = [
        ("Fig 3", "analytic/fig03_displacement.png", "Container lateral displacement, analytic model, no control."),
        ("Fig 4", "analytic/fig04_acceleration.png", "Container lateral acceleration, analytic model, no control."),
        ("Fig 6", "validation/displacement.png", "Displacement: MuJoCo prototype over the analytic model "
                                                 "(the paper compared Adams with Simulink by eye; we give NRMSE "
                                                 "in validation/validation.json)."),
        ("Fig 7", "validation/acceleration.png", "Acceleration: MuJoCo prototype over the analytic model."),
        ("Fig 8", "sensitivity/fig08_sensitivity.png", "One-at-a-time sensitivity of the first-impact peak "
                                                       "on the prototype."),
        ("Fig 8 (normalized)", "sensitivity/fig08_sensitivity_normalized.png",
         "The same, every parameter scaled by its default on one chart."),
        ("Fig 9", "damper/fig09_damper_force_velocity.png", "MR damper force-velocity loops, 50 mm / 2 Hz, 0-1 A."),
        ("Fig 10", "damper/fig10_damper_force_displacement.png", "MR damper force-displacement loops."),
        ("Fig 14", "damper/fig14_damper_inverse_check.png", "Inverse damper model recovering a random current."),
        ("Fig 18", "compare/fig18_displacement.png", "Container displacement under every controller (prototype)."),
        ("Fig 19", "compare/fig19_acceleration.png", "Container acceleration under every controller (prototype)."),
    ]
    for name in compare_names:
        if name != "none":
            entries.append(("Fig 20" if name in ("fuzzy_skyhook", "pid") else "ours",
                            f"compare/fig20_currents_{name}.png", f"The four damper currents, {name}."))
    entries.append(("ours (Table 5)", "compare/table5_bars.png",
                    "RMS and max acceleration after the fault per controller, with the paper's Table 5 "
                    "beside them (the paper had no passive rows)."))
    return entries


def make_all(config: Config, out: str | Path, plant_kind: str = "prototype", progress=None,
             sensitivity_factors=None) -> dict:
    """Run everything the figures need and write them with ``README.md`` into ``out``."""
    from hoist_mj.studies import sensitivity
    from hoist_mj.studies.validate import run_validation
    from hoist_mj.views import sensitivity_figures, validation_figures

    out = Path(out)
    steps = ["analytic", "validation", "damper", "compare", "sensitivity"]
    done = {}

    def tick(i):
        if progress is not None:
            progress(i, len(steps))

    tick(0)
    res = simulate(config)
    plots.displacement({"analytic": res}, config, out / "analytic" / "fig03_displacement.png")
    plots.acceleration({"analytic": res}, config, out / "analytic" / "fig04_acceleration.png")
    tick(1)
    runs: dict = {}
    done["validation"] = run_validation(config, out / "validation", keep_results=runs)
    validation_figures.write_figures(done["validation"], runs["analytic"], runs["prototype"], out / "validation")
    tick(2)
    done["damper"] = damper_report.run(out / "damper")
    tick(3)
    summary, results = compare(config, out / "compare", plant_kind=plant_kind)
    compare_figures.write_figures(results, config, out / "compare")
    compare_figures.table5_bars(summary, out / "compare" / "table5_bars.png")
    tick(4)
    kwargs = {} if sensitivity_factors is None else {"factors": sensitivity_factors}
    # A figures run regenerates: reuse the finished cases of this study, replace any other.
    sens = sensitivity.run_sensitivity(config, out / "sensitivity", plant_kind=plant_kind, show_progress=False,
                                       resume=True, force=True, **kwargs)
    sensitivity_figures.write_figures(sens.table, out / "sensitivity")
    tick(5)
    entries = _gallery_entries(summary["controllers"])
    lines = ["# hoist-mj figures", "",
             "Regenerated by `hoist-mj figures` from runs of the configuration in "
             "`compare/summary.json`. Each figure names the figure of the source paper it corresponds to.", ""]
    missing = []
    for paper_fig, rel, caption in entries:
        if not (out / rel).is_file():
            missing.append(rel)
            continue
        lines += [f"## {paper_fig}: {caption}", "", f"![{paper_fig}]({rel})", ""]
    write_text(out / "README.md", "\n".join(lines))
    return {"gallery": str(out / "README.md"), "figures": [rel for _, rel, _ in entries if rel not in missing],
            "missing": missing}


def cmd_figures(args) -> int:
    """``hoist-mj figures``: every figure and the gallery; 1 when a figure is missing."""
    from hoist_mj.cli.common import dump, load_args_config, out_dir
    from hoist_mj.progress import Progress

    cfg = load_args_config(args)
    out = out_dir(args)
    bar = Progress("figures", enabled=not args.json)
    info = make_all(cfg, out, plant_kind=args.plant, progress=bar)
    bar.close()
    if args.json:
        print(dump(info))
        return 0
    print(f"Wrote {len(info['figures'])} figures and the gallery {info['gallery']}")
    if info["missing"]:
        print("Missing: " + ", ".join(info["missing"]))
    return 0 if not info["missing"] else 1
