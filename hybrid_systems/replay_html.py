"""A self-contained HTML replay of a run: one file, no server, no network.

``write_replay_html`` writes a single HTML file that any browser opens from
disk. It replays the run from its signals (the DataFrame of
``runner.signals_frame``):

- the arm as its kinematic chain: the origin of every joint's child frame
  of the arm's model instance (chain order) and the TCP frame, computed here
  with the plant's forward kinematics for every frame, joined by thick lines;
- the environment as boxes (``ReplayBox``), optionally moving in z per frame
  (the plate of a guided spring);
- the TCP path so far as a trail, and the reference path dashed;
- a time slider, play/pause, playback speed; mouse drag orbits, the wheel
  zooms (a small perspective projection on a 2D canvas, no libraries);
- beside it, the contact force z and the measured force z over time with a
  cursor at the current time.

The data is embedded as JSON: at most ``max_frames`` frames (evenly
decimated, first and last row kept), positions as integers of 0.1 mm,
forces of 1 mN, times of 0.1 ms. Layout of the JSON and the controls:
docs/replay.md.
"""

from __future__ import annotations

import html
import json
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Sequence

import numpy as np
from pydrake.geometry import Box

from hybrid_systems.environments.native import NativeEnvironment

__all__ = ["ReplayBox", "arm_chain", "box_from_geometry", "decimation_indices",
           "plate_offset_from_tcp", "replay_data", "station_environment_boxes",
           "write_replay_html",
           "POSITION_UNIT_M", "FORCE_UNIT_N", "TIME_UNIT_S"]

# Quanta of the embedded integers.
POSITION_UNIT_M = 1e-4
FORCE_UNIT_N = 1e-3
TIME_UNIT_S = 1e-4
# Version of the embedded JSON layout (docs/replay.md).
DATA_VERSION = 1

DEFAULT_FORCE_COLUMNS = ("contact_force_z_N", "force_z_N")


@dataclass(frozen=True)
class ReplayBox:
    """A box of the environment, drawn translucent.

    ``center_m``: centre in W, m (3). ``size_m``: edge lengths along the
    box's own x, y, z, m (3, > 0). ``R``: rotation R_WB (3x3 array-like or
    a pydrake RotationMatrix), None for identity. ``color``: a CSS colour.
    ``z_offset_column``: name of a signals column (m) added to the centre's
    z in every frame (a guided spring's plate moving on its guide), None for
    a fixed box. ``label``: shown in the legend.
    """

    center_m: Sequence[float]
    size_m: Sequence[float]
    R: Optional[object] = None
    color: str = "#8f9bb3"
    z_offset_column: Optional[str] = None
    label: str = ""


def _box_rotation(R):
    if R is None:
        return np.eye(3)
    if hasattr(R, "matrix"):
        R = R.matrix()
    R = np.asarray(R, dtype=float)
    if R.shape != (3, 3) or not np.all(np.isfinite(R)):
        raise ValueError(f"ReplayBox.R must be a finite 3x3 rotation; got shape {R.shape}")
    if not np.allclose(R.T @ R, np.eye(3), atol=1e-6) or np.linalg.det(R) <= 0:
        raise ValueError("ReplayBox.R must be a rotation matrix (orthonormal, det +1)")
    return R


def _vector3(values, what):
    v = np.asarray(values, dtype=float).reshape(-1)
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise ValueError(f"{what} must be 3 finite numbers; got {values!r}")
    return v


def arm_chain(plant, model_instance, tcp_frame: str = "tcp"):
    """The frames drawn for the arm: (names, frames, parents).

    Every joint of ``model_instance`` contributes the origin of its child
    frame, ordered by the depth of the child body in the tree (chain order
    for a serial arm); the frame ``tcp_frame`` comes last. ``parents[i]`` is
    the index of the point drawn joined to point i (the joint whose child
    body is the parent body of joint i; for the TCP, the joint whose child
    body carries the frame), or -1.
    """
    all_joints = [plant.get_joint(i) for i in plant.GetJointIndices()]
    by_child = {j.child_body().index(): j for j in all_joints}
    world = plant.world_body().index()

    def depth(body_index):
        d, seen = 0, set()
        while body_index != world and body_index in by_child and body_index not in seen:
            seen.add(body_index)
            body_index = by_child[body_index].parent_body().index()
            d += 1
        return d

    joints = [plant.get_joint(i) for i in plant.GetJointIndices(model_instance)]
    joints.sort(key=lambda j: (depth(j.child_body().index()), int(j.index())))
    point_of_body = {}
    names, frames, parents = [], [], []
    for j in joints:
        parents.append(point_of_body.get(j.parent_body().index(), -1))
        point_of_body[j.child_body().index()] = len(names)
        names.append(j.name())
        frames.append(j.frame_on_child())
    tcp = plant.GetFrameByName(tcp_frame, model_instance)
    parents.append(point_of_body.get(tcp.body().index(), -1))
    names.append(tcp_frame)
    frames.append(tcp)
    return names, frames, parents


def decimation_indices(count: int, max_frames: int) -> np.ndarray:
    """Row indices kept: all rows, or ``max_frames`` evenly spaced ones
    (the first and the last row included)."""
    if max_frames < 1:
        raise ValueError(f"max_frames must be >= 1; got {max_frames}")
    if count <= max_frames:
        return np.arange(count)
    if max_frames == 1:
        return np.array([0])
    return np.unique(np.rint(np.linspace(0, count - 1, max_frames)).astype(int))


def _quantize(values, unit):
    """Integers of ``unit``; None where not finite."""
    a = np.asarray(values, dtype=float)
    out = []
    for v in a.reshape(-1):
        out.append(int(round(v / unit)) if math.isfinite(v) else None)
    return out


def replay_data(*, signals, plant, model_instance, environment_boxes=(), title: str = "",
                max_frames: int = 2000, tcp_frame: str = "tcp",
                force_columns: Sequence[str] = DEFAULT_FORCE_COLUMNS) -> dict:
    """The dictionary ``write_replay_html`` embeds as JSON (layout: docs/replay.md).

    ``signals`` needs ``time_s`` and ``q_0`` ... ``q_{n-1}`` (n positions of
    ``model_instance``); rows whose q is not finite are left out. Optional:
    ``tcp_ref_{x,y,z}_m``, ``mode``, the ``force_columns``, and every
    box's ``z_offset_column`` (required when named).
    """
    n = plant.num_positions(model_instance)
    q_cols = [f"q_{i}" for i in range(n)]
    missing = [c for c in ["time_s"] + q_cols if c not in signals]
    boxes = list(environment_boxes)
    missing += [b.z_offset_column for b in boxes
                if b.z_offset_column is not None and b.z_offset_column not in signals]
    if missing:
        raise ValueError(f"signals lack the columns {missing}")
    q_all = np.asarray(signals[q_cols].to_numpy(dtype=float)).reshape(-1, n)
    t_all = np.asarray(signals["time_s"].to_numpy(dtype=float))
    usable = np.flatnonzero(np.all(np.isfinite(q_all), axis=1) & np.isfinite(t_all))
    rows = usable[decimation_indices(usable.size, max_frames)]

    names, frames, parents = arm_chain(plant, model_instance, tcp_frame)
    context = plant.CreateDefaultContext()
    world = plant.world_frame()
    points = []
    for k in rows:
        plant.SetPositions(context, model_instance, q_all[k])
        xyz = np.concatenate([plant.CalcRelativeTransform(context, world, f).translation()
                              for f in frames])
        points.append(_quantize(xyz, POSITION_UNIT_M))

    def column(name):
        return signals[name].to_numpy(dtype=float)[rows]

    ref_cols = [f"tcp_ref_{a}_m" for a in "xyz"]
    reference = None
    if all(c in signals for c in ref_cols):
        ref = np.stack([column(c) for c in ref_cols], axis=1)
        reference = [None if not np.all(np.isfinite(r)) else _quantize(r, POSITION_UNIT_M)
                     for r in ref]
    mode = None
    if "mode" in signals:
        mode = [1 if (math.isfinite(v) and v > 0.5) else 0 for v in column("mode")]
    forces = [{"name": c, "values": _quantize(column(c), FORCE_UNIT_N)}
              for c in force_columns if c in signals]
    box_data = []
    for b in boxes:
        size = _vector3(b.size_m, "ReplayBox.size_m")
        if np.any(size <= 0):
            raise ValueError(f"ReplayBox.size_m must be > 0; got {b.size_m!r}")
        box_data.append({
            "center": _quantize(_vector3(b.center_m, "ReplayBox.center_m"), POSITION_UNIT_M),
            "size": _quantize(size, POSITION_UNIT_M),
            "R": [round(float(v), 6) for v in _box_rotation(b.R).reshape(-1)],
            "color": str(b.color),
            "label": str(b.label),
            "dz": (_quantize(column(b.z_offset_column), POSITION_UNIT_M)
                   if b.z_offset_column is not None else None),
        })
    return {
        "version": DATA_VERSION,
        "title": str(title),
        "units": {"position_m": POSITION_UNIT_M, "force_N": FORCE_UNIT_N,
                  "time_s": TIME_UNIT_S},
        "source_rows": int(len(t_all)),
        "names": names,
        "parents": parents,
        "tcp_index": len(names) - 1,
        "t": _quantize(t_all[rows], TIME_UNIT_S),
        "points": points,
        "reference": reference,
        "mode": mode,
        "forces": forces,
        "boxes": box_data,
    }


def _json_for_script(data) -> str:
    """Compact JSON safe inside <script>: no '<' (so no '</script>')."""
    text = json.dumps(data, separators=(",", ":"), allow_nan=False, ensure_ascii=True)
    return text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")


def write_replay_html(path, *, signals, plant, model_instance, environment_boxes=(),
                      title: str = "", max_frames: int = 2000, tcp_frame: str = "tcp",
                      force_columns: Sequence[str] = DEFAULT_FORCE_COLUMNS) -> Path:
    """Writes the self-contained replay of a run to ``path``; returns the Path.

    ``plant``: a finalized MultibodyPlant holding the arm (the station's
    plant or ``robots.robot_plant``'s); ``model_instance``: the arm's model
    instance; ``signals``: the run's signals DataFrame; ``environment_boxes``:
    ReplayBox items; ``max_frames``: frames kept at most (even decimation).
    Raises ValueError for missing columns or malformed boxes.
    """
    data = replay_data(signals=signals, plant=plant, model_instance=model_instance,
                       environment_boxes=environment_boxes, title=title,
                       max_frames=max_frames, tcp_frame=tcp_frame, force_columns=force_columns)
    parts = {"TITLE": html.escape(title or "hybrid_systems replay"),
             "DATA": _json_for_script(data), "SCRIPT": _SCRIPT}
    page = re.sub(r"@@(TITLE|DATA|SCRIPT)@@", lambda m: parts[m.group(1)], _PAGE)
    path = Path(path)
    path.write_text(page, encoding="utf-8")
    return path


def box_from_geometry(plant, scene_graph, geometry_id, *, color: str = "#8f9bb3",
                      z_offset_column: Optional[str] = None, label: str = "") -> ReplayBox:
    """A ReplayBox for a registered Box geometry at the plant's default context
    (e.g. ``station.native_env.geometry_id``: the plate at rest, or the wall)."""
    inspector = scene_graph.model_inspector()
    shape = inspector.GetShape(geometry_id)
    if not isinstance(shape, Box):
        raise ValueError(f"geometry {geometry_id} is a {type(shape).__name__}, not a Box")
    body = plant.GetBodyFromFrameId(inspector.GetFrameId(geometry_id))
    context = plant.CreateDefaultContext()
    X_WG = body.EvalPoseInWorld(context) @ inspector.GetPoseInFrame(geometry_id)
    return ReplayBox(center_m=X_WG.translation(), size_m=[shape.width(), shape.depth(),
                                                          shape.height()],
                     R=X_WG.rotation().matrix(), color=color,
                     z_offset_column=z_offset_column, label=label)


def station_environment_boxes(station, signals, *, color: str = "#8f9bb3",
                              offset_column: str = "plate_dz_m"):
    """(boxes, signals) for a station's native environment, ready for write_replay_html.

    The wall, fixed; or the guided spring's plate, moving by
    ``plate_offset_from_tcp`` in a column ``offset_column`` added to a copy
    of ``signals``. FMU environments have no geometry in the plant: no box.
    """
    env = getattr(station, "systems", {}).get("environment")
    if not isinstance(env, NativeEnvironment):
        return [], signals
    if env.name == "guided_spring":
        signals = signals.assign(**{offset_column: plate_offset_from_tcp(
            signals, float(env.surface_position_W[2]))})
        return [box_from_geometry(station.plant, station.scene_graph, env.geometry_id,
                                  color=color, z_offset_column=offset_column,
                                  label="plate (guided spring)")], signals
    return [box_from_geometry(station.plant, station.scene_graph, env.geometry_id,
                              color=color, label=env.name)], signals


def plate_offset_from_tcp(signals, surface_z_m: float, *, column: str = "tcp_z_m"):
    """A visual estimate of a guided spring plate's z offset from rest, m, per row:
    ``min(0, tcp_z - surface_z)`` (the tool tip is at the TCP and holds the
    plate down while below its rest height). It ignores the contact's own
    penetration (force / contact stiffness: 0.02 mm at 2 N on 1e5 N/m) and
    the plate's separate motion after the tool leaves it."""
    return np.minimum(0.0, signals[column].to_numpy(dtype=float) - float(surface_z_m))


_PAGE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>@@TITLE@@</title>
<style>
body { margin: 0; padding: 12px; font: 14px system-ui, sans-serif; color: #1d2433;
       background: #f4f5f8; }
h1 { font-size: 17px; font-weight: 600; margin: 0 0 8px 0; }
.main { display: flex; flex-wrap: wrap; gap: 10px; }
canvas { background: #ffffff; border: 1px solid #c9cdd8; border-radius: 4px; display: block; }
#view { flex: 3 1 480px; height: 520px; min-width: 0; cursor: grab; touch-action: none; }
#plot { flex: 2 1 320px; height: 520px; min-width: 0; cursor: crosshair; }
.bar { display: flex; flex-wrap: wrap; align-items: center; gap: 10px; margin-top: 10px; }
#slider { flex: 1 1 300px; }
#readout { font-variant-numeric: tabular-nums; white-space: pre; }
.hint { color: #5b6374; font-size: 12px; margin-top: 6px; }
button, select { font: inherit; }
</style>
</head>
<body>
<h1 id="title">@@TITLE@@</h1>
<div class="main">
<canvas id="view"></canvas>
<canvas id="plot"></canvas>
</div>
<div class="bar">
<button id="play" type="button">Play</button>
<input id="slider" type="range" min="0" max="0" step="1" value="0">
<label>speed <select id="speed">
<option value="0.05">0.05x</option><option value="0.1">0.1x</option>
<option value="0.25">0.25x</option><option value="0.5">0.5x</option>
<option value="1" selected>1x</option><option value="2">2x</option>
<option value="4">4x</option></select></label>
<button id="fit" type="button">Whole arm</button>
<button id="follow" type="button">Follow TCP</button>
<span id="readout"></span>
</div>
<div class="hint">Drag to orbit, wheel to zoom, double-click to reset the view;
space plays or pauses, arrow keys step; click the plot to seek.</div>
<script id="replay-data" type="application/json">@@DATA@@</script>
<script>
@@SCRIPT@@
</script>
</body>
</html>
"""

_SCRIPT = r"""
(function () {
  "use strict";
  var D = JSON.parse(document.getElementById("replay-data").textContent);
  var PU = D.units.position_m, FU = D.units.force_N, TU = D.units.time_s;
  var n = D.t.length, tcp = D.tcp_index;
  var T = D.t.map(function (v) { return v * TU; });
  var view = document.getElementById("view"), vc = view.getContext("2d");
  var plot = document.getElementById("plot"), pc = plot.getContext("2d");
  var slider = document.getElementById("slider"), playBtn = document.getElementById("play");
  var speedSel = document.getElementById("speed"), readout = document.getElementById("readout");
  var frame = 0, playing = false, simT = n ? T[0] : 0, lastTs = null, follow = false;
  var cam = { yaw: -2.2, pitch: 0.5, dist: 1, target: [0, 0, 0], fov: 0.8 };
  var FORCE_COLORS = ["#d03030", "#2a62c9", "#2d9c5a", "#9a5bc2"];

  function pt(f, i) { var a = D.points[f]; return [a[3*i]*PU, a[3*i+1]*PU, a[3*i+2]*PU]; }
  function sub(a, b) { return [a[0]-b[0], a[1]-b[1], a[2]-b[2]]; }
  function dot(a, b) { return a[0]*b[0] + a[1]*b[1] + a[2]*b[2]; }
  function cross(a, b) { return [a[1]*b[2]-a[2]*b[1], a[2]*b[0]-a[0]*b[2], a[0]*b[1]-a[1]*b[0]]; }
  function unit(a) { var l = Math.sqrt(dot(a, a)) || 1; return [a[0]/l, a[1]/l, a[2]/l]; }

  function boxCorners(b, f) {
    var c = b.center.map(function (v) { return v * PU; });
    if (b.dz && b.dz[f] !== null) c[2] += b.dz[f] * PU;
    var R = b.R, out = [];
    for (var k = 0; k < 8; k++) {
      var l = [(k & 1 ? 0.5 : -0.5) * b.size[0] * PU, (k & 2 ? 0.5 : -0.5) * b.size[1] * PU,
               (k & 4 ? 0.5 : -0.5) * b.size[2] * PU];
      out.push([c[0] + R[0]*l[0] + R[1]*l[1] + R[2]*l[2],
                c[1] + R[3]*l[0] + R[4]*l[1] + R[5]*l[2],
                c[2] + R[6]*l[0] + R[7]*l[1] + R[8]*l[2]]);
    }
    return out;
  }
  var FACES = [[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4], [1, 3, 7, 5]];

  // Scene bounds (all frames, all boxes): the view's default target and distance.
  var lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
  function grow(p) { for (var i = 0; i < 3; i++) { lo[i] = Math.min(lo[i], p[i]); hi[i] = Math.max(hi[i], p[i]); } }
  for (var f = 0; f < n; f += Math.max(1, Math.floor(n / 50))) {
    for (var i = 0; i < D.names.length; i++) grow(pt(f, i));
  }
  D.boxes.forEach(function (b) { boxCorners(b, 0).forEach(grow); });
  if (!n && !D.boxes.length) { lo = [-0.5, -0.5, 0]; hi = [0.5, 0.5, 0.5]; }
  function fit() {
    cam.target = [(lo[0]+hi[0])/2, (lo[1]+hi[1])/2, (lo[2]+hi[2])/2];
    cam.dist = Math.max(0.2, 1.6 * Math.sqrt(dot(sub(hi, lo), sub(hi, lo))));
    follow = false;
  }
  function resetView() { cam.yaw = -2.2; cam.pitch = 0.5; fit(); }
  resetView();

  var W = 0, H = 0, eye, fwd, right, up, focal;
  function setCamera() {
    if (follow && n) cam.target = pt(frame, tcp);
    var cp = Math.cos(cam.pitch);
    eye = [cam.target[0] + cam.dist * cp * Math.cos(cam.yaw),
           cam.target[1] + cam.dist * cp * Math.sin(cam.yaw),
           cam.target[2] + cam.dist * Math.sin(cam.pitch)];
    fwd = unit(sub(cam.target, eye));
    right = unit(cross(fwd, [0, 0, 1]));
    up = cross(right, fwd);
    focal = 0.5 * H / Math.tan(cam.fov / 2);
  }
  // Screen x, y, depth and pixels per metre; null behind the camera.
  function project(p) {
    var d = sub(p, eye), z = dot(d, fwd);
    if (z < 1e-4) return null;
    var s = focal / z;
    return [W / 2 + dot(d, right) * s, H / 2 - dot(d, up) * s, z, s];
  }
  function polyline(ctx, pts) {
    var pen = false;
    ctx.beginPath();
    pts.forEach(function (p) {
      var s = p && project(p);
      if (!s) { pen = false; return; }
      if (pen) ctx.lineTo(s[0], s[1]); else ctx.moveTo(s[0], s[1]);
      pen = true;
    });
    ctx.stroke();
  }

  function drawView() {
    var dpr = window.devicePixelRatio || 1;
    W = view.clientWidth; H = view.clientHeight;
    view.width = Math.round(W * dpr); view.height = Math.round(H * dpr);
    vc.setTransform(dpr, 0, 0, dpr, 0, 0);
    vc.clearRect(0, 0, W, H);
    setCamera();
    vc.lineCap = "round"; vc.lineJoin = "round";
    // Ground grid (0.1 m) under the scene, and the world axes.
    var g0 = [Math.floor(lo[0]*10 - 1)/10, Math.floor(lo[1]*10 - 1)/10];
    var g1 = [Math.ceil(hi[0]*10 + 1)/10, Math.ceil(hi[1]*10 + 1)/10], gz = Math.min(0, lo[2]);
    vc.strokeStyle = "#e1e4ea"; vc.lineWidth = 1;
    for (var x = g0[0]; x <= g1[0] + 1e-9; x += 0.1) polyline(vc, [[x, g0[1], gz], [x, g1[1], gz]]);
    for (var y = g0[1]; y <= g1[1] + 1e-9; y += 0.1) polyline(vc, [[g0[0], y, gz], [g1[0], y, gz]]);
    ["#d03030", "#2d9c5a", "#2a62c9"].forEach(function (c, i) {
      var e = [0, 0, 0]; e[i] = 0.1;
      vc.strokeStyle = c; vc.lineWidth = 2; polyline(vc, [[0, 0, 0], e]);
    });
    // Boxes: faces far to near, translucent.
    D.boxes.forEach(function (b) {
      var s = boxCorners(b, frame).map(project);
      if (s.some(function (p) { return !p; })) return;
      FACES.map(function (fc) {
        return { fc: fc, z: fc.reduce(function (a, k) { return a + s[k][2]; }, 0) / 4 };
      }).sort(function (a, b2) { return b2.z - a.z; }).forEach(function (face) {
        vc.beginPath();
        face.fc.forEach(function (k, j) { if (j) vc.lineTo(s[k][0], s[k][1]); else vc.moveTo(s[k][0], s[k][1]); });
        vc.closePath();
        vc.globalAlpha = 0.35; vc.fillStyle = b.color; vc.fill();
        vc.globalAlpha = 0.9; vc.strokeStyle = b.color; vc.lineWidth = 1; vc.stroke();
        vc.globalAlpha = 1;
      });
    });
    if (!n) { vc.fillStyle = "#1d2433"; vc.fillText("no samples to replay", 12, 20); return; }
    // Arm links far to near, then the joint points.
    var P = D.names.map(function (_, i) { return project(pt(frame, i)); });
    var links = [];
    D.parents.forEach(function (p, i) { if (p >= 0 && P[p] && P[i]) links.push([p, i, (P[p][2] + P[i][2]) / 2]); });
    links.sort(function (a, b) { return b[2] - a[2]; });
    links.forEach(function (l) {
      var a = P[l[0]], b = P[l[1]];
      vc.strokeStyle = "#45506a"; vc.lineWidth = Math.min(14, Math.max(3, 0.03 * (a[3] + b[3]) / 2));
      vc.beginPath(); vc.moveTo(a[0], a[1]); vc.lineTo(b[0], b[1]); vc.stroke();
    });
    // Reference path (dashed) and the TCP trail so far, over the links.
    if (D.reference) {
      vc.setLineDash([6, 5]); vc.strokeStyle = "#9aa3b5"; vc.lineWidth = 1.5;
      polyline(vc, D.reference.map(function (r) { return r && [r[0]*PU, r[1]*PU, r[2]*PU]; }));
      vc.setLineDash([]);
    }
    var trail = [];
    for (var k = 0; k <= frame; k++) trail.push(pt(k, tcp));
    vc.strokeStyle = "#f08a24"; vc.lineWidth = 2.5; polyline(vc, trail);
    var force = D.mode && D.mode[frame] === 1;
    P.forEach(function (s, i) {
      if (!s) return;
      vc.beginPath();
      vc.arc(s[0], s[1], i === tcp ? Math.min(8, Math.max(5, 0.012 * s[3]))
                                   : Math.min(9, Math.max(3, 0.02 * s[3])), 0, 2 * Math.PI);
      vc.fillStyle = i === tcp ? (force ? "#d03030" : "#2a62c9") : "#c7ccd8";
      vc.fill(); vc.strokeStyle = "#1d2433"; vc.lineWidth = 1; vc.stroke();
    });
    // Legend.
    vc.font = "12px system-ui, sans-serif"; vc.fillStyle = "#1d2433";
    vc.fillText("TCP " + (D.mode ? (force ? "force control" : "position control") : ""), 12, 20);
    var y0 = 38;
    [["#f08a24", "TCP path"], ["#9aa3b5", "reference"]].concat(D.boxes.map(function (b) {
      return [b.color, b.label || "environment"]; })).forEach(function (e) {
      vc.fillStyle = e[0]; vc.fillRect(12, y0 - 8, 14, 8);
      vc.fillStyle = "#1d2433"; vc.fillText(e[1], 32, y0); y0 += 16;
    });
  }

  // Force plot: all series over the run, a cursor at the current time.
  var M = { l: 58, r: 12, t: 30, b: 40 }, tMin = n ? T[0] : 0, tMax = n ? T[n - 1] : 1;
  if (tMax <= tMin) tMax = tMin + 1;
  var fLo = 0, fHi = 0;
  D.forces.forEach(function (s) { s.values.forEach(function (v) {
    if (v !== null) { fLo = Math.min(fLo, v * FU); fHi = Math.max(fHi, v * FU); } }); });
  if (fHi - fLo < 1e-3) { fLo -= 1; fHi += 1; }
  var pad = 0.08 * (fHi - fLo); fLo -= pad; fHi += pad;
  function niceStep(span, count) {
    var raw = span / count, p = Math.pow(10, Math.floor(Math.log(raw) / Math.LN10)), m = raw / p;
    return p * (m < 1.5 ? 1 : m < 3.5 ? 2 : m < 7.5 ? 5 : 10);
  }
  function drawPlot() {
    var dpr = window.devicePixelRatio || 1, w = plot.clientWidth, h = plot.clientHeight;
    plot.width = Math.round(w * dpr); plot.height = Math.round(h * dpr);
    pc.setTransform(dpr, 0, 0, dpr, 0, 0);
    pc.clearRect(0, 0, w, h);
    var pw = w - M.l - M.r, ph = h - M.t - M.b;
    function X(t) { return M.l + (t - tMin) / (tMax - tMin) * pw; }
    function Y(f) { return M.t + (fHi - f) / (fHi - fLo) * ph; }
    pc.font = "12px system-ui, sans-serif"; pc.lineWidth = 1;
    var st = niceStep(tMax - tMin, 6), sf = niceStep(fHi - fLo, 6), v;
    pc.textAlign = "center"; pc.fillStyle = "#5b6374";
    for (v = Math.ceil(tMin / st) * st; v <= tMax + 1e-9; v += st) {
      pc.strokeStyle = "#eceef2"; pc.beginPath(); pc.moveTo(X(v), M.t); pc.lineTo(X(v), M.t + ph); pc.stroke();
      pc.fillText((Math.abs(v) < st * 1e-6 ? 0 : v).toFixed(st < 0.1 ? 2 : 1), X(v), M.t + ph + 16);
    }
    pc.textAlign = "right";
    for (v = Math.ceil(fLo / sf) * sf; v <= fHi + 1e-9; v += sf) {
      pc.strokeStyle = Math.abs(v) < sf / 2 ? "#b8bdc9" : "#eceef2";
      pc.beginPath(); pc.moveTo(M.l, Y(v)); pc.lineTo(M.l + pw, Y(v)); pc.stroke();
      var label = Math.abs(v) < sf * 1e-6 ? 0 : v;
      pc.fillText(label.toFixed(sf < 0.1 ? 2 : sf < 1 ? 1 : 0), M.l - 6, Y(v) + 4);
    }
    pc.strokeStyle = "#8a91a3"; pc.strokeRect(M.l, M.t, pw, ph);
    pc.textAlign = "center"; pc.fillText("time (s)", M.l + pw / 2, h - 6);
    pc.save(); pc.translate(14, M.t + ph / 2); pc.rotate(-Math.PI / 2);
    pc.fillText("force z (N)", 0, 0); pc.restore();
    pc.textAlign = "left";
    D.forces.forEach(function (s, j) {
      var c = FORCE_COLORS[j % FORCE_COLORS.length], pen = false;
      pc.strokeStyle = c; pc.lineWidth = 1.5; pc.beginPath();
      s.values.forEach(function (val, k) {
        if (val === null) { pen = false; return; }
        if (pen) pc.lineTo(X(T[k]), Y(val * FU)); else pc.moveTo(X(T[k]), Y(val * FU));
        pen = true;
      });
      pc.stroke();
      pc.fillStyle = c; pc.fillRect(M.l + 8 + 170 * j, 10, 14, 8);
      pc.fillStyle = "#1d2433"; pc.fillText(s.name, M.l + 28 + 170 * j, 18);
      var cur = n ? s.values[frame] : null;
      if (cur !== null) {
        pc.fillStyle = c; pc.beginPath(); pc.arc(X(T[frame]), Y(cur * FU), 3.5, 0, 2 * Math.PI); pc.fill();
      }
    });
    if (n) {
      pc.strokeStyle = "#1d2433"; pc.lineWidth = 1;
      pc.beginPath(); pc.moveTo(X(T[frame]), M.t); pc.lineTo(X(T[frame]), M.t + ph); pc.stroke();
    }
  }

  function updateReadout() {
    var text = n ? "t = " + T[frame].toFixed(3) + " s" : "no samples";
    D.forces.forEach(function (s) {
      var v = s.values[frame];
      text += "   " + s.name + " = " + (v === null || v === undefined ? "-" : (v * FU).toFixed(3));
    });
    readout.textContent = text;
    playBtn.textContent = playing ? "Pause" : "Play";
  }
  function draw() { drawView(); drawPlot(); updateReadout(); }
  function setFrame(k) {
    frame = Math.max(0, Math.min(n - 1, k)) || 0;
    slider.value = String(frame);
    document.documentElement.setAttribute("data-frame", String(frame));
    draw();
  }
  function frameAt(t) {
    var a = 0, b = n - 1;
    while (a < b) { var m = (a + b + 1) >> 1; if (T[m] <= t) a = m; else b = m - 1; }
    return a;
  }
  function tick(ts) {
    if (!playing) { lastTs = null; return; }
    if (lastTs !== null) simT += (ts - lastTs) / 1000 * parseFloat(speedSel.value);
    lastTs = ts;
    if (simT >= T[n - 1]) { simT = T[n - 1]; playing = false; }
    setFrame(frameAt(simT));
    if (playing) window.requestAnimationFrame(tick); else lastTs = null;
  }
  function togglePlay() {
    if (!n) return;
    playing = !playing;
    if (playing) {
      if (frame >= n - 1) frame = 0;
      simT = T[frame]; lastTs = null; window.requestAnimationFrame(tick);
    }
    updateReadout();
  }

  slider.max = String(Math.max(0, n - 1));
  slider.addEventListener("input", function () {
    setFrame(parseInt(slider.value, 10)); simT = n ? T[frame] : 0;
  });
  playBtn.addEventListener("click", togglePlay);
  document.getElementById("fit").addEventListener("click", function () { fit(); draw(); });
  document.getElementById("follow").addEventListener("click", function () {
    follow = true; cam.dist = 0.05; draw();
  });
  var drag = null;
  view.addEventListener("pointerdown", function (e) {
    drag = [e.clientX, e.clientY]; view.setPointerCapture(e.pointerId); view.style.cursor = "grabbing";
  });
  view.addEventListener("pointermove", function (e) {
    if (!drag) return;
    cam.yaw -= (e.clientX - drag[0]) * 0.008;
    cam.pitch = Math.max(-1.55, Math.min(1.55, cam.pitch + (e.clientY - drag[1]) * 0.008));
    drag = [e.clientX, e.clientY]; drawView();
  });
  function endDrag() { drag = null; view.style.cursor = "grab"; }
  view.addEventListener("pointerup", endDrag);
  view.addEventListener("pointercancel", endDrag);
  view.addEventListener("wheel", function (e) {
    e.preventDefault();
    cam.dist = Math.max(0.002, Math.min(50, cam.dist * Math.exp(e.deltaY * 0.0015)));
    drawView();
  }, { passive: false });
  view.addEventListener("dblclick", function () { resetView(); drawView(); });
  function seek(e) {
    var r = plot.getBoundingClientRect(), pw = r.width - M.l - M.r;
    var t = tMin + (e.clientX - r.left - M.l) / pw * (tMax - tMin);
    setFrame(frameAt(t)); simT = n ? T[frame] : 0;
  }
  var seeking = false;
  plot.addEventListener("pointerdown", function (e) { seeking = true; plot.setPointerCapture(e.pointerId); seek(e); });
  plot.addEventListener("pointermove", function (e) { if (seeking) seek(e); });
  plot.addEventListener("pointerup", function () { seeking = false; });
  document.addEventListener("keydown", function (e) {
    if (e.target && (e.target.tagName === "SELECT" || e.target.tagName === "BUTTON")) return;
    if (e.key === " ") { e.preventDefault(); togglePlay(); }
    else if (e.key === "ArrowRight") { setFrame(frame + 1); simT = T[frame]; }
    else if (e.key === "ArrowLeft") { setFrame(frame - 1); simT = T[frame]; }
  });
  window.addEventListener("resize", draw);
  // Optional start from the address: replay.html#t=1.5 (seconds); "follow" zooms on the
  // TCP, "play" starts playing (e.g. replay.html#t=0.3&follow&play).
  var h = window.location.hash, m0 = /t=([0-9.eE+-]+)/.exec(h);
  if (/follow/.test(h)) { follow = true; cam.dist = 0.05; }
  setFrame(m0 && n ? frameAt(parseFloat(m0[1])) : 0);
  simT = n ? T[frame] : 0;
  if (/play/.test(h)) togglePlay();
  document.documentElement.setAttribute("data-replay", "ready");
})();
"""
