"""The prototype's guide faces: fixed boxes for a face of a few flat pieces, else a window of boxes that
follows each roller, rebuilt from the roller-centre envelope every control tick.

A guide face is cut at its edges (a step's riser, an open joint's rims) into
*pieces* (:meth:`hoist_mj.model.faults.GuideProfile.pieces`).  The rollers touch
boxes through explicit ``<pair>`` contacts (unilateral, exact sphere-over-box
geometry, see :mod:`hoist_mj.sim.prototype_model`).

A face of flat pieces only (steps, gaps: a few boxes) is built once, fixed: one
box per piece, its end faces at the edges, so the roller rolls over an edge's
exact corner.  Any other face is a *window*: each roller has a pool of boxes
paired with it alone, one slot per piece within its reach, and before every
control tick (from node height ``z_k`` to ``z_k+1`` of the roller's centre)
:meth:`GuideWindow.place` puts in each slot

* for a flat piece, its box as the fixed build has it (exact);
* for a curved piece, the box whose face is the secant of that piece's envelope
  between the tick's two nodes, moved one roller radius towards the guide and
  cut at the piece's edges: the roller centre runs through the exact envelope
  at both nodes and straight between them -- what the analytic model's
  first-order hold of the same envelope gives its rollers;
* for a curved piece whose contact is on one of its edges at either node (the
  roller rolls over that corner), the box through the exact corner along the
  face's own direction there.

Why, measured (``models/VALIDATION.md``).  The envelope is right for every face
the schema accepts: the roller touches the face where the envelope says,
however short or sharp the fault (over a needle the roller centre circles its
tip).  The earlier window held a polyline of the face in 25 mm chords and
activated the chord under the roller centre: a fault shorter than a chord was
one flat chord (a 5 mm x 20 mm bump gave 0.4 % of its impact), and a fault
shorter than the roller's footprint put the contact far from under the centre.
One box per piece: two boxes touching one roller at once (a seam) are two
near-rigid contacts in parallel, twice as stiff as their time constant allows,
and the rim bounces.  Few boxes: a box costs every physics step whether a
roller is near it or not (~0.08 us per box and pair, MuJoCo 4.0.1).  The
secant's error is the tick's, at most ``Delta^2 |y''| / 8`` between nodes
(``Delta`` the travel in one tick; on a cap ``|y''| <= 1 / R``: 67 um at 9 m/s, 1 ms,
R = 0.15 m); :mod:`hoist_mj.sim.resolution` says where that is large against the fault.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import mujoco
import numpy as np

from hoist_mj.model.faults import Chords, GuideProfile
from hoist_mj.model.faults.profile import piece_middles
from hoist_mj.model.guide import (
    SHOE_SIDES,
    SIDE_SIGN,
    guide_extent,
    guide_profiles,
    shoe_heights,
    tick_envelope,
)
from hoist_mj.model.motion import HoistCycle
from hoist_mj.model.params import Config
from hoist_mj.sim.contact import SHOES

#: Chord length (m) of the polyline that draws a curved face (recordings, exported visual faces).
DRAW_SEGMENT = 0.025
#: Piecewise-flat faces with more boxes than this are built as a window too (cost per box, see above).
MAX_FIXED_CHORDS = 40
#: Where an unused window box waits (m, far below any guide).
_PARK = np.array([0.0, 0.0, -1.0e5])
#: Length (m) a window box runs past the roller's path in a tick, each way: the container's pitch
#: moves a roller's height by ~1 mm off the cycle's (theta ~ 2e-3 rad at ~1 m from the axis).
MARGIN = 0.005
#: Ticks of window boxes computed at once (bounded memory on a long shaft).
CHUNK_TICKS = 1024
#: A contact within this distance (m) of a piece's end is on its edge.
_AT_EDGE = 1e-9


@dataclass(frozen=True)
class FaceBoxes:
    """Box poses of a face's chords: centre (n, 3), quaternion (n, 4), half sizes (n, 3), in the world (m);
    ``at_edge[j]``: chord ``j`` ends at a face edge (a jump in offset or a missing face) on either side."""

    pos: np.ndarray
    quat: np.ndarray
    size: np.ndarray
    z0: np.ndarray
    z1: np.ndarray
    at_edge: np.ndarray
    slope: np.ndarray

    rbound: np.ndarray  # bounding-sphere radius of each box (m)

    def __len__(self) -> int:
        return len(self.z0)


def face_boxes(chords: Chords, side: str, half_span: float, thick: float) -> FaceBoxes:
    """Boxes of thickness ``thick`` (m) whose roller-side faces are the chords of guide ``side``."""
    s = SIDE_SIGN[side]  # +1: the face of A points to +x
    x_rest = -s * half_span
    n = len(chords)
    z0, z1, y0, y1 = (np.asarray(a, dtype=float) for a in (chords.z0, chords.z1, chords.y0, chords.y1))
    smooth_joint = (z1[:-1] == z0[1:]) & (y1[:-1] == y0[1:])  # joint j | j+1 without an edge
    smooth_lo = np.concatenate([[False], smooth_joint])
    smooth_hi = np.concatenate([smooth_joint, [False]])
    pos, quat, size = np.zeros((n, 3)), np.zeros((n, 4)), np.zeros((n, 3))
    for j in range(n):
        xa = x_rest + s * y0[j]
        if y0[j] == y1[j]:
            # flat: an upright box (the same arithmetic as one long guide)
            pos[j] = [xa - s * 0.5 * thick, 0.0, 0.5 * (z0[j] + z1[j])]
            quat[j] = [1.0, 0.0, 0.0, 0.0]
            size[j] = [0.5 * thick, 0.5 * thick, 0.5 * (z1[j] - z0[j])]
            continue
        p, q, sz = tilted_boxes(np.array([z0[j]]), np.array([y0[j]]), np.array([z1[j]]), np.array([y1[j]]),
                                side, half_span, thick)
        pos[j], quat[j], size[j] = p[0], q[0], sz[0]
    at_edge = np.ones(n, dtype=bool) if n < 2 else ~(smooth_lo & smooth_hi)
    slope = (y1 - y0) / np.maximum(z1 - z0, 1e-300)
    return FaceBoxes(pos, quat, size, z0, z1, at_edge, slope, np.linalg.norm(size, axis=1))


def tilted_boxes(z0, y0, z1, y1, side: str, half_span: float, thick: float):
    """Poses (centre (n, 3), quaternion (n, 4), half sizes (n, 3)) of boxes of thickness ``thick`` whose
    roller-side faces run from (z0, y0) to (z1, y1) (height up the shaft, offset into the rollers; m)."""
    s = SIDE_SIGN[side]
    x_rest = -s * half_span
    xa, xb = x_rest + s * y0, x_rest + s * y1
    dx, dz = xb - xa, z1 - z0
    length = np.hypot(dx, dz)
    phi = np.arctan2(dx, dz)  # rotation about +y taking local z onto the face
    n = len(z0)
    pos, quat, size = np.zeros((n, 3)), np.zeros((n, 4)), np.zeros((n, 3))
    # The box lies on the guide's side of its face: local x (cos phi, 0, -sin phi) is the face normal.
    pos[:, 0] = 0.5 * (xa + xb) - s * 0.5 * thick * np.cos(phi)
    pos[:, 2] = 0.5 * (z0 + z1) + s * 0.5 * thick * np.sin(phi)
    quat[:, 0], quat[:, 2] = np.cos(0.5 * phi), np.sin(0.5 * phi)
    size[:, 0] = size[:, 1] = 0.5 * thick
    size[:, 2] = 0.5 * length
    return pos, quat, size


@dataclass(frozen=True)
class Piece:
    """A stretch of face between two edges, ``lo`` to ``hi`` (m; +-inf at the guide's ends).

    ``flat``: one constant offset ``level`` (m) all along.  ``corner_lo`` / ``corner_hi``: the face's
    offset (m) and slope (m/m) at that end, from inside the piece (``None`` at an open end).
    """

    lo: float
    hi: float
    flat: bool
    level: float
    corner_lo: tuple[float, float] | None
    corner_hi: tuple[float, float] | None


def face_pieces(prof: GuideProfile) -> tuple[Piece, ...]:
    """The pieces of a guide face (:meth:`GuideProfile.pieces`) with what the window needs of each."""
    bounds = prof.pieces()
    if not bounds:
        return ()
    lo, hi = np.array([b[0] for b in bounds]), np.array([b[1] for b in bounds])
    flat = np.array([prof.is_flat(a, b) for a, b in bounds], dtype=bool)
    fin_lo, fin_hi = np.isfinite(lo), np.isfinite(hi)
    eps = np.where(fin_lo & fin_hi, np.minimum(1e-6, 0.25 * (hi - lo)), 1e-6)
    zl, zh = np.where(fin_lo, lo, 0.0), np.where(fin_hi, hi, 0.0)
    # One-sided values and slopes of the face at each end, from inside the piece.
    right = prof.offset(np.concatenate([piece_middles(lo, hi), zl, zl + eps, zh - eps]))
    level, y_lo, y_lo2, y_hi1 = np.split(right, 4)
    y_hi = prof.offset(zh, left=True)
    s_lo = np.where(flat, 0.0, (y_lo2 - y_lo) / eps)
    s_hi = np.where(flat, 0.0, (y_hi - y_hi1) / eps)
    return tuple(Piece(float(lo[k]), float(hi[k]), bool(flat[k]), float(level[k]),
                       (float(y_lo[k]), float(s_lo[k])) if fin_lo[k] else None,
                       (float(y_hi[k]), float(s_hi[k])) if fin_hi[k] else None) for k in range(len(bounds)))


@dataclass(frozen=True)
class _PieceArrays:
    """The pieces of one guide as arrays (``nan`` for an open end's corner)."""

    lo: np.ndarray
    hi: np.ndarray
    flat: np.ndarray
    lo_y: np.ndarray
    lo_slope: np.ndarray
    hi_y: np.ndarray
    hi_slope: np.ndarray

    @classmethod
    def of(cls, pieces: tuple[Piece, ...]) -> _PieceArrays:
        nan = (np.nan, np.nan)
        return cls(np.array([p.lo for p in pieces]), np.array([p.hi for p in pieces]),
                   np.array([p.flat for p in pieces], dtype=bool),
                   *(np.array([(p.corner_lo or nan)[i] for p in pieces]) for i in (0, 1)),
                   *(np.array([(p.corner_hi or nan)[i] for p in pieces]) for i in (0, 1)))


@dataclass(frozen=True)
class FaceLayout:
    """How each guide is built: fixed boxes (per side) or a window over its pieces, and the pool size."""

    boxes: dict[str, FaceBoxes]
    windowed: dict[str, bool]
    pieces: dict[str, tuple[Piece, ...]]
    slots: dict[str, int]
    reach: float
    extent: tuple[float, float]  # heights (m) the guides cover for the run


def face_layout(config: Config) -> FaceLayout:
    """The faces of both guides for ``config``: fixed boxes where every piece is flat and there are few."""
    return _face_layout(config, MAX_FIXED_CHORDS)


@functools.lru_cache(maxsize=8)
def _face_layout(config: Config, max_fixed: int) -> FaceLayout:
    hoist, _, scenario = config
    R = hoist.roller_radius
    z_lo, z_hi = guide_extent(config)
    profs = guide_profiles(hoist, scenario)
    v_max = HoistCycle(scenario).max_speed
    reach = R + v_max * scenario.control_period + MARGIN
    boxes, windowed, pieces, slots = {}, {}, {}, {}
    for side in ("A", "B"):
        prof = profs[side]
        curved = any(not f.piecewise_flat for _, f in prof.faults)
        fixed = None if curved else face_boxes(prof.chords(z_lo, z_hi, DRAW_SEGMENT), side, 0.5 * hoist.guide_span, R)
        windowed[side] = fixed is None or len(fixed) > max_fixed
        boxes[side] = fixed
        pieces[side] = face_pieces(prof) if windowed[side] else ()
        slots[side] = _pool_size(pieces[side], reach) if windowed[side] else 0
    return FaceLayout(boxes, windowed, pieces, slots, reach, (z_lo, z_hi))


def _pool_size(pieces: tuple[Piece, ...], reach: float) -> int:
    """Most pieces a roller's reach (2 * reach long) can overlap at once."""
    lo = np.array([p.lo for p in pieces])
    hi = np.array([p.hi for p in pieces])
    most = 1
    for i in range(len(pieces)):
        # A window starting just below the top of piece i.
        most = max(most, int(np.sum((hi > hi[i] - 1e-12) & (lo < hi[i] + 2.0 * reach))))
    return most


def window_geom(side: str, shoe: int, slot: int) -> str:
    return f"guide_{side.lower()}_w{shoe}_{slot}"


def fixed_geom(side: str, j: int) -> str:
    return f"guide_{side.lower()}" if j == 0 else f"guide_{side.lower()}_{j}"


@dataclass
class _Roller:
    shoe: int      # 1..4
    side: str
    dz: float      # roller height relative to the centre of mass (m)
    first: int     # its first slot in the window's arrays
    slots: int


@dataclass
class _Poses:
    """Window geom poses for a run of ticks: arrays (ticks, geoms, ...)."""

    pos: np.ndarray
    quat: np.ndarray
    size: np.ndarray
    rbound: np.ndarray
    aabb: np.ndarray

    def at(self, i: int) -> tuple[np.ndarray, ...]:
        return self.pos[i], self.quat[i], self.size[i], self.rbound[i], self.aabb[i]

    def same_size(self) -> np.ndarray:
        """Per tick, whether every geom's size is the previous tick's (the first tick: False)."""
        same = np.zeros(len(self.size), dtype=bool)
        same[1:] = np.all(self.size[1:] == self.size[:-1], axis=(1, 2))
        return same


class GuideWindow:
    """Moves each roller's pool of boxes along its guide (see the module docstring)."""

    def __init__(self, model: mujoco.MjModel, config: Config, layout: FaceLayout):
        self.model = model
        self.layout = layout
        hoist, _, scenario = config
        self.R = hoist.roller_radius
        self.half_span = 0.5 * hoist.guide_span
        self.profiles = guide_profiles(hoist, scenario)
        self.rollers: list[_Roller] = []
        ids: list[int] = []
        for i, side, dz in zip(SHOES, SHOE_SIDES, shoe_heights(hoist)):
            if not layout.windowed[side]:
                continue
            K = layout.slots[side]
            self.rollers.append(_Roller(i, side, float(dz), len(ids), K))
            ids += [model.geom(window_geom(side, i, k)).id for k in range(K)]
        self.ids = np.array(ids, dtype=int)
        # The compiler marks a box built upright as sharing its body's orientation, and
        # kinematics then ignores geom_quat: these boxes get their pose at run time.
        model.geom_sameframe[self.ids] = 0
        contiguous = len(ids) > 0 and np.array_equal(self.ids, np.arange(ids[0], ids[0] + len(ids)))
        self._sel = slice(ids[0], ids[0] + len(ids)) if contiguous else self.ids
        self.dt = scenario.control_period
        # Long enough for a tick's travel along the steepest roller path (a slope of 1 is a 45 degree
        # climb: a step of the roller's radius) and the margin either way.
        self.box_length = 2.0 * (math.sqrt(2.0) * HoistCycle(scenario).max_speed * self.dt + MARGIN)
        # The container's height at every tick node (the hoist drive tracks this law).
        self.z_nodes = HoistCycle(scenario).height(np.arange(scenario.n_ticks + 2) * self.dt)
        self._static = {side: self._static_boxes(side) for side in ("A", "B") if layout.windowed[side]}
        self._pieces = {side: _PieceArrays.of(layout.pieces[side]) for side in ("A", "B") if layout.windowed[side]}
        self._ticks = tick_envelope(hoist, scenario)
        self._chunk_k0 = -1
        self._chunk: _Poses | None = None
        self._same_size = np.zeros(0, dtype=bool)
        self._last_tick: int | None = None
        # The model's arrays, fetched once (each attribute access builds a new array view).
        self._arrays = (model.geom_pos, model.geom_quat, model.geom_size, model.geom_rbound, model.geom_aabb)

    def __bool__(self) -> bool:
        return bool(self.rollers)

    # -- placing -----------------------------------------------------------
    def place(self, z_cm: float, tick: int | None = None) -> None:
        """Put into each roller's pool the boxes of the pieces within its reach for the control tick ``tick``
        (container centre at height ``z_cm``, m).  Without a tick (or off the hoisting cycle by more than
        1 mm) the boxes are built for this height and the roller standing still."""
        if not self.rollers:
            return
        if tick is not None and 0 <= tick < len(self.z_nodes) - 1 and abs(z_cm - self.z_nodes[tick]) < 1e-3:
            k0 = tick - tick % CHUNK_TICKS
            if k0 != self._chunk_k0:
                self._chunk = self._poses(k0, min(k0 + CHUNK_TICKS, len(self.z_nodes) - 1))
                self._same_size = self._chunk.same_size()
                self._chunk_k0 = k0
                self._last_tick = None
            i = tick - k0
            c = self._chunk
            sel, arrays = self._sel, self._arrays
            arrays[0][sel] = c.pos[i]
            arrays[1][sel] = c.quat[i]
            if not (self._last_tick == tick - 1 and self._same_size[i]):
                arrays[2][sel], arrays[3][sel], arrays[4][sel, 3:] = c.size[i], c.rbound[i], c.aabb[i]
            self._last_tick = tick
        else:
            self._write(*self._poses_at(np.array([z_cm]), np.array([z_cm])).at(0), True)
            self._last_tick = None

    def _write(self, pos, quat, size, rbound, aabb, sizes: bool) -> None:
        sel, (g_pos, g_quat, g_size, g_rbound, g_aabb) = self._sel, self._arrays
        g_pos[sel] = pos
        g_quat[sel] = quat
        if sizes:
            g_size[sel] = size
            g_rbound[sel] = rbound
            g_aabb[sel, 3:] = aabb

    def poses_at_tick(self, tick: int) -> _Poses:
        """Window box poses (one row per slot) for control tick ``tick``."""
        return self._poses(tick, tick + 1)

    # -- building ----------------------------------------------------------
    def _static_boxes(self, side: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Boxes of the flat pieces of ``side`` (exact, the fixed build's arithmetic); curved pieces: zeros."""
        pieces = self.layout.pieces[side]
        n = len(pieces)
        pos, quat, size = np.zeros((n, 3)), np.zeros((n, 4)), np.zeros((n, 3))
        z_lo, z_hi = self.layout.extent
        for j, p in enumerate(pieces):
            if not p.flat:
                continue
            a, b = max(p.lo, z_lo), min(p.hi, z_hi)
            fb = face_boxes(Chords(np.array([a]), np.array([p.level]), np.array([b]), np.array([p.level])),
                            side, self.half_span, self.R)
            pos[j], quat[j], size[j] = fb.pos[0], fb.quat[0], fb.size[0]
        return pos, quat, size

    def _poses(self, k0: int, k1: int) -> _Poses:
        """Window geom poses for ticks ``k0`` to ``k1 - 1``."""
        return self._poses_at(self.z_nodes[k0:k1], self.z_nodes[k0 + 1:k1 + 1], k0)

    def _poses_at(self, zc_s: np.ndarray, zc_e: np.ndarray, k0: int | None = None) -> _Poses:
        """Window box poses for ticks whose container centre runs from ``zc_s`` to ``zc_e`` (m); ``k0``: the
        first is control tick ``k0`` of the run (its roller paths are known), else heights off the cycle."""
        T, G = len(zc_s), len(self.ids)
        R = self.R
        pos = np.tile(_PARK, (T, G, 1))
        quat = np.zeros((T, G, 4))
        quat[:, :, 0] = 1.0
        size = np.full((T, G, 3), 0.5 * R)
        for r in self.rollers:
            pc = self._pieces[r.side]
            zs, ze = zc_s + r.dz, zc_e + r.dz
            path_lo = np.minimum(zs, ze) - R - MARGIN
            path_hi = np.maximum(zs, ze) + R + MARGIN
            near = np.nonzero((pc.lo < path_hi.max()) & (pc.hi > path_lo.min()))[0]
            # Every (tick, piece) pair in reach.
            ticks, js = [], []
            for j in near:
                t = np.nonzero((pc.lo[j] < path_hi) & (pc.hi[j] > path_lo))[0]
                ticks.append(t)
                js.append(np.full(len(t), j))
            if not ticks:
                continue
            t, j = np.concatenate(ticks), np.concatenate(js)
            slot = r.first + j % r.slots
            if len(np.unique(t * G + slot)) < len(t):
                raise RuntimeError(f"guide window: more than {r.slots} pieces of guide {r.side} within reach "
                                   "of a roller")
            flat = pc.flat[j]
            st_pos, st_quat, st_size = self._static[r.side]
            tf, jf, sf = t[flat], j[flat], slot[flat]
            pos[tf, sf], quat[tf, sf], size[tf, sf] = st_pos[jf], st_quat[jf], st_size[jf]
            tc, jc, sc = t[~flat], j[~flat], slot[~flat]
            if len(tc):
                nodes = None if k0 is None else k0 + tc
                ok, bp, bq, bs = self._curved(r.side, pc, jc, zs[tc], ze[tc], nodes, r.shoe - 1)
                pos[tc[ok], sc[ok]], quat[tc[ok], sc[ok]], size[tc[ok], sc[ok]] = bp[ok], bq[ok], bs[ok]
        rbound = np.linalg.norm(size, axis=2)
        aabb = size
        return _Poses(pos, quat, size, rbound, aabb)

    def _node_contact(self, side: str, roller: int | None, z: np.ndarray, node: np.ndarray | None,
                      lo: np.ndarray, hi: np.ndarray, n_pieces: int, j: np.ndarray):
        """The envelope of piece ``j`` (bounds ``lo``, ``hi``) and the contact offset (m) at roller-centre
        heights ``z``: at a tick node far from every edge the whole face's (one piece within reach, from
        :func:`hoist_mj.model.guide.tick_envelope`), else the piece's own, each (node, piece) once."""
        y, u = np.full(len(z), -np.inf), np.zeros(len(z))
        R = self.R
        # Whole: the piece holds every face point within R of the node (the whole face's envelope is the
        # piece's); apart: it holds none (no contact); else it meets another piece within R: its own.
        whole = (lo <= z - R) & (z + R <= hi)
        apart = (hi <= z - R) | (z + R <= lo)
        near = ~whole & ~apart
        if node is None:
            near |= whole
        else:
            y_t, s_t = self._ticks
            s = s_t[node[whole], roller]
            y[whole] = y_t[node[whole], roller]
            u[whole] = R * s / np.sqrt(1.0 + s * s)
        if near.any():
            key = (node[near] if node is not None else np.arange(int(near.sum()))) * n_pieces + j[near]
            _, first, back = np.unique(key, return_index=True, return_inverse=True)
            zz = z[near][first]
            yy, uu = self.profiles[side].contact(zz, within=(lo[near][first], hi[near][first]))
            y[near], u[near] = yy[back], uu[back]
        return y, u

    def _curved(self, side: str, pc: _PieceArrays, j: np.ndarray, zs: np.ndarray, ze: np.ndarray,
                node: np.ndarray | None, roller: int | None):
        """Per (tick, curved piece ``j``) pair, roller centre from ``zs`` to ``ze`` (m): whether the piece
        gets a box, and its pose: the face one radius off the secant of the piece's envelope (a tangent with
        one node in reach), or through the piece's corner where the roller's contact is on it."""
        R = self.R
        n = len(zs)
        lo, hi = pc.lo[j], pc.hi[j]
        # Without tick nodes (a height given directly: the renderer, the export) each piece's own envelope.
        nodes = None if node is None else np.concatenate([node, node + 1])
        y, u = self._node_contact(side, roller, np.concatenate([zs, ze]), nodes,
                                  np.concatenate([lo, lo]), np.concatenate([hi, hi]), len(pc.lo),
                                  np.concatenate([j, j]))
        ys, ye, us, ue = y[:n], y[n:], u[:n], u[n:]
        in_s, in_e = np.isfinite(ys), np.isfinite(ye)
        ys, ye = np.where(in_s, ys, 0.0), np.where(in_e, ye, 0.0)  # -inf: no face of the piece within R
        foot_s, foot_e = zs + us, ze + ue
        at_lo = np.isfinite(lo) & ((in_s & (foot_s <= lo + _AT_EDGE)) | (in_e & (foot_e <= lo + _AT_EDGE)))
        at_hi = np.isfinite(hi) & ((in_s & (foot_s >= hi - _AT_EDGE)) | (in_e & (foot_e >= hi - _AT_EDGE)))
        both = in_s & in_e
        travel = np.hypot(ze - zs, np.where(both, ye - ys, 0.0))
        # The face segment of each box, (z0, y0) to (z1, y1), in (height, offset into the roller).
        ya = np.where(in_s, ys, ye)
        za = np.where(in_s, zs, ze)
        ua = np.where(in_s, us, ue)
        secant = both & (np.abs(ze - zs) > 1e-12)
        dz = np.where(secant, ze - zs, 1.0)
        dy = np.where(secant, ye - ys, ua / np.sqrt(np.clip(R * R - ua * ua, 1e-300, None)))
        norm = np.hypot(dz, dy)
        tz, ty = dz / norm, dy / norm
        nz, ny = -ty, tz  # normal towards the roller
        fz, fy = za - R * nz, ya + R - R * ny  # foot of the first node's centre on the box face
        # One length for every box of the run (its size then changes only where a box is cut at an edge,
        # and a tick writes poses only), centred on the tick's path: the secant's middle, or the node.
        half = 0.5 * self.box_length
        mid = np.where(secant, 0.5 * travel, 0.0)
        z0, y0 = fz + (mid - half) * tz, fy + (mid - half) * ty
        z1, y1 = fz + (mid + half) * tz, fy + (mid + half) * ty
        # Over a corner: the box through it along the face there, into the piece.
        for hit, zc, yc, slope, direction in ((at_lo & ~at_hi, lo, pc.lo_y[j], pc.lo_slope[j], 1.0),
                                              (at_hi, hi, pc.hi_y[j], pc.hi_slope[j], -1.0)):
            if not hit.any():
                continue
            k = 1.0 / np.hypot(1.0, slope[hit])
            cz, cy = direction * k, direction * slope[hit] * k
            z0[hit], y0[hit] = zc[hit], yc[hit]
            z1[hit], y1[hit] = zc[hit] + self.box_length * cz, yc[hit] + self.box_length * cy
        # Cut at the piece's edges (a box that runs past an edge would carry the roller over it).
        keep = (in_s | in_e) & (np.maximum(z0, z1) > lo) & (np.minimum(z0, z1) < hi)
        for lim, below in ((lo, True), (hi, False)):
            for za_, ya_, zb_, yb_ in ((z0, y0, z1, y1), (z1, y1, z0, y0)):
                bad = ((za_ < lim) if below else (za_ > lim)) & keep & (zb_ != za_) & np.isfinite(lim)
                w = (lim[bad] - za_[bad]) / (zb_[bad] - za_[bad])
                ya_[bad] = ya_[bad] + w * (yb_[bad] - ya_[bad])
                za_[bad] = lim[bad]
        # The box's face runs up the shaft (its normal then points to the roller).
        order = z1 < z0
        z0, z1 = np.where(order, z1, z0), np.where(order, z0, z1)
        y0, y1 = np.where(order, y1, y0), np.where(order, y0, y1)
        keep &= z1 > z0
        pos, quat, size = tilted_boxes(z0, y0, z1, y1, side, self.half_span, R)
        return keep, pos, quat, size
