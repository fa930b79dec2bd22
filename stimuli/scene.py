"""The stimulus scene: two identical avatars 1.5 m apart facing a camera 3 m in front.

Two framings. ``head`` (the default) shows the whole gesture: the camera looks straight
ahead from chest height, the picture's top edge a little above the head, so that raised
hands stay in view; the head shows, still relative to the chest, its face a smooth mask.
``chin`` is the paper's crop: the camera looks straight ahead from just below the chin,
with its principal point on the picture's top row (a shift lens), so the top edge is the
horizontal plane at that height and no part of the head can enter the frame at any depth
(checked every frame). Verticals stay vertical in both.
"""
from collections.abc import Generator
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from . import gl
from .avatars import Body, build_body, check_avatar
from .retarget import AvatarPose

pyrender = gl.pyrender

FRAMINGS = ("head", "chin")
DEEPEST = 0.5  # m behind the avatars' plane: their still legs reach no further back
BACKGROUND = (0.56, 0.58, 0.60)
SKIN = (0.80, 0.77, 0.73, 1.0)
KEY_LIGHT = np.array([-0.35, 0.55, 1.0])
FILL_LIGHT = np.array([0.6, 0.1, 1.0])

def check_framing(framing: str) -> str:
    if framing not in FRAMINGS:
        raise ValueError(f"framing must be one of {', '.join(FRAMINGS)}, not {framing!r}")
    return framing


@dataclass(frozen=True)
class Framing:
    width: int = 1000
    height: int = 360
    spacing: float = 1.5
    camera_distance: float = 3.0
    min_view_width: float = 3.0
    min_view_height: float = 0.85
    avatar: str = "human"
    crop: str = "head"  # one of FRAMINGS
    # The head crop's top edge, at the avatars' plane, this far above the head (m): room for a hand raised
    # above it, while the bottom edge stays below the hanging hands at the hips, the still figure's too
    # (bench/framing.py measures how often a hand still leaves the picture).
    headroom: float = 0.06

    def __post_init__(self):
        check_avatar(self.avatar)
        check_framing(self.crop)

    @property
    def shows_head(self) -> bool:
        return self.crop == "head"

    @cached_property
    def top(self) -> float:
        """Height (m) of the picture's top edge at the avatars' plane: above the head, or just below the chin."""
        body = build_body(self.avatar)
        return body.head_top + self.headroom if self.shows_head else body.chin_height - body.chin_margin

    @cached_property
    def camera_height(self) -> float:
        """Height of the camera (m): the picture's middle at the avatars' plane, or the chin crop's top edge."""
        if not self.shows_head:
            return self.top
        return self.top - self.height / 2 / self.focal * self.camera_distance

    @cached_property
    def principal_row(self) -> float:
        """The picture row (from the top) the camera looks at level: the middle, or the top row for the chin."""
        return self.focal * (self.top - self.camera_height) / self.camera_distance

    @cached_property
    def lowest_visible(self) -> float:
        """Height (m) below which nothing up to ``DEEPEST`` behind the avatars can be in the picture."""
        below = (self.height - self.principal_row) / self.focal
        return self.camera_height - below * (self.camera_distance + DEEPEST)

    @cached_property
    def focal(self) -> float:
        """Pixels per metre-at-1-m: wide enough for both avatars' reach, tall enough for the hips (chin crop)."""
        return min(self.width * self.camera_distance / self.min_view_width,
                   self.height * self.camera_distance / self.min_view_height)

    @cached_property
    def offsets(self) -> tuple[np.ndarray, np.ndarray]:
        """World offsets of the left and right avatar (as the viewer sees them); read-only."""
        return (_read_only([-self.spacing / 2, 0.0, 0.0]), _read_only([self.spacing / 2, 0.0, 0.0]))

    @cached_property
    def camera_position(self) -> np.ndarray:
        """Read-only."""
        return _read_only([0.0, self.camera_height, self.camera_distance])

    def project(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) world points -> (N, 2) pixel columns and rows (row 0 at the top)."""
        x, y, z = self.camera_position
        scale = self.focal / (z - points[:, 2])
        return np.stack([self.width / 2 + scale * (points[:, 0] - x),
                         self.principal_row - scale * (points[:, 1] - y)], axis=1)

    def columns(self, points: np.ndarray) -> tuple[float, float]:
        """The lowest and highest picture column of (N, 3) world points (what ``project`` gives, cheaper)."""
        x, _, z = self.camera_position
        columns = (points[:, 0] - x) / (z - points[:, 2])
        return self.width / 2 + self.focal * float(columns.min()), self.width / 2 + self.focal * float(columns.max())


@dataclass
class FrameCheck:
    """Per clip: frames where any head vertex showed, and per side (left, right, as the viewer sees them)
    the frames where a vertex of that avatar's hands lay outside the picture."""

    head_visible: list = field(default_factory=list)
    hand_outside: tuple[list, list] = field(default_factory=lambda: ([], []))


class Stage:
    """One GL context with the two-avatar scene (the body ``framing.avatar`` names); renders posed frames."""

    def __init__(self, framing: Framing = Framing(), antialias: str = "edges"):
        self.framing = framing
        self.body = build_body(framing.avatar)
        key, fill = (v / np.linalg.norm(v) for v in (KEY_LIGHT, FILL_LIGHT))
        self.renderer = gl.FrameRenderer(framing.width, framing.height, {
            "base_color": np.array(SKIN), "key_dir": key, "fill_dir": fill,
            "cam_pos": framing.camera_position,
        }, antialias=antialias)
        self.scene = pyrender.Scene(bg_color=list(BACKGROUND) + [1.0], ambient_light=[0, 0, 0])
        self.avatars = tuple(_AvatarRows.build(self.body, framing, offset) for offset in framing.offsets)
        # One vertex buffer: both avatars' moving vertices first (rewritten every frame), then their still ones.
        moving, still, colors = [], [], self.body.colors
        start = [0, sum(len(a.moving) for a in self.avatars)]
        faces = []
        for avatar in self.avatars:
            slot = np.empty(len(self.body.vertices), np.int64)
            slot[avatar.moving] = start[0] + np.arange(len(avatar.moving))
            slot[avatar.still] = start[1] + np.arange(len(avatar.still))
            start = [start[0] + len(avatar.moving), start[1] + len(avatar.still)]
            faces.append(slot[avatar.faces])
            moving.append(avatar.moving)
            still.append(avatar.still)
        rows = np.concatenate(moving + still)
        offsets = np.concatenate([np.repeat([o], len(r), axis=0) for o, r in zip(framing.offsets * 2, moving + still)])
        self.primitive = pyrender.Primitive(
            positions=self.body.vertices[rows] + offsets.astype(np.float32), normals=self.body.normals[rows],
            color_0=colors[rows], indices=np.concatenate(faces), mode=4)
        self.scene.add(pyrender.Mesh([self.primitive]))
        f = framing.focal * self.renderer.scale
        camera = pyrender.IntrinsicsCamera(fx=f, fy=f, cx=framing.width * self.renderer.scale / 2,
                                           cy=framing.principal_row * self.renderer.scale,
                                           znear=0.5, zfar=20.0)
        pose = np.eye(4)
        pose[:3, 3] = framing.camera_position
        self.scene.add(camera, pose=pose)
        self.renderer.render_bottom_up(self.scene)  # uploads the mesh, so its buffer can be rewritten

    def pose_both(self, poses: tuple[AvatarPose, AvatarPose], frame: int) -> list[tuple[np.ndarray, np.ndarray]]:
        """Per avatar (left, right): world positions and normals (K, 3) at the frame of the vertices it skins
        (``_AvatarRows.skinned``: the drawn moving ones, then the head and hands); a one-frame pose holds still."""
        return [self.body.pose(pose, frame if pose.frame_count > 1 else 0, offset, avatar.skinned)
                for pose, offset, avatar in zip(poses, self.framing.offsets, self.avatars)]

    def render(self, poses: tuple[AvatarPose, AvatarPose], frame: int, check: FrameCheck | None = None) -> np.ndarray:
        """(H, W, 4) uint8 bottom-up RGBA pixels of one frame (a view valid until the next render).

        poses : (left, right) AvatarPose; a one-frame pose (``standing_still``) stands still.
        """
        return self._draw(self._prepare(poses, frame, check))

    def frames(self, poses: tuple[AvatarPose, AvatarPose], count: int,
               check: FrameCheck | None = None) -> Generator[np.ndarray, None, None]:
        """Frames 0 to count - 1 in order, as ``render`` gives each (a view valid until the next is drawn).

        Each frame's vertices are posed and checked on a second thread while GL draws the one before (numpy
        and the GL calls let go of the GIL), so the two overlap on two cores.
        """
        with ThreadPoolExecutor(max_workers=1) as pool:
            upcoming = pool.submit(self._prepare, poses, 0, check)
            for frame in range(count):
                prepared = upcoming.result()
                if frame + 1 < count:
                    upcoming = pool.submit(self._prepare, poses, frame + 1, check)
                yield self._draw(prepared)

    def _prepare(self, poses, frame, check):
        """What drawing a frame needs from the CPU: the moving vertices' positions and normals, and the columns
        the avatars span; the frame's check is recorded on the way."""
        posed = self.pose_both(poses, frame)
        if check is not None:
            for side, ((positions, _), avatar) in enumerate(zip(posed, self.avatars)):
                self._check(positions[avatar.head], positions[avatar.hands], frame, check, side)
        drawn = [len(avatar.moving) for avatar in self.avatars]
        moving = [p[:n] for (p, _), n in zip(posed, drawn)]
        return (np.concatenate(moving), np.concatenate([v[:n] for (_, v), n in zip(posed, drawn)]),
                self._columns(moving))

    def _draw(self, prepared):
        positions, normals, columns = prepared
        self.renderer.update_vertices(self.primitive, positions, normals)
        return self.renderer.render_bottom_up(self.scene, columns)

    def _columns(self, moving: list[np.ndarray]) -> tuple[tuple[int, int], ...]:
        """Half-open column ranges that hold both avatars' pixels this frame (one where they overlap)."""
        spans = []
        for positions, avatar in zip(moving, self.avatars):
            lowest, highest = self.framing.columns(positions)
            lo, hi = min(lowest, avatar.still_columns[0]), max(highest, avatar.still_columns[1])
            spans.append((max(int(np.floor(lo)) - 2, 0), min(int(np.ceil(hi)) + 2, self.framing.width)))
        spans.sort()
        merged = [spans[0]]
        for lo, hi in spans[1:]:
            if lo <= merged[-1][1]:
                merged[-1] = (merged[-1][0], max(merged[-1][1], hi))
            else:
                merged.append((lo, hi))
        return tuple(merged)

    def _check(self, head, hands, frame, check, side):
        framing = self.framing
        if (framing.project(head)[:, 1] >= 0).any():
            check.head_visible.append(frame)
        hands = framing.project(hands)
        if ((hands[:, 0] < 0) | (hands[:, 0] >= framing.width) | (hands[:, 1] < 0)
                | (hands[:, 1] >= framing.height)).any():
            check.hand_outside[side].append(frame)

    def close(self):
        self.renderer.close()


@dataclass(frozen=True)
class _AvatarRows:
    """Which of the body's vertices one avatar draws and skins.

    faces : (F, 3) int, the faces drawn: those ``visible_faces`` keeps, less the still ones facing away
        from the camera (GL would cull them every frame anyway)
    moving, still : (K,) int, the drawn vertices that move and those that never do
    skinned : (M,) int, ``moving`` then the head's outline and hands' vertices (checked every frame)
    head, hands : (H,) int, where the head's outline (none when the framing shows the head) and hands' vertices
        are in ``skinned``
    still_columns : the picture columns the still vertices span (lowest, highest), as floats
    """

    faces: np.ndarray
    moving: np.ndarray
    still: np.ndarray
    skinned: np.ndarray
    head: np.ndarray
    hands: np.ndarray
    still_columns: tuple[float, float]

    @classmethod
    def build(cls, body: Body, framing: Framing, offset: np.ndarray) -> "_AvatarRows":
        faces = body.visible_faces(framing.lowest_visible, head=framing.shows_head)
        still = np.zeros(len(body.vertices), bool)
        still[body.still_rows] = True
        corners = body.vertices[faces].astype(float) + offset
        normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
        away = np.einsum("ij,ij->i", normals, framing.camera_position - corners[:, 0]) < 0
        faces = faces[~(still[faces].all(axis=1) & away)]
        drawn = np.unique(faces)
        moving, still_drawn = drawn[~still[drawn]], drawn[still[drawn]]
        head = np.zeros(0, np.int64) if framing.shows_head else body.head_outline_rows
        hands = body.hand_rows
        extra = np.setdiff1d(np.union1d(head, hands), moving)
        skinned = np.concatenate([moving, extra])
        where = np.empty(len(body.vertices), np.int64)
        where[skinned] = np.arange(len(skinned))
        columns = framing.project(body.vertices[still_drawn].astype(float) + offset)[:, 0]
        still_columns = (float(columns.min()), float(columns.max())) if len(columns) else (np.inf, -np.inf)
        return cls(faces, moving, still_drawn, skinned, where[head], where[hands], still_columns)


def _read_only(values) -> np.ndarray:
    array = np.array(values, dtype=float)
    array.flags.writeable = False
    return array


def top_down_rgb(bottom_up_rgba: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8 copy, top row first, of what ``Stage.render`` returned."""
    return np.ascontiguousarray(bottom_up_rgba[::-1, :, :3])
