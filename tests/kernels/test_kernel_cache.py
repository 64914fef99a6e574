"""numba's on-disk cache of the kernels: reused by a new process, dropped when a kernel source changes."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

cache = pytest.importorskip("hoist_kernels.cache")
ROOT = Path(__file__).resolve().parents[2]


def test_stale_entries_are_dropped_when_any_kernel_source_changes(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    for folder in (a, b):
        (folder / "__pycache__").mkdir(parents=True)
        (folder / "k.py").write_text("x = 1\n")
    entries = [a / "__pycache__" / "k.f-3.py311.nbi", b / "__pycache__" / "k.g-5.py311.1.nbc"]

    def fill():
        for e in entries:
            e.write_bytes(b"compiled")

    fill()
    assert cache.check_sources((a, b))  # entries with no record of their sources: dropped
    assert not any(e.exists() for e in entries)
    fill()
    assert not cache.check_sources((a, b))  # same sources: kept
    assert all(e.exists() for e in entries)
    (a / "k.py").write_text("x = 2\n")  # a change in one folder drops the other's entries too
    assert cache.check_sources((a, b))
    assert not any(e.exists() for e in entries)
    assert (b / "__pycache__" / cache.STAMP_NAME).read_text() == cache.sources_hash((a, b))


def test_kernels_compile_in_memory_when_no_cache_directory_is_writable(monkeypatch):
    from numba import types
    from numba.core import caching

    monkeypatch.setattr(caching.CacheImpl, "_locator_classes", [])  # as if nothing were writable

    @cache.kernel_jit(types.float64(types.float64))
    def twice(x):
        return 2.0 * x

    assert twice(1.5) == 3.0
    assert twice._cache.__class__.__name__ == "NullCache"


_PROBE = """
import json
from controllers.kernels import fuzzy_skyhook, passive, pid, skyhook
from hoist_kernels import chain
from hoist_mj.kernels import actuation, analytic_loop, damper_lag, mr_damper, prototype_loop, sensors
fns = [fuzzy_skyhook.fuzzy_skyhook, passive.constant, pid.pid, skyhook.skyhook, actuation.mr_dampers_check,
       actuation.mr_dampers_force, actuation.accept_any, actuation.no_force, actuation.ideal_force_check,
       actuation.ideal_force, analytic_loop.run_ticks, mr_damper.force, mr_damper.inverse_current,
       prototype_loop.run_ticks, chain.step, damper_lag.lag, sensors.sensors]
print(json.dumps({f.__name__: sum(f.stats.cache_hits.values()) for f in fns}))
"""


@pytest.mark.slow
def test_a_new_process_loads_every_kernel_from_the_cache():
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    runs = [subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True, env=env, cwd=ROOT,
                           timeout=600, check=False) for _ in range(2)]
    for r in runs:
        assert r.returncode == 0, r.stderr
    hits = json.loads(runs[1].stdout.strip().splitlines()[-1])
    assert hits and all(n >= 1 for n in hits.values()), hits
