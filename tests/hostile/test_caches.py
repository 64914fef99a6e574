"""Stale caches: a cache key hashes the content of every file a case reads, for the sweep and the benchmark alike."""

from __future__ import annotations

import pytest

from hoist_mj.errors import OutputError
from hoist_mj.model.config_io import load_config
from hoist_mj.sim import loop
from hoist_mj.studies import sweep
from hoist_mj.studies.benchmark import Evaluation
from hoist_mj.studies.cache_key import files_read
from hoist_mj.studies.metrics import summarize

PROFILE = "position_m,offset_m\n8.0,0.0\n8.5,{h}\n9.5,0.0\n"
CONFIG = '[[faults]]\nkind = "profile"\nfile = "survey.csv"\n[scenario]\nduration = 2.5\n'


def test_editing_a_profile_csv_between_runs_is_never_a_cache_hit(tmp_path, toml):
    csv = tmp_path / "survey.csv"
    csv.write_text(PROFILE.format(h=0.01))
    cfg = load_config(toml(CONFIG))
    cases = sweep.make_cases(cfg, {"scenario.speed": [9.0]}, ["none"], plant_kind="analytic")
    first = sweep.run_sweep(cases, tmp_path / "out", sweep.ExecutorSpec(workers=1), show_progress=False)
    old_peak = first.records[0]["metrics"]["impact_peak"]
    ev_before = Evaluation("none", (), "s", {"faults": [{"kind": "profile", "file": str(csv)}]}, "analytic")
    key_before = ev_before.key

    csv.write_text(PROFILE.format(h=0.02))  # the survey edited, same path
    cfg = load_config(toml(CONFIG))
    edited = sweep.make_cases(cfg, {"scenario.speed": [9.0]}, ["none"], plant_kind="analytic")
    assert edited[0].key != cases[0].key
    # The benchmark's key follows the same rule (one function: hoist_mj.studies.cache_key).
    assert Evaluation("none", (), "s", ev_before.config, "analytic").key != key_before
    assert files_read(ev_before.config) == [str(csv)]
    # --resume refuses to mix the old survey's results in, and says why ...
    with pytest.raises(OutputError, match="input file .*edited since"):
        sweep.run_sweep(edited, tmp_path / "out", sweep.ExecutorSpec(workers=1), resume=True, show_progress=False)
    # ... and with --force it runs the edited survey: the number of a fresh run of it.
    res = sweep.run_sweep(edited, tmp_path / "out", sweep.ExecutorSpec(workers=1), resume=True, force=True,
                          show_progress=False)
    fresh = summarize(loop.run(cfg, "none", plant_kind="analytic"), cfg)["impact_peak"]
    assert res.skipped == [] and res.records[0]["metrics"]["impact_peak"] == fresh != old_peak


def test_a_file_a_run_depends_on_that_is_a_folder_missing_or_edited_is_named_or_rehashed(tmp_path):
    """The one content hash (cache_key.file_sha256, read in chunks) on what a user may point a profile at."""
    from hoist_mj.errors import InputFileError
    from hoist_mj.studies.cache_key import file_digests, file_sha256

    for path, why in ((tmp_path, "Is a directory"), (tmp_path / "missing.csv", "No such file")):
        with pytest.raises(InputFileError, match=f"{path}: cannot read the file this run depends on: {why}"):
            file_digests([str(path)])
    big = tmp_path / "big.csv"  # more than one 1 MiB chunk: the streamed digest is the whole file's
    data = bytes(range(256)) * 9000
    big.write_bytes(data)
    import hashlib
    assert file_sha256(big) == hashlib.sha256(data).hexdigest()
    big.write_bytes(data[:-1] + b"x")  # edited between two runs: another digest
    assert file_sha256(big) != hashlib.sha256(data).hexdigest()
