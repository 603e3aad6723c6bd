"""Matplotlib figures of the demo report: the scene graph as a graph, precision/recall curves, disparity error
maps and error curves, per-stage timing bars, the OctoMap seen from above.

Every function returns a :class:`matplotlib.figure.Figure` built without pyplot (Agg canvas, no display, no
global state); :func:`holoscene.viz.report.figure_png` renders it.
"""
from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

__all__ = ["scene_graph_figure", "pr_curves_figure", "error_map_figure", "error_curve_figure", "timing_figure",
           "octomap_figure"]

#: how each relation type is drawn: colour, line style, arrow (support and parent are directed)
EDGE_STYLE = {"support": ("#2f9e44", "solid", True), "parent": ("#9c36b5", "dashed", True),
              "adjacency": ("#f08c00", "dotted", False)}
SPREAD = 0.5  #: metres: the spring length that separates stacked objects in the scene-graph drawing


def _figure(w: float, h: float):
    from matplotlib.figure import Figure

    return Figure(figsize=(w, h), layout="constrained")


def _graph_layout(graph, seed: int = 0) -> dict[str, np.ndarray]:
    """Node positions in metres: objects start at their box centre seen from above and a short spring
    relaxation (natural length ``SPREAD``) pulls apart objects stacked on one spot (a book on a desk) without
    moving the layout far from the map; a room then sits at the mean of its objects (else its box centre)."""
    import networkx as nx

    pos: dict[str, np.ndarray] = {o.id: np.asarray(o.box.center[:2], float) for o in graph.objects.values()}
    if len(pos) > 1:
        G = nx.Graph()
        G.add_nodes_from(pos)
        G.add_edges_from((r.source, r.target) for r in graph.relations if r.source in pos and r.target in pos)
        pos = nx.spring_layout(G, pos=pos, k=SPREAD, iterations=12, seed=seed, scale=None, center=None)
    for r in graph.rooms.values():
        mine = [pos[o.id] for o in graph.objects.values() if o.room == r.id]
        if mine:
            pos[r.id] = np.mean(mine, axis=0)
        elif r.box is not None:
            pos[r.id] = np.asarray(r.box.center[:2], float)
    return pos


def _draw_graph(ax, graph, title: str) -> None:
    import networkx as nx
    from matplotlib import colormaps

    pos = _graph_layout(graph)
    G = nx.DiGraph()
    G.add_nodes_from(pos)
    rooms = list(graph.rooms)
    cmap = colormaps["tab10"]
    room_colour = {r: cmap(i % 10) for i, r in enumerate(rooms)}
    member = [(o.id, o.room) for o in graph.objects.values() if o.room in pos]
    nx.draw_networkx_edges(G, pos, edgelist=member, ax=ax, edge_color="#dddddd", width=0.7, arrows=False)
    for kind, (colour, style, arrow) in EDGE_STYLE.items():
        edges = [(r.source, r.target) for r in graph.relations if r.type == kind and r.source in pos
                 and r.target in pos]
        if edges:
            bend = {"arrowsize": 12, "node_size": 160, "connectionstyle": "arc3,rad=0.12"} if arrow else {}
            nx.draw_networkx_edges(G, pos, edgelist=edges, ax=ax, edge_color=colour, style=style, width=1.8,
                                   arrows=arrow, **bend)
    objs = list(graph.objects.values())
    nx.draw_networkx_nodes(G, pos, nodelist=[o.id for o in objs], ax=ax, node_size=160,
                           node_color=[room_colour.get(o.room, (0.6, 0.6, 0.6, 1.0)) for o in objs],
                           edgecolors="black", linewidths=0.6)
    if rooms:
        nx.draw_networkx_nodes(G, pos, nodelist=rooms, ax=ax, node_shape="s", node_size=700,
                               node_color=[room_colour[r] for r in rooms], edgecolors="black", linewidths=1.5)
    labels = {o.id: o.category.replace("_", " ") for o in objs}
    nx.draw_networkx_labels(G, pos, {k: f"{v}\n" for k, v in labels.items()}, ax=ax, font_size=8,
                            verticalalignment="bottom")
    nx.draw_networkx_labels(G, pos, {r: graph.rooms[r].scene_type.replace("_", " ") for r in rooms}, ax=ax,
                            font_size=9, font_weight="bold", verticalalignment="top")
    ax.set_title(f"{title}: {len(graph.rooms)} rooms, {len(objs)} objects, {len(graph.relations)} relations",
                 fontsize=11)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.tick_params(labelleft=True, labelbottom=True, left=True, bottom=True)


def scene_graph_figure(graphs: Mapping[str, object]):
    """One panel per (title, SceneGraph): objects (circles, coloured by room) near their position seen from
    above, rooms (squares), room membership (grey) and the support / parent / adjacency relations."""
    from matplotlib.lines import Line2D

    fig = _figure(7.2 * len(graphs), 6.6)
    axes = fig.subplots(1, len(graphs), squeeze=False)[0]
    for ax, (title, g) in zip(axes, graphs.items()):
        _draw_graph(ax, g, title)
    handles = [Line2D([], [], color=c, linestyle=s, linewidth=2, label=f"{k}" + (" (A \u2192 B: A on / in B)"
               if k != "adjacency" else "")) for k, (c, s, _) in EDGE_STYLE.items()]
    handles += [Line2D([], [], color="#cccccc", linewidth=1, label="in room"),
                Line2D([], [], marker="s", color="w", markerfacecolor="#bbbbbb", markeredgecolor="black",
                       markersize=11, label="room"),
                Line2D([], [], marker="o", color="w", markerfacecolor="#bbbbbb", markeredgecolor="black",
                       markersize=8, label="object (colour: its room)")]
    fig.legend(handles=handles, loc="outside lower center", ncol=6, fontsize=9, frameon=False)
    return fig


def pr_curves_figure(curves: Mapping[str, Mapping[str, tuple[np.ndarray, np.ndarray, float]]], columns: int = 4):
    """Precision against recall per class; ``curves[class][variant] = (recall, precision, AP)``."""
    n = max(1, len(curves))
    cols = min(columns, n)
    rows = -(-n // cols)
    fig = _figure(3.3 * cols, 3.0 * rows)
    axes = fig.subplots(rows, cols, squeeze=False).ravel()
    for ax, (cls, variants) in zip(axes, curves.items()):
        for (name, (rec, prec, ap)), colour in zip(variants.items(), ("#1c7ed6", "#e8590c", "#2f9e44")):
            r = np.concatenate([[0.0], np.asarray(rec, float)])
            p = np.concatenate([[1.0], np.asarray(prec, float)])
            ax.step(r, p, where="post", color=colour, linewidth=1.6, label=f"{name} (AP {ap:.3f})")
        ax.set_title(cls, fontsize=11)
        ax.set_xlim(0, 1.02)
        ax.set_ylim(0, 1.05)
        ax.grid(alpha=0.3)
        ax.set_xlabel("recall")
        ax.set_ylabel("precision")
        ax.legend(fontsize=8, loc="lower left")
    for ax in axes[n:]:
        ax.set_visible(False)
    return fig


def error_map_figure(disparity: np.ndarray, ground_truth: np.ndarray, title: str, vmax: float = 8.0):
    """|disparity - GT| in pixels (colour bar), grey where there is GT but no estimate, black without GT."""
    from matplotlib import colormaps
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    from .._validation import disparity_map, number

    d, gt = disparity_map(disparity, "disparity"), disparity_map(ground_truth, "ground_truth")
    if d.shape != gt.shape:
        raise ValueError(f"disparity has shape {d.shape}, ground_truth {gt.shape}: they must match")
    if not number(vmax, "vmax") > 0:
        raise ValueError(f"vmax must be > 0, got {vmax!r}")
    err = np.abs(d.astype(float) - gt)
    h, w = gt.shape
    fig = _figure(min(9.0, 2.0 + 7.0 * w / max(w, h)), 7.0 * h / max(w, h) * 0.85 + 0.8)
    ax = fig.subplots()
    rgba = colormaps["inferno"](np.clip(np.nan_to_num(err, nan=0.0) / vmax, 0, 1))
    rgba[np.isfinite(gt) & ~np.isfinite(err)] = (0.6, 0.6, 0.6, 1.0)
    rgba[~np.isfinite(gt)] = (0.0, 0.0, 0.0, 1.0)
    ax.imshow(rgba, interpolation="nearest")
    fig.colorbar(ScalarMappable(Normalize(0, vmax), colormaps["inferno"]), ax=ax, shrink=0.85,
                 label=f"|error| [px] (clipped at {vmax:g})")
    ax.set_title(title, fontsize=11)
    ax.set_axis_off()
    return fig


def error_curve_figure(errors: Mapping[str, np.ndarray], max_error: float = 10.0):
    """Fraction of the GT pixels whose error is at most t, against t, per method (missing estimates never
    count as good, so a curve tops out at the method's density)."""
    fig = _figure(5.2, 3.6)
    ax = fig.subplots()
    t = np.linspace(0, max_error, 201)
    for name, e in errors.items():
        e = np.asarray(e, float).ravel()
        ok = np.sort(e[np.isfinite(e)])
        frac = np.searchsorted(ok, t, side="right") / max(e.size, 1)
        ax.plot(t, frac, linewidth=1.8, label=name)
    ax.axvline(2.0, color="#888888", linestyle=":", linewidth=1)
    ax.set_xlabel("error threshold t [px]")
    ax.set_ylabel("fraction of GT pixels with error \u2264 t")
    ax.set_ylim(0, 1.0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=9, loc="lower right")
    return fig


def timing_figure(parts: Mapping[str, Mapping[str, float]], unit: str = "ms per frame"):
    """Horizontal bars of the time per stage, one panel per part (``parts[title][stage] = time``)."""
    n = max(1, len(parts))
    heights = [max(1.6, 0.24 * len(v) + 0.8) for v in parts.values()] or [1.6]
    fig = _figure(7.5, sum(heights) + 0.3)
    axes = fig.subplots(n, 1, squeeze=False, height_ratios=heights).ravel()
    for ax, (title, stages) in zip(axes, parts.items()):
        names = list(stages)[::-1]
        vals = np.array([stages[s] for s in names], float)
        total = vals.sum()
        bars = ax.barh(names, vals, color="#4c8bd6")
        for b, v in zip(bars, vals):
            ax.text(b.get_width(), b.get_y() + b.get_height() / 2, f" {v:.1f} ({100 * v / total:.0f} %)"
                    if total else f" {v:.1f}", va="center", fontsize=8)
        ax.set_title(f"{title}: {total:.1f} {unit} in all", fontsize=11)
        ax.set_xlabel(unit)
        ax.set_xlim(0, max(vals.max() * 1.25, 1e-9) if len(vals) else 1)
        ax.tick_params(axis="y", labelsize=8)
        ax.grid(axis="x", alpha=0.3)
    return fig


def octomap_figure(points: np.ndarray, resolution: float, trajectory: Sequence[np.ndarray] | None = None):
    """The occupied voxel centres seen from above, coloured by height, with the camera path."""
    pts = np.asarray(points, float).reshape(-1, 3)
    fig = _figure(7.0, 5.0)
    ax = fig.subplots()
    order = np.argsort(pts[:, 2])  # higher voxels drawn last: the top view
    sc = ax.scatter(pts[order, 0], pts[order, 1], c=pts[order, 2], s=1.5, cmap="viridis", marker="s",
                    linewidths=0)
    if trajectory is not None and len(trajectory):
        tr = np.asarray(trajectory, float)
        ax.plot(tr[:, 0], tr[:, 1], color="#e03131", linewidth=1.5, label="camera path")
        ax.legend(fontsize=9, loc="upper right")
    fig.colorbar(sc, ax=ax, label="voxel height z [m]", shrink=0.85)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"OctoMap, occupied voxels from above ({len(pts)} voxels of {100 * resolution:.0f} cm)",
                 fontsize=11)
    return fig
