"""An offscreen animation of the container passing its faults (MuJoCo's renderer), one panel per controller.

Each controller's co-simulation runs as usual on the prototype's scene model
(``models/scene.xml``: lights, cameras, shaft wall), keeping the joint
positions at every frame time.  Frames are drawn afterwards with the lateral
joints (container slide and pitch, shoe slides, tyre deflections) exaggerated
about the rest pose by a factor, so millimetres of motion can be seen on
metres of container; the vertical hoisting motion stays true.  The camera
either frames the container (``"container"``) or follows one shoe's roller
(``"shoe_1"`` ... ``"shoe_4"``, true scale by default) so a viewer sees it roll
across a fault.  Under each view: the container's lateral acceleration over
the rendered window with a cursor at the frame's time, and the time.  Panels
sit side by side (``controllers = ("none", "fuzzy_skyhook")``).

Files: ``.mp4`` (H.264 through the ffmpeg that imageio-ffmpeg ships, 1280x720
by default) or ``.gif``; an ``.mp4`` without imageio-ffmpeg falls back to a
``.gif`` beside it, and says so.

Headless: MuJoCo needs an offscreen GL.  ``MUJOCO_GL`` must be chosen before
``mujoco`` is imported, so the command line sets it (``egl`` if unset, else
what the user set, e.g. ``osmesa``) before importing this module.
"""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
from PIL import Image, ImageDraw

from hoist_mj.errors import ParameterError
from hoist_mj.io_safe import atomic_path, check_out_file
from hoist_mj.model.params import Config
from hoist_mj.sim import loop
from hoist_mj.sim.contact import SHOES
from hoist_mj.views.gl import open_renderer

#: Joints whose displacement from rest is exaggerated in the picture.
LATERAL_JOINTS = ("x_c", "theta", "shoe_1", "shoe_2", "shoe_3", "shoe_4", "tyre_1", "tyre_2", "tyre_3", "tyre_4")
CAMERAS = ("container",) + tuple(f"shoe_{i}" for i in SHOES)
#: Share of a panel's height given to the 3D view (the rest holds the acceleration trace).
VIEW_SHARE = 0.74
#: Colours that read on the dark shaft: shoes orange, roller rims light steel, guides brown.
_COLOURS = {"shoe_{}_arm": (0.95, 0.55, 0.12, 1.0), "roller_{}_visual": (0.78, 0.8, 0.85, 1.0)}


#: A .gif's frames are at most this many per second: its delays are whole hundredths of a second, and
#: common viewers (browsers) show a delay under 20 ms as 100 ms.
GIF_MAX_FPS = 50.0
#: Memory the frames may take (RGB, held until the file is written): 2 GB.
MAX_FRAME_BYTES = 2e9


def frame_ticks(fps: float, config: Config, t_start: float, t_end: float, gif: bool) -> int:
    """Control ticks between frames for ``fps`` (the frames land on ticks: the run keeps no state between
    them), or ``ParameterError`` naming fps, its unit and the bounds for this run and file."""
    dt = config.scenario.control_period
    window = t_end - t_start
    top = min(1.0 / dt, GIF_MAX_FPS) if gif else 1.0 / dt
    low = 2.0 / window if window > 0 else math.inf
    if not (math.isfinite(fps) and low <= fps <= top * (1 + 1e-9)):
        why_top = (f"{GIF_MAX_FPS:g} for a .gif (its delays are whole hundredths of a second; viewers show delays "
                   "under 20 ms at 100 ms; an .mp4 takes more)" if gif and top == GIF_MAX_FPS else
                   f"{top:g} (one frame per {dt:g} s control tick: the run keeps no state between ticks)")
        raise ParameterError(f"fps = {fps} frames/s is invalid: allowed {low:.3g} (two frames in the rendered "
                             f"{t_start:.2f}-{t_end:.2f} s) to {why_top}")
    every = max(1, round(1.0 / (fps * dt)))
    if gif:  # a delay of whole hundredths, at least two: the .gif then plays at the rate it reports
        every = max(1, round(max(2, round(every * dt / 0.01)) * 0.01 / dt))
    return every


def record_frames(config: Config, controller: str, every: int, t_start: float, t_end: float):
    """Run the co-simulation and keep qpos every ``every`` control ticks in the window; returns
    (frame times, qpos rows, plant, result)."""
    from hoist_mj.sim.prototype import Prototype

    dt = config.scenario.control_period
    plant = Prototype(config, scene=True)
    times, rows = [], []

    def keep(k, p):
        t = k * dt
        if k % every == 0 and t_start - 1e-12 <= t <= t_end + 1e-12:
            times.append(t)
            rows.append(p.data.qpos.copy())

    result = loop.run(config, controller, plant, observer=keep)
    return np.array(times), np.array(rows), plant, result


def _check(out: Path, fps, exaggeration, width, height, camera, controllers) -> None:
    if out.suffix.lower() not in (".gif", ".mp4"):
        raise ParameterError(f"out = {str(out)!r} is invalid: allowed a .gif or .mp4 file name")
    for name, value, unit in (("fps", fps, "frames/s"), ("exaggeration", exaggeration, "(dimensionless)"),
                              ("width", width, "px"), ("height", height, "px")):
        if not np.isfinite(value) or value <= 0:
            raise ParameterError(f"{name} = {value} {unit} is invalid: allowed a finite number > 0")
    if camera not in CAMERAS:
        raise ParameterError(f"camera = {camera!r} is invalid: allowed one of {', '.join(CAMERAS)}")
    if not controllers or len(controllers) > 4:
        raise ParameterError(f"controllers = {list(controllers)} is invalid: allowed 1 to 4 names")
    if out.suffix.lower() == ".mp4" and (width % 2 or height % 2):
        raise ParameterError(f"width x height = {width} x {height} px is invalid for .mp4: allowed even numbers")


def _trace(img: Image.Image, t: np.ndarray, acc: np.ndarray, now: float, box: tuple[int, int, int, int],
           a_max: float, label: str) -> None:
    """The acceleration over the window into ``box`` (x0, y0, x1, y1 px), a cursor at ``now``."""
    x0, y0, x1, y1 = box
    draw = ImageDraw.Draw(img)
    draw.rectangle(box, fill=(20, 22, 28))
    mid = 0.5 * (y0 + y1)
    draw.line([(x0, mid), (x1, mid)], fill=(70, 70, 80))
    if len(t) > 1:
        xs = x0 + (t - t[0]) / max(t[-1] - t[0], 1e-12) * (x1 - x0)
        ys = mid - acc / a_max * 0.45 * (y1 - y0)
        shown = t <= now + 1e-12
        if shown.sum() > 1:
            draw.line(list(zip(xs[shown], ys[shown])), fill=(90, 200, 255), width=1)
        xc = x0 + (now - t[0]) / max(t[-1] - t[0], 1e-12) * (x1 - x0)
        draw.line([(xc, y0), (xc, y1)], fill=(255, 210, 80))
    draw.text((x0 + 4, y0 + 2), label, fill=(230, 230, 230))


def render(config: Config, out: str | Path, controller: str = "fuzzy_skyhook", fps: float = 25.0,
           exaggeration: float | None = None, width: int = 1280, height: int = 720,
           t_start: float | None = None, t_end: float | None = None, progress=None,
           controllers: tuple[str, ...] | None = None, camera: str = "container") -> dict:
    """Render the run(s) to ``out`` (.mp4 or .gif); returns what was written.

    Parameters
    ----------
    config : hoist, faults and scenario.
    out : animation file.
    controller : the controller when ``controllers`` is not given.
    fps : frames per second of simulated time (:func:`frame_ticks` bounds it; the frames land on
        control ticks, so the rate written and returned is the nearest one they give).
    exaggeration : lateral factor (default 30 for the container view, 1 when following a shoe).
    width, height : size of the whole frame (px), split between the panels.
    t_start, t_end : window (s); default 0.3 s before the first contact to 1.5 s after the last passage.
    controllers : one panel each, side by side.
    camera : ``"container"`` or ``"shoe_N"`` (the camera follows that shoe's roller).
    """
    names = tuple(controllers) if controllers else (controller,)
    out = check_out_file(out, "--out", (".gif", ".mp4"))
    exaggeration = (30.0 if camera == "container" else 1.0) if exaggeration is None else exaggeration
    _check(out, fps, exaggeration, width, height, camera, names)
    from hoist_mj.model.guide import first_contact_time, passage_time
    t0 = first_contact_time(config.hoist, config.scenario) - 0.3 if t_start is None else t_start
    t1 = passage_time(config.hoist, config.scenario) + 1.5 if t_end is None else t_end
    for name, value in (("t_start", t0), ("t_end", t1)):
        if not math.isfinite(value):
            raise ParameterError(f"{name} = {value} s is invalid: allowed a finite time within the run")
    t0, t1 = max(0.0, t0), min(config.scenario.duration, t1)
    if t1 <= t0:
        raise ParameterError(f"t_end = {t1} s is invalid: allowed a time after t_start ({t0} s), within the "
                             f"{config.scenario.duration:g} s run")
    every = frame_ticks(fps, config, t0, t1, out.suffix.lower() == ".gif")
    fps = 1.0 / (every * config.scenario.control_period)  # the rate the frames really have
    n_frames = int((t1 - t0) * fps) + 1
    need = n_frames * width * height * 3  # the frames are held until the file is written
    if need > MAX_FRAME_BYTES:
        raise ParameterError(f"width x height = {width} x {height} px is invalid for {n_frames} frames: they need "
                             f"{need / 1e9:.1f} GB of memory, allowed up to {MAX_FRAME_BYTES / 1e9:g} GB (lower "
                             "--width/--height or --fps)")
    # An OpenGL context first: a backend that cannot work is reported before the runs.
    open_renderer(mujoco.MjModel.from_xml_string("<mujoco/>"), 2, 2).close()
    runs = [record_frames(config, n, every, t0, t1) for n in names]
    n_frames = len(runs[0][0])
    panel_w = width // len(names)
    view_h = max(2, round(VIEW_SHARE * height))
    a_max = max(1e-9, max(float(np.max(np.abs(r[3]["acc"][(r[3].t >= t0) & (r[3].t <= t1)]))) for r in runs))
    canvases = [Image.new("RGB", (width, height)) for _ in range(n_frames)]
    for p, (name, (times, rows, plant, result)) in enumerate(zip(names, runs)):
        sel = (result.t >= t0 - 1e-12) & (result.t <= t1 + 1e-12)
        t_tr, a_tr = result.t[sel], result["acc"][sel]
        frames = Frames(plant, config, camera, exaggeration, panel_w, view_h)
        try:
            for i, (t, q) in enumerate(zip(times, rows)):
                view = Image.fromarray(frames.draw(q))
                canvas = canvases[i]
                canvas.paste(view, (p * panel_w, 0))
                ImageDraw.Draw(canvas).text((p * panel_w + 8, 8),
                                            f"{name}   t = {t:5.2f} s   lateral x{exaggeration:g}",
                                            fill=(255, 255, 255))
                a_now = float(np.interp(t, t_tr, a_tr))
                _trace(canvas, t_tr, a_tr, t, (p * panel_w + 2, view_h + 2, (p + 1) * panel_w - 3, height - 3),
                       a_max, f"lateral acc. {a_now:+.3f} m/s^2 (scale +-{a_max:.2f})")
                if progress is not None:
                    progress(p * n_frames + i + 1, len(names) * n_frames)
        finally:
            frames.close()
    written, note = out, ""
    if out.suffix.lower() == ".mp4":
        try:
            with atomic_path(out) as tmp:  # never a truncated animation under the final name
                _write_mp4(canvases, tmp, fps)
        except ImportError:
            written = out.with_suffix(".gif")
            note = "imageio-ffmpeg is not installed: wrote a GIF instead (pip install imageio-ffmpeg for MP4)"
    if written.suffix.lower() == ".gif":
        if fps > GIF_MAX_FPS * (1 + 1e-9):  # an .mp4 fallen back to a .gif: keep its delays >= 20 ms
            keep = math.ceil(fps / GIF_MAX_FPS - 1e-9)
            canvases, fps = canvases[::keep], fps / keep
            note += f"; every {keep}th frame kept, {fps:g} fps (a .gif holds at most {GIF_MAX_FPS:g})"
        with atomic_path(written) as tmp:
            canvases[0].save(tmp, save_all=True, append_images=canvases[1:], duration=round(1000 / fps),
                             loop=0)  # >= 20 ms (frame_ticks)
    return {"file": str(written), "frames": len(canvases), "fps": fps, "t_start_s": float(runs[0][0][0]),
            "t_end_s": float(runs[0][0][-1]), "exaggeration": exaggeration, "controllers": list(names),
            "camera": camera, "size_px": [width, height], "note": note}


class Frames:
    """Pictures of a prototype (built with ``scene=True``) at given joint positions, as :func:`render` draws them.

    The lateral joints (:data:`LATERAL_JOINTS`) are exaggerated about the rest
    pose by ``exaggeration``; the camera frames the container (``"container"``)
    or follows a roller (``"shoe_N"``).  ``draw(qpos)`` returns an RGB image
    (``height`` x ``width`` x 3, uint8); ``close()`` frees the OpenGL context.
    Needs an offscreen OpenGL backend (``MUJOCO_GL``, :mod:`hoist_mj.views.gl`).
    """

    def __init__(self, plant, config: Config, camera: str = "container", exaggeration: float = 30.0,
                 width: int = 640, height: int = 480):
        m = plant.model
        for fmt, rgba in _COLOURS.items():
            for i in SHOES:
                m.geom_rgba[m.geom(fmt.format(i)).id] = rgba
        self.plant, self.exaggeration = plant, exaggeration
        self.data = mujoco.MjData(m)
        self.rest = m.key_qpos[m.key("rest").id].copy()
        self.adrs = [int(m.jnt_qposadr[m.joint(j).id]) for j in LATERAL_JOINTS]
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.follow = m.body("container" if camera == "container" else f"roller_{camera.split('_')[1]}").id
        self.on_container = camera == "container"
        cam.distance = 1.6 * config.hoist.container_height if camera == "container" else 2.2
        cam.azimuth, cam.elevation = 90.0, (-5.0 if camera == "container" else 0.0)
        self.camera = cam
        # The offscreen buffer must hold the picture (the model's default is 640 x 480).
        m.vis.global_.offwidth = max(m.vis.global_.offwidth, width)
        m.vis.global_.offheight = max(m.vis.global_.offheight, height)
        self.renderer = open_renderer(m, height, width)

    def draw(self, q: np.ndarray) -> np.ndarray:
        """The picture at joint positions ``q`` (the model's ``qpos``)."""
        m, d, adrs, rest = self.plant.model, self.data, self.adrs, self.rest
        qq = np.array(q, dtype=float)
        qq[adrs] = rest[adrs] + self.exaggeration * (qq[adrs] - rest[adrs])
        d.qpos[:] = qq
        if self.plant.guide_window is not None:  # the guide boxes near the rollers at this height
            self.plant.guide_window.place(float(q[0]))
        mujoco.mj_kinematics(m, d)
        self.camera.lookat[:] = d.xipos[self.follow] if self.on_container else d.xpos[self.follow]
        self.renderer.update_scene(d, camera=self.camera)
        return self.renderer.render()

    def close(self) -> None:
        self.renderer.close()


def _write_mp4(frames, out: Path, fps: float) -> None:
    """H.264 MP4 through imageio-ffmpeg's own ffmpeg (raises ImportError without it)."""
    import imageio_ffmpeg

    w, h = frames[0].size
    writer = imageio_ffmpeg.write_frames(str(out), (w, h), fps=fps, codec="libx264", pix_fmt_out="yuv420p",
                                         macro_block_size=1, ffmpeg_log_level="error")
    writer.send(None)
    try:
        for f in frames:
            writer.send(np.asarray(f, dtype=np.uint8).tobytes())
    finally:
        writer.close()
