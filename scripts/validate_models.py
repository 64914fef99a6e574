#!/usr/bin/env python
"""Cross-check the MuJoCo prototype against the analytic model (thin wrapper).

    python scripts/validate_models.py [--config FILE] [--out DIR]

Writes displacement.png, acceleration.png and validation.json into DIR and
exits non-zero when a validation target is missed.
"""

from __future__ import annotations

import argparse
import json
import sys

from hoist_mj.params import load_config
from hoist_mj.studies.validate import run_validation
from hoist_mj.views.validation_figures import write_figures


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=None, help="TOML configuration (default: built-in defaults)")
    ap.add_argument("--out", default="out/validation", help="output directory (default: %(default)s)")
    args = ap.parse_args(argv)
    runs: dict = {}
    report = run_validation(load_config(args.config), args.out, keep_results=runs)
    write_figures(report, runs["analytic"], runs["prototype"], args.out)
    summary = {k: {m: report[k][m] for m in ("nrmse", "peak_error", "freq_analytic_hz", "freq_prototype_hz")}
               for k in ("displacement", "acceleration")}
    summary.update(contact_lost=report["contact_lost"], min_roller_force_n=report["min_roller_force_n"],
                   passed=report["pass"])
    print(json.dumps(summary, indent=2))
    return 0 if report["pass"] else 1


if __name__ == "__main__":
    sys.exit(main())
