"""Train a damper policy with Stable-Baselines3 on the benchmark's training scenarios and export it as an .npz.

    pip install -e ".[rl]"
    python scripts/train_policy.py --algo sac --hardware ideal --steps 120000 --seed 0 \\
        --out models/policies/ideal.npz --log out/train_ideal.log

(the command that made the shipped ``models/policies/ideal.npz``; ``realistic`` likewise).

The environment is ``hoist_mj/SemiActive-v0`` on the scenario file's
``[train.*]`` scenarios (``examples/benchmark.toml`` by default: the held-out
ones are never seen), on the chosen hardware.  The observation is normalised
by fixed statistics taken before training (per input: mean and standard
deviation over one episode per training scenario under uniformly random
currents; the time ``t`` gets scale 0, so the policy is a map from what the
sensors read to currents, like the classical laws), and the same
normalisation is written into the file, so the exported network sees exactly
what the trained one saw.  Training is seeded (SB3's ``seed``, the episode
draw, torch on one thread) and bounded by ``--steps`` environment steps (1 ms
control ticks).

The export (``controllers.policy``, no torch needed to run it) is checked
against SB3's own deterministic ``predict`` on observations of a rollout
before it is written.  Beside ``OUT.npz`` goes ``OUT.json``: the command,
seed, steps, wall time, algorithm and its settings, the versions, the
training throughput and the final policy's score on each training scenario.
Progress goes to ``--log`` as it runs (steps, steps/s, recent episode scores).
"""

from __future__ import annotations

import argparse
import platform
import shlex
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _log(path: Path | None, line: str) -> None:
    stamp = time.strftime("%H:%M:%S")
    text = f"[{stamp}] {line}"
    print(text, flush=True)
    if path is not None:
        with open(path, "a", encoding="utf-8") as fh:
            fh.write(text + "\n")


def normalisation(env_kwargs: dict, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """``(offset, scale)``: per input the mean and 1 / standard deviation under random currents; ``t`` dropped."""
    import gymnasium

    import hoist_mj.envs  # noqa: F401  (registers the env)

    env = gymnasium.make("hoist_mj/SemiActive-v0", **env_kwargs)
    rng = np.random.default_rng(seed)
    rows = []
    for name in env.unwrapped.scenario_names:
        obs, _ = env.reset(seed=seed, options={"scenario": name})
        rows.append(obs)
        done = False
        while not done:
            obs, _, term, trunc, _ = env.step(rng.uniform(0.0, 1.0, 4))
            rows.append(obs)
            done = term or trunc
    env.close()
    x = np.array(rows)
    offset, std = x.mean(axis=0), x.std(axis=0)
    scale = np.where(std > 0, 1.0 / np.where(std > 0, std, 1.0), 0.0)
    offset[0], scale[0] = 0.0, 0.0  # t: the policy reads the sensors, not the clock
    return offset, scale


def make_env(env_kwargs: dict, offset: np.ndarray, scale: np.ndarray):
    import gymnasium
    from gymnasium.wrappers import TransformObservation

    import hoist_mj.envs  # noqa: F401

    env = gymnasium.make("hoist_mj/SemiActive-v0", **env_kwargs)
    space = gymnasium.spaces.Box(-np.inf, np.inf, shape=env.observation_space.shape, dtype=np.float64)
    return TransformObservation(env, lambda o: (o - offset) * scale, space)


def export(model, algo: str, offset: np.ndarray, scale: np.ndarray):
    """The SB3 actor as a ``controllers.policy.MLP`` (the mean action, float64)."""
    import torch

    from controllers.policy import MLP

    if algo == "ppo":
        body = model.policy.mlp_extractor.policy_net
        head = model.policy.action_net
        output = "clip"
    else:
        body = model.actor.latent_pi
        head = model.actor.mu
        output = "squash"
    layers = [m for m in body if isinstance(m, torch.nn.Linear)] + [head]
    acts = {type(m).__name__ for m in body if not isinstance(m, torch.nn.Linear)}
    activation = {"Tanh": "tanh", "ReLU": "relu"}[acts.pop()]
    weights = [m.weight.detach().cpu().double().numpy() for m in layers]
    biases = [m.bias.detach().cpu().double().numpy() for m in layers]
    return MLP(offset, scale, weights, biases, activation, output, source="export")


def check_export(model, net, env_kwargs: dict, offset, scale, seed: int) -> float:
    """Largest |current difference| (A) between SB3's deterministic predict and the export over a rollout."""
    env = make_env(env_kwargs, offset, scale)
    raw = env.env  # the unnormalised observation, as the controller gets it
    obs, _ = env.reset(seed=seed)
    worst = 0.0
    for _ in range(2000):
        a_sb3, _ = model.predict(obs, deterministic=True)
        a_net = net(np.asarray(raw.unwrapped._obs))
        worst = max(worst, float(np.max(np.abs(np.asarray(a_sb3, dtype=float) - a_net))))
        obs, _, term, trunc, _ = env.step(np.clip(a_net, 0.0, 1.0))
        if term or trunc:
            obs, _ = env.reset()
    env.close()
    return worst


def train_scores(path: Path, env_kwargs: dict) -> dict[str, float]:
    """The exported policy's benchmark score on each training scenario (the env's return, negated)."""
    import gymnasium

    import controllers
    from controllers.base import Observation

    env = gymnasium.make("hoist_mj/SemiActive-v0", **env_kwargs)
    law = controllers.Policy(file=path)
    out = {}
    for name in env.unwrapped.scenario_names:
        obs, _ = env.reset(options={"scenario": name})
        done, info = False, {}
        while not done:
            o = Observation(t=obs[0], acc=obs[1], v=obs[2:6], vr=obs[6:10], deflection=obs[10:14],
                            deflection_rate=obs[14:18])
            obs, _, term, trunc, info = env.step(law(o))
            done = term or trunc
        out[name] = float(info["score"]) if "event" not in info else float("nan")
    env.close()
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--algo", choices=("ppo", "sac"), default="ppo")
    p.add_argument("--hardware", choices=("ideal", "realistic"), default="ideal")
    p.add_argument("--scenarios", help="scenario file (default examples/benchmark.toml); its [train.*] are used")
    p.add_argument("--steps", type=int, default=1_000_000, help="environment steps (1 ms ticks) to train for")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--reward", choices=("score", "squared"), default="score")
    p.add_argument("--chatter-penalty", type=float, default=0.0, help="score per A/s of chatter")
    p.add_argument("--gamma", type=float, default=0.99)
    p.add_argument("--out", required=True, help="policy file to write (.npz; a .json beside it)")
    p.add_argument("--log", help="progress log (appended)")
    args = p.parse_args(argv)
    if args.steps < 1:
        p.error(f"--steps {args.steps} is invalid: allowed an integer >= 1")

    import torch
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.monitor import Monitor

    torch.set_num_threads(1)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    log = Path(args.log) if args.log else None
    if log is not None:
        log.parent.mkdir(parents=True, exist_ok=True)
    env_kwargs = {"hardware": args.hardware, "reward": args.reward, "chatter_penalty": args.chatter_penalty}
    if args.scenarios:
        env_kwargs["scenarios"] = str(Path(args.scenarios).resolve())
    command = "python " + " ".join(shlex.quote(a) for a in [str(Path(sys.argv[0]))] + (argv or sys.argv[1:]))
    _log(log, f"start: {command}")
    t0 = time.perf_counter()
    offset, scale = normalisation(env_kwargs, args.seed)
    t_norm = time.perf_counter() - t0
    _log(log, f"normalisation from random-current rollouts in {t_norm:.0f} s")
    env = Monitor(make_env(env_kwargs, offset, scale))
    if args.algo == "ppo":
        settings = {"n_steps": 4096, "batch_size": 256, "n_epochs": 10, "learning_rate": 3e-4, "gamma": args.gamma,
                    "gae_lambda": 0.95, "clip_range": 0.2, "ent_coef": 0.0,
                    "policy_kwargs": {"net_arch": [64, 64], "log_std_init": -1.0}}
        model = PPO("MlpPolicy", env, seed=args.seed, verbose=0, device="cpu", **settings)
    else:
        settings = {"learning_rate": 3e-4, "buffer_size": 300_000, "batch_size": 256, "gamma": args.gamma,
                    "tau": 0.005, "train_freq": 1, "gradient_steps": 1, "learning_starts": 5000,
                    "policy_kwargs": {"net_arch": [64, 64]}}
        model = SAC("MlpPolicy", env, seed=args.seed, verbose=0, device="cpu", **settings)

    class Progress(BaseCallback):
        def __init__(self):
            super().__init__()
            self.t_start = time.perf_counter()
            self.next = 20_000
            self.scores: list[float] = []

        def _on_step(self) -> bool:
            for info in self.locals.get("infos", []):
                if "score" in info:
                    self.scores.append(info["score"] if "event" not in info else float("nan"))
            if self.num_timesteps >= self.next:
                self.next += 20_000
                el = time.perf_counter() - self.t_start
                recent = self.scores[-6:]
                _log(log, f"{self.num_timesteps} steps, {el:.0f} s, {self.num_timesteps / el:.0f} steps/s; "
                          f"{len(self.scores)} episodes, recent scores {[round(s, 3) for s in recent]}")
            return True

    progress = Progress()
    t_train0 = time.perf_counter()
    model.learn(total_timesteps=args.steps, callback=progress)
    t_train = time.perf_counter() - t_train0
    net = export(model, args.algo, offset, scale)
    worst = check_export(model, net, env_kwargs, offset, scale, args.seed)
    _log(log, f"export against SB3's predict: largest difference {worst:.2e} A")
    if not worst < 1e-4:
        raise SystemExit(f"error: the exported network differs from SB3's predict by {worst:.3g} A (> 1e-4 A)")
    net.save(out, algorithm=args.algo, hardware=args.hardware, seed=str(args.seed), steps=str(args.steps))
    scores = train_scores(out, env_kwargs)
    wall = time.perf_counter() - t0
    import gymnasium
    import stable_baselines3

    meta = {"file": out.name, "command": command, "algorithm": args.algo.upper(), "hardware": args.hardware,
            "seed": args.seed, "steps": args.steps, "episodes": len(progress.scores),
            "wall_time_s": round(wall, 1), "training_time_s": round(t_train, 1),
            "training_steps_per_s": round(args.steps / t_train, 1), "reward": args.reward,
            "chatter_penalty": args.chatter_penalty, "settings": settings,
            "scenarios": env_kwargs.get("scenarios", "examples/benchmark.toml"), "role": "train",
            "train_scores": scores, "export_max_difference_a": worst,
            "versions": {"python": platform.python_version(), "torch": torch.__version__,
                         "stable_baselines3": stable_baselines3.__version__, "gymnasium": gymnasium.__version__},
            "machine": "2 cores shared with other jobs (times are under that load)"}
    from hoist_mj.io_safe import write_json

    write_json(out.with_suffix(".json"), meta)
    _log(log, f"wrote {out} and {out.with_suffix('.json')} in {wall:.0f} s; train scores {scores}")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    raise SystemExit(main())
