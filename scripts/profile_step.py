#!/usr/bin/env python
"""Where the bare physics' time goes: MuJoCo's own timers over ``mj_step`` on the default model.

    python scripts/profile_step.py [--config FILE] [--steps N] [--json]

MuJoCo times each stage of a step (``data.timer``) when a clock is installed
(``mujoco.set_mjcb_time``); the clock here is a numba C callback reading
``CLOCK_MONOTONIC``, called without Python, so it adds ~40 ns per timer pair.
Prints per physics step the wall time, each stage's time and share, and the
sensors' share (the same steps with sensors disabled).  Then, for each
disable flag whose steps give the same state to the last bit on this model,
the time per step with it set, measured interleaved with the default
(``--flags``): what the results allow taking.
"""

from __future__ import annotations

import argparse
import ctypes
import json
import time

import mujoco
import numpy as np


def _clock():
    import numba
    from numba import types

    libc = ctypes.CDLL(None)
    clock_gettime = libc.clock_gettime
    clock_gettime.argtypes = [ctypes.c_int, ctypes.c_void_p]
    clock_gettime.restype = ctypes.c_int
    monotonic = 1  # CLOCK_MONOTONIC on Linux

    @numba.cfunc(types.float64())
    def now():
        ts = np.empty(2, np.int64)
        clock_gettime(monotonic, ts.ctypes.data)
        return ts[0] + 1e-9 * ts[1]

    return now


def _run(m, d, key, steps):
    mujoco.mj_resetDataKeyframe(m, d, key)
    t0 = time.perf_counter()
    mujoco.mj_step(m, d, steps)
    return time.perf_counter() - t0, np.concatenate([d.qpos, d.qvel, d.qacc])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=None)
    ap.add_argument("--steps", type=int, default=None, help="physics steps (default: the scenario's)")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--flags", action="store_true", help="also time the disable flags that change no result")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)

    from hoist_mj.params import load_config
    from hoist_mj.sim.prototype import Prototype

    cfg = load_config(args.config)
    plant = Prototype(cfg)
    m, d, key = plant.model, plant.data, plant.key_id
    steps = args.steps or cfg.scenario.n_ticks * cfg.scenario.substeps
    now = _clock()
    mujoco.set_mjcb_time(now.ctypes)
    try:
        # mj_resetDataKeyframe clears the timers: they hold the last round.
        walls = [_run(m, d, key, steps)[0] for _ in range(args.rounds)]
        timer = d.timer
        T = mujoco.mjtTimer
        total = timer[T.mjTIMER_STEP].duration
        n_step = timer[T.mjTIMER_STEP].number
        stages = {}
        for i in range(int(T.mjNTIMER)):
            t = timer[i]
            if t.number:
                stages[T(i).name.replace("mjTIMER_", "").lower()] = {
                    "us_per_step": 1e6 * t.duration / n_step, "share": t.duration / total}
    finally:
        mujoco.set_mjcb_time(None)
    out = {"steps": steps, "wall_us_per_step_best": 1e6 * min(walls) / steps, "stages": stages}
    D = mujoco.mjtDisableBit
    flags0 = m.opt.disableflags
    _, ref = _run(m, d, key, steps)
    candidates = ["mjDSBL_SENSOR"] + ([n for n in dir(D) if n.startswith("mjDSBL_") and n != "mjDSBL_SENSOR"]
                                      if args.flags else [])
    flags = {}
    for name in candidates:
        bit = int(getattr(D, name))
        times = {"default": [], name: []}
        same = True
        for _ in range(args.rounds):  # interleaved: both see the same load
            m.opt.disableflags = flags0
            times["default"].append(_run(m, d, key, steps)[0])
            m.opt.disableflags = flags0 | bit
            dt, state = _run(m, d, key, steps)
            times[name].append(dt)
            same = same and np.array_equal(state, ref)
        m.opt.disableflags = flags0
        flags[name] = {"same_state": bool(same), "ratio_to_default": float(np.median(
            np.array(times[name]) / np.array(times["default"])))}
    out["flags"] = flags
    width = max(len(k) for k in stages) + 2
    print(f"mj_step on the default model: {out['wall_us_per_step_best']:.2f} µs per step (best of {args.rounds})")
    for name, s in sorted(stages.items(), key=lambda kv: -kv[1]["us_per_step"]):
        print(f"  {name:<{width}} {s['us_per_step']:7.3f} µs  {100 * s['share']:5.1f} %")
    for name, f in flags.items():
        print(f"  with {name}: {f['ratio_to_default']:.3f}x the default, state "
              f"{'identical' if f['same_state'] else 'differs'}")
    if args.json:
        print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
