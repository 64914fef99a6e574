"""The sweep engine: grids, executors, streaming records, resume, failures."""

import argparse
import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest
from plants import ONE_ROW_FIT, one_row_config  # written for the one-row plant (tests/plants.py)

from hoist_mj.cli import sweep_cmd
from hoist_mj.errors import OutputError
from hoist_mj.model.config_io import config_to_dict, with_overrides
from hoist_mj.sim import loop
from hoist_mj.studies import sweep
from hoist_mj.studies.metrics import summarize

# 2.5 s covers the passage of the last shoe at 6 m/s (2.08 s); the analytic plant
# keeps the engine tests quick (the point there is the engine, not the physics).
SHORT = with_overrides(one_row_config(), {"scenario.duration": 2.5})
GRID = {"scenario.speed": [6.0, 9.0], "fault.height": [0.01, 0.02]}
# Wall time and the worker's pid legitimately differ between runs.
VOLATILE = ("wall_time_s",)


def _assert_manifest_agrees(out) -> str:
    """sweep.json says what results.csv holds; returns its status."""
    from hoist_mj.studies.cache_key import file_sha256

    m = sweep.read_manifest(out)
    csv_path = out / "results.csv"
    if m is None:  # killed before the sweep started: no table either
        assert not csv_path.exists()
        return "none"
    # A kill between sweep.json ("running") and the table's first write leaves no table: 0 rows.
    rows = sweep.read_results(csv_path) if m["status"] != "running" or csv_path.exists() else []
    on_disk = set(sweep.load_records(out))
    assert {r["key"] for r in rows} <= on_disk, "every row has its case record"
    if m["status"] == "running":
        assert len(rows) <= m["cases"]
    elif m["status"] == "interrupted":
        assert len(rows) == m["done"] < m["cases"]
    else:
        assert m["status"] == "complete"
        assert len(rows) == m["done"] == m["cases"] and file_sha256(csv_path) == m["results_sha256"]
    return m["status"]


def _table(out):
    return [{k: v for k, v in row.items() if k not in VOLATILE} for row in sweep.read_results(out / "results.csv")]


@pytest.fixture(scope="module")
def small_cases():
    return sweep.make_cases(SHORT, GRID, ["none", "passive_on"], plant_kind="analytic")


@pytest.fixture(scope="module")
def serial_table(small_cases, tmp_path_factory):
    out = tmp_path_factory.mktemp("serial")
    res = sweep.run_sweep(small_cases, out, sweep.ExecutorSpec(workers=1), show_progress=False)
    assert [r["status"] for r in res.records] == ["ok"] * len(small_cases)
    return _table(out)


# --------------------------------------------------------------------------- grid and cases
def test_grid_file_dotted_and_nested_keys_give_the_same_grid(tmp_path):
    a = tmp_path / "a.toml"
    a.write_text('controllers = ["none", "skyhook"]\nplant = "analytic"\n[grid]\n'
                 '"scenario.speed" = [6, 9.0]\n"fault.height" = [0.01]\n')
    b = tmp_path / "b.toml"
    b.write_text('[grid]\ncontrollers = ["none", "skyhook"]\nscenario.speed = [6, 9.0]\nfault.height = [0.01]\n')
    ga, ca, pa = sweep.load_grid(a)
    gb, cb, pb = sweep.load_grid(b)
    assert ga == gb == {"scenario.speed": [6, 9.0], "fault.height": [0.01]}
    assert ca == cb == ["none", "skyhook"] and pa == "analytic" and pb is None
    cases = sweep.make_cases(SHORT, ga, ca)
    assert len(cases) == 2 * 1 * 2
    # 6 (TOML integer) and 6.0 are one case, one key.
    assert cases[0].overrides == (("scenario.speed", 6.0), ("fault.height", 0.01))
    assert isinstance(cases[0].overrides[0][1], float)


@pytest.mark.parametrize("text, match", [
    ('controllers = ["none"]\n[grid]\n"hoist.mass" = [1.0]\n', "no field 'mass'.*allowed: m, J"),
    ('controllers = ["none"]\n[grid]\n"rotor.m" = [1.0]\n', "grid key 'rotor.m' is invalid: allowed 'hoist.<field>'"),
    ('controllers = ["none"]\n[grid]\n"faults.0.heigth" = [1.0]\n', "no fault kind has a field 'heigth'"),
    ('controllers = ["none"]\n[grid]\n"hoist.m" = []\n', "non-empty list"),
    ('controllers = ["none"]\n[grid]\n"hoist.m" = 5.0\n', "non-empty list"),
    ('[grid]\n"hoist.m" = [1.0]\n', "no controllers"),
    ('controllers = ["none"]\nplant = "adams"\n[grid]\n"hoist.m" = [1.0]\n', "plant = 'adams'"),
    ('controllers = ["none"]\nspeed = 3\n[grid]\n"hoist.m" = [1.0]\n', "unknown top-level key"),
])
def test_bad_grid_files_are_refused_with_the_key_named(tmp_path, text, match):
    p = tmp_path / "g.toml"
    p.write_text(text)
    with pytest.raises(ValueError, match=match):
        sweep.load_grid(p)


def test_unknown_controller_is_refused():
    with pytest.raises(ValueError, match="unknown controller 'lqr': allowed none, "):
        sweep.check_controllers(["none", "lqr"])


def test_case_key_is_stable_and_depends_on_every_input():
    base = one_row_config()
    c = sweep.Case(config_to_dict(base), (("scenario.speed", 6.0), ("fault.height", 0.01)), "none", "analytic")
    same = sweep.Case(config_to_dict(base), (("fault.height", 0.01), ("scenario.speed", 6.0)), "none",
                      "analytic")
    assert c.key == same.key  # override order does not matter
    other_base = config_to_dict(with_overrides(base, {"hoist.m": 12000.0}))
    variants = [sweep.Case(other_base, c.overrides, "none", "analytic"),
                sweep.Case(c.base, (("scenario.speed", 6.000000000000001), ("fault.height", 0.01)), "none",
                           "analytic"),
                sweep.Case(c.base, c.overrides, "skyhook", "analytic"),
                sweep.Case(c.base, c.overrides, "none", "prototype")]
    assert len({c.key, *(v.key for v in variants)}) == 5


# --------------------------------------------------------------------------- executors
@pytest.mark.slow
def test_process_pool_gives_the_serial_table_to_the_last_digit(small_cases, serial_table, tmp_path):
    sweep.run_sweep(small_cases, tmp_path, sweep.ExecutorSpec(workers=2), show_progress=False)
    assert _table(tmp_path) == serial_table


@pytest.mark.slow
def test_dask_local_cluster_gives_the_serial_table_to_the_last_digit(small_cases, serial_table, tmp_path):
    pytest.importorskip("distributed")
    res = sweep.run_sweep(small_cases, tmp_path, sweep.ExecutorSpec(dask_local=2), show_progress=False)
    assert _table(tmp_path) == serial_table
    # It really ran on the cluster's worker processes, not in the driver.
    assert all(not r["worker"].endswith(f":{os.getpid()}") for r in res.records)


def test_records_hold_the_metrics_of_a_direct_run(small_cases, serial_table):
    case = small_cases[-1]
    cfg = with_overrides(SHORT, dict(case.overrides))
    want = summarize(loop.run(cfg, case.controller, plant_kind="analytic"), cfg)
    row = next(r for r in serial_table if r["key"] == case.key)
    for k in ("rms", "mean", "max", "impact_peak", "damper_energy"):
        assert float(row[k]) == want[k]  # repr round-trips: bit-identical


def test_reductions_are_against_none_of_the_same_grid_point(small_cases, serial_table):
    for row in serial_table:
        base = next(r for r in serial_table if r["controller"] == "none" and
                    (r["scenario.speed"], r["fault.height"]) == (row["scenario.speed"], row["fault.height"]))
        want = 100 * (float(base["rms"]) - float(row["rms"])) / float(base["rms"])
        assert float(row["rms_reduction_pct"]) == pytest.approx(want, rel=1e-12)
    assert {float(r["rms_reduction_pct"]) for r in serial_table if r["controller"] == "none"} == {0.0}


# --------------------------------------------------------------------------- failures
def test_a_bad_parameter_fails_its_case_only(tmp_path):
    cases = sweep.make_cases(SHORT, {"hoist.m": [10_000.0, -5.0, 12_000.0]}, ["none"], plant_kind="analytic")
    res = sweep.run_sweep(cases, tmp_path, sweep.ExecutorSpec(workers=1), show_progress=False)
    assert [r["status"] for r in res.records] == ["ok", "failed", "ok"]
    rows = sweep.read_results(tmp_path / "results.csv")
    assert rows[1]["status"] == "failed" and "HoistParams.m = -5.0 kg is invalid" in rows[1]["error"]
    assert rows[1]["rms"] == "" and rows[0]["error"] == "" and float(rows[2]["rms"]) > 0
    rec = json.loads((tmp_path / "cases" / f"{cases[1].key}.json").read_text())
    assert rec["status"] == "failed" and "allowed a finite number > 0" in rec["error"]


def test_resume_skips_done_cases_and_retry_failed_reruns_failures(tmp_path):
    cases = sweep.make_cases(SHORT, {"hoist.m": [10_000.0, -5.0]}, ["none"], plant_kind="analytic")
    sweep.run_sweep(cases, tmp_path, sweep.ExecutorSpec(workers=1), show_progress=False)
    again = sweep.run_sweep(cases, tmp_path, sweep.ExecutorSpec(workers=1), resume=True, show_progress=False)
    assert again.executed == [] and again.skipped == [c.key for c in cases]
    retry = sweep.run_sweep(cases, tmp_path, sweep.ExecutorSpec(workers=1), resume=True, retry_failed=True,
                            show_progress=False)
    assert retry.executed == [cases[1].key]


# --------------------------------------------------------------------------- interruption
_DRIVER = textwrap.dedent("""
    import sys
    from hoist_mj.studies import sweep
    from hoist_mj.model.config_io import load_config, with_overrides
    if __name__ == "__main__":
        # Prototype cases of 4 s (~0.1 s each on the compiled engine): long enough to be stopped part-way.
        base = with_overrides(load_config(ONE_ROW_FIT), {"scenario.duration": 4.0})
        cases = sweep.make_cases(base, {"scenario.speed": [6.0, 7.0, 8.0, 9.0, 10.0, 11.0],
                                        "fault.height": [0.01, 0.02]}, ["none"], plant_kind="prototype")
        sweep.run_sweep(cases, sys.argv[1], sweep.ExecutorSpec(workers=int(sys.argv[2])), show_progress=False)
""").replace("ONE_ROW_FIT", repr(str(ONE_ROW_FIT)))


def _record_files(folder):
    """The case records in ``folder`` (not the hidden temporaries io_safe writes them under first)."""
    return [p for p in folder.glob("*.json") if not p.name.startswith(".")]


@pytest.mark.slow
@pytest.mark.parametrize("workers", [1, 2])
def test_killed_driver_then_resume_gives_the_uninterrupted_table(tmp_path, workers):
    script = tmp_path / "driver.py"
    script.write_text(_DRIVER)
    cut, full = tmp_path / "cut", tmp_path / "full"
    # Its own session, so that killing the group takes the pool's workers too.
    proc = subprocess.Popen([sys.executable, str(script), str(cut), str(workers)], start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            if len(list(_record_files(cut / "cases"))) >= 3:
                break
            assert proc.poll() is None, "driver ended before it could be interrupted"
            time.sleep(0.01)
        os.killpg(proc.pid, signal.SIGKILL)
    finally:
        proc.wait()
    cases = sweep.make_cases(with_overrides(one_row_config(), {"scenario.duration": 4.0}),
                             {"scenario.speed": [6.0, 7.0, 8.0, 9.0, 10.0, 11.0], "fault.height": [0.01, 0.02]},
                             ["none"], plant_kind="prototype")  # the driver's cases
    before = set(sweep.load_records(cut))
    assert 3 <= len(before) < len(cases), "the kill must land part-way"
    _assert_manifest_agrees(cut)
    res = sweep.run_sweep(cases, cut, sweep.ExecutorSpec(workers=workers), resume=True, show_progress=False)
    assert _assert_manifest_agrees(cut) == "complete"
    assert not set(res.executed) & before  # no finished case run twice
    assert set(res.executed) | before == {c.key for c in cases}
    sweep.run_sweep(cases, full, sweep.ExecutorSpec(workers=1), show_progress=False)
    assert _table(cut) == _table(full)


@pytest.mark.slow
def test_dask_worker_killed_mid_sweep_loses_no_case(small_cases, serial_table, tmp_path):
    pytest.importorskip("distributed")
    import threading

    done_at_kill = []

    def kill_one_worker(ex):
        # Kill a worker process (its nanny restarts it) once the first case is
        # recorded: the scheduler must rerun the lost case elsewhere.  The victim
        # is the worker that recorded that case, so the records name at least two
        # workers however fast the cases are (with compiled cases of a few ms the
        # other worker could otherwise finish them all before the first is killed).
        ex.dask_client.run(os.getpid)  # both workers up

        def watch():
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline and not list(_record_files(tmp_path / "cases")):
                time.sleep(0.005)
            recorded = list(_record_files(tmp_path / "cases"))  # written atomically
            done_at_kill.append(len(recorded))
            os.kill(int(json.loads(recorded[0].read_text())["worker"].rsplit(":", 1)[1]), signal.SIGKILL)
        threading.Thread(target=watch, daemon=True).start()

    res = sweep.run_sweep(small_cases, tmp_path, sweep.ExecutorSpec(dask_local=2), show_progress=False,
                          on_executor=kill_one_worker)
    assert done_at_kill and 1 <= done_at_kill[0] < len(small_cases), "the kill must land part-way"
    assert [r["status"] for r in res.records] == ["ok"] * len(small_cases)
    assert len({r["worker"] for r in res.records}) >= 2
    assert _table(tmp_path) == serial_table


# --------------------------------------------------------------------------- command
def _parser():
    p = argparse.ArgumentParser()
    p.add_argument("--config")
    p.add_argument("--out")
    p.add_argument("--json", action="store_true")
    sweep_cmd.add_sweep_arguments(p)
    return p


def test_sweep_command_adds_the_baseline_writes_table_and_heatmap(tmp_path, capsys):
    cfg = tmp_path / "base.toml"
    cfg.write_text("[scenario]\nduration = 2.5\n")
    grid = tmp_path / "grid.toml"
    grid.write_text('controllers = ["passive_on"]\n[grid]\n"scenario.speed" = [6.0, 9.0]\n'
                    '"fault.height" = [0.01, 0.02]\n')
    args = _parser().parse_args(["--config", str(cfg), "--out", str(tmp_path / "o"), "--grid", str(grid),
                                 "--plant", "analytic", "--workers", "1", "--json"])
    assert sweep_cmd.cmd_sweep(args) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["added_baseline"] == ["none"] and summary["cases"] == 8
    rows = sweep.read_results(tmp_path / "o" / "results.csv")
    assert list(rows[0])[:3] == ["scenario.speed", "fault.height", "controller"]
    assert {r["controller"] for r in rows} == {"none", "passive_on"}
    assert all(r["rms_reduction_pct"] != "" for r in rows)
    assert (tmp_path / "o" / "heatmap_rms_reduction.png").stat().st_size > 10_000


def test_sweep_command_exit_1_when_a_case_failed(tmp_path, capsys):
    grid = tmp_path / "grid.toml"
    grid.write_text('controllers = ["none"]\n[grid]\n"hoist.m" = [10000.0, -1.0]\n"scenario.duration" = [2.0]\n')
    args = _parser().parse_args(["--out", str(tmp_path / "o"), "--grid", str(grid), "--plant", "analytic",
                                 "--workers", "1"])
    assert sweep_cmd.cmd_sweep(args) == 1
    out = capsys.readouterr().out
    assert "1 failed" in out and "HoistParams.m = -1.0 kg is invalid" in out


def test_executor_choice_is_validated():
    with pytest.raises(ValueError, match="choose one executor"):
        sweep.ExecutorSpec(workers=2, dask_local=2)
    with pytest.raises(ValueError, match="workers = 0 is invalid"):
        sweep.ExecutorSpec(workers=0)


# --------------------------------------------------------------------------- prototype
def test_a_prototype_case_matches_a_direct_prototype_run(tmp_path):
    base = with_overrides(one_row_config(), {"scenario.duration": 2.0})
    cases = sweep.make_cases(base, {"fault.height": [0.015]}, ["none"])
    assert cases[0].plant_kind == "prototype"  # the default plant
    res = sweep.run_sweep(cases, tmp_path, sweep.ExecutorSpec(workers=1), show_progress=False)
    rec = res.records[0]
    assert rec["status"] == "ok", rec["error"]
    cfg = with_overrides(base, {"fault.height": 0.015})
    want = summarize(loop.run(cfg, "none", plant_kind="prototype"), cfg)
    assert rec["metrics"]["impact_peak"] == want["impact_peak"]
    assert float(sweep.read_results(tmp_path / "results.csv")[0]["impact_peak"]) == want["impact_peak"]


@pytest.mark.slow
def test_dask_scheduler_address_runs_the_sweep_there(small_cases, serial_table, tmp_path):
    distributed = pytest.importorskip("distributed")
    import logging

    # A scheduler started outside the sweep, as a real cluster's would be.
    # The scheduler's HTTP routes on a free port: 8787 may be taken on a shared machine.
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, dashboard_address=None,
                                  scheduler_kwargs={"dashboard_address": ":0"},
                                  silence_logs=logging.ERROR) as cluster:
        spec = sweep.ExecutorSpec(dask_address=cluster.scheduler_address)
        assert spec.describe() == f"Dask scheduler {cluster.scheduler_address}"
        sweep.run_sweep(small_cases, tmp_path, spec, show_progress=False)
        assert _table(tmp_path) == serial_table


@pytest.mark.slow
def test_unreachable_scheduler_is_a_clear_error(tmp_path, small_cases):
    pytest.importorskip("distributed")
    with pytest.raises(ValueError, match="cannot reach the scheduler"):
        with sweep.executor(sweep.ExecutorSpec(dask_address="tcp://127.0.0.1:1", connect_timeout=1.0)):
            pass


def test_a_worker_with_other_code_refuses_the_case(tmp_path):
    case = sweep.make_cases(SHORT, {"fault.height": [0.01]}, ["none"], plant_kind="analytic")[0]
    other = sweep.Case(case.base, case.overrides, case.controller, case.plant_kind, code="0123456789ab")
    assert other.key != case.key  # results of other code are other results: resume will not reuse them
    rec = sweep.run_case(other)
    assert rec["status"] == "failed" and "install the same hoist-mj version on every worker" in rec["error"]


# --------------------------------------------------------------------------- hardening: the output folder
def _snapshot(folder):
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_a_finished_sweep_is_refused_without_resume_or_force_and_left_untouched(small_cases, tmp_path):
    serial = sweep.ExecutorSpec(workers=1)
    sweep.run_sweep(small_cases, tmp_path, serial, show_progress=False)
    before = _snapshot(tmp_path)
    with pytest.raises(OutputError, match=r"holds this sweep, finished \(8 of 8 cases\): rerun with --resume .*"
                                          r"--force"):
        sweep.run_sweep(small_cases, tmp_path, serial, show_progress=False)
    assert _snapshot(tmp_path) == before  # not a byte changed
    # Another sweep into it: refused with or without --resume (its table would replace this one's).
    other = sweep.make_cases(SHORT, {"scenario.speed": [7.0]}, ["none"], plant_kind="analytic")
    for resume in (False, True):
        with pytest.raises(OutputError, match="holds a different sweep: 8 finished case record.*--force"):
            sweep.run_sweep(other, tmp_path, serial, resume=resume, show_progress=False)
    assert _snapshot(tmp_path) == before
    # Resume reuses everything and reruns nothing.
    again = sweep.run_sweep(small_cases, tmp_path, serial, resume=True, show_progress=False)
    assert again.executed == [] and _assert_manifest_agrees(tmp_path) == "complete"


def test_part_of_a_sweep_is_refused_without_resume_and_finished_with_it(small_cases, tmp_path):
    serial = sweep.ExecutorSpec(workers=1)
    sweep.run_sweep(small_cases[:3], tmp_path, serial, show_progress=False)
    with pytest.raises(OutputError, match=r"holds 3 of this sweep's 8 cases, from a finished smaller sweep: rerun "
                                          r"with --resume to finish it"):
        sweep.run_sweep(small_cases, tmp_path, serial, show_progress=False)
    # A larger sweep that contains the finished cases resumes them.
    res = sweep.run_sweep(small_cases, tmp_path, serial, resume=True, show_progress=False)
    assert len(res.skipped) == 3 and len(res.executed) == 5


def test_force_deletes_the_records_and_resume_force_only_the_other_cases(small_cases, tmp_path):
    serial = sweep.ExecutorSpec(workers=1)
    sweep.run_sweep(small_cases, tmp_path, serial, show_progress=False)
    res = sweep.run_sweep(small_cases, tmp_path, serial, force=True, show_progress=False)
    assert len(res.executed) == len(small_cases)  # everything ran again
    part = small_cases[:2]
    other = sweep.make_cases(SHORT, {"scenario.speed": [7.0]}, ["none"], plant_kind="analytic")
    res = sweep.run_sweep(part + other, tmp_path, serial, resume=True, force=True, show_progress=False)
    assert res.skipped == [c.key for c in part] and res.executed == [other[0].key]
    assert set(sweep.load_records(tmp_path)) == {c.key for c in part + other}  # the 6 others are gone


def test_an_output_path_that_is_a_file_is_refused_before_anything_runs(small_cases, tmp_path):
    blocker = tmp_path / "afile"
    blocker.write_text("x")
    with pytest.raises(OutputError, match="is a file: allowed a folder"):
        sweep.run_sweep(small_cases, blocker, sweep.ExecutorSpec(workers=1), show_progress=False)
    with pytest.raises(OutputError, match="cannot create the output folder"):
        sweep.run_sweep(small_cases, blocker / "sub", sweep.ExecutorSpec(workers=1), show_progress=False)
    assert blocker.read_text() == "x"


def test_a_second_driver_on_the_same_folder_is_refused(small_cases, tmp_path):
    from hoist_mj.studies.sweep import folder

    with folder.locked(tmp_path):  # as another live driver would hold it
        with pytest.raises(OutputError, match=f"in use by another sweep \\(pid {os.getpid()} on "):
            sweep.run_sweep(small_cases, tmp_path, sweep.ExecutorSpec(workers=1), show_progress=False)
    assert not (tmp_path / "results.csv").exists()


def _as_from_a_terminal():
    # A command started from a shell begins with Ctrl-C at its default disposition and unblocked,
    # whatever this test process inherited (Python keeps an inherited SIG_IGN, and a blocked SIGINT
    # stays blocked across exec): the tests below are about the command, not the harness.
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


@pytest.mark.slow
@pytest.mark.parametrize("kill_after, sig", [(0, signal.SIGKILL), (2, signal.SIGKILL), (7, signal.SIGKILL),
                                             (3, signal.SIGINT)])
def test_sweep_json_agrees_with_results_csv_wherever_the_driver_is_stopped(tmp_path, kill_after, sig):
    script = tmp_path / "driver.py"
    script.write_text(_DRIVER)
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, str(script), str(out), "1"], stderr=subprocess.DEVNULL,
                            preexec_fn=_as_from_a_terminal)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            if (out / "sweep.json").exists() and len(list(_record_files(out / "cases"))) >= kill_after:
                break
            assert proc.poll() is None, "driver ended before it could be stopped"
            time.sleep(0.002)
        proc.send_signal(sig)
    finally:
        proc.wait(timeout=60)
    status = _assert_manifest_agrees(out)
    assert status != "complete", "the stop must land part-way"
    if sig == signal.SIGINT:
        assert status == "interrupted"  # the driver had the time to say how many rows the table holds
    done = len(sweep.load_records(out))
    if done:  # finished cases are never deleted by a run that was not asked to
        base = with_overrides(one_row_config(), {"scenario.duration": 4.0})
        cases = sweep.make_cases(base, {"scenario.speed": [6.0, 7.0, 8.0, 9.0, 10.0, 11.0],
                                        "fault.height": [0.01, 0.02]}, ["none"], plant_kind="prototype")
        with pytest.raises(OutputError, match=rf"holds this sweep, interrupted \({done} of 12 cases done\)"):
            sweep.run_sweep(cases, out, sweep.ExecutorSpec(workers=1), show_progress=False)
        assert len(sweep.load_records(out)) == done


def test_stale_temporaries_are_cleaned_on_resume(small_cases, tmp_path):
    sweep.run_sweep(small_cases[:2], tmp_path, sweep.ExecutorSpec(workers=1), show_progress=False)
    stale = [tmp_path / "cases" / f".{small_cases[3].key}.tmp4242.json", tmp_path / ".results.tmp4242.csv",
             tmp_path / ".sweep.tmp99.json"]
    for p in stale:
        p.write_text("")  # what a kill during a write leaves
    res = sweep.run_sweep(small_cases, tmp_path, sweep.ExecutorSpec(workers=1), resume=True, show_progress=False)
    assert not any(p.exists() for p in stale) and len(res.skipped) == 2


def test_a_failed_write_leaves_the_old_file_whole_and_no_temporary(tmp_path, monkeypatch):
    from hoist_mj import io_safe
    from hoist_mj.studies.sweep import store

    target = tmp_path / "r.json"
    store.write_json(target, {"a": 1})

    def disk_full(fd):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(io_safe.os, "fsync", disk_full)
    with pytest.raises(OSError, match="No space left"):
        store.write_json(target, {"a": 2, "b": "x" * 10_000})
    assert json.loads(target.read_text()) == {"a": 1} and list(tmp_path.iterdir()) == [target]


# --------------------------------------------------------------------------- hardening: processes
@pytest.mark.slow
def test_pool_workers_and_resource_tracker_die_with_a_killed_driver(tmp_path):
    psutil = pytest.importorskip("psutil")
    script = tmp_path / "driver.py"
    script.write_text(_DRIVER)
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, str(script), str(out), "2"], stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120
        while not list(_record_files(out / "cases")):
            assert proc.poll() is None and time.monotonic() < deadline, "driver ended before it could be killed"
            time.sleep(0.01)
        children = psutil.Process(proc.pid).children(recursive=True)
        lines = [" ".join(c.cmdline()) for c in children]
        assert sum("spawn_main" in x for x in lines) == 2 and sum("resource_tracker" in x for x in lines) == 1
        proc.kill()  # SIGKILL to the driver alone: nothing of it runs any more
    finally:
        proc.wait()

    def alive(p):
        try:
            return p.status() != psutil.STATUS_ZOMBIE  # a zombie has ended; only its parent may not have reaped it
        except psutil.NoSuchProcess:
            return False

    # 10 s: the kernel kills the workers at once (PR_SET_PDEATHSIG), the tracker exits when the
    # last of them closes its pipe; the margin is for a loaded 2-core machine.
    deadline = time.monotonic() + 10.0
    while any(alive(c) for c in children) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not [c.pid for c in children if alive(c)], "orphaned worker or resource tracker"


@pytest.mark.slow
@pytest.mark.parametrize("executor_args", [["--workers", "2"], ["--dask-local", "2"]])
def test_ctrl_c_prints_one_clean_line_and_leaves_no_process(tmp_path, executor_args):
    if "--dask-local" in executor_args:
        pytest.importorskip("distributed")
    grid = tmp_path / "grid.toml"
    # Prototype cases of 6 s (~0.15 s each on the compiled engine): the sweep is still running at Ctrl-C.
    grid.write_text('controllers = ["none", "passive_on"]\nplant = "prototype"\n[grid]\n'
                    '"scenario.duration" = [6.0]\n'
                    '"scenario.speed" = [6.0, 7.0, 8.0, 9.0, 10.0, 11.0]\n"fault.height" = [0.01, 0.015, 0.02]\n')
    out = tmp_path / "out"
    # Its own process group, as a terminal's foreground job: Ctrl-C is SIGINT to the whole group.
    proc = subprocess.Popen([sys.executable, "-m", "hoist_mj.cli", "sweep", "--grid", str(grid), "--out", str(out),
                             *executor_args], start_new_session=True, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, preexec_fn=_as_from_a_terminal)
    try:
        deadline = time.monotonic() + 120
        while len(list(_record_files(out / "cases"))) < 2:
            assert proc.poll() is None and time.monotonic() < deadline, "sweep ended before Ctrl-C"
            time.sleep(0.01)
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 130
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert err.startswith("hoist-mj sweep: interrupted; ") and "--resume" in err
    # Nothing of the sweep is left running (10 s: cluster and pool shut down after the driver returns).
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline:
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            break
        time.sleep(0.05)
    else:
        pytest.fail("processes of the interrupted sweep still run")


# --------------------------------------------------------------------------- hardening: warnings
def test_run_warnings_name_the_event_the_shoe_and_the_time():
    events = {"contact_lost": True, "contact_losses": [
        {"shoe": 3, "start_s": 0.9, "end_s": 1.0, "duration_s": 0.1, "recovered": True},
        {"shoe": 2, "start_s": 0.5, "end_s": 8.0, "duration_s": 7.5, "recovered": False}],
        "end_stop_hit": [1, 4], "energy_runaway": True, "max_lateral_energy_j": 2.0e4, "fault_energy_scale_j": 1.2e3,
        "face_unresolved": ["faults[0] (bump): its crest lasts 1.2 ticks"]}
    w = sweep.run_warnings(events)
    assert [x["event"] for x in w] == list(sweep.WARNING_EVENTS)
    assert w[0]["shoe"] == 2 and w[0]["t_s"] == 0.5
    # The texts are the plants' own event lines (hoist_mj.sim.events.Events.warnings), per shoe.
    assert w[0]["text"].startswith("contact lost: shoe 2 off its guide from t = 0.500 s")
    assert "contact lost: shoe 3 off its guide from t = 0.900 s" in w[0]["text"]
    assert w[1]["text"].startswith("end stop hit: shoe 1") and "shoe 4" in w[1]["text"]
    assert w[2]["text"].startswith("energy runaway")
    assert w[3]["text"] == "guide face unresolved: faults[0] (bump): its crest lasts 1.2 ticks"
    clean = {"contact_lost": False, "contact_losses": [], "end_stop_hit": [], "energy_runaway": False}
    assert sweep.run_warnings(clean) == [] and sweep.run_warnings(None) == []


def test_a_case_with_lost_contact_is_a_warning_with_the_event_in_its_own_column(tmp_path):
    # preload = 0: the rollers touch their guides with no force, so they are off them from t = 0.
    cases = sweep.make_cases(SHORT, {"hoist.preload": [2000.0, 0.0]}, ["none"], plant_kind="analytic")
    res = sweep.run_sweep(cases, tmp_path, sweep.ExecutorSpec(workers=1), show_progress=False)
    assert [r["status"] for r in res.records] == ["ok", "warning"]
    rows = sweep.read_results(tmp_path / "results.csv")
    assert rows[0]["warning"] == "" and rows[1]["status"] == "warning" and rows[1]["error"] == ""
    assert rows[1]["warning"].startswith("contact lost: shoe 1 off its guide from t = 0.000 s")
    assert float(rows[1]["rms"]) > 0  # the numbers are kept, flagged
    assert res.failed == [] and [r["key"] for r in res.warned] == [cases[1].key]
    m = sweep.read_manifest(tmp_path)
    assert [w["key"] for w in m["warnings"]] == [cases[1].key] and m["failed"] == []


def test_a_broken_prototype_run_warns_of_its_events():
    # c_r = 1e9 N*s/m: a tyre 10^6 times too stiff in damping throws the shoes about: they
    # leave their guides and hit their end stops.  The lateral energy stays below the runaway
    # line (1.3 kJ against 11.8 kJ, from the kinematics: hoist_mj.sim.events.lateral_energy).
    base = with_overrides(one_row_config(), {"scenario.duration": 2.0})
    rec = sweep.run_case(sweep.make_cases(base, {"hoist.c_r": [1e9]}, ["none"])[0])
    assert rec["status"] == "warning"
    assert [w["event"] for w in rec["warnings"]] == ["contact_lost", "end_stop_hit"]


def test_sweep_command_prints_warnings_and_strict_exits_3(tmp_path, capsys):
    grid = tmp_path / "grid.toml"
    grid.write_text('controllers = ["none"]\n[grid]\n"hoist.preload" = [0.0]\n"scenario.duration" = [2.5]\n')
    base = ["--grid", str(grid), "--plant", "analytic", "--workers", "1"]
    assert sweep_cmd.cmd_sweep(_parser().parse_args([*base, "--out", str(tmp_path / "a")])) == 0
    err = capsys.readouterr().err
    assert err.startswith("warning: {'hoist.preload': 0.0, 'scenario.duration': 2.5} none: contact lost: shoe 1")
    args = _parser().parse_args([*base, "--out", str(tmp_path / "b"), "--strict"])
    assert sweep_cmd.cmd_sweep(args) == sweep_cmd.EXIT_WARNING == 3
