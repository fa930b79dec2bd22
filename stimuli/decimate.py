"""Mesh decimation by half-edge collapse: fewer triangles where the surface is flat, nothing moved.

A vertex is removed by merging it into a neighbour that stays where it is (a half-edge
collapse), cheapest first by the quadric error (the squared distances from the kept
position to the planes of the removed vertex's faces and the kept one's). Every kept
vertex is an original one, so whatever is stored per vertex (skinning weights, colour)
carries over exactly. A collapse is refused if it would pinch the surface (the link
condition) or turn a face over, so a closed connected surface stays one.
"""
import heapq

import numpy as np


def _plane_quadrics(vertices, faces):
    """(V, 4, 4) per vertex: the sum of p pᵀ over the planes p = (n, -n·a) of its faces."""
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    normals = np.cross(b - a, c - a)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True).clip(1e-12)
    planes = np.concatenate([normals, -np.sum(normals * a, axis=1, keepdims=True)], axis=1)
    outer = planes[:, :, None] * planes[:, None, :]
    quadrics = np.zeros((len(vertices), 4, 4))
    for k in range(3):
        np.add.at(quadrics, faces[:, k], outer)
    return quadrics


def collapse(vertices: np.ndarray, faces: np.ndarray, removable: np.ndarray, fraction: float,
             tolerance: float) -> np.ndarray:
    """(G, 3) int the faces after removing up to that fraction of the removable vertices.

    vertices : (V, 3) float, metres; faces : (F, 3) int, a closed manifold surface
    removable : (V,) bool, the vertices that may go (the others stay, though their faces may change)
    tolerance : metres; no collapse whose quadric error exceeds its square
    The faces index the original vertices; those no face uses any more are the removed ones.
    """
    vertices = np.asarray(vertices, float)
    faces = np.array(faces, np.int64)
    quadrics = _plane_quadrics(vertices, faces)
    homogeneous = np.concatenate([vertices, np.ones((len(vertices), 1))], axis=1)
    vertex_faces: list[set] = [set() for _ in range(len(vertices))]
    for f, face in enumerate(faces.tolist()):
        for v in face:
            vertex_faces[v].add(f)
    alive = np.ones(len(faces), bool)
    version = np.zeros(len(vertices), np.int64)
    normals = np.cross(vertices[faces[:, 1]] - vertices[faces[:, 0]], vertices[faces[:, 2]] - vertices[faces[:, 0]])

    def neighbours(v):
        return {w for f in vertex_faces[v] for w in faces[f]} - {v}

    def cost(u, v):
        q = quadrics[u] + quadrics[v]
        return float(homogeneous[v] @ q @ homogeneous[v])

    heap: list[tuple] = []
    limit = tolerance ** 2
    for u in np.flatnonzero(removable):
        for v in neighbours(u):
            c = cost(u, v)
            if c <= limit:
                heap.append((c, u, v, 0, 0))
    heapq.heapify(heap)
    target = int(fraction * removable.sum())
    removed = 0
    while heap and removed < target:
        _, u, v, version_u, version_v = heapq.heappop(heap)
        if version[u] != version_u or version[v] != version_v or not vertex_faces[u] or not vertex_faces[v]:
            continue
        shared = vertex_faces[u] & vertex_faces[v]
        opposite = {w for f in shared for w in faces[f]} - {u, v}
        if len(shared) != 2 or neighbours(u) & neighbours(v) != opposite:
            continue  # not an interior edge with exactly two faces, or the collapse would pinch the surface
        moved = vertex_faces[u] - shared
        turned = False
        for f in moved:
            corners = np.where(faces[f] == u, v, faces[f])
            normal = np.cross(vertices[corners[1]] - vertices[corners[0]], vertices[corners[2]] - vertices[corners[0]])
            if normal @ normals[f] <= 0.2 * np.linalg.norm(normal) * np.linalg.norm(normals[f]):
                turned = True
                break
        if turned:
            continue
        for f in shared:
            alive[f] = False
            for w in faces[f]:
                vertex_faces[w].discard(f)
        for f in moved:
            faces[f] = np.where(faces[f] == u, v, faces[f])
            normals[f] = np.cross(vertices[faces[f][1]] - vertices[faces[f][0]],
                                  vertices[faces[f][2]] - vertices[faces[f][0]])
            vertex_faces[v].add(f)
        vertex_faces[u] = set()
        quadrics[v] += quadrics[u]
        version[v] += 1
        version[u] += 1
        removed += 1
        for w in neighbours(v):
            for a, b in ((w, v), (v, w)):
                if removable[a]:
                    c = cost(a, b)
                    if c <= limit:
                        heapq.heappush(heap, (c, a, b, version[a], version[b]))
    return faces[alive]
