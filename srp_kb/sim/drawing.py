"""Pictures (matplotlib, Agg): the camera view with detections, and a top-down map.

For ``srp sim show`` and for others to reuse: ``draw_camera_view`` and ``draw_top_down``
take a matplotlib ``Axes``; ``draw_top_down`` can add belief particles and a search path
over the floor map (as in seed figures 5.3 and 5.7). ``save_picture`` puts a camera view
and a map side by side in one PNG. :func:`show_scene` is the whole ``srp sim show`` run.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.patches import Circle, Rectangle  # noqa: E402
from matplotlib.patches import Polygon as PolygonPatch

from srp_kb.sim.camera import Frame, Intrinsics  # noqa: E402
from srp_kb.sim.detector import Detection  # noqa: E402
from srp_kb.sim.occupancy import footprint_polygon  # noqa: E402

_ROOM_COLOURS = ("#e8f1fa", "#fbf0e0", "#eaf6e8", "#f6e8f3", "#f3f3e1", "#e5f3f3")


def _label_colour(label: str) -> tuple[float, float, float]:
    import colorsys
    import hashlib

    h = int(hashlib.md5(label.encode()).hexdigest()[:6], 16) / 0xFFFFFF
    return colorsys.hsv_to_rgb(h, 0.8, 0.9)


def draw_camera_view(ax: Axes, frame: Frame, detections: Sequence[Detection] = (), title: str | None = None) -> None:
    """The RGB image with each detection's box and ``label score``."""
    ax.imshow(frame.rgb)
    for d in detections:
        u0, v0, u1, v1 = d.box
        c = _label_colour(d.label)
        ax.add_patch(Rectangle((u0, v0), u1 - u0, v1 - v0, fill=False, edgecolor=c, linewidth=1.5,
                               linestyle="-" if d.truth is not None else "--"))
        ax.text(u0, max(v0 - 3, 8), f"{d.label} {d.score:.2f}", color="white", fontsize=7,
                bbox={"facecolor": c, "alpha": 0.8, "pad": 1, "edgecolor": "none"})
    ax.set_axis_off()
    ax.set_title(title or f"head camera {frame.intrinsics.width}x{frame.intrinsics.height}, t = {frame.time:.1f} s",
                 fontsize=9)


def view_cone(T_world_cam: np.ndarray, intrinsics: Intrinsics, reach: float) -> np.ndarray:
    """The floor-plan triangle [3, 2] of the horizontal field of view out to ``reach`` m."""
    pos = T_world_cam[:3, 3]
    axis = T_world_cam[:3, 2]
    yaw = math.atan2(axis[1], axis[0])
    half = math.radians(intrinsics.hfov_deg) / 2
    return np.array([pos[:2],
                     pos[:2] + reach * np.array([math.cos(yaw + half), math.sin(yaw + half)]),
                     pos[:2] + reach * np.array([math.cos(yaw - half), math.sin(yaw - half)])])


def draw_top_down(
    ax: Axes, scene: Any, states: Sequence[Any] | None = None, *, robot_pose: Sequence[float] | None = None,
    T_world_cam: np.ndarray | None = None, intrinsics: Intrinsics | None = None, reach: float = 4.0,
    particles: Mapping[str, np.ndarray] | np.ndarray | None = None, path: Sequence[Sequence[float]] | None = None,
    title: str | None = None, label_objects: bool = True,
) -> None:
    """Walls, rooms, object footprints (labelled), the robot and its view cone.

    ``states`` are objects with ``id, cls, pose, size`` (default: the scene's objects);
    ``particles`` [N, 2] (or a dict name -> [N, 2], or [N, 3] with a weight column) are
    drawn as dots; ``path`` [(x, y), ...] as a line with its start and end marked."""
    states = list(states) if states is not None else list(scene.objects)
    for k, room in enumerate(getattr(scene, "rooms", None) or []):
        poly = np.asarray(room.polygon, dtype=float)
        ax.add_patch(PolygonPatch(poly, closed=True, facecolor=_ROOM_COLOURS[k % len(_ROOM_COLOURS)],
                                  edgecolor="none", zorder=0))
        cx, cy = poly.mean(axis=0)
        ax.text(cx, cy, room.id, fontsize=8, color="#777777", ha="center", va="center", style="italic", zorder=1)
    for wall in getattr(scene, "walls", None) or []:
        (x0, y0), (x1, y1) = wall.start, wall.end
        ax.plot([x0, x1], [y0, y1], color="#333333", linewidth=3, solid_capstyle="butt", zorder=2)
    for st in sorted(states, key=lambda s: -s.size[0] * s.size[1]):
        fp = footprint_polygon(st.pose, st.size)
        c = _label_colour(st.cls)
        ax.add_patch(PolygonPatch(np.asarray(fp.exterior.coords), closed=True, facecolor=(*c, 0.35),
                                  edgecolor=c, linewidth=1, zorder=3))
        if label_objects:
            ax.text(fp.centroid.x, fp.centroid.y, st.id, fontsize=6, ha="center", va="center", zorder=6)
    if particles is not None:
        groups = particles.items() if isinstance(particles, Mapping) else [("", particles)]
        for name, pts in groups:
            a = np.asarray(pts, dtype=float).reshape(-1, np.asarray(pts).shape[-1])
            size = 4.0 if a.shape[1] < 3 else 2.0 + 30.0 * a[:, 2] / max(a[:, 2].max(), 1e-12)
            ax.scatter(a[:, 0], a[:, 1], s=size, alpha=0.5, zorder=4, label=name or None,
                       color=_label_colour(name) if name else "#d62728")
        if isinstance(particles, Mapping):
            ax.legend(fontsize=6, loc="upper right", markerscale=2)
    if path is not None and len(path) > 0:
        pa = np.asarray(path, dtype=float)[:, :2]
        ax.plot(pa[:, 0], pa[:, 1], color="#1f77b4", linewidth=1.5, zorder=5)
        ax.plot(*pa[0], marker="o", color="#1f77b4", zorder=5)
        ax.plot(*pa[-1], marker="*", markersize=10, color="#1f77b4", zorder=5)
    if T_world_cam is not None and intrinsics is not None:
        ax.add_patch(PolygonPatch(view_cone(T_world_cam, intrinsics, reach), closed=True,
                                  facecolor=(1.0, 0.85, 0.2, 0.25), edgecolor=(0.9, 0.6, 0.0), zorder=4))
    if robot_pose is not None:
        x, y, yaw = (float(v) for v in robot_pose)
        ax.add_patch(Circle((x, y), 0.30, facecolor="#555555", edgecolor="black", alpha=0.8, zorder=7))
        ax.arrow(x, y, 0.35 * math.cos(yaw), 0.35 * math.sin(yaw), width=0.04, color="white", zorder=8)
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_xlabel("x (m)", fontsize=8)
    ax.set_ylabel("y (m)", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.set_title(title or f"{getattr(scene, 'name', 'scene')}: top-down map", fontsize=9)


def save_picture(out: Path | str, frame: Frame | None, detections: Sequence[Detection], scene: Any, *,
                 states: Sequence[Any] | None = None, robot_pose: Sequence[float] | None = None,
                 particles: Any = None, path: Any = None, reach: float = 4.0, dpi: int = 110) -> Path:
    """Camera view (when ``frame`` is given) and top-down map side by side, as one PNG."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    ncols = 2 if frame is not None else 1
    fig, axes = plt.subplots(1, ncols, figsize=(6.2 * ncols, 4.8), squeeze=False)
    try:
        if frame is not None:
            draw_camera_view(axes[0, 0], frame, detections)
        draw_top_down(axes[0, -1], scene, states, robot_pose=robot_pose,
                      T_world_cam=None if frame is None else frame.T_world_cam,
                      intrinsics=None if frame is None else frame.intrinsics,
                      reach=reach, particles=particles, path=path)
        fig.tight_layout()
        fig.savefig(out, dpi=dpi)
    finally:
        plt.close(fig)
    return out


@dataclass
class ShowResult:
    scene: str
    out: Path
    detections: list[Detection] = field(default_factory=list)
    look: str = ""

    def to_json(self) -> dict[str, Any]:
        return {"scene": self.scene, "out": str(self.out), "detections": [d.to_json() for d in self.detections]}


def show_target(scene: Any, states: Sequence[Any], robot_pose: Sequence[float]) -> tuple[np.ndarray, str]:
    """Where ``srp sim show`` looks: the top of the table (tabletop), else 3 m ahead at 0.6 m."""
    if scene.kind == "tabletop":
        supports = [s for s in states if s.cls in ("Table", "Desk", "Counter", "CoffeeTable")]
        if supports:
            t = max(supports, key=lambda s: s.size[0] * s.size[1])
            return np.array([t.pose[0], t.pose[1], t.pose[2] + t.size[2]]), t.id
        if states:
            pts = np.array([s.pose[:3] for s in states])
            return pts.mean(axis=0), "the objects"
    x, y, yaw = (float(v) for v in robot_pose)
    return np.array([x + 3.0 * math.cos(yaw), y + 3.0 * math.sin(yaw), 0.6]), "ahead"


def show_scene(scene_path: Path | str, out: Path | str, *, seed: int = 0, gui: bool = False,
               width: int = 640, height: int = 480) -> ShowResult:
    """``srp sim show``: load the scene, build the world, look, capture, detect, draw."""
    from srp_kb.errors import InputError
    from srp_kb.scene.loader import load_scene
    from srp_kb.sim.camera import Camera
    from srp_kb.sim.detector import Detector
    from srp_kb.sim.navigation import look_at
    from srp_kb.sim.world import World

    out = Path(out)
    if out.suffix.lower() != ".png":
        raise InputError(f"--out must name a .png file, got '{out}'; try '{out.with_suffix('.png')}'")
    scene = load_scene(scene_path)
    with World.from_scene(scene, gui=gui, seed=seed) as world:
        states = world.object_states()
        target, what = show_target(scene, states, world.robot.base_pose())
        look_at(world, target)
        frame = Camera(world, width, height).capture()
        detections = Detector(seed=seed).detect(frame, world)
        reach = 2.0 if scene.kind == "tabletop" else 5.0
        try:
            save_picture(out, frame, detections, scene, states=states, robot_pose=world.robot.base_pose(), reach=reach)
        except OSError as exc:
            raise InputError(f"cannot write --out '{out}': {exc.strerror or exc}") from exc
    return ShowResult(scene.name, out, detections, what)
