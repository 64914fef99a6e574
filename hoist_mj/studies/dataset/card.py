"""The dataset card: ``README.md`` in the dataset's folder, for a reader who has not seen the code.

The front matter (YAML) is a Hugging Face dataset card's: two configurations,
``samples`` (the shards) and ``labels``, so ``datasets.load_dataset(DIR)``
and the Hub's viewer find both.
"""

from __future__ import annotations

from pathlib import Path

from hoist_mj import io_safe
from hoist_mj.io_safe import dumps
from hoist_mj.studies.dataset.spec import ALL_SPLITS, FAULT_KINDS


def _table(head: list[str], rows: list[list]) -> list[str]:
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return out


def card_text(m: dict) -> str:
    """The card's Markdown for the complete ``dataset.json`` ``m``."""
    c = m["counts"]
    gen = m["generation"]
    rate = gen["samples_per_minute"]
    lines = ["---", "configs:", "- config_name: samples", "  data_files: \"samples/*.parquet\"", "  default: true",
             "- config_name: labels", "  data_files: \"labels.parquet\"", "license: mit",
             "tags: [mine-hoist, guide-faults, fault-detection, mujoco, simulation]", "---", "",
             "# hoist-mj guide-fault dataset", "",
             f"Labelled trip segments of a mine hoisting container simulated on the MuJoCo prototype of hoist-mj "
             f"{m['hoist_mj_version']} (code {m['code']}), each with the exact guide faults it met. "
             f"{c['samples']} samples, {c['faults']} faults, seed {m['seed']}, fingerprint `{m['fingerprint']}`.", "",
             "Each sample is one segment of a trip up the shaft: the container's lateral accelerations at the two "
             "shoe levels, the four buffer strokes and the four damper currents (null for a sample without MR "
             "dampers), logged at the control rate through a realistic sensor chain (noise, bias), in the record "
             "format of hoist-mj's docs/record.md, with the faults as labels. The `shift` split is "
             "drawn outside the ranges of the other three (see the spec below), to measure how a detector "
             "generalises.", "",
             "## Counts", ""]
    rows = [[s, c["per_split"][s], *(c["faults_per_kind_and_split"][s][k] for k in FAULT_KINDS)] for s in ALL_SPLITS]
    lines += _table(["split", "samples", *(f"{k} faults" for k in FAULT_KINDS)], rows)
    lines += ["", f"Samples whose run reported a contact loss, an end-stop hit or an energy runaway (column "
              f"`warnings`): {c['samples_with_warnings']}. Samples whose run failed (not in the files, listed in "
              f"`dataset.json`): {c['failed']}.", "",
              "## Files", "",
              "- `samples/part-*.parquet`: one row per sample: `sample_id`, `split`, the sampled parameters, the "
              "labels (`faults`, a list) and one list column per record channel;",
              "- `labels.parquet`: one row per fault: `sample_id`, `split`, `fault_index`, kind, side, position "
              "and size fields;",
              "- `dataset.json`: the spec, counts, shard hashes, generation times, schema.", "",
              "## Loading", "", "```python", "import pandas as pd", "",
              "samples = pd.read_parquet(\"DIR/samples\")            # every shard, one row per sample",
              "labels = pd.read_parquet(\"DIR/labels.parquet\")      # one row per fault",
              "test = samples[samples.split == \"test\"]",
              "record = pd.DataFrame({ch: test.iloc[0][ch] for ch in [\"time_s\", \"position_m\", "
              "\"acc_top_m_s2\", \"acc_bottom_m_s2\"]})", "```", "",
              "With Hugging Face `datasets`:", "", "```python", "from datasets import load_dataset", "",
              "samples = load_dataset(\"parquet\", data_dir=\"DIR/samples\", split=\"train\")  # 'train' = all rows",
              "test = samples.filter(lambda row: row[\"split\"] == \"test\")",
              "labels = load_dataset(\"parquet\", data_files=\"DIR/labels.parquet\", split=\"train\")", "```", "",
              "(`datasets` puts every file of one configuration in a split it calls `train`; the dataset's own "
              "splits are the `split` column.)", "",
              "## Schema", "", "Samples:", ""]
    lines += _table(["column", "type", "unit", "meaning"],
                    [[f"`{k}`", v["type"], v["unit"], v["doc"]] for k, v in m["schema"]["samples"].items()])
    lines += ["", "Labels:", ""]
    lines += _table(["column", "type", "unit", "meaning"],
                    [[f"`{k}`", v["type"], v["unit"], v["doc"]] for k, v in m["schema"]["labels"].items()])
    lines += ["", "Signs: +x points from guide A to guide B; a positive fault offset pushes its guide's face into "
              "that guide's rollers. Shoes 1 (guide A) and 2 (guide B) are the lower pair, 3 (A) and 4 (B) the "
              "upper pair; a positive stroke is compression.", "",
              "## The spec", "", f"From `{m['spec_file']}` (with `--n`, `--seed` applied), in normal form "
              "(every range `[low, high]`, every choice as weights):", "", "```json",
              dumps(m["spec"], indent=1), "```", "",
              "## Generation", ""]
    lines += _table(["started (UTC)", "executor", "samples run", "wall time (s)", "samples/min", "engines"],
                    [[s["started"], s["executor"], s["samples_run"], f"{s['wall_time_s']:.1f}",
                      f"{s['samples_per_minute']:.1f}" if s["samples_per_minute"] else "",
                      ", ".join(f"{k} {v}" for k, v in s["engines"].items())] for s in m["sessions"]])
    lines += ["", f"In all: {gen['samples_run']} samples in {gen['wall_time_s']:.1f} s"
              + (f" ({rate:.1f} per minute)." if rate else "."), ""]
    if m["failed"]:
        lines += ["## Failed samples", ""]
        lines += [f"- {f['sample_id']}: {f['error']}" for f in m["failed"][:50]]
        lines += [f"- ... and {len(m['failed']) - 50} more (dataset.json)"] if len(m["failed"]) > 50 else []
        lines += [""]
    lines += ["## Limits", "",
              "- Simulated, not measured: the MuJoCo prototype of hoist-mj, rigid guides, the fitted default plant "
              "with the spec's ranges; no real shaft's irregularity spectrum is public.",
              "- The acceleration at a shoe level adds the pitch contribution as a central difference of the "
              "container's velocity at the shoe at the control rate.", ""]
    return "\n".join(lines)


def write_card(path: Path, manifest: dict) -> Path:
    """Write the card atomically."""
    return io_safe.write_text(path, card_text(manifest))
