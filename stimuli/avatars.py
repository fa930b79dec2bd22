"""The avatars a stimulus can show: the ``Body`` interface both implement, and ``AVATARS`` by name.

A body is one avatar at rest in one vertex array, posed on the CPU every frame. Its arrays
are shared by every caller (each body is built once per process), so they are read-only.
"""
from collections.abc import Callable
from typing import Protocol

import numpy as np

from .human import Human
from .mannequin import Mannequin
from .retarget import AvatarPose


class Body(Protocol):
    """vertices, normals : (V, 3) float32, metres, rest pose, feet at y = 0, facing +z
    faces : (F, 3) int; colors : (V, 4) float32 RGBA
    head_rows, hand_rows : (K,) int, the vertices of the head and of both hands
    head_outline_rows : (K,) int, the head's vertices that can be its lowest in the picture in any pose
    still_rows : (K,) int, the vertices that never move
    chin_height, head_top : float, metres at rest; chin_margin : how far below the chin a chin crop sits
    """

    @property
    def vertices(self) -> np.ndarray: ...
    @property
    def normals(self) -> np.ndarray: ...
    @property
    def faces(self) -> np.ndarray: ...
    @property
    def colors(self) -> np.ndarray: ...
    @property
    def head_rows(self) -> np.ndarray: ...
    @property
    def head_outline_rows(self) -> np.ndarray: ...
    @property
    def hand_rows(self) -> np.ndarray: ...
    @property
    def still_rows(self) -> np.ndarray: ...
    @property
    def chin_height(self) -> float: ...
    @property
    def chin_margin(self) -> float: ...
    @property
    def head_top(self) -> float: ...
    @property
    def triangle_count(self) -> int: ...

    def visible_faces(self, lowest: float, head: bool) -> np.ndarray:
        """(G, 3) the faces that can be in a picture whose bottom edge is above ``lowest`` (m) everywhere,
        with or without the head's."""
        ...

    def pose(self, pose: AvatarPose, frame: int, offset: np.ndarray,
             rows: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Vertices and normals (V, 3) float32 in the world for one frame, the avatar moved by offset;
        with rows (K,) int, only those vertices in that order (then (K, 3) each)."""
        ...


AVATARS: dict[str, Callable[[], Body]] = {"human": Human.build, "mannequin": Mannequin.build}


def check_avatar(avatar: str) -> str:
    if avatar not in AVATARS:
        raise ValueError(f"avatar must be one of {', '.join(AVATARS)}, not {avatar!r}")
    return avatar


def build_body(avatar: str) -> Body:
    """The named body, built once per process."""
    return AVATARS[check_avatar(avatar)]()

