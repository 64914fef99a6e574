"""The MuJoCo model of the prototype, built from the parameters: guides, shoes, rollers, pairs, dampers.

``models/hoist_base.xml`` holds what never varies (defaults per physical role,
carrier, container, hoist drive, the container's sensors).  :func:`build_spec`
adds the rest through :class:`mujoco.MjSpec` with every number from the
parameter objects (:mod:`hoist_mj.model.params`): the two guides with their
fault, the four roller cage shoes (one function, called per shoe), their
contact pairs, dampers, sensors and the rest keyframe.  :func:`export_xml`
writes the result; ``models/hoist.xml`` is that file for the defaults, so
``python -m mujoco.viewer --mjcf models/scene.xml`` shows the plant every
result comes from.

Roller and contact.  The roller is a rigid rim (a sphere, ``roller_mass``)
on a slide relative to its shoe: the tyre, spring ``k_t`` and damper ``c_r``.
The rim touches its guide through an explicit ``<pair>`` that is near-rigid
(MuJoCo's soft constraint with time constant ``2 h`` and impedance 0.95), so
the rim's centre follows the envelope of the guide face exactly as the
analytic model's ``x_ri`` does.  The tyre spring is set so that tyre and
contact in series give ``k_r``:  ``1/k_t + 1/K_c = 1/k_r``, with the contact's
static stiffness ``K_c = 1 / ((1 - d) tau^2 zeta^2 D)`` (``D`` = the contact's
approximate inverse mass, ``efc_diagA``).

Why not put ``k_r`` in the contact itself (MuJoCo's "direct" negative
``solref``): with the calibrated tyre the preload alone penetrates the sphere
by ``preload / k_r`` (27 mm on a 150 mm roller), so near the step edge the
roller overlaps both the lower face and the edge and the two contact forces
add where the envelope takes the larger one.  Measured on the default
scenario that design gave displacement / acceleration NRMSE 4.1 % / 13.5 %
(16 % / 53 % for a 5 mm step); the rigid rim removes the double count.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from hoist_mj.errors import ParameterError
from hoist_mj.io_safe import check_out_file, write_text
from hoist_mj.model.guide import (
    SHOE_SIDES,
    SIDE_SIGN,
    guide_extent,
    guide_profiles,
    shoe_excitation,
    shoe_heights,
)
from hoist_mj.model.motion import HoistCycle
from hoist_mj.model.params import Config, check_config, value_error
from hoist_mj.model.statespace import deflection_matrix, equilibrium
from hoist_mj.sim.contact import SHOES
from hoist_mj.sim.guide_faces import face_layout, fixed_geom, window_geom
from hoist_mj.sim.modes import MAX_STEP_OMEGA, check_time_step  # noqa: F401  (MAX_STEP_OMEGA: kept importable here)

MODEL_DIR = Path(__file__).resolve().parents[2] / "models"
BASE_XML = MODEL_DIR / "hoist_base.xml"
SCENE_XML = MODEL_DIR / "scene.xml"
#: Impedance of the rim contact: near-hard, so the rim penetrates ~0.1 mm.
CONTACT_IMPEDANCE = 0.95
#: Rim contact time constant in physics steps (MuJoCo's stability limit is 2)
#: and damping ratio (critical: the rim does not bounce on its guide).
CONTACT_TIMECONST_STEPS = 2.0
CONTACT_DAMPRATIO = 1.0
_JOINT, _SITE = mujoco.mjtObj.mjOBJ_JOINT, mujoco.mjtObj.mjOBJ_SITE
_S = mujoco.mjtSensor


# ----------------------------------------------------------------- checks
def check_geometry(config: Config) -> None:
    """Refuse a configuration the prototype cannot run, before building it.

    On top of :func:`hoist_mj.model.params.check_config` (a step the roller can
    pass, a container that fits between the guides): the preload must not
    squash the tyre to its axle.  Whether the physics step resolves the
    plant's fastest mode is checked on the assembled model
    (:func:`hoist_mj.sim.modes.check_time_step`, from :func:`build_spec`).

    Raises
    ------
    ParameterError naming the parameter, its value and unit, and what is allowed.
    """
    check_config(config)
    hoist, fault, scenario = config
    pen0 = hoist.preload / hoist.k_r
    if pen0 >= 0.5 * hoist.roller_radius:
        raise value_error("HoistParams", "preload", hoist.preload, "N",
                          f"a preload compressing the roller tyre by less than half its radius: "
                          f"preload < 0.5 * k_r * roller_radius = {0.5 * hoist.k_r * hoist.roller_radius:g} N "
                          f"(now {pen0 * 1e3:.1f} mm of {hoist.roller_radius * 1e3:.0f} mm)")


# ----------------------------------------------------------------- parts
def add_guides(spec: mujoco.MjSpec, config: Config) -> dict[int, list[str]]:
    """Guides A (at -x) and B (at +x) built from their profiles; returns, per shoe, the face geoms its roller touches.

    Each face is cut at its edges into pieces (:mod:`hoist_mj.sim.guide_faces`).
    A face of a few flat pieces is one box per piece, fixed; any other face gets
    a window: a pool of boxes per roller that ``GuideWindow`` fills before each
    tick, one per piece in reach, built from the roller-centre envelope.

    Why boxes: a sphere against a box gives one contact with exact
    circle-over-edge geometry, so a step and a gap are exact, and a box whose
    face is one roller radius off the envelope's secant puts the roller centre
    on the envelope.  A height field was tried and rejected: its prism contacts
    (several per roller, depth from the convex solver) gave a roller pressed
    with 4 kN on a flat field a +-290 N (7 %) ripple at 20 mm cells and lost
    the roller at 5 mm cells.  Why a window: ``models/VALIDATION.md``.
    """
    layout = face_layout(config)
    faces: dict[int, list[str]] = {i: [] for i in SHOES}
    for side in ("A", "B"):
        body = spec.worldbody.add_body(name=f"guide_{side.lower()}", childclass="hoist")
        boxes = layout.boxes[side]
        if layout.windowed[side]:
            for i, s in zip(SHOES, SHOE_SIDES):
                if s != side:
                    continue
                for k in range(layout.slots[side]):
                    name = window_geom(side, i, k)
                    body.add_geom(spec.find_default("guide"), name=name, size=[0.5, 0.5, 0.5],
                                  pos=[0.0, 0.0, -1.0e5])
                    faces[i].append(name)
            continue
        for j in range(len(boxes)):
            name = fixed_geom(side, j)
            geom = body.add_geom(spec.find_default("guide"), name=name, size=boxes.size[j], pos=boxes.pos[j])
            if boxes.quat[j][0] != 1.0:
                geom.quat = boxes.quat[j]
            for i, s in zip(SHOES, SHOE_SIDES):
                if s == side:
                    faces[i].append(name)
    return faces


def add_shoe(spec: mujoco.MjSpec, config: Config, i: int, z: float, side: str, k_t: float, pen_c: float) -> None:
    """Roller cage shoe ``i`` at height ``z`` (m, from the centre of mass) on guide ``side``.

    The shoe slides on its buffer (spring ``k_s``, damper ``c_s``, free stroke
    ``shoe_travel``); its roller's rim slides on the tyre (``k_t``, ``c_r``).
    Both slides point into their spring, so ``q > 0`` is compression from rest
    and ``springref`` carries the preload at ``q = 0``.
    """
    hoist = config.hoist
    R = hoist.roller_radius
    s = SIDE_SIGN[side]
    container = spec.body("container")
    container.add_site(name=f"container_at_shoe_{i}", pos=[0.0, 0.0, z], size=[0.05, 0.05, 0.05])
    # Rim centre at rest: one radius minus the (tiny) contact penetration off its face.
    x_roll = -s * (0.5 * hoist.guide_span - R + pen_c)
    shoe = container.add_body(name=f"shoe_{i}", pos=[x_roll, 0.0, z], childclass="shoe")
    shoe_mass = hoist.m_r - hoist.roller_mass  # the rim is part of the shoe's lateral mass m_r
    shoe.mass = shoe_mass
    shoe.inertia = [0.5 * shoe_mass * R * R] * 3  # slides only: never used
    shoe.ipos = [0.0, 0.0, 0.0]
    shoe.explicitinertial = True
    for body, name, k, c, travel in ((shoe, f"shoe_{i}", hoist.k_s, hoist.c_s, hoist.shoe_travel),
                                     (None, f"tyre_{i}", k_t, hoist.c_r, None)):
        if body is None:
            body = shoe.add_body(name=f"roller_{i}")
            body.mass = hoist.roller_mass
            body.inertia = [0.5 * hoist.roller_mass * R * R] * 3
            body.ipos = [0.0, 0.0, 0.0]
            body.explicitinertial = True
            rim = body
        joint = body.add_joint(spec.find_default("buffer" if travel is not None else "tyre"), name=name,
                               axis=[s, 0.0, 0.0])
        joint.stiffness = [k, 0.0, 0.0]  # linear spring (higher terms zero)
        joint.damping = [c, 0.0, 0.0]
        joint.springref = -hoist.preload / k
        if travel is not None:
            joint.range = [-travel, travel]
    arm_len = abs(x_roll) - 0.5 * hoist.container_width
    shoe.add_geom(spec.find_default("visual"), name=f"shoe_{i}_arm", type=mujoco.mjtGeom.mjGEOM_BOX,
                  size=[0.5 * arm_len, 0.25 * R, 0.25 * R], pos=[s * 0.5 * arm_len, 0.0, 0.0])
    shoe.add_site(name=f"shoe_{i}", size=[0.03, 0.03, 0.03])
    rim.add_geom(spec.find_default("roller"), name=f"roller_{i}", size=[R, 0.0, 0.0])
    rim.add_geom(spec.find_default("visual"), name=f"roller_{i}_visual", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                 size=[R, 0.25 * R, 0.0], zaxis=[0.0, 1.0, 0.0])
    # The touch sensor's zone: every contact inside the roller (a contact point
    # lies half a penetration inside the sphere).
    rim.add_site(name=f"roller_{i}", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[R, R, R])
    # gear -1: the joint axis points into the buffer, so f > 0 pushes shoe and container apart.
    spec.add_actuator(spec.find_default("damper"), name=f"damper_{i}", target=f"shoe_{i}",
                      trntype=mujoco.mjtTrn.mjTRN_JOINT)


def add_shoe_sensors(spec: mujoco.MjSpec) -> None:
    """Per shoe, by name: buffer and tyre stroke and rate, lab position and velocity, container velocity there,
    roller force."""
    for kind, stype, obj, fmt in (
            ("pos", _S.mjSENS_JOINTPOS, _JOINT, "shoe_{}"), ("vel", _S.mjSENS_JOINTVEL, _JOINT, "shoe_{}"),
            ("pos", _S.mjSENS_JOINTPOS, _JOINT, "tyre_{}"), ("vel", _S.mjSENS_JOINTVEL, _JOINT, "tyre_{}"),
            ("lab_pos", _S.mjSENS_FRAMEPOS, _SITE, "shoe_{}"), ("lab_vel", _S.mjSENS_FRAMELINVEL, _SITE, "shoe_{}"),
            ("vel", _S.mjSENS_FRAMELINVEL, _SITE, "container_at_shoe_{}")):
        for i in SHOES:
            target = fmt.format(i)
            spec.add_sensor(name=f"{target}_{kind}", type=stype, objtype=obj, objname=target)
    for i in SHOES:
        spec.add_sensor(name=f"roller_{i}_force", type=_S.mjSENS_TOUCH, objtype=_SITE, objname=f"roller_{i}")


def add_contact_pairs(spec: mujoco.MjSpec, faces: dict[int, list[str]], timestep: float) -> None:
    """One explicit pair per roller and face geom it can touch: frictionless, near-rigid, critically damped."""
    tau = CONTACT_TIMECONST_STEPS * timestep
    for i in SHOES:
        for face in faces[i]:
            spec.add_pair(name=f"roller_{i}_{face}", geomname1=f"roller_{i}", geomname2=face, condim=1,
                          solref=[tau, CONTACT_DAMPRATIO],
                          solimp=[CONTACT_IMPEDANCE, CONTACT_IMPEDANCE, 0.001, 0.5, 2.0], margin=0.0)


def contact_stiffness_from(model: mujoco.MjModel, geom: str, timestep: float) -> float:
    """Static stiffness (N/m) of the rim contact of ``geom`` in a compiled model.

    MuJoCo's soft constraint with ``solref = (tau, zeta)`` and constant
    impedance ``d``: ``aref = -k d r`` with ``k = 1/(d^2 tau^2 zeta^2)``, and at rest
    (zero constraint acceleration) ``f = -aref / R`` with ``R = (1 - d)/d * D``, so
    ``f = r / ((1 - d) tau^2 zeta^2 D)`` at penetration ``r``; ``D`` is the
    approximate inverse mass of the contact: for a frictionless contact with
    the static guide, the rim body's translational ``body_invweight0``.
    """
    d = CONTACT_IMPEDANCE
    tau = CONTACT_TIMECONST_STEPS * timestep
    D = model.body_invweight0[model.geom(geom).bodyid[0], 0]
    return 1.0 / ((1.0 - d) * tau ** 2 * CONTACT_DAMPRATIO ** 2 * D)


# ----------------------------------------------------------------- assembly
def build_spec(config: Config, scene: bool = False) -> mujoco.MjSpec:
    """The model as an :class:`mujoco.MjSpec` with every number from ``config``.

    Parameters
    ----------
    config : hoist, faults and scenario.
    scene : wrap it in ``models/scene.xml`` (lights, cameras, shaft walls).
    """
    check_geometry(config)
    hoist, fault, scenario = config
    R = hoist.roller_radius
    spec = mujoco.MjSpec.from_file(str(BASE_XML))
    spec.option.timestep = scenario.physics_timestep
    faces = add_guides(spec, config)

    cont = spec.body("container")
    cont.mass = hoist.m
    # Only the pitch axis (y) has a joint; the other two entries are unused.
    cont.inertia = [hoist.J, hoist.J, hoist.J]
    spec.geom("container_body").size = [0.5 * hoist.container_width, R * 4, 0.5 * hoist.container_height]
    carrier = spec.body("carrier")
    # The carrier only moves vertically under a prescribed speed: its mass never
    # enters the lateral dynamics; give it the shoe's so the drive sees no extreme ratio.
    carrier.mass = hoist.m_r
    carrier.inertia = [hoist.m_r * R * R] * 3

    # The rim contact's stiffness depends on the rim's mass (its inverse weight):
    # build the shoes with a trial tyre, measure the contact, then set the tyre.
    pen_trial = 0.0
    for i, z, side in zip(SHOES, shoe_heights(hoist), SHOE_SIDES, strict=True):
        add_shoe(spec, config, i, z, side, k_t=10 * hoist.k_r, pen_c=pen_trial)
    add_contact_pairs(spec, faces, scenario.physics_timestep)
    K_c = _contact_stiffness(spec.compile(), config)
    k_t = hoist.k_r * K_c / (K_c - hoist.k_r)  # tyre in series with the contact gives k_r
    pen_c = hoist.preload / K_c
    for i, side in zip(SHOES, SHOE_SIDES, strict=True):
        s = SIDE_SIGN[side]
        shoe = spec.body(f"shoe_{i}")
        shoe.pos = [-s * (0.5 * hoist.guide_span - R + pen_c), 0.0, shoe.pos[2]]
        tyre = spec.joint(f"tyre_{i}")
        tyre.stiffness = [k_t, 0.0, 0.0]
        tyre.springref = -hoist.preload / k_t
        arm_len = abs(shoe.pos[0]) - 0.5 * hoist.container_width
        arm = spec.geom(f"shoe_{i}_arm")
        arm.size = [0.5 * arm_len, 0.25 * R, 0.25 * R]
        arm.pos = [s * 0.5 * arm_len, 0.0, 0.0]
    add_shoe_sensors(spec)

    # The drive's time constant (total mass / kv) is one physics step: the speed
    # sags by F / kv under a vertical contact force F (~1e-4 m/s at 5 kN).
    total_mass = hoist.m + 4 * hoist.m_r + carrier.mass
    drive = spec.actuator("hoist_drive")
    kv = total_mass / scenario.physics_timestep
    drive.gainprm[0] = kv
    drive.biasprm[2] = -kv

    qpos, qvel = rest_state(spec.compile(), config, k_t)
    v0 = float(qvel[0])
    spec.add_key(name="rest", qpos=qpos, qvel=qvel, ctrl=np.array([v0, 0.0, 0.0, 0.0, 0.0]))
    # Every mode of the plant as built, at its rest keyframe (not a list of expected ones), against the step.
    check_time_step(spec.compile(), config)
    return _in_scene(spec, config) if scene else spec


def start_state(config: Config) -> np.ndarray:
    """The analytic state (12,) both plants start from: rest on the faces under the rollers at t = 0."""
    hoist, _, scenario = config
    x_r, xd_r = (a[0] for a in shoe_excitation(np.array([0.0]), hoist, scenario))
    return equilibrium(hoist, x_r, xd_r)


def rest_state(model: mujoco.MjModel, config: Config, k_t: float) -> tuple[np.ndarray, np.ndarray]:
    """``qpos``, ``qvel`` of the plant at rest on the guide faces under its rollers at t = 0.

    On an undisturbed guide: everything at zero but the hoist's height and speed.  Where a fault already
    lies under a roller (a survey from 0 m), the analytic model's equilibrium on those faces
    (:func:`hoist_mj.model.statespace.equilibrium`), so both plants start from the same state: container
    and pitch, each buffer's deflection, and each tyre compressed by the change of its roller's force
    (the rim contact takes the rest, ``1/k_r = 1/k_t + 1/K_c``).
    """
    hoist, _, scenario = config
    qpos, qvel = np.zeros(model.nq), np.zeros(model.nv)
    qpos[0] = scenario.start_height
    qvel[0] = float(HoistCycle(scenario).speed(0.0))  # a trapezoid starts from rest
    x_r, xd_r = (a[0] for a in shoe_excitation(np.array([0.0]), hoist, scenario))
    if not (np.any(x_r) or np.any(xd_r)):
        return qpos, qvel
    X = start_state(config)
    q, qd = X[:6], X[6:]
    S = deflection_matrix(hoist)
    adr = lambda name: int(model.joint(name).qposadr[0])  # noqa: E731  (1-dof joints: qpos = qvel address)
    for name, v, rate in (("x_c", q[0], qd[0]), ("theta", q[1], qd[1])):
        qpos[adr(name)], qvel[adr(name)] = v, rate
    for k, (i, side) in enumerate(zip(SHOES, SHOE_SIDES, strict=True)):
        s = SIDE_SIGN[side]
        qpos[adr(f"shoe_{i}")], qvel[adr(f"shoe_{i}")] = S[k] @ q, S[k] @ qd
        qpos[adr(f"tyre_{i}")] = hoist.k_r * s * (x_r[k] - q[2 + k]) / k_t
        qvel[adr(f"tyre_{i}")] = hoist.k_r * s * (xd_r[k] - qd[2 + k]) / k_t
    return qpos, qvel


def _contact_stiffness(model: mujoco.MjModel, config: Config) -> float:
    """Rim contact stiffness (N/m) in a model built with the masses of ``config``."""
    hoist = config.hoist
    # The four rims are alike; take the smallest stiffness to be safe.
    h = config.scenario.physics_timestep
    K = min(contact_stiffness_from(model, f"roller_{i}", h) for i in SHOES)
    if K <= 10.0 * hoist.k_r:
        # K scales as roller_mass / h^2 (the contact's time constant is two steps).
        ratio = K / (10.0 * hoist.k_r)
        raise ParameterError(
            f"Scenario.physics_timestep = {h!r} s with HoistParams.roller_mass = {hoist.roller_mass!r} kg is "
            f"invalid: the rim contact (time constant 2 physics steps) must be stiffer than 10 k_r = "
            f"{10 * hoist.k_r:g} N/m, now {K:.3g} N/m; allowed physics_timestep < {h * ratio ** 0.5:.3g} s "
            f"for this rim, or roller_mass > {hoist.roller_mass / ratio:.3g} kg at this step")
    return K


def _in_scene(spec: mujoco.MjSpec, config: Config) -> mujoco.MjSpec:
    """Add what ``models/scene.xml`` adds around the hoist (lights, cameras, a shaft wall sized to the run).

    Built in code rather than by loading scene.xml, whose ``<include>`` would
    read the plant back through MJCF text (6 significant digits); a test holds
    the two scenes equal.
    """
    hoist = config.hoist
    spec.stat.center = [0.0, 0.0, 6.0]
    spec.stat.extent = 12.0
    spec.visual.headlight.diffuse = [0.6, 0.6, 0.6]
    spec.visual.headlight.ambient = [0.3, 0.3, 0.3]
    spec.visual.headlight.specular = [0.0, 0.0, 0.0]
    spec.visual.global_.azimuth = 90.0
    spec.visual.global_.elevation = -10.0
    spec.add_texture(name="shaft_concrete", type=mujoco.mjtTexture.mjTEXTURE_2D,
                     builtin=mujoco.mjtBuiltin.mjBUILTIN_FLAT, rgb1=[0.5, 0.5, 0.48], mark=mujoco.mjtMark.mjMARK_RANDOM,
                     random=0.02, markrgb=[0.4, 0.4, 0.4], width=256, height=256)
    material = spec.add_material(name="shaft_wall", texrepeat=[2.0, 20.0])
    material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "shaft_concrete"
    world = spec.worldbody
    world.add_light(name="shaft_light", pos=[0.0, -6.0, 12.0], dir=[0.0, 1.0, -0.3])
    for name, pos in (("side", [0.0, -16.0, 4.0]), ("shoe_3_closeup", [-1.0, -2.0, 4.0])):
        cam = world.add_camera(name=name, pos=pos, mode=mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM)
        cam.alt.type = mujoco.mjtOrientation.mjORIENTATION_XYAXES
        cam.alt.xyaxes = [1.0, 0.0, 0.0, 0.0, 0.0, 1.0]
    z_lo, z_hi = guide_extent(config)
    half_span, R = 0.5 * hoist.guide_span, hoist.roller_radius
    world.add_geom(name="shaft_wall_back", type=mujoco.mjtGeom.mjGEOM_BOX, material="shaft_wall",
                   size=[half_span + R, 0.05, 0.5 * (z_hi - z_lo)], pos=[0.0, 4 * R + 0.5, 0.5 * (z_lo + z_hi)],
                   contype=0, conaffinity=0)
    return spec


def build_model(config: Config, scene: bool = False) -> mujoco.MjModel:
    """Compiled model for ``config`` (see :func:`build_spec`)."""
    return build_spec(config, scene).compile()


#: First lines of an exported model.
EXPORT_HEADER = """<!-- Generated by `hoist-mj export-model` from the parameters (hoist_mj.model.params): do not edit.
     The hoisting container, its four roller cage shoes and the two guides with their faults, as the
     prototype runs them. Units: SI (m, kg, s, N, rad). Axes: x lateral, from guide A (x < 0) to guide B
     (x > 0); z up the shaft; pitch theta about +y. Gravity is off: the rope carries the weight.
     Where each number comes from: models/README.md. Rebuild: hoist-mj export-model --out models/hoist.xml -->
"""


#: Heading of the note in a model whose guides are a window (see :func:`window_note`).
WINDOW_NOTE = """<!-- Guide {sides}: a window in the prototype.  The prototype rebuilds these guide faces every control
     tick from the roller-centre envelope (hoist_mj.sim.guide_faces.GuideWindow: a few boxes per roller, moved
     along its guide), which a model file cannot do.  This file holds the window's boxes as they stand at
     t = 0, each lengthened along its face while the roller's path stays on it: stepped in plain MuJoCo
     (keyframe "rest", ctrl as in it) the container stays on its guides until t = {hold:.4g} s{why}; later
     its rollers run off those boxes and the container drifts.  The whole face is drawn as visual geoms
     (guide_a_face_*, guide_b_face_*) that touch nothing.  Run the plant with hoist-mj to go further. -->
"""
#: Most visual chords drawn per guide in an exported model (a long irregular guide is drawn coarser).
EXPORT_MAX_VISUAL_CHORDS = 4000
#: A roller's path departs from the straight face of a lengthened export box by at most this (m).
EXPORT_HOLD_TOLERANCE = 1e-5


def model_xml(config: Config) -> str:
    """The MJCF text of the prototype for ``config`` (what :func:`export_xml` writes).

    A guide with curved faults is a window in the prototype (:mod:`hoist_mj.sim.guide_faces`): the file
    then holds its boxes as placed for t = 0, lengthened while the rollers' paths stay on them, the
    whole face as visual geoms, and a note saying until when plain MuJoCo keeps the container on its
    guides (:func:`exported_hold`).
    """
    spec = build_spec(config)
    layout = face_layout(config)
    if not any(layout.windowed.values()):
        return EXPORT_HEADER + spec.to_xml()
    hold, why = _bake_window(spec, config, layout)
    _add_visual_faces(spec, config)
    sides = " and ".join(s for s in ("A", "B") if layout.windowed[s])
    return EXPORT_HEADER + WINDOW_NOTE.format(sides=sides, hold=hold, why=why) + spec.to_xml()


def exported_hold(config: Config) -> float | None:
    """Until when (s) plain MuJoCo keeps the container of an exported model on its guides, or ``None``
    when its guides are fixed boxes (then for the whole run)."""
    layout = face_layout(config)
    if not any(layout.windowed.values()):
        return None
    return _bake_window(build_spec(config), config, layout)[0]


def _bake_window(spec: mujoco.MjSpec, config: Config, layout) -> tuple[float, str]:
    """Give each window box of ``spec`` its pose for tick 0, a curved piece's box lengthened along its face
    over the ticks its roller's path stays on it; returns until when (s) every roller stays on its boxes,
    and why it stops there."""
    from hoist_mj.model.guide import tick_envelope
    from hoist_mj.sim.guide_faces import GuideWindow, tilted_boxes

    hoist, _, scenario = config
    model = spec.compile()
    window = GuideWindow(model, config, layout)
    pos, quat, size = (a[0].copy() for a in (window.poses_at_tick(0).pos, window.poses_at_tick(0).quat,
                                             window.poses_at_tick(0).size))
    y_t, _ = tick_envelope(hoist, scenario)
    z_nodes, dt, R = window.z_nodes, scenario.control_period, hoist.roller_radius
    hold_ticks = scenario.n_ticks
    for r in window.rollers:
        pieces = layout.pieces[r.side]
        z = z_nodes + r.dz
        y = y_t[:, r.shoe - 1] * SIDE_SIGN[r.side]  # into the roller
        j = next(k for k, p in enumerate(pieces) if p.lo <= z[0] < p.hi or (p.lo < z[0] <= p.hi))
        piece = pieces[j]
        # The straight path of tick 0; the roller stays on its box while its envelope does.
        slope = (y[1] - y[0]) / (z[1] - z[0])
        off = np.abs(y - (y[0] + slope * (z - z[0])))
        k = int(np.argmax(off > EXPORT_HOLD_TOLERANCE)) if np.any(off > EXPORT_HOLD_TOLERANCE) else len(z) - 1
        hold_ticks = min(hold_ticks, max(k - 1, 0))
        if piece.flat:  # its box is the whole flat piece already
            continue
        end = min(float(z[max(k, 1)]), piece.hi)
        slot = r.first + j % r.slots
        # The face of that box, lengthened: one radius off the path, from the start to ``end``.
        t = np.array([1.0, slope]) / np.hypot(1.0, slope)
        n = np.array([-t[1], t[0]])
        a = np.array([z[0], y[0] + R]) - R * n - MARGIN_EXPORT * t
        b = np.array([end, y[0] + slope * (end - z[0]) + R]) - R * n + MARGIN_EXPORT * t
        if b[0] > piece.hi:
            b = a + (piece.hi - a[0]) / (b[0] - a[0]) * (b - a)
        p_, q_, s_ = tilted_boxes(np.array([a[0]]), np.array([a[1]]), np.array([b[0]]), np.array([b[1]]),
                                  r.side, 0.5 * hoist.guide_span, R)
        pos[slot], quat[slot], size[slot] = p_[0], q_[0], s_[0]
    names = [model.geom(int(g)).name for g in window.ids]
    for name, p_, q_, s_ in zip(names, pos, quat, size):
        g = spec.geom(name)
        g.pos, g.quat, g.size = p_, q_, s_
    hold = hold_ticks * dt
    why = " (the end of the run)" if hold_ticks >= scenario.n_ticks else (
        ", when the first roller meets a change of its face")
    return hold, why


#: Length (m) an exported box runs past the roller's path at either end.
MARGIN_EXPORT = 0.01


def _add_visual_faces(spec: mujoco.MjSpec, config: Config) -> None:
    """Each guide's whole face as thin visual boxes (chords; touch nothing), guide_a_face_0, ..."""
    from hoist_mj.sim.guide_faces import DRAW_SEGMENT, face_boxes

    hoist, _, scenario = config
    z_lo, z_hi = guide_extent(config)
    profs = guide_profiles(hoist, scenario)
    seg = max(DRAW_SEGMENT, (z_hi - z_lo) / EXPORT_MAX_VISUAL_CHORDS)
    for side in ("A", "B"):
        chords = profs[side].chords(z_lo, z_hi, seg)
        boxes = face_boxes(chords, side, 0.5 * hoist.guide_span, 0.01)
        body = spec.body(f"guide_{side.lower()}")
        for j in range(len(boxes)):
            geom = body.add_geom(spec.find_default("visual"), name=f"guide_{side.lower()}_face_{j}",
                                 type=mujoco.mjtGeom.mjGEOM_BOX, size=boxes.size[j], pos=boxes.pos[j],
                                 rgba=[0.55, 0.55, 0.6, 1.0])
            if boxes.quat[j][0] != 1.0:
                geom.quat = boxes.quat[j]


def export_xml(config: Config, path: str | Path) -> Path:
    """Write the prototype's model for ``config`` to ``path`` (MJCF), atomically (temporary name, then rename)."""
    path = check_out_file(path, suffixes=(".xml",))
    return write_text(path, model_xml(config))
