"""The node tree of a glTF file: which nodes the file's scene draws, each node's parent and its
rest transform.

The scene is walked from its root nodes (the `scene` the file names, else the first; a file
without scenes draws every node that is nobody's child). A node reached a second time (a second
parent or a cycle), a child index that does not exist, a node deeper than MAX_NODE_DEPTH and a
node whose transform is broken are skipped with one warning each, with everything below them;
the rest of the tree is drawn. Nodes outside the scene (a skeleton kept apart, say) get parents
and transforms the same way but are never drawn and never warned about.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from viewer.scene.animation import NodeGraph
from viewer.scene.gltf_checks import MAX_NODE_DEPTH, Broken, items, obj, short
from viewer.scene.gltf_json import GltfDocument

IDENTITY_TRS = (np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]), np.ones(3))


@dataclass
class NodeTree:
    order: list[int]  # the scene's nodes, parents before children
    parents: list[int]  # per node of the file: its parent, -1 for a root (or a node left out)
    graph: NodeGraph  # parents and rest transforms, for every node of the file


def _parentless(nodes: list) -> list[int]:
    """Nodes no node names as a child."""
    children = {c for n in nodes if isinstance(n, dict) and isinstance(n.get("children"), list)
                for c in n["children"] if isinstance(c, int)}
    return [i for i in range(len(nodes)) if i not in children]


def scene_roots(doc: GltfDocument, warnings: list[str]) -> tuple[list, str]:
    """The root node indices of the file's scene, as written (not yet checked), and where they are."""
    scenes = doc.list("scenes")
    if not scenes:
        return _parentless(doc.list("nodes")), "/nodes"
    si = doc.tree.get("scene", 0)
    if isinstance(si, bool) or not isinstance(si, int) or not 0 <= si < len(scenes):
        warnings.append(f"/scene: {short(si)} is not an index into scenes ({len(scenes)}): the first scene is drawn")
        si = 0
    try:
        s = obj(f"/scenes/{si}", scenes[si], False)
        return items(f"/scenes/{si}/nodes", s.get("nodes", [])), f"/scenes/{si}/nodes"
    except Broken as exc:
        warnings.append(f"{exc}: the scene has no nodes")
        return [], f"/scenes/{si}/nodes"


def node_tree(doc: GltfDocument, warnings: list[str]) -> NodeTree:
    nodes = doc.list("nodes")
    parents = [-1] * len(nodes)
    rest: list[tuple] = [IDENTITY_TRS] * len(nodes)
    seen: set[int] = set()
    order: list[int] = []
    roots, where = scene_roots(doc, warnings)

    def walk(start: list, start_where: str, in_scene: bool) -> None:
        say = warnings.append if in_scene else (lambda _: None)
        # (node, parent, depth, index in the parent's children); the pointer is made only to warn
        stack = [(start[k], -1, 0, k) for k in range(len(start) - 1, -1, -1)]
        while stack:
            i, parent, depth, k = stack.pop()
            at = (lambda: f"{start_where}/{k}" if parent < 0 else f"/nodes/{parent}/children/{k}")
            if isinstance(i, bool) or not isinstance(i, int) or not 0 <= i < len(nodes):
                say(f"{at()}: {short(i)} is not an index into nodes ({len(nodes)}): ignored")
                continue
            if i in seen:
                say(f"{at()}: node {i} is reached a second time (a second parent, or a cycle): ignored there")
                continue
            if depth >= MAX_NODE_DEPTH:
                say(f"/nodes/{i}: is {depth + 1} levels deep in the node hierarchy (at most {MAX_NODE_DEPTH}): "
                    "it and its children are skipped")
                continue
            try:
                n = doc.checks.node(i)
            except Broken as exc:
                say(f"/nodes/{i} and its children are skipped: {exc}")
                continue
            seen.add(i)
            parents[i] = parent
            rest[i] = _rest(n)
            if in_scene:
                order.append(i)
            children = n.get("children", ())
            stack.extend((children[c], i, depth + 1, c) for c in range(len(children) - 1, -1, -1))

    walk(roots, where, True)
    # Nodes outside the scene: trees kept apart (a skeleton) from their own roots, then whatever a
    # cycle left unreached.
    walk([i for i in _parentless(nodes) if i not in seen], "/nodes", False)
    walk([i for i in range(len(nodes)) if i not in seen], "/nodes", False)
    return NodeTree(order, parents, NodeGraph(parents, rest))


def _rest(n: dict) -> tuple:
    if "matrix" in n:
        return ("matrix", np.asarray(n["matrix"], dtype=np.float64).reshape(4, 4).T)
    return (np.asarray(n.get("translation", (0.0, 0.0, 0.0)), dtype=np.float64),
            np.asarray(n.get("rotation", (0.0, 0.0, 0.0, 1.0)), dtype=np.float64),
            np.asarray(n.get("scale", (1.0, 1.0, 1.0)), dtype=np.float64))
