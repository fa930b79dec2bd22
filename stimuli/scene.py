"""The stimulus scene: two identical mannequins 1.5 m apart facing a camera 3 m in front.

The camera looks straight ahead from just below the chin, with its principal point on
the picture's top row (a shift lens). The top edge of the picture is then the
horizontal plane at that height, so no part of the head can enter the frame at any
depth, while hands can rise to chin level and stay in view. Verticals stay vertical.
"""
from dataclasses import dataclass, field

import numpy as np

from . import body, gl
from .mannequin import Mannequin
from .skeleton import FINGERS

pyrender = gl.pyrender

BACKGROUND = (0.56, 0.58, 0.60)
SKIN = (0.80, 0.77, 0.73, 1.0)
KEY_LIGHT = np.array([-0.35, 0.55, 1.0])
FILL_LIGHT = np.array([0.6, 0.1, 1.0])


@dataclass(frozen=True)
class Framing:
    width: int = 1000
    height: int = 360
    spacing: float = 1.5
    camera_distance: float = 3.0
    top: float = body.CHIN_HEIGHT - 0.02
    min_view_width: float = 3.0
    min_view_height: float = 0.85

    @property
    def focal(self):
        """Pixels per metre-at-1-m: wide enough for both avatars' reach, tall enough for the hips."""
        return min(self.width * self.camera_distance / self.min_view_width,
                   self.height * self.camera_distance / self.min_view_height)

    @property
    def offsets(self):
        """World offsets of the left and right avatar (as the viewer sees them)."""
        return (np.array([-self.spacing / 2, 0.0, 0.0]), np.array([self.spacing / 2, 0.0, 0.0]))

    @property
    def camera_position(self):
        return np.array([0.0, self.top, self.camera_distance])

    def project(self, points):
        """(N, 3) world points -> (N, 2) pixel columns and rows (row 0 at the top)."""
        relative = points - self.camera_position
        depth = -relative[:, 2]
        column = self.width / 2 + self.focal * relative[:, 0] / depth
        row = -self.focal * relative[:, 1] / depth
        return np.stack([column, row], axis=1)


@dataclass
class FrameCheck:
    """Per clip: frames where any head vertex showed, and where a hand left the picture."""

    head_visible: list = field(default_factory=list)
    hand_outside: list = field(default_factory=list)


class Stage:
    """One GL context with the two-avatar scene; renders posed frames."""

    def __init__(self, framing=Framing()):
        self.framing = framing
        self.mannequin = Mannequin.build()
        key, fill = (v / np.linalg.norm(v) for v in (KEY_LIGHT, FILL_LIGHT))
        self.renderer = gl.FrameRenderer(framing.width, framing.height, {
            "base_color": np.array(SKIN), "key_dir": key, "fill_dir": fill,
            "cam_pos": framing.camera_position,
        })
        self.scene = pyrender.Scene(bg_color=list(BACKGROUND) + [1.0], ambient_light=[0, 0, 0])
        faces = np.concatenate([self.mannequin.faces, self.mannequin.faces + len(self.mannequin.vertices)])
        vertices = np.concatenate([self.mannequin.vertices] * 2)
        normals = np.concatenate([self.mannequin.normals] * 2)
        self.primitive = pyrender.Primitive(positions=vertices, normals=normals, indices=faces, mode=4)
        self.scene.add(pyrender.Mesh([self.primitive]))
        f = framing.focal
        camera = pyrender.IntrinsicsCamera(fx=f, fy=f, cx=framing.width / 2, cy=0.0, znear=0.5, zfar=20.0)
        pose = np.eye(4)
        pose[:3, 3] = framing.camera_position
        self.scene.add(camera, pose=pose)
        self.renderer.render_bottom_up(self.scene)  # uploads the mesh, so its buffer can be rewritten
        self._hand_rows = np.concatenate([np.arange(lo, hi) for name, lo, hi in self.mannequin.parts
                                          if name.split("_")[1:2] in (["hand"],) + tuple([f] for f in FINGERS)])

    def render(self, poses, frame, check=None):
        """Bottom-up RGBA pixels of one frame (a view valid until the next render).

        poses : (left AvatarPose or None, right AvatarPose or None); None stands still.
        """
        positions, normals = [], []
        for pose, offset in zip(poses, self.framing.offsets):
            p, n = self.mannequin.pose(pose, frame if pose.frame_count > 1 else 0, offset)
            positions.append(p)
            normals.append(n)
            if check is not None:
                self._check(p, frame, check)
        self.renderer.update_vertices(self.primitive, np.concatenate(positions), np.concatenate(normals))
        return self.renderer.render_bottom_up(self.scene)

    def _check(self, positions, frame, check):
        framing = self.framing
        head = framing.project(positions[self.mannequin.head_rows])
        if (head[:, 1] >= 0).any():
            check.head_visible.append(frame)
        hands = framing.project(positions[self._hand_rows])
        if ((hands[:, 0] < 0) | (hands[:, 0] >= framing.width) | (hands[:, 1] < 0)
                | (hands[:, 1] >= framing.height)).any():
            check.hand_outside.append(frame)

    def close(self):
        self.renderer.close()


def top_down_rgb(bottom_up_rgba):
    """(H, W, 3) uint8 copy, top row first, of what ``Stage.render`` returned."""
    return np.ascontiguousarray(bottom_up_rgba[::-1, :, :3])
