"""The mannequin: a smooth, textureless, gender-neutral figure built from trimesh primitives.

Each part is a rigid mesh in its own frame (``body.py``); the whole avatar is one
vertex array posed on the CPU each frame, because on llvmpipe every extra draw call
costs more than moving a few thousand vertices in numpy.
"""
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import trimesh

from . import body
from .retarget import AvatarPose
from .skeleton import FINGERS, SIDES

CLAY = (0.80, 0.77, 0.73, 1.0)  # RGBA, linear-ish before the shader's gamma
Z_TO_Y = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, -1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]])


def limb(length: float, r0: float, r1: float, sections: int = 12, cap_rings: int = 3) -> trimesh.Trimesh:
    """A tapered capsule along +y from the origin: rounded joint of radius r0, end of radius r1."""
    points = []
    for a in np.linspace(-np.pi / 2, 0.0, cap_rings + 1):
        points.append((r0 * np.cos(a), r0 * np.sin(a)))
    for a in np.linspace(0.0, np.pi / 2, cap_rings + 1):
        points.append((r1 * np.cos(a), length + r1 * np.sin(a)))
    profile = np.array(points)
    profile[[0, -1], 0] = 0.0
    mesh = trimesh.creation.revolve(profile, sections=sections)
    mesh.apply_transform(Z_TO_Y)
    return mesh


def ellipsoid(centre, radii, subdivisions: int = 2) -> trimesh.Trimesh:
    mesh = trimesh.creation.icosphere(subdivisions=subdivisions)
    mesh.apply_scale(radii)
    mesh.apply_translation(centre)
    return mesh


def loft(rings: list[tuple[float, float, float]], sections: int = 28) -> trimesh.Trimesh:
    """A closed body through horizontal elliptic rings [(height, half-width, half-depth), ...]."""
    angles = np.linspace(0.0, 2 * np.pi, sections, endpoint=False)
    vertices = [[0.0, rings[0][0], 0.0]]
    for y, a, b in rings:
        vertices += [[a * np.cos(t), y, b * np.sin(t)] for t in angles]
    vertices.append([0.0, rings[-1][0], 0.0])
    faces = []
    last = len(vertices) - 1
    for k in range(sections):
        nxt = (k + 1) % sections
        faces.append([0, 1 + nxt, 1 + k])
        top = 1 + (len(rings) - 1) * sections
        faces.append([last, top + k, top + nxt])
    for r in range(len(rings) - 1):
        lo, hi = 1 + r * sections, 1 + (r + 1) * sections
        for k in range(sections):
            nxt = (k + 1) % sections
            faces += [[lo + k, lo + nxt, hi + nxt], [lo + k, hi + nxt, hi + k]]
    mesh = trimesh.Trimesh(np.array(vertices), np.array(faces), process=True)
    mesh.fix_normals()
    return mesh


def _relative(mesh, origin):
    mesh = mesh.copy()
    mesh.apply_translation(-np.asarray(origin))
    return mesh


def _mirror(mesh, matrix):
    mesh = mesh.copy()
    mesh.vertices = mesh.vertices @ matrix.T
    mesh.faces = mesh.faces[:, ::-1]
    return mesh


def part_meshes() -> dict:
    """{part name: trimesh in the part's own frame}."""
    parts = {}
    pelvis = [loft([
        (0.86, 0.085, 0.070), (0.885, 0.140, 0.098), (0.93, 0.166, 0.110), (0.98, 0.163, 0.108),
        (1.03, 0.145, 0.100), (1.08, 0.130, 0.094), (1.13, 0.122, 0.091), (1.17, 0.116, 0.088),
        (1.19, 0.09, 0.07),
    ], sections=28)]
    for x in (-0.088, 0.088):
        thigh = limb(0.43, 0.078, 0.055, sections=12)
        thigh.apply_transform(trimesh.transformations.rotation_matrix(np.pi, [0, 0, 1]))
        thigh.apply_translation([x, 0.93, 0.0])
        shin = limb(0.42, 0.048, 0.040, sections=10, cap_rings=2)
        shin.apply_transform(trimesh.transformations.rotation_matrix(np.pi, [0, 0, 1]))
        shin.apply_translation([x * 1.05, 0.50, 0.0])
        foot = ellipsoid([x * 1.1, 0.045, 0.06], [0.045, 0.035, 0.12], subdivisions=1)
        pelvis += [thigh, shin, foot]
    parts["pelvis"] = trimesh.util.concatenate(pelvis)
    chest = loft([
        (1.085, 0.10, 0.075), (1.11, 0.140, 0.100), (1.18, 0.152, 0.107), (1.25, 0.163, 0.112), (1.32, 0.170, 0.111),
        (1.375, 0.166, 0.102), (1.41, 0.140, 0.088), (1.432, 0.085, 0.062), (1.44, 0.05, 0.045),
    ])
    neck = limb(0.19, 0.055, 0.05, sections=16)
    neck.apply_translation(body.NECK - [0.0, 0.05, 0.0])
    head = ellipsoid(body.HEAD_CENTRE, body.HEAD_RADII, subdivisions=2)
    parts["chest"] = _relative(trimesh.util.concatenate([chest, neck, head]), body.LUMBAR)

    right = {
        "clavicle": limb(body.CLAVICLE, 0.05, 0.053),
        "upper_arm": limb(body.UPPER_ARM, 0.05, 0.041),
        "forearm": limb(body.FOREARM, 0.042, 0.029),
        "hand": trimesh.util.concatenate([
            ellipsoid([0.0, 0.0, 0.0], [0.027, 0.027, 0.022], subdivisions=1),
            ellipsoid([0.002, 0.05, 0.0], [0.043, 0.05, 0.0165], subdivisions=2),
        ]),
    }
    right["forearm"].apply_scale([1.0, 1.0, 0.78])
    for finger in FINGERS:
        radius = body.FINGER_RADII[finger]
        for k, length in enumerate(body.FINGER_SEGMENTS[finger]):
            r0 = radius * (1.3 if finger == "thumb" and k == 0 else 1.0) * (0.93 ** k)
            right[f"{finger}_{k + 1}"] = limb(length, r0, r0 * 0.9, sections=8, cap_rings=2)
    for side in SIDES:
        for name, mesh in right.items():
            if side == "left":
                # Arms mirror across the body's midplane; a hand's frame has its own handedness.
                is_hand = name == "hand" or name.split("_")[0] in FINGERS
                mesh = _mirror(mesh, body.MIRROR_Z) if is_hand else mesh
            parts[f"{side}_{name}"] = mesh
    return parts


HEAD_PART = "chest"


@dataclass(frozen=True)
class Mannequin:
    """All parts in one array: vertices and normals in part frames, faces, each part's rows, one clay colour.

    The arrays are shared by every caller (``build`` makes one per process), so they are read-only.
    """

    vertices: np.ndarray
    normals: np.ndarray
    faces: np.ndarray
    colors: np.ndarray
    parts: tuple
    head_rows: np.ndarray
    hand_rows: np.ndarray

    @classmethod
    @lru_cache(maxsize=1)
    def build(cls) -> "Mannequin":
        meshes = part_meshes()
        vertices, normals, faces, parts, start = [], [], [], [], 0
        head_rows = np.zeros(0, np.int64)
        for name, mesh in meshes.items():
            faces.append(mesh.faces + start)
            vertices.append(np.asarray(mesh.vertices))
            normals.append(np.asarray(mesh.vertex_normals))
            parts.append((name, start, start + len(mesh.vertices)))
            if name == HEAD_PART:
                head_rows = _head_rows(mesh, start)
            start += len(mesh.vertices)
        hand_rows = np.concatenate([np.arange(lo, hi) for name, lo, hi in parts
                                    if name.split("_")[1:2] in (["hand"],) + tuple([f] for f in FINGERS)])
        colors = np.tile(np.array(CLAY, np.float32), (start, 1))
        mannequin = cls(np.concatenate(vertices).astype(np.float32), np.concatenate(normals).astype(np.float32),
                        np.concatenate(faces), colors, tuple(parts), head_rows, hand_rows)
        for array in (mannequin.vertices, mannequin.normals, mannequin.faces, colors, head_rows, hand_rows):
            array.flags.writeable = False
        return mannequin

    @property
    def triangle_count(self) -> int:
        return len(self.faces)

    def visible_faces(self, lowest: float, head: bool) -> np.ndarray:
        """All faces: the head, above a chin crop's top edge, is hidden by it."""
        return self.faces

    @property
    def head_top(self) -> float:
        return float(body.HEAD_CENTRE[1] + body.HEAD_RADII[1])

    @property
    def chin_height(self) -> float:
        return float(body.CHIN_HEIGHT)

    @property
    def chin_margin(self) -> float:
        return 0.02

    @property
    def head_outline_rows(self) -> np.ndarray:
        """(K,) int: all the head's vertices (few, on one rigid part)."""
        return self.head_rows

    @property
    def still_rows(self) -> np.ndarray:
        """(0,) int: every part may move."""
        return np.zeros(0, np.int64)

    def pose(self, pose: AvatarPose, frame: int, offset: np.ndarray,
             rows: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Vertices and normals (V, 3) float32 in the world for one frame, the avatar moved by offset.

        rows : (K,) int, optional: only these vertices, in this order (then (K, 3) each).
        """
        positions = np.empty_like(self.vertices)
        normals = np.empty_like(self.normals)
        for name, lo, hi in self.parts:
            rotation = pose.rotations[name][frame].astype(np.float32)
            positions[lo:hi] = self.vertices[lo:hi] @ rotation.T + (pose.origins[name][frame] + offset)
            normals[lo:hi] = self.normals[lo:hi] @ rotation.T
        return (positions, normals) if rows is None else (positions[rows], normals[rows])


def _head_rows(chest_mesh, start):
    """(K,) int: the head is the last mesh concatenated into the chest; its vertices are the chest's last ones."""
    count = len(trimesh.creation.icosphere(subdivisions=2).vertices)
    end = start + len(chest_mesh.vertices)
    return np.arange(end - count, end)
