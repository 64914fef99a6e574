"""Copy the shipped policies' leaderboard rows into their provenance files (models/policies/<hardware>.json).

    python scripts/policy_rows.py [--benchmark out/benchmark]

After ``hoist-mj benchmark --out out/benchmark``: for each leaderboard (ideal,
realistic) the ``policy`` entry of ``leaderboard.json`` (its held-out metrics
per scenario, held-out mean, train score) goes under ``"leaderboard"`` in the
policy file's JSON, with the benchmark's budget, plant and the file's SHA-256,
so ``tests/controllers/test_policy.py`` can check that ``controllers.make("policy", config)``
and ``cosim.run`` reproduce every number.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--benchmark", default=str(ROOT / "out" / "benchmark"), help="a hoist-mj benchmark --out folder")
    args = p.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    from hoist_mj.io_safe import write_json

    for label in ("ideal", "realistic"):
        board = json.loads((Path(args.benchmark) / label / "leaderboard.json").read_text(encoding="utf-8"))
        entry = board["controllers"]["policy"]
        meta_path = ROOT / "models" / "policies" / f"{label}.json"
        meta = json.loads(meta_path.read_text(encoding="utf-8"))
        npz = meta_path.with_suffix(".npz")
        ranked = sorted(board["controllers"], key=lambda n: board["controllers"][n]["heldout_mean"])
        meta["leaderboard"] = {
            "leaderboard": label, "budget": board["budget"], "plant": board["plant"],
            "scenarios": board["scenarios"], "realism": board["realism"],
            "policy_sha256": hashlib.sha256(npz.read_bytes()).hexdigest(),
            "rank": ranked.index("policy") + 1, "of": len(ranked),
            "heldout_mean": entry["heldout_mean"], "train_score": entry["train_score"], "heldout": entry["heldout"],
            "others_heldout_mean": {n: board["controllers"][n]["heldout_mean"] for n in ranked if n != "policy"},
        }
        # a path inside the checkout is stored relative to it, so the shipped file names no one's machine
        scenarios = meta["leaderboard"]["scenarios"]
        src = scenarios.get("source") if isinstance(scenarios, dict) else None
        if src and Path(src).is_absolute() and Path(src).resolve().is_relative_to(ROOT):
            scenarios["source"] = Path(src).resolve().relative_to(ROOT).as_posix()
        meta["leaderboard"]["on_other_hardware"] = _on_other_hardware(label, board)
        write_json(meta_path, meta)
        print(f"{label}: policy ranks {meta['leaderboard']['rank']} of {len(ranked)}, held-out "
              f"{entry['heldout_mean']:.3f}; trained for the other hardware: "
              f"{meta['leaderboard']['on_other_hardware']['heldout_mean']:.3f} -> {meta_path}")
    return 0


def _on_other_hardware(label: str, board: dict) -> dict:
    """The policy trained for the other hardware, scored on this leaderboard's held-out scenarios."""
    import numpy as np

    from controllers.policy import SHIPPED
    from hoist_mj.model.config_io import merge_sections
    from hoist_mj.studies.benchmark import Evaluation, evaluate, load_scenarios, score

    other = "realistic" if label == "ideal" else "ideal"
    held = load_scenarios(None).heldout
    out = {}
    for name, cfg in held.items():
        cfg = merge_sections(cfg, board["realism"])
        run = evaluate(Evaluation("policy", (("file", str(SHIPPED[other])),), name, cfg, board["plant"]))
        base = evaluate(Evaluation("none", (), name, cfg, board["plant"]))
        out[name] = {"score": score(run, base), "chatter": run["chatter"], "damper_energy": run["damper_energy"],
                     "warnings": run["warnings"]}
    return {"policy": f"{other}.npz", "heldout": out,
            "heldout_mean": float(np.mean([v["score"] for v in out.values()]))}


if __name__ == "__main__":
    raise SystemExit(main())
