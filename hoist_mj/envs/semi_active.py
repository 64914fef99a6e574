"""``hoist_mj/SemiActive-v0``: the four MR-damper currents of the hoist, one 1 ms control tick per step.

The environment steps the co-simulation loop's own parts
(:class:`hoist_mj.sim.loop.TickParts`: the scenario's sensor chain, the
actuation's check, the damper lag and the tanh damper model) on one of the
registered plants (``hoist_mj.sim.plants``), one control tick per
:meth:`SemiActiveEnv.step`.  Driven by a law's currents it records what
``cosim.run`` records for that law, to the last bit on the Python engine
(``tests/envs/test_envs.py``).

Two engines, as ``cosim.run``'s: ``engine="auto"`` (the default) makes each
step one compiled call (``plant.compiled().command_ticks``,
:class:`hoist_mj.sim.compiled.CommandTicks`: the same compiled parts as the
compiled loop, the tick cut where the law would answer, with the reward's
terms and the contact watch in a compiled monitor,
:mod:`hoist_mj.kernels.env_monitor`) when the plant, the actuation, the damper
lag and the sensor chain all have compiled forms, and steps them in Python
otherwise (a plant without ``compiled``, a subclass overriding a method the
compiled form stands in for); ``engine="python"`` always steps them in Python.
The two give the same observations, rewards and ends (``tests/envs/test_env_compiled.py``);
``reset``'s ``info["engine"]`` says which ran.

Observation (``Box``, float64, shape (18,)): what a controller's
:class:`controllers.Observation` holds, through the configured sensor chain
(so a policy sees what a real controller sees), in the layout of the
compiled laws (``controllers.kernels.OBS_*``):

=======  ====================  ======  ===========  ============================================
index    field                 unit    bounds       meaning
=======  ====================  ======  ===========  ============================================
0        t                     s       [0, 1e6]     time since the episode's start
1        acc                   m/s^2   +-1e3        container lateral acceleration at its CoM
2-5      v (4)                 m/s     +-50         container lateral velocity at shoe i
6-9      vr (4)                m/s     +-50         relative velocity container - shoe i
10-13    deflection (4)        m       +-1          buffer deflection, + in compression
14-17    deflection_rate (4)   m/s     +-50         its rate
=======  ====================  ======  ===========  ============================================

The bounds are far beyond anything a run reaches before the plant diverges
(the container has centimetres to the guides; the longest run is 1e6 ticks):
they are there because Gymnasium asks for finite ones, not to clip anything.

Action (``Box``, float64, shape (4,), in [0, 1]): the four damper currents
(A).  An action that is NaN, of another shape, or outside [0, 1] is refused
with the loop's own error (:class:`hoist_mj.errors.ControllerError`, naming the
tick); it is never clipped silently.  Agents whose Gaussian policies sample
outside the box clip it themselves (Stable-Baselines3 does), or wrap the env in
``gymnasium.wrappers.ClipAction``.

Reward: :mod:`hoist_mj.envs.reward`.  With the default ``"score"`` reward an
episode's return is minus the controller benchmark's score of that run (1 = no
control), minus the optional energy and chatter penalties.

Episodes (:mod:`hoist_mj.envs.episodes`): a scenario of a scenario file's train
set (the benchmark's, by default) or of a :class:`~hoist_mj.envs.episodes.FaultDistribution`.
An episode has ``n_ticks + 1`` steps, the ticks ``0 .. n_ticks`` a run records.
It ends

* with ``truncated`` after the scenario's last tick (the scenario's duration is
  a time limit: the state is not terminal);
* with ``terminated`` when a roller loses contact with its guide for longer than
  a rim bounce (``hoist_mj.sim.contact.RIM_BOUNCE_MAX_S``, as the run's events
  count it; ``info["event"] = "contact lost"``, ``info["shoe"]``) or when the plant
  diverges (``info["event"] = "diverged"``, ``info["message"]``); either adds
  ``-failure_penalty`` to that step's reward.

``info`` of a step: ``t`` (s), ``acc`` (m/s^2, under the forces just applied:
what a run records and the benchmark scores), ``damper_force`` (N, (4,)),
``scenario``, and at the end ``score`` (the benchmark's score of the run).

``reset(seed=...)`` seeds the episode draw (and, with ``randomize_noise``, the
sensor noise); the same seed gives the same episode, bit for bit.
``reset(options={"scenario": NAME})`` picks a scenario of the file by name.

``render_mode="rgb_array"``: :meth:`render` returns the prototype's picture at
the present state (the renderer of ``hoist-mj render``, :class:`hoist_mj.views.render.Frames`;
needs an offscreen OpenGL, ``MUJOCO_GL=egl`` or ``osmesa`` set before MuJoCo is
first imported).
"""

from __future__ import annotations

import math

import gymnasium
import numpy as np
from gymnasium import spaces

from hoist_mj.deprecation import renamed_keywords
from hoist_mj.errors import ParameterError
from hoist_mj.model.config_io import config_from_dict
from hoist_mj.sim.contact import CONTACT_LOST_FORCE, RIM_BOUNCE_MAX_S

#: The observation's fields in order, with their units (the table in the module docstring).
OBSERVATION_FIELDS = (("t", "s"), ("acc", "m/s^2"), *((f"v_{i}", "m/s") for i in range(1, 5)),
                      *((f"vr_{i}", "m/s") for i in range(1, 5)), *((f"deflection_{i}", "m") for i in range(1, 5)),
                      *((f"deflection_rate_{i}", "m/s") for i in range(1, 5)))
N_OBS = len(OBSERVATION_FIELDS)
#: The observation space's bounds (SI, the table in the module docstring).
OBS_HIGH = np.array([1e6, 1e3] + [50.0] * 8 + [1.0] * 4 + [50.0] * 4)
OBS_LOW = np.concatenate([[0.0], -OBS_HIGH[1:]])
#: Name the loop's error messages give the environment's actions.
ACTOR = "SemiActiveEnv action"
#: Episodes' plants kept built, by scenario (a fault distribution's episodes are built afresh each time).
_MAX_CACHED = 16
#: The env's engines (``cosim.run``'s names).
ENGINES = ("auto", "python")
_FLOAT64 = np.dtype(np.float64)


def _check_weight(name: str, value, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and value >= 0):
        raise ParameterError(f"SemiActiveEnv.{name} = {value!r}{' ' + unit if unit else ''} is invalid: "
                             "allowed a finite number >= 0")
    return float(value)


class _Episode:
    """One scenario, ready to step: its config, plant, tick parts, reward and uncontrolled baseline."""

    def __init__(self, name: str, cfg_dict: dict, plant_kind: str, scene: bool, reward_args: dict, engine: str):
        from hoist_mj.sim.actuation import make_actuation
        from hoist_mj.sim.loop import TickParts
        from hoist_mj.sim.plants import make_plant

        from .reward import Reward, baseline_metrics

        self.name = name
        self.config = config_from_dict(cfg_dict)
        if scene:
            from hoist_mj.sim.prototype import Prototype

            self.plant = Prototype(self.config, scene=True)
        else:
            self.plant = make_plant(self.config, plant_kind)
        self.parts = TickParts(self.config, make_actuation("mr_damper"))
        self.baseline = baseline_metrics(self.config, self.plant)
        self.reward = Reward(self.config, self.baseline, **reward_args)
        self.last = self.config.scenario.n_ticks
        self.dt = self.config.scenario.control_period
        # A loss is real once it lasts longer than a rim bounce (as hoist_mj.sim.events counts them).
        self.off_limit = RIM_BOUNCE_MAX_S / self.dt * (1.0 + 1e-9)
        self.ticks = self._command_ticks() if engine == "auto" else None

    def _command_ticks(self):
        """The compiled form of a step (``CommandTicks``), or ``None`` when a part has none."""
        from hoist_mj.sim.compiled import command_parts

        parts = self.parts
        found = command_parts(self.plant, parts.actuation, parts.lag, parts.sensors, self.last)
        if found is None:
            return None
        from hoist_kernels.parts import StageKernel
        from hoist_mj.kernels import env_monitor as em

        form, chain = found
        rw = self.reward
        params = em.params(rw.first, rw.n_window, rw.kind, rw._rms, rw._peak, rw._squared, rw.energy_penalty,
                           rw.dt, rw._chatter, CONTACT_LOST_FORCE, self.off_limit)
        monitor = StageKernel(em.monitor, params=params, state=np.zeros(em.STATE_SIZE))
        return form.command_ticks(chain, monitor, em.OUT_SIZE)


class SemiActiveEnv(gymnasium.Env):
    """The hoist's four MR dampers as a Gymnasium environment (see the module docstring for spaces and reward).

    Parameters
    ----------
    scenarios : str or Path, optional
        A scenario file in the benchmark's format (``[train.NAME]``, ``[heldout.NAME]``);
        default ``examples/benchmark.toml``.  Not with ``faults``.
    role : ``"train"`` (default) or ``"heldout"``: which of the file's sets the episodes come from.
    faults : FaultDistribution or dict, optional
        Draw each episode's fault, mass and speed from this instead of a file.
    hardware : ``"ideal"`` (default), ``"realistic"`` (the benchmark's realistic leaderboard: 20 ms
        damper lag, MEMS sensors, estimated velocities) or a dict of config sections.
    plant_kind : a registered plant (``hoist_mj.sim.plants.PLANTS``): ``"prototype"`` (default) or ``"analytic"``.
    config : the base config the scenarios apply over (None, a ``Config``, a TOML path or a config dict).
    reward : ``"score"`` (default) or ``"squared"`` (:mod:`hoist_mj.envs.reward`).
    energy_penalty : score per J of damper energy (default 0).
    chatter_penalty : score per A/s of current chatter (default 0).
    failure_penalty : added (negated) to the reward of a step that ends the episode with a contact loss or
        a divergence (score units, default 1: as bad as no control again).
    randomize_noise : draw each episode's sensor-noise seed from the episode seed (default False: the
        scenario's own ``sensors.seed``, as the benchmark runs it).
    engine : ``"auto"`` (default: each step one compiled call when every part has a compiled form) or
        ``"python"`` (the parts stepped in Python; the reference the compiled steps are held to).
    render_mode : ``None`` or ``"rgb_array"`` (prototype only).
    render_width, render_height : picture size (px).
    camera : ``"container"`` or ``"shoe_N"`` (``hoist_mj.views.render.CAMERAS``).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 25}

    @renamed_keywords(plant="plant_kind")
    def __init__(self, scenarios=None, role: str = "train", faults=None, hardware="ideal",
                 plant_kind: str = "prototype",
                 config=None, reward: str = "score", energy_penalty: float = 0.0, chatter_penalty: float = 0.0,
                 failure_penalty: float = 1.0, randomize_noise: bool = False, render_mode: str | None = None,
                 render_width: int = 480, render_height: int = 360, camera: str = "container",
                 engine: str = "auto"):
        from hoist_mj.sim.plants import check_plant

        from .episodes import EpisodeSource
        from .reward import REWARDS

        check_plant(plant_kind)
        if reward not in REWARDS:
            raise ParameterError(f"SemiActiveEnv.reward = {reward!r} is invalid: allowed one of "
                                 f"{', '.join(map(repr, REWARDS))}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ParameterError(f"SemiActiveEnv.render_mode = {render_mode!r} is invalid: allowed None or "
                                 "'rgb_array'")
        if render_mode is not None and plant_kind != "prototype":
            raise ParameterError(f"SemiActiveEnv.render_mode = {render_mode!r} needs plant_kind = 'prototype' "
                                 f"(got {plant_kind!r}): only the MuJoCo prototype has a picture")
        if render_mode is not None:
            from hoist_mj.views.render import CAMERAS

            if camera not in CAMERAS:
                raise ParameterError(f"SemiActiveEnv.camera = {camera!r} is invalid: allowed one of "
                                     f"{', '.join(CAMERAS)}")
            for name, value in (("render_width", render_width), ("render_height", render_height)):
                if isinstance(value, bool) or not isinstance(value, int) or value < 2:
                    raise ParameterError(f"SemiActiveEnv.{name} = {value!r} px is invalid: allowed an integer >= 2")
        if not isinstance(engine, str) or engine not in ENGINES:
            raise ParameterError(f"SemiActiveEnv.engine = {engine!r} is invalid: allowed one of "
                                 f"{', '.join(map(repr, ENGINES))}")
        self.engine = engine
        if not isinstance(randomize_noise, bool):
            raise ParameterError(f"SemiActiveEnv.randomize_noise = {randomize_noise!r} is invalid: allowed True "
                                 "or False")
        self.source = EpisodeSource(scenarios, role, faults, hardware, config)
        self.plant_kind = plant_kind
        self.render_mode = render_mode
        self._render_size = (render_width, render_height)
        self._camera = camera
        self._reward_args = {"kind": reward,
                             "energy_penalty": _check_weight("energy_penalty", energy_penalty, "per J"),
                             "chatter_penalty": _check_weight("chatter_penalty", chatter_penalty, "per A/s")}
        self.failure_penalty = _check_weight("failure_penalty", failure_penalty, "")
        self.randomize_noise = randomize_noise
        self.observation_space = spaces.Box(OBS_LOW, OBS_HIGH, dtype=np.float64)
        self.action_space = spaces.Box(0.0, 1.0, shape=(4,), dtype=np.float64)
        self._episodes: dict[str, _Episode] = {}
        self._ep: _Episode | None = None
        self._frames = None
        self._obs = np.zeros(N_OBS)

    # ------------------------------------------------------------------ episodes
    def _episode(self, name: str, cfg_dict: dict) -> _Episode:
        cached = self.source.faults is None and not self.randomize_noise
        if cached and name in self._episodes:
            return self._episodes[name]
        ep = _Episode(name, cfg_dict, self.plant_kind, self.render_mode is not None, self._reward_args, self.engine)
        if cached:
            if len(self._episodes) >= _MAX_CACHED:
                self._episodes.pop(next(iter(self._episodes)))
            self._episodes[name] = ep
        return ep

    def reset(self, *, seed=None, options=None):
        """Start an episode: ``(observation, info)``; ``seed`` (an integer >= 0) makes the draw repeatable,
        ``options={"scenario": NAME}`` picks one of the scenario file's by name."""
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0):
            raise ParameterError(f"SemiActiveEnv.reset: seed = {seed!r} is invalid: allowed None or an integer >= 0")
        if options is not None and not isinstance(options, dict):
            raise ParameterError(f"SemiActiveEnv.reset: options = {options!r} is invalid: allowed None or a dict "
                                 "such as {'scenario': NAME}")
        options = options or {}
        unknown = sorted(set(options) - {"scenario"})
        if unknown:
            raise ParameterError(f"SemiActiveEnv.reset: unknown option(s) {', '.join(map(repr, unknown))}: "
                                 "allowed 'scenario'")
        super().reset(seed=None if seed is None else int(seed))  # Gymnasium takes Python ints only
        name, cfg_dict = self.source.draw(self.np_random, options.get("scenario"))
        if self.randomize_noise:
            from .episodes import merge

            cfg_dict = merge(cfg_dict, {"sensors": {"seed": int(self.np_random.integers(2**31 - 1))}})
        ep = self._ep = self._episode(name, cfg_dict)
        if self._frames is not None and self._frames.plant is not ep.plant:  # pictures of another plant
            self._frames.close()
            self._frames = None
        ep.parts.reset()
        ep.reward.reset()
        self._k = 0
        self._done = False
        if ep.ticks is not None:
            ep.ticks.reset()
            self._obs = ep.ticks.seen.copy()
            return self._obs, {"scenario": name, "t": 0.0, "engine": "compiled"}
        ep.plant.reset()
        self._off = [0, 0, 0, 0]
        self._any_off = False
        self._off_limit = ep.off_limit
        self._r = ep.plant.read()
        return self._observe(), {"scenario": name, "t": 0.0, "engine": "python"}

    def _observe(self) -> np.ndarray:
        r, parts = self._r, self._ep.parts
        out = np.empty(N_OBS)
        if parts.sensors is None:  # the plant's own values: Observation.from_readings's, without the object
            out[0], out[1] = r.t, r.acc
            out[2:6] = r.container_v_at_shoe
            np.subtract(r.container_v_at_shoe, r.shoe_v, out=out[6:10])
        else:
            o = parts.observe(r)
            out[0], out[1] = o.t, o.acc
            out[2:6] = o.v
            out[6:10] = o.vr
        if parts.sensors is None:
            out[10:14] = r.deflection
            out[14:18] = r.deflection_rate
        else:
            out[10:14] = o.deflection
            out[14:18] = o.deflection_rate
        self._obs = out
        return out

    # ------------------------------------------------------------------ stepping
    def step(self, action):
        """Apply the four currents (A) at this tick and advance one control period."""
        ep = self._ep
        if ep is None or self._done:
            raise ParameterError("SemiActiveEnv.step: call reset() first (the episode has not started or has ended)")
        if ep.ticks is not None:
            return self._step_compiled(ep, action)
        k, r, plant = self._k, self._r, ep.plant
        command, force = ep.parts.forces(action, ACTOR, k, r)
        plant.set_damper_forces(force)
        acc = plant.acceleration()
        reward = ep.reward.step(k, acc, command, force, r.deflection_rate)
        info = {"t": r.t, "acc": acc, "damper_force": force, "scenario": ep.name}
        terminated = False
        roller = plant.roller_force().tolist()
        off = self._off
        if min(roller) <= CONTACT_LOST_FORCE or self._any_off:  # the common case: every roller on its guide
            for i, f in enumerate(roller):
                off[i] = off[i] + 1 if f <= CONTACT_LOST_FORCE else 0
                if off[i] > self._off_limit:
                    terminated = True
                    info.update(event="contact lost", shoe=i + 1)
            self._any_off = any(off)
        truncated = k == ep.last
        if not (terminated or truncated):
            try:
                plant.advance()
            except (FloatingPointError, RuntimeError) as exc:
                terminated = True
                info.update(event="diverged", message=str(exc))
        if terminated:
            reward -= self.failure_penalty
            truncated = False
        if terminated or truncated:
            self._done = True
            info["score"] = ep.reward.score
            return self._obs.copy(), reward, terminated, truncated, info
        self._k = k + 1
        self._r = plant.read()
        return self._observe(), reward, False, False, info

    def _step_compiled(self, ep: _Episode, action):
        """:meth:`step` as one compiled call (``CommandTicks.step``): the same checks, numbers and ends."""
        ticks, k = ep.ticks, self._k
        if not (type(action) is np.ndarray and action.dtype is _FLOAT64 and action.shape == (4,)
                and action.flags.c_contiguous and action.flags.writeable):  # the kernel's own types
            # Converted and checked as the Python path does (type, shape, range: its one message); a copy,
            # so a read-only or non-contiguous array is accepted as there.  (On the fast path the kernel's
            # check refuses NaN and values out of range, and the actuation's check gives the message.)
            action = np.array(ep.parts.actuation.check(action, ACTOR, k, k * ep.dt), dtype=np.float64)
        try:
            status = ticks.step(k, action)
        except (FloatingPointError, RuntimeError) as exc:
            status, message = None, str(exc)
        if status == 0:
            self._k = k + 1
            reward, _, _, acc = ticks.out.tolist()
            obs = self._obs = ticks.seen.copy()
            return obs, reward, False, False, {"t": k * ep.dt, "acc": acc, "damper_force": ticks.force.copy(),
                                               "scenario": ep.name}
        if status == 1:  # refused: nothing changed; the actuation's own message
            ep.parts.actuation.check(action, ACTOR, k, k * ep.dt)
            raise AssertionError(f"the compiled check refused currents at tick {k} that the actuation accepts")
        reward, shoe, score, acc = ticks.out.tolist()
        info = {"t": k * ep.dt, "acc": acc, "damper_force": ticks.force.copy(), "scenario": ep.name}
        terminated = truncated = False
        if status is None:
            terminated = True
            info.update(event="diverged", message=message)
        elif status == ticks.STOPPED:
            terminated = True
            info.update(event="contact lost", shoe=int(shoe))
        elif status == ticks.LAST:
            truncated = True
        else:
            raise AssertionError(f"compiled env step: status {status} at tick {k}")
        if terminated:
            reward -= self.failure_penalty
        self._done = True
        info["score"] = score
        return self._obs.copy(), reward, terminated, truncated, info

    # ------------------------------------------------------------------ pictures
    def render(self):
        """The prototype at the present state (RGB, ``render_height`` x ``render_width`` x 3), or ``None``
        without ``render_mode="rgb_array"``."""
        if self.render_mode is None:
            return None
        if self._ep is None:
            raise ParameterError("SemiActiveEnv.render: call reset() first")
        if self._frames is None:
            from hoist_mj.views.render import Frames

            w, h = self._render_size
            self._frames = Frames(self._ep.plant, self._ep.config, self._camera,
                                  30.0 if self._camera == "container" else 1.0, w, h)
        return self._frames.draw(self._ep.plant.data.qpos)

    def close(self):
        if self._frames is not None:
            self._frames.close()
            self._frames = None
        super().close()

    @property
    def scenario_names(self) -> tuple[str, ...]:
        """The scenario file's episode names (empty for a fault distribution)."""
        return self.source.names
