"""The benchmark over several tuner seeds: how much of a leaderboard's ordering is the seed's.

With a budget of 20 trials the tuned parameters, and so a tuned law's held-out
score, depend on the tuner's seed (:func:`hoist_mj.studies.benchmark.tuner_seed`).
:func:`aggregate` takes the leaderboards of one benchmark run per seed and
returns, per hardware and law, the held-out mean score's mean, min, max and
standard deviation over the seeds, the mean rank, and on how many seeds the law
ranks first among the semi-active laws; a law with nothing to tune must score
the same under every seed (the seed moves the tuning only), and the result says
whether it does.  Data only: :mod:`hoist_mj.views.benchmark_figures` draws it.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

#: Laws that are not semi-active damper laws: the ideal force actuator and the passive settings.
#: "First among semi-active laws" ranks the others (the learned ``policy`` among them).
NOT_SEMI_ACTIVE = ("active_skyhook", "none", "passive_off", "passive_on")
#: Per-law held-out quantities averaged over each board's scenarios, then over the seeds.
EXTRAS = ("rms_reduction_pct", "peak_reduction_pct", "damper_energy", "chatter")


def is_semi_active(name: str) -> bool:
    """Whether ``name`` is a semi-active law (a damper current from measurements), not a reference."""
    import controllers

    return name not in NOT_SEMI_ACTIVE and name not in controllers.IDEAL_FORCE_NAMES


def ranks(scores: dict[str, float | None]) -> dict[str, float | None]:
    """Rank of each law by score, 1 = lowest (best); tied scores share the mean of their ranks;
    an undefined score (``None``) has no rank."""
    defined = sorted((v, n) for n, v in scores.items() if v is not None)
    out: dict[str, float | None] = {n: None for n, v in scores.items() if v is None}
    i = 0
    while i < len(defined):
        j = i
        while j + 1 < len(defined) and defined[j + 1][0] == defined[i][0]:
            j += 1
        for k in range(i, j + 1):
            out[defined[k][1]] = (i + j) / 2 + 1
        i = j + 1
    return out


def _heldout_mean(entry: dict, key: str) -> float | None:
    values = [h.get(key) for h in entry.get("heldout", {}).values()]
    defined = [float(v) for v in values if v is not None]
    return float(np.mean(defined)) if defined else None


def _stats(values: list[float]) -> dict[str, float | None]:
    if not values:
        return {"mean": None, "min": None, "max": None, "std": None}
    a = np.asarray(values, dtype=float)
    lo = float(a.min())
    # The mean as min + mean offset: equal scores (a law with nothing to tune) give exactly that score.
    return {"mean": lo + float((a - lo).mean()), "min": lo, "max": float(a.max()),
            # The sample standard deviation (ddof = 1): the spread one more seed would show; undefined for one seed.
            "std": float((a - lo).std(ddof=1)) if a.size > 1 else None}


def aggregate(boards: dict[int, dict[str, dict]]) -> dict[str, Any]:
    """Aggregate ``{seed: {leaderboard label: leaderboard dict}}`` (each as ``run_benchmark`` returns it).

    Returns ``{"seeds": [...], "leaderboards": {label: {"laws": {name: ...}, "order": [...],
    "per_seed": {seed: {name: score}}, "rank_per_seed": {seed: {name: rank}}}}}``; per law:
    ``mean``/``min``/``max``/``std`` of the held-out mean score over the seeds (std: sample, ddof = 1),
    ``mean_rank`` (1 = best, among every law on the board), ``first_semi_active`` (seeds on which it has
    the lowest score of the semi-active laws; a tie counts for each), ``seeds`` (seeds with a defined score),
    ``tunable``, ``seed_independent`` (every seed gave the same score: must hold for a law with nothing to
    tune), and the seed-mean of :data:`EXTRAS`.  ``order``: the laws by mean score.
    Every seed must hold the same leaderboards and laws (they are one benchmark, reseeded).
    """
    if not boards:
        raise ValueError("aggregate needs the leaderboards of at least one seed")
    seeds = sorted(boards)
    labels = list(boards[seeds[0]])
    for s in seeds:
        if list(boards[s]) != labels:
            raise ValueError(f"seed {s} holds leaderboards {list(boards[s])}, seed {seeds[0]} holds {labels}")
    out: dict[str, Any] = {"seeds": seeds, "leaderboards": {}}
    for label in labels:
        names = list(boards[seeds[0]][label]["controllers"])
        for s in seeds:
            if sorted(boards[s][label]["controllers"]) != sorted(names):
                raise ValueError(f"seed {s}, leaderboard {label}: laws {sorted(boards[s][label]['controllers'])} "
                                 f"differ from seed {seeds[0]}'s {sorted(names)}")
        per_seed = {s: {n: boards[s][label]["controllers"][n]["heldout_mean"] for n in names} for s in seeds}
        rank_per_seed = {s: ranks(per_seed[s]) for s in seeds}
        semi = [n for n in names if is_semi_active(n)]
        firsts = dict.fromkeys(names, 0)
        for s in seeds:
            defined = [per_seed[s][n] for n in semi if per_seed[s][n] is not None]
            if defined:
                best = min(defined)
                for n in semi:
                    firsts[n] += per_seed[s][n] == best
        laws = {}
        for n in names:
            values = [per_seed[s][n] for s in seeds if per_seed[s][n] is not None]
            r = [rank_per_seed[s][n] for s in seeds if rank_per_seed[s][n] is not None]
            entries = [boards[s][label]["controllers"][n] for s in seeds]
            extras = {}
            for key in EXTRAS:
                v = [x for x in (_heldout_mean(e, key) for e in entries) if x is not None]
                extras[key] = float(np.mean(v)) if v else None
            laws[n] = {**_stats(values), "mean_rank": float(np.mean(r)) if r else None,
                       "first_semi_active": int(firsts[n]) if n in semi else None,
                       "semi_active": n in semi, "seeds": len(values),
                       "tunable": any(e.get("tuned_params") for e in entries),
                       "seed_independent": len(set(values)) <= 1 and len(values) == len(seeds),
                       **extras}
        order = sorted(names, key=lambda n: (laws[n]["mean"] is None, laws[n]["mean"] or 0.0))
        out["leaderboards"][label] = {"laws": laws, "order": order, "per_seed": per_seed,
                                      "rank_per_seed": rank_per_seed}
    return out


def untunable_differences(agg: dict) -> list[str]:
    """``"label: law"`` for each law with nothing to tune whose score differs between seeds (must be none)."""
    return [f"{label}: {n}" for label, b in agg["leaderboards"].items() for n, law in b["laws"].items()
            if not law["tunable"] and not law["seed_independent"]]


def overlaps(agg: dict, label: str) -> list[tuple[str, str]]:
    """Neighbouring laws in ``label``'s order whose min–max ranges over the seeds overlap:
    an ordering within the seed spread."""
    laws = agg["leaderboards"][label]["laws"]
    order = [n for n in agg["leaderboards"][label]["order"] if laws[n]["mean"] is not None]
    return [(a, b) for a, b in zip(order, order[1:]) if laws[b]["min"] <= laws[a]["max"]]


def _num(v: float | None, fmt: str = ".3f") -> str:
    return "n/a" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, fmt)


def markdown(agg: dict, budget: int | None = None) -> str:
    """``seeds.md``: per leaderboard the aggregate table (laws by mean score) and the per-seed table."""
    seeds = agg["seeds"]
    lines = [f"# Controller benchmark over {len(seeds)} tuner seeds: {', '.join(map(str, seeds))}", "",
             "Held-out mean score per seed (lower is better, 1 = no control); over the seeds its mean, "
             "min, max and sample standard deviation; the mean rank among every law on the board; on how "
             "many seeds the law ranks first among the semi-active laws"
             + (f"; budget {budget} tuning trials per law with free parameters" if budget else "") + "."]
    for label, b in agg["leaderboards"].items():
        lines += ["", f"## {label}", "",
                  "| law | mean | min | max | std | mean rank | first (semi-active) | RMS red. (%) | "
                  "peak red. (%) | energy (J) | chatter (A/s) |",
                  "|---|---|---|---|---|---|---|---|---|---|---|"]
        for n in b["order"]:
            x = b["laws"][n]
            first = "–" if x["first_semi_active"] is None else f"{x['first_semi_active']}/{len(seeds)}"
            tune = "" if x["tunable"] else " (nothing to tune)"
            lines.append(f"| `{n}`{tune} | {_num(x['mean'])} | {_num(x['min'])} | {_num(x['max'])} | "
                         f"{_num(x['std'])} | {_num(x['mean_rank'], '.1f')} | {first} | "
                         f"{_num(x['rms_reduction_pct'], '.1f')} | {_num(x['peak_reduction_pct'], '.1f')} | "
                         f"{_num(x['damper_energy'], '.1f')} | {_num(x['chatter'], '.1f')} |")
        lines += ["", f"Per seed ({label}, held-out mean score; rank in brackets):", "",
                  "| law | " + " | ".join(f"seed {s}" for s in seeds) + " |",
                  "|---|" + "---|" * len(seeds)]
        for n in b["order"]:
            lines.append(f"| `{n}` | " + " | ".join(
                f"{_num(b['per_seed'][s][n])} ({_num(b['rank_per_seed'][s][n], 'g')})" for s in seeds) + " |")
        ov = overlaps(agg, label)
        if ov:
            lines += ["", "Neighbours whose min–max ranges overlap (their order is within the seed spread): "
                      + ", ".join(f"`{a}`–`{c}`" for a, c in ov) + "."]
    return "\n".join(lines) + "\n"
