"""Pictures the front end writes to runs/: the scene graph drawn (networkx + matplotlib)."""

from __future__ import annotations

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
