"""The self-contained HTML replay: no external references, data true to the plant, decimation."""

import json
import re
import shutil
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from hybrid_systems.arm import YUMI_JOINT_NAMES
from hybrid_systems.replay_html import (
    FORCE_UNIT_N, POSITION_UNIT_M, TIME_UNIT_S, ReplayBox, arm_chain, box_from_geometry,
    decimation_indices, plate_offset_from_tcp, station_environment_boxes,
    write_replay_html)
from hybrid_systems.robots import robot_plant
from hybrid_systems.scenario import load_scenario

REPO = Path(__file__).resolve().parents[1]
TEST_FILE = REPO / "scenarios" / "test_scenarios.yaml"
VOID = {"meta", "input", "br", "hr", "img", "link", "area", "base", "col", "embed",
        "source", "track", "wbr"}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """A real run's signals (Defaults, 0.3 s, from its signals.csv) and the robot's plant."""
    out = tmp_path_factory.mktemp("replay_run")
    proc = subprocess.run(
        [sys.executable, "-m", "hybrid_systems.cli", "run", str(TEST_FILE), "--scenario",
         "Defaults", "--scenario_text", "{duration_s: 0.3}", "--out", str(out), "--no-progress"],
        capture_output=True, text=True, timeout=600, cwd=REPO)
    assert proc.returncode == 0, proc.stderr
    signals = pd.read_csv(out / "signals.csv")
    scenario, _, _ = load_scenario(TEST_FILE, "Defaults")
    plant, instance, _ = robot_plant(scenario)
    return signals, plant, instance


@pytest.fixture(scope="module")
def station_run(tmp_path_factory):
    """The runner's own result (with its station) for a short Defaults run."""
    from hybrid_systems.runner import run_scenario

    scenario, name, scenario_dir = load_scenario(TEST_FILE, "Defaults",
                                                 scenario_text="{duration_s: 0.1}")
    return run_scenario(scenario, name=name, out_dir=tmp_path_factory.mktemp("station_run"),
                        scenario_dir=scenario_dir, progress=False)


def _plate(signals):
    surface = np.array([signals.tcp_x_m[0], signals.tcp_y_m[0], signals.tcp_z_m[0] - 0.005])
    return ReplayBox(center_m=surface - [0, 0, 0.005], size_m=[0.08, 0.08, 0.01],
                     color="#7f8fb0", z_offset_column="plate_dz_m", label="plate")


def _write(run, path, **kw):
    signals, plant, instance = run
    signals = signals.assign(plate_dz_m=plate_offset_from_tcp(signals, signals.tcp_z_m[0] - 0.005))
    kw.setdefault("environment_boxes", [_plate(signals)])
    return write_replay_html(path, signals=signals, plant=plant, model_instance=instance,
                             title="Defaults: replay", **kw)


def _embedded(text):
    m = re.search(r'<script id="replay-data" type="application/json">(.*?)</script>', text, re.S)
    assert m, "no embedded data"
    return json.loads(m.group(1))


class _Checker(HTMLParser):
    """Tag balance of an HTML document (void elements excepted)."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.stack, self.problems, self.doctype, self.counts = [], [], None, {}

    def handle_decl(self, decl):
        self.doctype = decl

    def handle_starttag(self, tag, attrs):
        self.counts[tag] = self.counts.get(tag, 0) + 1
        if tag not in VOID:
            self.stack.append(tag)

    def handle_endtag(self, tag):
        if not self.stack or self.stack[-1] != tag:
            self.problems.append(f"</{tag}> closes {self.stack[-1:] or 'nothing'}")
        else:
            self.stack.pop()


def test_file_is_valid_and_self_contained(run, tmp_path):
    path = _write(run, tmp_path / "replay.html")
    assert path == tmp_path / "replay.html"
    text = path.read_text(encoding="utf-8")
    checker = _Checker()
    checker.feed(text)
    checker.close()
    assert checker.doctype and checker.doctype.lower() == "doctype html"
    assert not checker.problems and not checker.stack, (checker.problems, checker.stack)
    for tag in ("html", "head", "body", "title"):
        assert checker.counts.get(tag) == 1, tag
    assert checker.counts.get("canvas") == 2
    lowered = text.lower()
    for external in ("http://", "https://", "src=", "url(", "@import", "<link", "<iframe",
                     "fetch(", "xmlhttprequest", "websocket", "href="):
        assert external not in lowered, external
    assert len(text.encode("utf-8")) < 200_000


def test_first_frame_is_the_plants_forward_kinematics(run, tmp_path):
    signals, plant, instance = run
    data = _embedded(_write(run, tmp_path / "replay.html").read_text(encoding="utf-8"))
    assert data["units"] == {"position_m": POSITION_UNIT_M, "force_N": FORCE_UNIT_N,
                             "time_s": TIME_UNIT_S}
    names, frames, _ = arm_chain(plant, instance)
    assert data["names"] == names and names[-1] == "tcp" and data["tcp_index"] == len(names) - 1
    q0 = signals[[f"q_{i}" for i in range(7)]].to_numpy()[0]
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, instance, q0)
    X_WT = plant.CalcRelativeTransform(context, plant.world_frame(),
                                       plant.GetFrameByName("tcp", instance))
    first = np.array(data["points"][0], dtype=float).reshape(-1, 3) * POSITION_UNIT_M
    np.testing.assert_allclose(first[-1], X_WT.translation(), atol=1e-4)
    # The runner's own TCP column agrees, and every joint point is its child frame's origin.
    np.testing.assert_allclose(first[-1], signals[["tcp_x_m", "tcp_y_m", "tcp_z_m"]].iloc[0],
                               atol=1e-4)
    for point, frame in zip(first, frames):
        np.testing.assert_allclose(
            point, plant.CalcRelativeTransform(context, plant.world_frame(), frame).translation(),
            atol=1e-4)
    assert data["t"][0] * TIME_UNIT_S == pytest.approx(signals.time_s[0], abs=1e-4)
    assert [f["name"] for f in data["forces"]] == ["contact_force_z_N", "force_z_N"]
    np.testing.assert_allclose(np.array(data["forces"][1]["values"]) * FORCE_UNIT_N,
                               signals.force_z_N, atol=1e-3)
    assert len(data["mode"]) == len(signals) and len(data["reference"]) == len(signals)
    (box,) = data["boxes"]
    assert box["size"] == [800, 800, 100] and box["label"] == "plate"
    assert len(box["dz"]) == len(signals)


def test_chain_is_the_arm_in_order(run):
    _, plant, instance = run
    names, frames, parents = arm_chain(plant, instance)
    revolute = [n for n in names if n in YUMI_JOINT_NAMES]
    assert tuple(revolute) == YUMI_JOINT_NAMES
    # A serial chain: each point is joined to the one before it.
    assert parents == [-1] + list(range(len(names) - 1))


def test_frames_are_decimated_as_promised(run, tmp_path):
    signals = run[0]
    rows = len(signals)
    assert rows > 40
    data = _embedded(_write(run, tmp_path / "r.html", max_frames=20).read_text(encoding="utf-8"))
    assert len(data["t"]) == 20 and len(data["points"]) == 20
    assert all(len(f["values"]) == 20 for f in data["forces"])
    assert len(data["boxes"][0]["dz"]) == 20
    assert data["source_rows"] == rows
    t = np.array(data["t"]) * TIME_UNIT_S
    assert t[0] == pytest.approx(signals.time_s.iloc[0], abs=1e-4)
    assert t[-1] == pytest.approx(signals.time_s.iloc[-1], abs=1e-4)
    assert np.all(np.diff(t) > 0)
    full = _embedded(_write(run, tmp_path / "f.html", max_frames=rows).read_text(encoding="utf-8"))
    assert len(full["t"]) == rows


@pytest.mark.parametrize("count,max_frames", [(0, 5), (1, 1), (5, 5), (6, 5), (751, 2000),
                                              (7501, 2000), (10, 1), (1000, 999)])
def test_decimation_indices(count, max_frames):
    idx = decimation_indices(count, max_frames)
    assert len(idx) == min(count, max_frames)
    assert np.all(np.diff(idx) > 0)
    if count:
        assert idx[0] == 0 and (max_frames == 1 or idx[-1] == count - 1)
    with pytest.raises(ValueError):
        decimation_indices(count, 0)


def test_bad_inputs_are_value_errors(run, tmp_path):
    signals, plant, instance = run
    with pytest.raises(ValueError, match="q_3"):
        write_replay_html(tmp_path / "x.html", signals=signals.drop(columns=["q_3"]),
                          plant=plant, model_instance=instance)
    with pytest.raises(ValueError, match="plate_dz_m"):
        write_replay_html(tmp_path / "x.html", signals=signals, plant=plant,
                          model_instance=instance, environment_boxes=[_plate(signals)])
    with pytest.raises(ValueError, match="rotation"):
        write_replay_html(tmp_path / "x.html", signals=signals, plant=plant,
                          model_instance=instance,
                          environment_boxes=[ReplayBox([0, 0, 0], [1, 1, 1], R=2 * np.eye(3))])
    with pytest.raises(ValueError, match="> 0"):
        write_replay_html(tmp_path / "x.html", signals=signals, plant=plant,
                          model_instance=instance,
                          environment_boxes=[ReplayBox([0, 0, 0], [1, 0, 1])])


def test_title_and_empty_runs_cannot_break_the_page(run, tmp_path):
    signals, plant, instance = run
    title = "a </script><b>&amp; title"
    path = write_replay_html(tmp_path / "t.html", signals=signals.iloc[:0], plant=plant,
                             model_instance=instance, title=title)
    text = path.read_text(encoding="utf-8")
    data = _embedded(text)
    assert data["title"] == title and data["t"] == [] and data["points"] == []
    assert "<b>" not in text and "&lt;/script&gt;" in text


def test_box_from_geometry():
    from pydrake.geometry import Box
    from pydrake.math import RigidTransform, RollPitchYaw
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, CoulombFriction
    from pydrake.multibody.tree import SpatialInertia
    from pydrake.systems.framework import DiagramBuilder

    plant, scene_graph = AddMultibodyPlantSceneGraph(DiagramBuilder(), 0.0)
    body = plant.AddRigidBody("wall", SpatialInertia.SolidBoxWithMass(1, 1, 1, 1))
    X_WB = RigidTransform(RollPitchYaw(0.3, 0, 0), [0.1, 0.2, 0.3])
    plant.WeldFrames(plant.world_frame(), body.body_frame(), X_WB)
    gid = plant.RegisterCollisionGeometry(body, RigidTransform([0, 0, -0.01]),
                                          Box(0.2, 0.3, 0.02), "wall",
                                          CoulombFriction(0.5, 0.5))
    plant.Finalize()
    box = box_from_geometry(plant, scene_graph, gid, label="wall")
    X_WG = X_WB @ RigidTransform([0, 0, -0.01])
    np.testing.assert_allclose(box.center_m, X_WG.translation(), atol=1e-12)
    np.testing.assert_allclose(box.size_m, [0.2, 0.3, 0.02])
    np.testing.assert_allclose(box.R, X_WG.rotation().matrix(), atol=1e-12)


def test_station_boxes_and_the_runners_call(station_run, tmp_path):
    station = station_run.station
    env = station.systems["environment"]
    assert env.name == "guided_spring"
    boxes, signals = station_environment_boxes(station, station_run.signals)
    (plate,) = boxes
    size = station.scenario.environment.plate_size_m
    np.testing.assert_allclose(plate.size_m, size)
    np.testing.assert_allclose(plate.center_m,
                               env.surface_position_W - [0, 0, 0.5 * size[2]], atol=1e-9)
    assert plate.z_offset_column == "plate_dz_m" and "plate_dz_m" not in station_run.signals
    assert np.all(signals["plate_dz_m"] <= 0)
    # What the runner calls after a run.
    path = write_replay_html(tmp_path / "replay.html", signals=signals, plant=station.plant,
                             model_instance=station.robot_instance, environment_boxes=boxes,
                             title="Defaults")
    data = _embedded(path.read_text(encoding="utf-8"))
    first = np.array(data["points"][0], dtype=float).reshape(-1, 3)[-1] * POSITION_UNIT_M
    np.testing.assert_allclose(first, station.X_WT0.translation(), atol=1e-4)
    assert len(data["t"]) == len(signals)


CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.mark.skipif(CHROMIUM is None, reason="chromium not installed")
def test_headless_browser_draws_the_canvas(run, tmp_path):
    from PIL import Image

    path = _write(run, tmp_path / "replay.html")
    flags = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
             "--virtual-time-budget=3000", f"--user-data-dir={tmp_path / 'profile'}"]
    dom = subprocess.run(flags + ["--dump-dom", path.as_uri()], capture_output=True, text=True,
                         timeout=120)
    assert 'data-replay="ready"' in dom.stdout, dom.stderr[-2000:]  # the script ran to its end
    assert 'data-frame="0"' in dom.stdout
    # A start time in the address moves the replay to that frame (playing by
    # animation frames depends on the machine's load in headless mode, so the
    # deterministic start option is what is checked).
    moved = subprocess.run(flags + ["--dump-dom", path.as_uri() + "#t=0.2"], capture_output=True,
                           text=True, timeout=120)
    frame = re.search(r'data-frame="(\d+)"', moved.stdout)
    assert frame and 0 < int(frame.group(1)) < len(run[0]), moved.stdout[:300]
    shot = tmp_path / "shot.png"
    subprocess.run(flags + ["--window-size=1300,700", f"--screenshot={shot}", path.as_uri()],
                   capture_output=True, timeout=120)
    image = np.asarray(Image.open(shot).convert("RGB")).astype(int)
    view = image[60:540, 30:740]  # inside the 3D canvas
    plot = image[60:540, 800:1280]  # inside the plot
    for region in (view, plot):
        non_white = np.any(region < 235, axis=2).mean()
        colors = len(np.unique(region.reshape(-1, 3), axis=0))
        assert non_white > 0.005 and colors > 20, (non_white, colors)
    # The arm's dark links are in the 3D view.
    assert np.all(np.abs(view - [0x45, 0x50, 0x6a]) < 12, axis=2).sum() > 500
