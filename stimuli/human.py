"""The human avatar: the MakeHuman body skinned on the CPU (linear blend) from the retargeted motion.

Retargeting (``retarget.py``) gives each part of the avatar a rotation per frame. The same
code run on the rest body's own joints gives each part's rest rotation, so a part's
change from rest is ``rotation @ rest_rotation.T`` in one convention; ``PART_BONES``
says which rig bones take it. Twist about a limb is spread over the rig's two bones
per limb segment (half on the upper one), so a turned wrist does not collapse the
forearm; the chest's turn is spread over three spine bones. Every other bone follows
its nearest driven ancestor. Per frame the bones' transforms are one palette
(S, 3, 4), blended per vertex by one sparse product with the weights.
"""
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np

from . import makehuman
from .retarget import AvatarPose, axis_angle, retarget
from .skeleton import FINGER_JOINTS, FINGERS, JOINT_NAMES, SIDES

RIG_SIDE = {"right": "R", "left": "L"}
RIG_FINGER = {"thumb": 1, "index": 2, "middle": 3, "ring": 4, "little": 5}

# Colours (linear-ish RGB before the shader's gamma): a shirt, trousers, shoes and skin.
SHIRT = (0.36, 0.45, 0.58)
SLEEVE = (0.25, 0.32, 0.42)
TROUSERS = (0.25, 0.26, 0.29)
SHOES = (0.16, 0.15, 0.15)
SKIN = (0.80, 0.66, 0.56)
CUFF = 0.88  # sleeves end this far along the forearm, elbow to wrist
COLLAR = 1.405  # m: the shirt's neckline
BORDER = 0.012  # m: half-width of the blend at a border
WAIST_BONE = "spine04"  # trousers reach up to this bone's head
SHOE_HEIGHT = 0.075
# The picture's top edge sits this far below the chin: the chest's roll lowers the jaw by at most
# 1.8 mm on the sample data, and every frame is checked anyway.
CHIN_MARGIN = 0.008
# The mask covers what lies in these directions from its centre (the cosine of the angle from straight ahead),
# blended in between: the face, its sockets and mouth, not the ears.
MASK_EDGE = (0.25, 0.55)
MASK_INSIDE = 1.1  # a vertex this many times nearer the mask's centre than the mask is lies inside the head
MASK_CENTRE = 0.35  # the mask's ellipsoid centre, from the back of the head to the nose's tip
MASK_SMOOTHING = 8
HEAD_CELL = 0.006  # m (2 pixels at the avatars' distance): the drawn head's vertices merged per cube this size
SHRUG = (0.3, 60.0, 20.0)  # degrees of clavicle lift per degree of arm elevation above 60°, at most 20°


def _keypoint_table():
    """Where each skeleton keypoint sits on the rig: (bone, "head" or "tail")."""
    table = {"neck": ("neck01", "head")}
    for side in SIDES:
        s = RIG_SIDE[side]
        table[f"{side}_shoulder"] = (f"upperarm01.{s}", "head")
        table[f"{side}_elbow"] = (f"lowerarm01.{s}", "head")
        table[f"{side}_wrist"] = (f"wrist.{s}", "head")
        table[f"{side}_hand"] = (f"wrist.{s}", "head")
        for finger in FINGERS:
            n = RIG_FINGER[finger]
            joints = FINGER_JOINTS[finger]
            for k, joint in enumerate(joints[:3]):
                table[f"{side}_{finger}_{joint}"] = (f"finger{n}-{k + 1}.{s}", "head")
            table[f"{side}_{finger}_{joints[3]}"] = (f"finger{n}-3.{s}", "tail")
    return table


def _part_table():
    """Which rig bones each retargeted part drives, with the share of the part's turn they take.

    ("spread", f): that fraction of the part's whole turn; ("twist", f): all of its swing and
    that fraction of its twist about the bone; ("shrug", 1): the whole turn, and the clavicle
    lifts as the arm rises (``SHRUG``).
    """
    table = {"chest": [("spine03", ("spread", 1 / 3)), ("spine02", ("spread", 2 / 3)),
                       ("spine01", ("spread", 1.0))]}
    for side in SIDES:
        s = RIG_SIDE[side]
        table[f"{side}_clavicle"] = [(f"clavicle.{s}", ("shrug", 1.0)), (f"shoulder01.{s}", ("shrug", 1.0))]
        table[f"{side}_upper_arm"] = [(f"upperarm01.{s}", ("twist", 0.5)), (f"upperarm02.{s}", ("twist", 1.0))]
        table[f"{side}_forearm"] = [(f"lowerarm01.{s}", ("twist", 0.5)), (f"lowerarm02.{s}", ("twist", 1.0))]
        table[f"{side}_hand"] = [(f"wrist.{s}", ("spread", 1.0))]
        for finger in FINGERS:
            for k in (1, 2, 3):
                table[f"{side}_{finger}_{k}"] = [(f"finger{RIG_FINGER[finger]}-{k}.{s}", ("spread", 1.0))]
    return table


KEYPOINT_BONES = _keypoint_table()
PART_BONES = _part_table()


def _axis_and_angle(rotation):
    """Unit axes (N, 3) and angles (N,) of rotations (N, 3, 3); any axis where the angle is 0."""
    vee = np.stack([rotation[:, 2, 1] - rotation[:, 1, 2], rotation[:, 0, 2] - rotation[:, 2, 0],
                    rotation[:, 1, 0] - rotation[:, 0, 1]], axis=1)
    norm = np.linalg.norm(vee, axis=1)
    angle = np.arctan2(norm, np.trace(rotation, axis1=1, axis2=2) - 1.0)
    axis = np.where(norm[:, None] > 1e-9, vee / np.where(norm > 1e-9, norm, 1.0)[:, None], [1.0, 0.0, 0.0])
    return axis, angle


def _spread(delta, fraction):
    """That fraction of each turn, about the same axis."""
    if fraction == 1.0:
        return delta
    axis, angle = _axis_and_angle(delta)
    return axis_angle(axis, fraction * angle)


def _twist(delta, parent, rest_direction, fraction):
    """All of each turn's swing of the bone's rest direction, and a fraction of its twist about it,
    both relative to the parent bone's turn (so a half-twisted bone sits between its neighbours)."""
    if fraction == 1.0:
        return delta
    delta = np.transpose(parent, (0, 2, 1)) @ delta
    posed = delta @ rest_direction
    axis = np.cross(rest_direction, posed)
    sin = np.linalg.norm(axis, axis=1)
    axis = np.where(sin[:, None] > 1e-9, axis / np.where(sin > 1e-9, sin, 1.0)[:, None], [1.0, 0.0, 0.0])
    swing = axis_angle(axis, np.arctan2(sin, posed @ rest_direction))
    twist = delta @ np.transpose(swing, (0, 2, 1))
    twist_axis, angle = _axis_and_angle(twist)
    angle = np.where(np.sum(twist_axis * posed, axis=1) < 0, -angle, angle)
    return parent @ axis_angle(posed, fraction * angle) @ swing


def _shrug(pose, side):
    """(N, 3, 3) the clavicle's lift with a rising arm: SHRUG[0] of the arm's elevation above SHRUG[1],
    at most SHRUG[2] (degrees)."""
    upper = pose.rotations[f"{side}_upper_arm"][:, :, 1]
    elevation = np.degrees(np.arccos(np.clip(-upper[:, 1], -1.0, 1.0)))
    lift = np.radians(np.clip(SHRUG[0] * (elevation - SHRUG[1]), 0.0, SHRUG[2]))
    outwards = pose.rotations[f"{side}_clavicle"][:, :, 1]
    axis = np.cross(outwards, [0.0, 1.0, 0.0])
    axis /= np.linalg.norm(axis, axis=1, keepdims=True).clip(1e-9)
    return axis_angle(axis, lift)


@dataclass(frozen=True)
class Human:
    """The rest body (one avatar) and what skinning it needs; its arrays are read-only (``build`` makes one
    per process, shared by every caller).

    vertices, normals : (V, 3) float32, metres, rest pose
    faces : (F, 3) int, a closed surface; drawn_faces : (G, 3) int, what a picture draws (the head simpler)
    colors : (V, 4) float32, RGBA
    head_rows, hand_rows : (K,) int, vertices of the head and of both hands
    head_outline_rows : (K,) int, the head's vertices that can be its lowest in the picture in any pose
    sleeve_rows : (K,) int, the shirt's vertices on the arms
    still_rows : (K,) int, vertices that never move (the legs)
    """

    vertices: np.ndarray
    normals: np.ndarray
    faces: np.ndarray
    drawn_faces: np.ndarray
    colors: np.ndarray
    head_rows: np.ndarray
    head_outline_rows: np.ndarray
    hand_rows: np.ndarray
    sleeve_rows: np.ndarray
    still_rows: np.ndarray
    chin_height: float
    rest_pose: AvatarPose
    slot_weights: Any  # (V, S) scipy.sparse CSR: weights summed per driven bone
    slot_bones: tuple  # (bone, parent slot, part, rule) per driven slot, slot 0 being the still pelvis
    slot_heads: np.ndarray  # (S, 3)
    slot_directions: np.ndarray  # (S, 3) unit rest directions
    bone_slots: dict  # every rig bone's slot: its own, or its nearest driven ancestor's
    # The last few poses' palettes and row subsets, as (key, value) pairs found by identity: a pose's
    # arrays and the stage's row arrays are not hashable, and each is reused every frame.
    _palettes: list = field(default_factory=list, repr=False, compare=False)
    _subsets: list = field(default_factory=list, repr=False, compare=False)

    @classmethod
    @lru_cache(maxsize=1)
    def build(cls) -> "Human":
        from scipy import sparse

        data = makehuman.load()
        driven = {bone: (part, rule) for part, bones in PART_BONES.items() for bone, rule in bones}
        slot_of: dict[str, int] = {}
        slots: list[tuple] = [(None, None, None, None)]
        for name, bone in data.bones.items():  # parents come first
            parent_slot = slot_of.get(bone.parent, 0)
            if name in driven:
                slot_of[name] = len(slots)
                slots.append((name, parent_slot) + driven[name])
            else:
                slot_of[name] = parent_slot
        driven_count = len(slots)
        for side in SIDES:  # after every driven slot: each half-way one needs its forearm's turn first
            lower = slot_of[f"lowerarm01.{RIG_SIDE[side]}"]
            slots.append((f"lowerarm01.{RIG_SIDE[side]}", slots[lower][1], f"{side}_forearm", ("half", lower)))
        to_slot = sparse.csr_matrix((np.ones(len(data.bone_names)), ([slot_of[n] for n in data.bone_names],
                                     np.arange(len(data.bone_names)))), shape=(driven_count, len(data.bone_names)))
        slot_weights = _elbow_weights((data.weights @ to_slot.T).toarray(), slots, driven_count)
        slot_weights = sparse.csr_matrix(slot_weights.astype(np.float32))
        slot_weights.sum_duplicates()  # canonical now: scipy would otherwise sort it in place later
        heads = np.array([np.zeros(3) if b is None else data.bones[b].head for b, *_ in slots])
        directions = np.array([[0.0, 1.0, 0.0] if b is None else _unit(data.bones[b].tail - data.bones[b].head)
                               for b, *_ in slots])

        subtree = _descendants(data.bones, "head")
        head_share = np.asarray(data.weights[:, [data.bone_names.index(n) for n in subtree]].sum(axis=1)).ravel()
        head_rows = np.flatnonzero(head_share > 0.5)
        vertices, faces, drawn_faces, normals = _masked(data, head_rows)
        vertices = vertices.astype(np.float32)
        hand_bones = set()
        for side in SIDES:
            hand_bones |= _descendants(data.bones, f"wrist.{RIG_SIDE[side]}")
        hand_share = np.asarray(data.weights[:, [data.bone_names.index(n) for n in hand_bones]].sum(axis=1)).ravel()
        hand_rows = np.flatnonzero(hand_share > 0.5)
        rest_keypoints = np.array([_bone_point(data, name) for name in JOINT_NAMES])[None]
        chin = float(data.vertices[head_rows, 1].min())  # unmasked (0.9 mm higher): the chin crop stays put
        still_rows = np.flatnonzero(np.asarray(slot_weights[:, 1:].sum(axis=1)).ravel() < 1e-6)
        colors, sleeve_rows = _colors(data)
        human = cls(vertices, normals, faces, drawn_faces, colors, head_rows,
                    _outline(head_rows, vertices, slot_weights),
                    hand_rows, sleeve_rows, still_rows, chin,
                    retarget(rest_keypoints), slot_weights, tuple(slots), heads, directions, slot_of)
        for array in (human.vertices, human.normals, human.faces, drawn_faces, human.colors, human.head_rows,
                      human.head_outline_rows, human.hand_rows, sleeve_rows, human.still_rows, heads, directions,
                      slot_weights.data, slot_weights.indices, slot_weights.indptr):
            array.flags.writeable = False
        return human

    @property
    def triangle_count(self) -> int:
        return len(self.faces)

    @property
    def chin_margin(self) -> float:
        return CHIN_MARGIN

    @property
    def head_top(self) -> float:
        return float(self.vertices[self.head_rows, 1].max())

    def visible_faces(self, lowest: float, head: bool) -> np.ndarray:
        """(G, 3) the faces that can be in a picture whose bottom edge is above ``lowest`` (m) everywhere:
        not still legs below ``lowest``, nor, without ``head``, the head (then kept above the top edge,
        checked every frame)."""
        hidden = np.zeros(len(self.vertices), bool)
        if not head:
            hidden[self.head_rows] = True
        low = np.zeros(len(self.vertices), bool)
        low[self.still_rows] = self.vertices[self.still_rows, 1] < lowest
        return self.drawn_faces[~(hidden | low)[self.drawn_faces].all(axis=1)]

    def palettes(self, pose: AvatarPose) -> np.ndarray:
        """(N, S, 3, 4) float32 per frame and driven slot: rotation and translation from rest to the pose.

        Computed once per pose for all its frames (the last few poses are kept).
        """
        cached = next((palettes for key, palettes in self._palettes if key is pose), None)
        if cached is not None:
            return cached
        n = pose.frame_count
        rotations = np.empty((n, len(self.slot_bones), 3, 3))
        translations = np.empty((n, len(self.slot_bones), 3))
        rotations[:, 0], translations[:, 0] = np.eye(3), 0.0
        for slot, (_, parent, part, (rule, fraction)) in enumerate(self.slot_bones[1:], start=1):
            delta = pose.rotations[part] @ self.rest_pose.rotations[part][0].T
            if rule == "shrug":
                rotation = _shrug(pose, part.removesuffix("_clavicle")) @ delta
            elif rule == "spread":
                rotation = _spread(delta, fraction)
            elif rule == "half":  # half-way between the upper arm's turn and the forearm's (slot ``fraction``)
                upper = rotations[:, parent]
                rotation = upper @ _spread(np.transpose(upper, (0, 2, 1)) @ rotations[:, fraction], 0.5)
            else:
                rotation = _twist(delta, rotations[:, parent], self.slot_directions[slot], fraction)
            rest_head = self.slot_heads[slot]
            head = rotations[:, parent] @ rest_head + translations[:, parent]
            rotations[:, slot] = rotation
            translations[:, slot] = head - rotation @ rest_head
        palettes = np.concatenate([rotations, translations[..., None]], axis=3).astype(np.float32)
        palettes.flags.writeable = False
        self._palettes[:] = self._palettes[-3:] + [(pose, palettes)]
        return palettes

    def pose(self, pose: AvatarPose, frame: int, offset: np.ndarray,
             rows: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Vertices and normals (V, 3) float32 in the world for one frame, the avatar moved by offset.

        rows : (K,) int, optional: only these vertices, in this order (then (K, 3) each).
        """
        palette = self.palettes(pose)[frame]
        weights, vertices, normals = self._rows(rows)
        blended = weights @ palette.reshape(len(palette), 12)  # (K, 12): per vertex a 3x4 transform, row-major
        x, y, z = vertices[:, 0:1], vertices[:, 1:2], vertices[:, 2:3]
        positions = blended[:, 0::4] * x + blended[:, 1::4] * y + blended[:, 2::4] * z + blended[:, 3::4]
        positions += offset.astype(np.float32)
        # Normals turn with each vertex's blended transform (exact for rigid parts; cheaper than faces).
        x, y, z = normals[:, 0:1], normals[:, 1:2], normals[:, 2:3]
        turned = blended[:, 0::4] * x + blended[:, 1::4] * y + blended[:, 2::4] * z
        turned /= np.sqrt(np.einsum("ij,ij->i", turned, turned))[:, None]
        return positions, turned

    def _rows(self, rows):
        """Weights, vertices and normals of those rows (all for None); the last few subsets are kept."""
        if rows is None:
            return self.slot_weights, self.vertices, self.normals
        cached = next((subset for key, subset in self._subsets if key is rows), None)
        if cached is not None:
            return cached
        subset = (self.slot_weights[rows], self.vertices[rows], self.normals[rows])
        self._subsets[:] = self._subsets[-7:] + [(rows, subset)]
        return subset

    def joints(self, pose: AvatarPose, frame: int, offset: np.ndarray | None = None) -> np.ndarray:
        """(49, 3) the posed rig's joints at the skeleton's keypoints (``skeleton.JOINT_NAMES``), metres."""
        palette = self.palettes(pose)[frame].astype(float)
        rotations, translations = palette[:, :, :3], palette[:, :, 3] + (0.0 if offset is None else offset)
        data = makehuman.load()
        points = []
        for name in JOINT_NAMES:
            bone, end = KEYPOINT_BONES[name]
            slot = self.bone_slots[bone]
            rest = getattr(data.bones[bone], end)
            points.append(rotations[slot] @ rest + translations[slot])
        return np.array(points)


def _masked(data, head_rows):
    """Vertices (V, 3), faces (F, 3), the faces drawn (G, 3) and vertex normals (V, 3) of the body with a smooth
    mask for a face.

    The front of the head, inner walls too, is laid onto an ellipsoid through the nose's tip (eye sockets,
    nose and lips gone), blended into the head towards the ears, so that the head shows its outline and
    turn but no face, eyes or mouth that could look alive, or dead."""
    head = data.vertices[head_rows]
    low, high = head.min(axis=0), head.max(axis=0)
    centre = np.array([0.0, (low[1] + high[1]) / 2, low[2] + MASK_CENTRE * (high[2] - low[2])])
    radii = np.array([high[0], (high[1] - low[1]) / 2, high[2] - centre[2]])
    direction = (head - centre) / radii
    scale = 1.0 / np.linalg.norm(direction, axis=1)
    weight = _smoothstep(MASK_EDGE[0], MASK_EDGE[1], direction[:, 2] * scale)
    # Inner walls well inside the head (sockets, the mouth) go onto the mask whole: half-way, they would show
    # through the gaps of the mask's surface (between the lips).
    weight = np.where((scale > MASK_INSIDE) & (weight > 0), 1.0, weight)
    vertices = data.vertices.copy()
    vertices[head_rows] = centre + (head - centre) * (1.0 + weight * (scale - 1.0))[:, None]
    vertices = makehuman.smoothed(vertices, data.faces, head_rows[weight > 0], MASK_SMOOTHING)
    # The sockets' and the mouth's inner walls now lie folded on the mask, some facing inwards (culled, they
    # would leave a slit between the lips): turned outwards and lit as the mask is there, they don't show.
    on_mask = np.zeros(len(vertices), bool)
    on_mask[head_rows[weight > 0]] = True

    def outwards(faces):
        corners = vertices[faces]
        facing = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
        inwards = on_mask[faces].all(axis=1) & (np.einsum("ij,ij->i", facing, corners.mean(axis=1) - centre) < 0)
        return np.where(inwards[:, None], faces[:, ::-1], faces)

    faces = outwards(data.faces)
    normals = _vertex_normals(vertices, faces)
    rows = head_rows[weight > 0]
    shell = _unit_rows((vertices[rows] - centre) / radii ** 2)
    normals[rows] = _unit_rows(normals[rows] + weight[weight > 0, None] * (shell - normals[rows]))
    # Drawn, the head needs far fewer triangles than the closed surface has (the mask is smooth, the folded
    # walls hidden): its vertices merged per small cube, the head draws 3,360 triangles instead of 8,090.
    return vertices, faces, outwards(_merged(vertices, faces, head_rows, HEAD_CELL)), normals


def _merged(vertices, faces, rows, cell):
    """(G, 3) the faces with those rows' vertices merged per cube of that size (m), each cube's into the one
    nearest their mean; faces left without area, or twice, go. Vertices keep their place and weights; the
    surface is then no longer closed, which only drawing it allows."""
    keys = np.floor(vertices[rows] / cell).astype(np.int64)
    cluster = np.unique(keys, axis=0, return_inverse=True)[1].ravel()
    sums = np.stack([np.bincount(cluster, vertices[rows, k]) for k in range(3)], axis=1)
    means = sums / np.bincount(cluster)[:, None]
    order = np.lexsort((np.linalg.norm(vertices[rows] - means[cluster], axis=1), cluster))
    nearest = order[np.r_[True, cluster[order][1:] != cluster[order][:-1]]]
    remap = np.arange(len(vertices))
    remap[rows] = rows[nearest][cluster]
    merged = remap[faces]
    merged = merged[(merged[:, 0] != merged[:, 1]) & (merged[:, 1] != merged[:, 2]) & (merged[:, 0] != merged[:, 2])]
    first = np.unique(np.sort(merged, axis=1), axis=0, return_index=True)[1]
    return merged[np.sort(first)]


def _elbow_weights(weights, slots, driven_count):
    """(V, S) the slot weights with each elbow's blend between upper arm and forearm moved to its half-way
    slot (the last ones): linear blending of two turns ~150° apart pulls the inner elbow towards the joint
    (the forearm sinks into the biceps); through a turn half-way, the elbow keeps its girth."""
    weights = np.concatenate([weights, np.zeros((len(weights), len(slots) - driven_count))], axis=1)
    for half in range(driven_count, len(slots)):
        lower = slots[half][3][1]
        upper = slots[lower][1]
        shared = np.minimum(weights[:, upper], weights[:, lower])
        weights[:, upper] -= shared
        weights[:, lower] -= shared
        weights[:, half] = 2 * shared
    return weights


def _unit(v):
    return v / np.linalg.norm(v)


def _unit_rows(v):
    return (v / np.linalg.norm(v, axis=1, keepdims=True)).astype(np.float32)


def _descendants(bones, root):
    out = {root}
    for name, bone in bones.items():  # parents come first
        if bone.parent in out:
            out.add(name)
    return out


def _bone_point(data, keypoint):
    bone, end = KEYPOINT_BONES[keypoint]
    return getattr(data.bones[bone], end)


def _outline(rows, vertices, weights):
    """Of those rows: the convex hull of each set that moves rigidly with one bone, and every blended vertex.

    A rigid motion keeps a set's lowest point on its hull, so no other vertex can be the first to
    enter the picture through its top edge (the plane at the camera's height).
    """
    from scipy.spatial import ConvexHull

    weights = weights[rows]
    single = np.diff(weights.indptr) == 1
    keep = [rows[~single]]
    slot = weights.indices[weights.indptr[:-1]]
    for s in np.unique(slot[single]):
        group = rows[single & (slot == s)]
        keep.append(group[ConvexHull(vertices[group]).vertices] if len(group) > 3 else group)
    return np.sort(np.concatenate(keep))


def _vertex_normals(vertices, faces):
    from scipy import sparse

    incidence = sparse.csr_matrix((np.ones(faces.size), (faces.ravel(), np.repeat(np.arange(len(faces)), 3))),
                                  shape=(len(vertices), len(faces)))
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    normals = incidence @ np.cross(b - a, c - a)  # area-weighted
    return (normals / np.linalg.norm(normals, axis=1, keepdims=True).clip(1e-12)).astype(np.float32)


def _smoothstep(edge0, edge1, x):
    t = np.clip((x - edge0) / (edge1 - edge0), 0.0, 1.0)
    return t * t * (3 - 2 * t)


def _colors(data):
    """Per vertex: skin on the neck and hands, a long-sleeved shirt, trousers, shoes; and the sleeves' rows.

    Each border is a smooth blend a few centimetres wide, across the mesh's own triangles.
    """
    dominant = np.array(data.bone_names)[np.asarray(data.weights.argmax(axis=1)).ravel()]
    y = data.vertices[:, 1]
    arm = np.isin(dominant, [n for side in SIDES for n in _descendants(data.bones, f"upperarm01.{RIG_SIDE[side]}")])
    neck = np.isin(dominant, list(_descendants(data.bones, "neck01")))
    skin = _smoothstep(COLLAR - BORDER, COLLAR + BORDER, y) * ~arm
    skin = np.maximum(skin, neck & (y > COLLAR + BORDER))
    for side in SIDES:
        s = RIG_SIDE[side]
        elbow, wrist = data.bones[f"lowerarm01.{s}"].head, data.bones[f"wrist.{s}"].head
        along = (data.vertices - elbow) @ (wrist - elbow) / np.sum((wrist - elbow) ** 2)
        on_side = arm & (np.sign(data.vertices[:, 0]) == np.sign(wrist[0]))
        skin = np.where(on_side, _smoothstep(CUFF - 0.04, CUFF + 0.04, along), skin)
    waist = data.bones[WAIST_BONE].head[1]
    trousers = _smoothstep(waist + BORDER, waist - BORDER, y) * ~arm
    shoes = _smoothstep(SHOE_HEIGHT + BORDER, SHOE_HEIGHT - BORDER, y)
    shirt = np.where(arm[:, None], np.array(SLEEVE)[None], np.array(SHIRT)[None])
    rgb = shirt * (1 - trousers)[:, None] + np.array(TROUSERS)[None] * trousers[:, None]
    rgb = rgb * (1 - shoes)[:, None] + np.array(SHOES)[None] * shoes[:, None]
    rgb = rgb * (1 - skin)[:, None] + np.array(SKIN)[None] * skin[:, None]
    colors = np.concatenate([rgb, np.ones((len(y), 1))], axis=1).astype(np.float32)
    return colors, np.flatnonzero(arm & (skin < 0.5))
