"""``srp sim show``: a PNG of the camera view and the map; bad input is exit 2."""

from __future__ import annotations

from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import pytest

from srp_kb.sim.drawing import draw_top_down, save_picture

TABLETOP = """\
srp_scene: 1
name: show_table
kind: tabletop
objects:
  - {id: table, class: Table, pose: [0.95, 0.0, 0.0, 0.0, 0.0, 0.0]}
  - {id: tray, class: Tray, on: table, at: [0.0, 0.1]}
  - {id: cup, class: Cup, on: table, at: [-0.1, -0.25]}
"""

BUILDING = """\
srp_scene: 1
name: show_flat
kind: building
objects:
  - {id: table, class: Table, pose: [3.0, 1.5, 0.0, 0.0, 0.0, 0.0]}
  - {id: sofa, class: Sofa, pose: [1.5, 3.3, 0.0, 0.0, 0.0, 0.0]}
rooms:
  - {id: kitchen, class: Kitchen, polygon: [[0, 0], [6, 0], [6, 4], [0, 4]]}
walls:
  - {from: [0, 0], to: [6, 0]}
  - {from: [6, 0], to: [6, 4]}
  - {from: [6, 4], to: [0, 4]}
  - {from: [0, 4], to: [0, 0]}
robot: {pose: [1.0, 1.5, 0.0]}
"""


@pytest.fixture
def scenes(tmp_path: Path) -> dict[str, Path]:
    out = {}
    for name, text in (("tabletop", TABLETOP), ("building", BUILDING)):
        out[name] = tmp_path / f"{name}.yaml"
        out[name].write_text(text)
    return out


def test_show_tabletop_writes_a_picture(cli, scenes, tmp_path: Path) -> None:
    out = tmp_path / "pics" / "table.png"
    res = cli("sim", "show", scenes["tabletop"], "--out", out, "--json", "--seed", "3")
    assert res.code == 0, res.err
    data = res.json()
    assert data["scene"] == "show_table" and Path(data["out"]) == out
    img = mpimg.imread(out)
    assert img.shape[1] > img.shape[0] > 300          # two panels side by side
    truths = {d["truth"] for d in data["detections"]}
    assert truths <= {"table", "tray", "cup", None}
    assert {"table", "tray"} & truths                 # the head looked at the table
    for d in data["detections"]:
        u0, v0, u1, v1 = d["box"]
        assert 0 <= u0 < u1 <= 640 and 0 <= v0 < v1 <= 480
    again = cli("sim", "show", scenes["tabletop"], "--out", out, "--json", "--seed", "3")
    assert again.json() == data                       # seeded


def test_show_building_and_the_readable_report(cli, scenes, tmp_path: Path) -> None:
    out = tmp_path / "flat.png"
    res = cli("sim", "show", scenes["building"], "--out", out)
    assert res.code == 0, res.err
    assert "show_flat" in res.out and str(out) in res.out
    assert out.stat().st_size > 10_000


def test_bad_input_is_exit_2(cli, scenes, tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text(TABLETOP.replace("class: Cup", "class: Cupp"))
    res = cli("sim", "show", bad, "--out", tmp_path / "x.png")
    assert res.code == 2 and "error:" in res.err and "Traceback" not in res.err
    res = cli("sim", "show", tmp_path / "missing.yaml", "--out", tmp_path / "x.png")
    assert res.code == 2 and "error:" in res.err
    res = cli("sim", "show", scenes["tabletop"], "--out", tmp_path / "x.jpg")
    assert res.code == 2 and ".png" in res.err
    assert not (tmp_path / "x.png").exists()
    (tmp_path / "plain").write_text("a file, not a folder")
    res = cli("sim", "show", scenes["tabletop"], "--out", tmp_path / "plain" / "x.png")
    assert res.code == 2 and "cannot write" in res.err


def test_map_drawing_with_particles_and_a_path(tmp_path: Path) -> None:
    from srp_kb.scene.loader import load_scene

    p = tmp_path / "b.yaml"
    p.write_text(BUILDING)
    scene = load_scene(p)
    rng = np.random.default_rng(0)
    particles = {"Cup": rng.normal([3.0, 1.5], 0.3, size=(100, 2)), "Laptop": rng.normal([1.5, 3.0], 0.2, size=(50, 2))}
    out = save_picture(tmp_path / "map.png", None, [], scene, robot_pose=(1.0, 1.5, 0.0),
                       particles=particles, path=[(1.0, 1.5), (2.0, 1.0), (4.0, 2.5)])
    assert out.exists() and mpimg.imread(out).shape[0] > 300
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    weighted = np.column_stack([rng.uniform(0, 6, 30), rng.uniform(0, 4, 30), rng.uniform(0, 1, 30)])
    draw_top_down(ax, scene, particles=weighted, robot_pose=(1, 1, 0), title="belief")
    assert ax.get_title() == "belief" and len(ax.collections) >= 1
    plt.close(fig)
