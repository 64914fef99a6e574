"""The detector benchmark: every detector fitted on ``train``, scored on ``test`` and ``shift``, a board per split.

:func:`run_detectors` returns the board (a dict, what ``leaderboard.json``
holds): per split and detector the figures of merit of
:mod:`.scoring`, the recall per kind and per size band, the confusion
counts; per detector its fit time and its time per record.
:func:`board_markdown` writes it for people.  Layers: this module returns
data; the figures are :mod:`hoist_mj.views.detector_figures`.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from hoist_mj.errors import ParameterError, UserError
from hoist_mj.studies.dataset.load import read_dataset_manifest, records, verify_shards
from hoist_mj.studies.dataset.spec import ALL_SPLITS, FAULT_KINDS
from hoist_mj.studies.detectors.base import as_detector, check_faults
from hoist_mj.studies.detectors.registry import REGISTRY, make
from hoist_mj.studies.detectors.scoring import MATCH_TOLERANCE, Tally, size_edges

DEFAULT_SPLITS = ("test", "shift")
#: Skipped records a board quotes per detector (their count is always there): enough to see the reasons.
SKIPPED_EXAMPLES = 5


def _km(record) -> float:
    z = record["position_m"].to_numpy()
    return float(z[-1] - z[0]) / 1000.0


def _labels_of(folder, splits, manifest) -> list[dict]:
    from hoist_mj.studies.dataset.load import iter_samples

    return [f for row in iter_samples(folder, splits, columns=["faults"], manifest=manifest) for f in row["faults"]]


def run_detectors(data: str | Path, names: Sequence[str] | None = None, extra: dict[str, Any] | None = None,
                  splits: Sequence[str] = DEFAULT_SPLITS,
                  progress: Callable[[str], None] | None = None, limit: int | None = None) -> dict:
    """Fit every detector on ``train``, score it on ``splits``; return the board.

    Parameters
    ----------
    data : a folder written by ``hoist-mj dataset``.
    names : registry names to run (default: every one in :data:`.registry.REGISTRY`).
    extra : more detectors by name (callables or detector objects), e.g. a user's own.
    splits : the splits scored (default ``test`` and ``shift``).
    progress : called with a line as each stage starts.
    limit : score at most this many samples per split, the first by sample id (a sample's split is drawn
        from (seed, i), so they are a random subsample of it); every detector scores the same ones.  None: all.
    """
    check_limit(limit)
    splits = list(splits)
    for s in splits:
        if s not in ALL_SPLITS:
            raise ParameterError(f"--splits {s!r} is invalid: allowed {', '.join(ALL_SPLITS)}")
    if not splits:
        raise ParameterError(f"--splits: no split to score: allowed one or more of {', '.join(ALL_SPLITS)}")
    twice = sorted({s for s in splits if splits.count(s) > 1})
    if twice:  # scored twice, a detector's record count and time per record would be wrong
        raise ParameterError(f"--splits {','.join(splits)!r}: {', '.join(twice)} given twice: allowed each split once")
    manifest = read_dataset_manifest(data)
    verify_shards(data, manifest)  # every shard there and unchanged before anything is fitted
    say = progress or (lambda line: None)
    names = list(REGISTRY) if names is None else list(names)
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ParameterError(f"--detectors: {', '.join(map(repr, twice))} given twice: allowed each detector once")
    detectors = {n: make(n) for n in names}
    for n, d in (extra or {}).items():
        if n in detectors:
            raise ParameterError(f"detector {n!r} is given twice")
        detectors[n] = as_detector(d, n)
    if not detectors:
        raise ParameterError("no detector to score: allowed at least one of the registry's or --detector")
    warnings = []
    learners = [n for n, d in detectors.items() if hasattr(d, "fit")]
    if "train" in splits and learners:
        warnings.append(f"--splits train: {', '.join(map(repr, learners))} fitted on the train split: their "
                        "scores there are not held out (score test or shift to compare detectors)")
    counts = manifest["counts"]
    info: dict[str, dict] = {}
    for n, det in detectors.items():
        t0 = time.perf_counter()
        if hasattr(det, "fit"):
            if not counts["per_split"]["train"]:
                raise ParameterError(f"detector {n!r} learns from the train split, and {data} has no train sample")
            say(f"fitting {n} on {counts['per_split']['train']} train samples")
            try:
                det.fit(records(data, ["train"], manifest=manifest))
            except UserError:
                raise
            except (Exception, SystemExit) as exc:
                raise UserError(f"detector {n!r} failed to fit: {_failure(exc)}") from exc
        info[n] = {"fit_s": time.perf_counter() - t0, "predict_s": 0.0, "records": 0,
                   "doc": (type(det).__doc__ or "").strip().splitlines()[0] if type(det).__doc__ else ""}
    board: dict = {"dataset": {"folder": str(data), "fingerprint": manifest["fingerprint"], "seed": manifest["seed"],
                               "n": manifest["n"], "counts": counts, "hoist_mj_version": manifest["hoist_mj_version"]},
                   "match_tolerance_m": MATCH_TOLERANCE, "detectors": info, "warnings": warnings, "splits": {}}
    for split in splits:
        available = counts["per_split"][split]
        scored = available if limit is None else min(limit, available)
        say(f"scoring on {scored} of {available} {split} samples")
        tallies = {n: Tally() for n in detectors}
        scored_labels: list[dict] = []
        for k, (record, labels) in enumerate(records(data, [split], manifest=manifest)):
            if k >= scored:
                break
            scored_labels.extend(labels)
            sid = record.attrs["sample_id"]
            km = _km(record)
            for n, det in detectors.items():
                t0 = time.perf_counter()
                try:
                    out = det(record.copy(deep=True))
                except UserError:
                    raise
                except (Exception, SystemExit) as exc:  # a detector's exit() is its failure, not the command's
                    raise UserError(f"detector {n!r} failed on sample {sid}: {_failure(exc)}") from exc
                info[n]["predict_s"] += time.perf_counter() - t0
                info[n]["records"] += 1
                tallies[n].add(labels, check_faults(out, n, sid), km)
        # The size bands of the whole split, so a subsample's board has the full board's bands.
        edges = size_edges(_labels_of(data, [split], manifest))
        board["splits"][split] = {
            "samples": scored, "samples_in_split": available, "faults": len(scored_labels),
            "detectors": {n: {**t.scores(), "recall_by_size": t.recall_by_size(edges)} for n, t in tallies.items()},
        }
    for n, det in detectors.items():
        i = info[n]
        i["predict_s_per_record"] = i["predict_s"] / i["records"] if i["records"] else None
        skipped = getattr(det, "skipped", None)
        if skipped is not None:  # records the detector could not use at all (it reported no fault there)
            i["skipped"] = len(skipped)
            i["skipped_examples"] = [f"sample {sid}: {why}" for sid, why in skipped[:SKIPPED_EXAMPLES]]
    return board


def check_limit(limit) -> None:
    """Refuse a ``limit`` (samples per split) that is not a whole number >= 1 (``None``: no limit)."""
    if limit is not None and (isinstance(limit, bool) or not isinstance(limit, int) or limit < 1):
        raise ParameterError(f"--limit {limit!r} is invalid: allowed a whole number of samples >= 1")


def _failure(exc: BaseException) -> str:
    """What a detector's exception says, in one line (``SystemExit``: the code it exited with)."""
    if isinstance(exc, SystemExit):
        return f"it called exit({exc.code!r})"
    return f"{type(exc).__name__}: {exc}"


def _f(x, fmt: str, scale: float = 1.0) -> str:
    return "–" if x is None else format(scale * x, fmt)


def board_markdown(board: dict) -> str:
    """The leaderboards as Markdown tables, best F1 first."""
    d = board["dataset"]
    lines = [f"# Fault detectors on dataset {d['fingerprint']} ({d['n']} samples, seed {d['seed']})", "",
             f"Fitted on `train` ({d['counts']['per_split']['train']} samples); a prediction matches a true fault "
             f"within {board['match_tolerance_m']:g} m of its stretch (one to one).", ""]
    for split, sb in board["splits"].items():
        of = sb.get("samples_in_split", sb["samples"])
        count = f"{sb['samples']} samples" if of == sb["samples"] else f"{sb['samples']} of its {of} samples"
        faults = f", {sb['faults']} faults" if "faults" in sb else ""
        lines += [f"## `{split}` ({count}{faults})", "",
                  "| detector | precision | recall | F1 | position error median / 95th (cm) | size error median "
                  "| kind accuracy | side accuracy | false alarms per km |", "|---|---|---|---|---|---|---|---|---|"]
        order = sorted(sb["detectors"], key=lambda n: -(sb["detectors"][n]["f1"] or 0.0))
        for n in order:
            s = sb["detectors"][n]
            lines.append(f"| `{n}` | {_f(s['precision'], '.3f')} | {_f(s['recall'], '.3f')} | {_f(s['f1'], '.3f')} | "
                         f"{_f(s['position_error_median_m'], '.1f', 100)} / {_f(s['position_error_p95_m'], '.1f', 100)}"
                         f" | {_f(s['size_error_median'], '.1%')} | {_f(s['kind_accuracy'], '.3f')} | "
                         f"{_f(s['side_accuracy'], '.3f')} | {_f(s['false_alarms_per_km'], '.2f')} |")
        lines += ["", "Recall per kind:", "", "| detector | " + " | ".join(FAULT_KINDS) + " |",
                  "|---|" + "---|" * len(FAULT_KINDS)]
        for n in order:
            r = sb["detectors"][n]["recall_per_kind"]
            lines.append(f"| `{n}` | " + " | ".join(_f(r[k], ".2f") for k in FAULT_KINDS) + " |")
        lines += [""]
    lines += [f"**Warning:** {w}" for w in board.get("warnings", [])] + ([""] if board.get("warnings") else [])
    blind = [f"`{n}` could not use {i['skipped']} record(s) (no fault reported there; e.g. "
             f"{i['skipped_examples'][0]})" for n, i in board["detectors"].items() if i.get("skipped")]
    if blind:
        lines += ["; ".join(blind), ""]
    lines += ["Cost: " + "; ".join(f"`{n}` fit {i['fit_s']:.1f} s, {_f(i['predict_s_per_record'], '.3f', 1e3)} ms "
                                   "per record" for n, i in board["detectors"].items()), ""]
    return "\n".join(lines)
