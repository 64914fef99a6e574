"""``hoist-mj detectors``: fit the fault detectors on a dataset's ``train`` split, score them on ``test`` and ``shift``.

Writes ``leaderboard.json``, ``leaderboard.md`` and per split
``confusion_<split>.png`` and ``recall_vs_size_<split>.png`` into ``--out``.
A user's own detector joins with ``--detector module:function`` or
``--detector path/to/file.py:function`` (a callable record -> list of faults,
see :mod:`hoist_mj.studies.detectors.base`).
"""

from __future__ import annotations

import sys
from pathlib import Path

from hoist_mj.errors import ParameterError
from hoist_mj.io_safe import check_out_dir, dumps, write_json, write_text


def add_detectors_arguments(p) -> None:
    """Arguments of ``hoist-mj detectors`` (the CLI adds --out and --json; --config does not apply)."""
    p.add_argument("--data", required=True, metavar="DIR", help="a dataset folder written by hoist-mj dataset")
    p.add_argument("--detectors", metavar="LIST", help="comma-separated registry names (default: all registered)")
    p.add_argument("--detector", action="append", default=[], metavar="MODULE:FUNC",
                   help="add your own detector, module:function or file.py:function (a function, a detector "
                        "object, or a class made with no arguments; repeatable, each name once)")
    p.add_argument("--splits", default="test,shift", metavar="LIST", help="splits to score (default: test,shift)")
    p.add_argument("--limit", metavar="N",
                   help="score at most N samples per split, the first by sample id: a random subsample, the same "
                        "for every detector (default: all)")


def cmd_detectors(args) -> int:
    from hoist_mj.studies.detectors import board_markdown, run_detectors
    from hoist_mj.studies.detectors.registry import REGISTRY, load_user_detector
    from hoist_mj.views import detector_figures

    if getattr(args, "config", None):
        raise ParameterError(f"--config {args.config}: not used by detectors; the dataset says which plant it ran")
    names = None
    if args.detectors is not None:
        names = [n.strip() for n in args.detectors.split(",") if n.strip()]
        for n in names:
            if n not in REGISTRY:
                raise ParameterError(f"--detectors: unknown detector {n!r}: allowed {', '.join(REGISTRY)}")
    extra: dict = {}
    for ref in args.detector:
        name, det = load_user_detector(ref)
        if name in extra:  # a dict would keep the last one, and score one detector where two were asked for
            raise ParameterError(f"--detector {ref!r}: a detector named {name!r} is already given: allowed each name "
                                 "once (rename one of the functions)")
        extra[name] = det
    splits = tuple(s.strip() for s in args.splits.split(",") if s.strip())
    limit = _limit(args.limit)
    _check_out_outside_data(args.out, args.data)
    out = check_out_dir(args.out, "--out")

    def say(line: str) -> None:  # progress for people at a terminal; a log or a pipe gets the results only
        if not args.json and sys.stderr.isatty():
            print(f"  {line}", file=sys.stderr)

    board = run_detectors(args.data, names, extra, splits, progress=say, limit=limit)
    for w in board["warnings"]:
        print(f"hoist-mj detectors: warning: {w}", file=sys.stderr)
    figures = []
    for split in board["splits"]:
        figures.append(detector_figures.confusion(board, split, out / f"confusion_{split}.png"))
        figures.append(detector_figures.recall_vs_size(board, split, out / f"recall_vs_size_{split}.png"))
    board["figures"] = [str(f) for f in figures]
    write_json(out / "leaderboard.json", board)
    text = board_markdown(board)
    write_text(out / "leaderboard.md", text)
    if args.json:
        print(dumps(board))
        return 0
    print(text)
    print(f"Wrote {out}/leaderboard.json, leaderboard.md, " + ", ".join(f.name for f in figures))
    return 0


def _limit(text: str | None) -> int | None:
    """``--limit`` as a whole number >= 1, checked before ``--out`` is made (the check run_detectors makes)."""
    from hoist_mj.studies.detectors.leaderboard import check_limit

    if text is None:
        return None
    try:
        limit = int(text)
    except ValueError:
        raise ParameterError(f"--limit {text} is invalid: allowed a whole number of samples >= 1") from None
    check_limit(limit)
    return limit


def _check_out_outside_data(out, data) -> None:
    """The board's files must not land in the dataset: ``pandas.read_parquet(DIR/samples)`` reads every file there."""
    if out is None or data is None:
        return
    o, d = Path(out).resolve(), Path(data).resolve()
    if o == d or d in o.parents:
        raise ParameterError(f"--out {out} is inside the dataset --data {data}: allowed a folder outside it (the "
                             "dataset's folders hold its own files only)")
