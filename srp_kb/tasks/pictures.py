"""Pictures the front end writes to runs/: the scene graph drawn (networkx + matplotlib)."""

from __future__ import annotations

import warnings
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import networkx as nx  # noqa: E402

from srp_kb.scene.graph import SceneGraph  # noqa: E402

_EDGE_COLOURS = {"on": "#1f77b4", "in": "#d62728", "near": "#2ca02c"}


def _layers(graph: SceneGraph) -> dict[str, tuple[float, float]]:
    """Supporters above what they support: depth of the support chain gives the row."""
    nodes = list(graph.graph.nodes)
    depth: dict[str, int] = {}

    def level(n: str, seen: frozenset[str] = frozenset()) -> int:
        if n in depth:
            return depth[n]
        sup = graph.supporter.get(n)
        d = 0 if sup is None or sup in seen else level(sup, seen | {n}) + 1
        depth[n] = d
        return d

    for n in nodes:
        level(n)
    rows: dict[int, list[str]] = {}
    for n in sorted(nodes):
        rows.setdefault(depth[n], []).append(n)
    pos: dict[str, tuple[float, float]] = {}
    for d in sorted(rows):
        # order each row under its supporters so that support edges do not cross
        members = sorted(rows[d], key=lambda n: (pos.get(graph.supporter.get(n) or "", (0.0, 0.0))[0], n))
        for i, n in enumerate(members):
            pos[n] = (i - (len(members) - 1) / 2.0, -float(d))
    return pos


def draw_scene_graph(graph: SceneGraph, classes: dict[str, str], out: Path | str, title: str) -> Path:
    """Draw objects as nodes (id and class) and on/in/near as coloured, labelled edges."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(7.5, 5.0), dpi=110)
    pos = _layers(graph)
    g = graph.graph
    labels = {n: f"{n}\n({classes.get(n, '')})" if classes.get(n) else n for n in g.nodes}
    nx.draw_networkx_nodes(g, pos, ax=ax, node_size=2200, node_color="#f5f0e1", edgecolors="#555")
    nx.draw_networkx_labels(g, pos, labels=labels, ax=ax, font_size=8)
    for rel, colour in _EDGE_COLOURS.items():
        edges = [(a, b) for a, b, d in g.edges(data=True) if d.get("relation") == rel]
        if not edges:
            continue
        nx.draw_networkx_edges(
            g, pos, edgelist=edges, ax=ax, edge_color=colour, arrows=rel != "near",
            style="dashed" if rel == "near" else "solid", node_size=2200, width=1.8,
        )
        nx.draw_networkx_edge_labels(g, pos, edge_labels={e: rel for e in edges}, ax=ax,
                                     font_color=colour, font_size=8)
    clear = [n for n in graph.clear if n in g.nodes]
    ax.set_title(f"{title}\nclear: {', '.join(clear) or '-'}", fontsize=10)
    ax.axis("off")
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)
    return out


def draw_search(scene, states, robot_pose, particles, weights, path, target: str, found_xy,  # noqa: ANN001
                out: Path | str, title: str) -> Path:
    """Belief particles over the floor map with the search path (seed figures 5.3 and 5.7):
    the whole building above, the searched part enlarged below."""
    import numpy as np

    from srp_kb.sim.drawing import draw_top_down

    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    walls = np.array([[*w.start] for w in scene.walls] + [[*w.end] for w in scene.walls]) if scene.walls else \
        np.asarray(particles)
    x0, y0 = walls.min(0)
    x1, y1 = walls.max(0)
    w = np.asarray(weights, dtype=float)
    pts = np.asarray(particles, dtype=float)[:, :2]
    order = np.argsort(-w)
    keep = order[: max(1, int(np.searchsorted(np.cumsum(w[order]) / max(w.sum(), 1e-12), 0.9)) + 1)]
    (zx0, zy0), (zx1, zy1) = pts[keep].min(0) - 1.0, pts[keep].max(0) + 1.0
    aspect = max((y1 - y0) / max(x1 - x0, 1e-6), 0.12)
    zaspect = min(max((zy1 - zy0) / max(zx1 - zx0, 1e-6), 0.3), 1.5)
    fig, (top, zoom) = plt.subplots(2, 1, figsize=(10, 10 * (aspect + zaspect) + 1.2), dpi=100,
                                    gridspec_kw={"height_ratios": [aspect, zaspect]}, layout="constrained")
    cloud = np.column_stack([particles, weights])
    for ax in (top, zoom):
        draw_top_down(ax, scene, states, robot_pose=robot_pose, particles={target: cloud}, path=path,
                      title=title if ax is top else "enlarged: 90% of the belief when the search ended",
                      label_objects=ax is zoom)
        if found_xy is not None:
            ax.plot(*found_xy, marker="X", markersize=12, color="#2ca02c", zorder=9, linestyle="none")
    zoom.set_xlim(zx0, zx1)
    zoom.set_ylim(zy0, zy1)
    with warnings.catch_warnings():  # equal-aspect maps leave the layout engine no slack; harmless
        warnings.filterwarnings("ignore", message="constrained_layout not applied")
        fig.savefig(out)
    plt.close(fig)
    return out
