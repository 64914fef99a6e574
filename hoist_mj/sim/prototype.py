"""The MuJoCo virtual prototype as a plant the control loop steps: sensors by name, divergence checks.

The model itself is built from the parameters by
:mod:`hoist_mj.sim.prototype_model`.  What the prototype has that the linear
model lacks: unilateral contact (a roller can lift off), the sphere-over-edge
geometry at the step with a preloaded (already penetrating) roller, exact
pitch kinematics (slide axes tilt with the container) and the vertical
component of the contact force at the step edge, taken by the hoist drive and
the pitch hinge.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import mujoco
import numpy as np

from hoist_mj.errors import PrototypeDiverged
from hoist_mj.interrupts import raise_if_noted
from hoist_mj.model.guide import SHOE_SIDES, SIDE_SIGN, guide_profiles, shoe_excitation, shoe_heights
from hoist_mj.model.motion import HoistCycle
from hoist_mj.model.params import Config
from hoist_mj.sim.compiled import CommandTicks
from hoist_mj.sim.contact import SHOES
from hoist_mj.sim.events import Events, detect_events
from hoist_mj.sim.guide_faces import GuideWindow, face_layout
from hoist_mj.sim.plant import SIGNAL_UNITS, PlantReadings, advance_failure, open_loop
from hoist_mj.sim.prototype_model import build_spec, contact_stiffness_from, start_state
from hoist_mj.sim.resolution import unresolved_faults
from hoist_mj.sim.signals import SimResult

#: Warnings after which MuJoCo has reset the state: the run is garbage.
_FATAL_WARNINGS = (mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL,
                   mujoco.mjtWarning.mjWARN_BADQACC)


# ------------------------------------------------------------------ plant
@dataclass
class _Index:
    """Sensor addresses, read by name once."""

    pos: int
    vel: int
    acc: int
    pitch: int
    pitch_rate: int
    shoe_pos: np.ndarray
    shoe_vel: np.ndarray
    shoe_x: np.ndarray  # x component address of each shoe's lab framepos
    shoe_v: np.ndarray
    tyre_pos: np.ndarray
    tyre_vel: np.ndarray
    cont_vel_at_shoe: np.ndarray
    roller_force: np.ndarray
    drive_force: int
    dampers: np.ndarray = field(default_factory=lambda: np.zeros(0, int))

    @classmethod
    def from_model(cls, m: mujoco.MjModel) -> _Index:
        adr = lambda name: int(m.sensor(name).adr[0])  # noqa: E731
        many = lambda fmt: np.array([adr(fmt.format(i)) for i in SHOES])  # noqa: E731
        return cls(
            pos=adr("container_pos"), vel=adr("container_vel"), acc=adr("container_acc"),
            pitch=adr("container_pitch"), pitch_rate=adr("container_pitch_rate"),
            shoe_pos=many("shoe_{}_pos"), shoe_vel=many("shoe_{}_vel"),
            shoe_x=many("shoe_{}_lab_pos"), shoe_v=many("shoe_{}_lab_vel"),
            tyre_pos=many("tyre_{}_pos"), tyre_vel=many("tyre_{}_vel"),
            cont_vel_at_shoe=many("container_at_shoe_{}_vel"),
            roller_force=many("roller_{}_force"), drive_force=adr("hoist_drive_force"),
            dampers=np.array([m.actuator(f"damper_{i}").id for i in SHOES]),
        )


_FRESH_NONE, _FRESH_VEL, _FRESH_ALL = 0, 1, 2
#: Time constant of the drive's position correction, in control ticks: the
#: drive follows the cycle's speed and closes the height error over this time.
DRIVE_TRACKING_TICKS = 5.0


class Prototype:
    """The MuJoCo prototype as a plant the control loop can step (``plant.Plant``).

    Each :meth:`advance` runs ``scenario.substeps`` physics steps with the damper
    forces held; the recording loop (``hoist_mj.sim.plant.record_run``) reads it
    each tick.  :meth:`events` reports contact losses, end-stop hits and energy
    runaways from the recorded signals.

    Raises
    ------
    ValueError (before building) for a geometry the prototype cannot run.
    PrototypeDiverged from :meth:`advance` when the state becomes non-finite
    (MuJoCo would silently reset it) or leaves the space between the guides.
    """

    def __init__(self, config: Config, scene: bool = False):
        self.config = config
        hoist, _, scenario = config
        self.spec = build_spec(config, scene)
        self.model = self.spec.compile()
        # Curved or long guides are a window of boxes that follows each roller (guide_faces).
        self.guide_window = GuideWindow(self.model, config, face_layout(config)) or None
        self.contact_stiffness = contact_stiffness_from(self.model, "roller_1", scenario.physics_timestep)
        # Where those faces cannot follow a fault's roller path closely, runs say so (a warning).
        self.face_unresolved = tuple(unresolved_faults(config, penetration=hoist.preload / self.contact_stiffness))
        # A hoisting cycle other than constant speed: the drive tracks the position-time law.
        cycle = HoistCycle(scenario)
        self._cycle = None if cycle.constant else cycle
        self._drive = self.model.actuator("hoist_drive").id
        self.data = mujoco.MjData(self.model)
        self._ctrl = self.data.ctrl  # MjData's buffers stay where they are for the life of ``data``
        self.idx = _Index.from_model(self.model)
        ix = self.idx
        self._shoe_adr = np.array([ix.shoe_x, ix.shoe_v, ix.shoe_pos, ix.shoe_vel, ix.cont_vel_at_shoe,
                                   ix.roller_force, ix.tyre_pos, ix.tyre_vel])
        self._scalar_adr = np.array([ix.pos, ix.pitch, ix.vel, ix.pitch_rate, ix.acc, ix.drive_force])
        self.k_t = float(self.model.jnt_stiffness[self.model.joint("tyre_1").id])
        self.contact_stiffness = contact_stiffness_from(self.model, "roller_1", scenario.physics_timestep)
        self.substeps = scenario.substeps
        self.dt = scenario.control_period
        self.key_id = self.model.key("rest").id
        self.heights = shoe_heights(hoist)
        self._profiles = guide_profiles(hoist, scenario)
        self._preload, self._c_r = hoist.preload, hoist.c_r
        # Beyond this lateral excursion a container or shoe would be in a guide.
        clearance = 0.5 * (hoist.guide_span - hoist.container_width) - hoist.roller_radius
        self._limit_x = clearance
        self._limit_theta = clearance / max(hoist.l_h1, hoist.l_h2)
        self._sub_rest = self.substeps - 1
        # mj_step is forward + checkAcc + the integrator; with the implicit
        # integrators the last two can run alone after a current forward.
        self._implicit = self.model.opt.integrator in (mujoco.mjtIntegrator.mjINT_IMPLICIT,
                                                      mujoco.mjtIntegrator.mjINT_IMPLICITFAST)
        self._adr_x = int(self.model.joint("x_c").qposadr[0])
        self._adr_theta = int(self.model.joint("theta").qposadr[0])
        W = mujoco.mjtWarning
        self._w_qacc, self._w_qvel, self._w_qpos = (
            self.data.warning[W.mjWARN_BADQACC], self.data.warning[W.mjWARN_BADQVEL],
            self.data.warning[W.mjWARN_BADQPOS])
        self.reset()
        # Shoe positions are reported from the rest on an undisturbed guide (as the analytic model's),
        # also when the run starts on faces that already displace them (prototype_model.rest_state).
        self.rest_shoe_x = self.data.sensordata[self.idx.shoe_x] - start_state(config)[2:6]

    # -- Plant protocol -------------------------------------------------
    def reset(self) -> None:
        mujoco.mj_resetDataKeyframe(self.model, self.data, self.key_id)
        self.k = 0
        self.prepare_tick()
        mujoco.mj_forward(self.model, self.data)
        self._fresh = _FRESH_ALL

    def prepare_tick(self) -> None:
        """Set up the next control tick from the present state: the guide window's boxes near each
        roller and the hoist drive's command (a no-op for a constant speed on a short guide).

        :meth:`advance` calls it after stepping; a loop that steps the model itself must call it
        once per tick, before the tick's physics steps.
        """
        d = self.data
        if self.guide_window is not None:
            self.guide_window.place(float(d.qpos[0]), self.k)
        if self._cycle is not None:
            t = self.k * self.dt
            z_ref = self._cycle.height_at(t)
            v_ref = self._cycle.speed_at(t + 0.5 * self.dt)
            d.ctrl[self._drive] = v_ref + (z_ref - float(d.qpos[0])) / (DRIVE_TRACKING_TICKS * self.dt)

    @property
    def time(self) -> float:
        return self.k * self.dt

    def set_damper_forces(self, forces: np.ndarray) -> None:
        """Damper forces f_i (N, shape (4,)), f > 0 pushes shoe and container apart."""
        self._ctrl[self.idx.dampers] = forces
        if self._fresh == _FRESH_ALL:
            self._fresh = _FRESH_VEL

    def advance(self) -> None:
        """One control period: ``substeps`` physics steps with the forces held."""
        m, d = self.model, self.data
        if self._fresh == _FRESH_ALL and self._implicit:
            # Forward dynamics are current, forces included (acceleration() or
            # read() after the last set): only the rest of mj_step is left.
            mujoco.mj_checkAcc(m, d)
            mujoco.mj_implicit(m, d)
        elif self._fresh:
            mujoco.mj_step2(m, d)  # position/velocity stages are already current
        else:
            mujoco.mj_step(m, d, 1)
        k = self.k
        if self._sub_rest:
            mujoco.mj_step(m, d, self._sub_rest)
        self.k = k + 1
        self._fresh = _FRESH_NONE
        if self.guide_window is not None or self._cycle is not None:
            self.prepare_tick()
        # Cheap per-tick guards (a Python loop over all checks would cost ~25 %).
        if self._w_qacc.number or self._w_qvel.number or self._w_qpos.number:
            self._raise_warning()
        q = d.qpos
        if not (abs(q[self._adr_x]) < self._limit_x and abs(q[self._adr_theta]) < self._limit_theta):
            self._raise_bounds()

    def read(self) -> PlantReadings:
        self._refresh()
        return self._readings(self.data.sensordata, self.time)

    def acceleration(self) -> float:
        """Container lateral acceleration at the CoM (m/s^2) now, under the forces last set."""
        self._refresh()
        return float(self.data.sensordata[self.idx.acc])

    def roller_force(self) -> np.ndarray:
        """The guide's normal force on each roller (N, (4,)) now, under the forces last set."""
        self._refresh()
        return self.data.sensordata[self.idx.roller_force]

    def guide_excitation(self) -> np.ndarray:
        """Guide-face (roller-centre envelope) displacement at each roller now (m, lab x)."""
        z = self.data.qpos[0] + self.heights
        out = np.zeros(4)
        for i, side in enumerate(SHOE_SIDES):
            prof = self._profiles[side]
            if prof.faults:
                y, _ = prof.envelope(z[i:i + 1])
                out[i] = SIDE_SIGN[side] * y[0]
        return out

    # -- internals ------------------------------------------------------
    def _refresh(self) -> None:
        if self._fresh == _FRESH_NONE:
            mujoco.mj_forward(self.model, self.data)
        elif self._fresh == _FRESH_VEL:
            mujoco.mj_forwardSkip(self.model, self.data, mujoco.mjtStage.mjSTAGE_VEL, 0)
        self._fresh = _FRESH_ALL

    def _raise_warning(self) -> None:
        names = [w.name for w in _FATAL_WARNINGS if self.data.warning[w].number]
        raise PrototypeDiverged(
            f"prototype diverged by t = {self.time:.4f} s: MuJoCo {', '.join(names)} "
            f"(non-finite state; MuJoCo reset it)")

    def _raise_bounds(self) -> None:
        q = self.data.qpos
        raise PrototypeDiverged(
            f"prototype diverged at t = {self.time:.4f} s: x_c = {q[self._adr_x]:.4g} m, theta = "
            f"{q[self._adr_theta]:.4g} rad, beyond the clearance to the guides "
            f"(|x_c| < {self._limit_x:.3g} m, |theta| < {self._limit_theta:.3g} rad)")

    def _readings(self, sd: np.ndarray, t: float) -> PlantReadings:
        # One gather for the per-shoe signals and one for the scalars (fancy indexing copies), and
        # the frozen record filled directly: the per-tick read costs a few microseconds, not a dozen.
        shoe_x, shoe_v, deflection, rate, cont_v, roller, tyre_pos, tyre_vel = sd[self._shoe_adr]
        x_c, theta, v_c, omega, acc, drive = sd[self._scalar_adr].tolist()
        r = object.__new__(PlantReadings)
        r.__dict__.update(
            t=t, x_c=x_c, theta=theta, v_c=v_c, omega=omega, acc=acc,
            shoe_x=shoe_x - self.rest_shoe_x, shoe_v=shoe_v, deflection=deflection, deflection_rate=rate,
            container_v_at_shoe=cont_v, roller_force=roller,
            tyre_force=self._preload + self.k_t * tyre_pos + self._c_r * tyre_vel, drive_force=drive)
        return r

    def warnings(self) -> dict[str, int]:
        """MuJoCo warnings raised so far, by name (empty when clean)."""
        return {mujoco.mjtWarning(i).name: int(self.data.warning[i].number)
                for i in range(int(mujoco.mjtWarning.mjNWARNING)) if self.data.warning[i].number}

    def events(self, signals: dict) -> Events:
        """Contact losses, end-stop hits and energy runaway of a run with these recorded signals, and the
        faults its guide faces follow too coarsely (``resolution.unresolved_faults``)."""
        return dataclasses.replace(detect_events(signals, self.config), face_unresolved=self.face_unresolved)

    # -- compiled engine ------------------------------------------------
    def compiled(self) -> _CompiledPrototype | None:
        """This plant's compiled form: its tick loop for the compiled engine (``hoist_mj.sim.compiled``).

        ``None`` when a subclass steps or reads differently (it runs on the Python
        engine) or when MuJoCo's C functions cannot be reached
        (:func:`hoist_mj.sim.mujoco_api.step_functions`).  The compiled loop makes
        the MuJoCo calls the Python engine's amount to, so both record the same
        signals to the last bit.
        """
        kind = type(self)
        if any(getattr(kind, name) is not getattr(Prototype, name) for name in _STEPPING):
            return None
        from hoist_mj.sim.mujoco_api import step_functions

        functions = step_functions()
        return None if functions is None else _CompiledPrototype(self, functions)


#: The methods the compiled loop stands in for: a subclass overriding one runs on the Python engine.
_STEPPING = ("reset", "read", "set_damper_forces", "advance", "acceleration", "roller_force", "prepare_tick")
#: Ticks per compiled call at most: Ctrl-C is seen between calls (a call of 1000 ticks is ~20 ms here).
_CHUNK_TICKS = 1000
_PROGRESS_EVERY = 100


class _CompiledPrototype:
    """A :class:`Prototype`'s tick loop on the compiled engine (:mod:`hoist_mj.kernels.prototype_loop`).

    :meth:`run` steps the whole run in compiled calls of up to ``_CHUNK_TICKS``
    ticks; between calls it sets up the next tick when the plant needs it (a
    guide window, a hoisting cycle: one tick per call then), reports progress
    every 100 ticks (after the period into the next tick passed its checks, as
    the Python engine does) and raises the plant's own errors.
    """

    def __init__(self, plant: Prototype, functions: dict[str, int]):
        self.plant = plant
        self.functions = functions

    def _layout(self, reads_acc: bool, hist, out, last: int | None = None):
        from hoist_mj.kernels import prototype_loop as pl
        from hoist_mj.sim.mujoco_api import disableflags_address

        plant = self.plant
        m, d, ix = plant.model, plant.data, plant.idx
        return pl.layout(m, d, self.functions, disableflags_address(m), int(mujoco.mjtDisableBit.mjDSBL_SENSOR),
                         int(mujoco.mjtStage.mjSTAGE_VEL), reads_acc, plant.substeps - 1, ix.acc,
                         ix.cont_vel_at_shoe, ix.shoe_v, ix.shoe_pos, ix.shoe_vel, ix.dampers,
                         [int(x) for x in _FATAL_WARNINGS], plant._adr_x, plant._adr_theta, plant._limit_x,
                         plant._limit_theta, plant.dt, hist, out, implicit=plant._implicit,
                         roller=ix.roller_force, last=last)

    def command_ticks(self, chain, monitor, out_size: int) -> _PrototypeTicks:
        """The run one tick per call, the commands from outside (:class:`hoist_mj.sim.compiled.CommandTicks`)."""
        return _PrototypeTicks(self, chain, monitor, out_size)

    def run(self, chain, *, label: str, progress=None, refused=None) -> dict[str, np.ndarray]:
        """The recorded signals of one run with the compiled control ``chain`` (``hoist_kernels.chain.Chain``),
        the commands under ``"command"``; ``refused(command, tick)`` raises for commands the actuator refused."""
        from hoist_kernels.chain import W_COMMAND
        from hoist_mj.kernels import prototype_loop as pl

        plant = self.plant
        plant.reset()
        m, ix = plant.model, plant.idx
        n = plant.config.scenario.n_ticks + 1
        last, dt = n - 1, plant.dt
        hist = np.empty((n, m.nsensordata))
        out = np.zeros((n, 8))
        iw, w = self._layout(chain.reads_acc, hist, out)
        chain_iw, chain_w = chain.pack()
        stop = np.zeros(1, dtype=np.int64)

        def ticks(k0: int, k1: int) -> None:
            status = pl.run_ticks(k0, k1, iw, w, chain_iw, chain_w, stop)
            if status == pl.OK:
                return
            k = int(stop[0])
            plant.k = k
            if status == pl.REFUSED:
                refused(chain_w[W_COMMAND:W_COMMAND + 4].copy(), k)
                raise AssertionError(f"the compiled chain refused commands at tick {k} that the actuator accepts")
            try:  # the period that led to tick k failed
                if status == pl.WARNING:
                    plant._raise_warning()
                plant._raise_bounds()
            except FloatingPointError as exc:
                raise advance_failure(plant, label, k, dt, exc) from exc

        prepare = plant.guide_window is not None or plant._cycle is not None
        k = 0
        while k < n:
            if prepare:  # the plant sets up each tick in Python
                k1 = k + 1
            else:  # a chunk, ending at the tick after the next progress report if one is wanted
                k1 = min(n, k + _CHUNK_TICKS)
                if progress is not None:
                    k1 = min(k1, ((k + _PROGRESS_EVERY - 1) // _PROGRESS_EVERY) * _PROGRESS_EVERY + 1)
            ticks(k, k1)
            raise_if_noted()  # a Ctrl-C some destructor swallowed (hoist_mj/interrupts.py)
            if prepare and k1 < n:
                plant.k = k1
                plant.prepare_tick()
            k = k1
            if progress is not None and (k - 1) % _PROGRESS_EVERY == 0:
                if k < n:
                    ticks(k, k)  # the period into tick k passes its checks before tick k - 1 is reported
                progress(k - 1, last)
        plant.k = last
        plant._fresh = _FRESH_ALL  # forward dynamics current, the last forces included
        h = plant.config.hoist
        return {
            "x_c": hist[:, ix.pos].copy(), "theta": hist[:, ix.pitch].copy(),
            "v_c": hist[:, ix.vel].copy(), "omega": hist[:, ix.pitch_rate].copy(), "acc": hist[:, ix.acc].copy(),
            "shoe_x": hist[:, ix.shoe_x] - plant.rest_shoe_x, "shoe_v": hist[:, ix.shoe_v],
            "deflection": hist[:, ix.shoe_pos], "deflection_rate": hist[:, ix.shoe_vel],
            "container_v_at_shoe": hist[:, ix.cont_vel_at_shoe], "roller_force": hist[:, ix.roller_force],
            "tyre_force": h.preload + plant.k_t * hist[:, ix.tyre_pos] + h.c_r * hist[:, ix.tyre_vel],
            "drive_force": hist[:, ix.drive_force].copy(),
            "command": out[:, :4].copy(), "damper_force": out[:, 4:].copy(),
        }


class _PrototypeTicks(CommandTicks):
    """A :class:`Prototype` stepped one tick per call by :func:`hoist_mj.kernels.prototype_loop.command_tick`.

    :meth:`step` (the tick, its four commands: float64, contiguous) returns ``0`` (advanced, the next
    observation in ``seen``), ``1`` (the actuator refused the commands: nothing changed),
    :data:`hoist_kernels.tick.STOPPED` or :data:`hoist_kernels.tick.LAST` (not advanced), and raises the
    plant's own :class:`PrototypeDiverged` when the period fails its checks
    (as ``Prototype.advance``).  Between calls the plant sets up ticks that need Python (a guide window, a
    hoisting cycle), as the full-run driver does.
    """

    def __init__(self, form: _CompiledPrototype, chain, monitor, out_size: int):
        super().__init__(chain, monitor, out_size)
        from hoist_mj.kernels import prototype_loop as pl

        self.plant = plant = form.plant
        self._pl = pl
        self._command_tick = pl.command_tick
        self.iw, self.w = form._layout(True, None, None, last=plant.config.scenario.n_ticks)
        self._prepare = int(plant.guide_window is not None or plant._cycle is not None)

    def reset(self) -> None:
        """The plant at rest, the stages at their reset state, tick 0 observed."""
        plant = self.plant
        plant.reset()
        self._reset_states()
        self._pl.observe_tick(0, self.iw, self.w, self.x)
        plant._fresh = _FRESH_ALL  # forward dynamics current (the zero forces of the reset included)

    def step(self, k: int, commands: np.ndarray) -> int:
        status = self._command_tick(k, self._prepare, self.iw, self.w, self.x, commands)
        if status == 0:
            return status
        pl = self._pl
        if status == pl.REFUSED or status == pl.tick.STOPPED or status == pl.tick.LAST:
            return status
        plant = self.plant
        plant.k = k + 1
        if status == pl.tick.PREPARE:
            plant.prepare_tick()
            pl.observe_tick(k + 1, self.iw, self.w, self.x)
            return pl.OK
        # The period into tick k + 1 failed its checks: the plant's own message.
        if status == self._pl.WARNING:
            plant._raise_warning()
        plant._raise_bounds()
        raise AssertionError(f"prototype command tick: status {status}")


# --------------------------------------------------------------- simulate
def simulate(config: Config, damper_forces=None) -> SimResult:
    """Run the prototype over the scenario (same signals as ``hoist_mj.sim.analytic.simulate``).

    Parameters
    ----------
    config : hoist, fault and scenario.
    damper_forces : optional callback ``(readings: PlantReadings) -> forces (N, (4,))``
        called once per control period; ``None`` means no damper force.

    Returns
    -------
    SimResult sampled every control period; ``meta`` holds ``events``
    (:class:`hoist_mj.sim.events.Events` as a dict), ``mujoco_warnings``
    (MuJoCo's warning counters by name) and ``ok`` (no MuJoCo warning, no runaway).

    Raises
    ------
    ParameterError for an impossible geometry (before running);
    PrototypeDiverged for a non-finite or runaway state.
    """
    plant = Prototype(config)
    signals = open_loop(plant, config, damper_forces, label="(prototype, open loop)")
    events = plant.events(signals)
    warnings = plant.warnings()
    meta = {"model": "prototype", "events": events.as_dict(), "mujoco_warnings": warnings,
            "contact_stiffness_n_per_m": plant.contact_stiffness, "tyre_stiffness_n_per_m": plant.k_t,
            "ok": not warnings and not events.energy_runaway}
    return SimResult(signals, {k: SIGNAL_UNITS[k] for k in signals}, meta)


def guide_trace(t: np.ndarray, config: Config) -> np.ndarray:
    """Envelope displacement seen by each roller at times ``t`` (m, lab x, (n, 4))."""
    x_r, _ = shoe_excitation(t, config.hoist, config.scenario)
    return x_r
