"""The avatar's own proportions and joint limits: a gender-neutral adult of about 1.70 m.

Avatar frame: the world frame of ``skeleton.py`` with the feet at the origin. Every
part has its own frame, origin at its joint and +y along the bone; a hand's frame
has +y from the wrist to the middle knuckle and +x towards the thumb side (radial),
so +z is the palm for the right hand and the back of the hand for the left.
"""
import numpy as np

LUMBAR = np.array([0.0, 1.08, 0.0])
NECK = np.array([0.0, 1.42, 0.0])
HEAD_CENTRE = np.array([0.0, 1.622, 0.012])
HEAD_RADII = np.array([0.078, 0.106, 0.095])
CHIN_HEIGHT = HEAD_CENTRE[1] - HEAD_RADII[1]

CLAVICLE = 0.19
UPPER_ARM = 0.285
FOREARM = 0.255

# Rest direction of the right clavicle (the left one mirrors x): from the neck keypoint
# down to the shoulder joint, about 6 cm lower, as in pose-estimation skeletons.
CLAVICLE_REST = np.array([-1.0, -0.34, -0.05]) / np.linalg.norm([-1.0, -0.34, -0.05])

# Right-hand frame; the left hand mirrors z.
KNUCKLES = {
    "thumb": np.array([0.021, 0.022, 0.012]),
    "index": np.array([0.031, 0.086, 0.0]),
    "middle": np.array([0.010, 0.089, 0.0]),
    "ring": np.array([-0.010, 0.084, 0.0]),
    "little": np.array([-0.028, 0.076, 0.0]),
}
FINGER_SEGMENTS = {
    "thumb": (0.040, 0.031, 0.026),
    "index": (0.042, 0.025, 0.020),
    "middle": (0.046, 0.028, 0.021),
    "ring": (0.043, 0.027, 0.020),
    "little": (0.034, 0.020, 0.018),
}
FINGER_RADII = {"thumb": 0.0100, "index": 0.0085, "middle": 0.0088, "ring": 0.0082, "little": 0.0072}
# Sideways angle of each finger at rest, towards the thumb side, degrees.
FINGER_SPLAY = {"index": 6.0, "middle": 0.0, "ring": -6.0, "little": -13.0}
THUMB_DIRECTION = np.array([0.72, 0.55, 0.42])
THUMB_FLEXES_TOWARDS = np.array([-1.0, 0.0, 0.9])

# Joint limits in degrees: (most backwards, most forwards) flexion; sideways for 2-DOF joints.
FINGER_LIMITS = {"mcp": (-20.0, 90.0), "pip": (-5.0, 110.0), "dip": (-10.0, 80.0)}
FINGER_SIDEWAYS = 20.0
THUMB_LIMITS = {"cmc": (-15.0, 50.0), "mcp": (-10.0, 60.0), "ip": (-20.0, 80.0)}
THUMB_SIDEWAYS = 30.0
# Relaxed flexion for a hand the source lacks, per joint from the base.
RELAXED_FLEXION = (15.0, 30.0, 15.0)
RELAXED_THUMB = (10.0, 15.0, 10.0)

# The wrist's bend (the hand's axis against the forearm's, any direction) and the chest's turn over the
# still hips are what a body can do, not what the data does: a wrist flexes at most about 90 degrees, a
# standing trunk turns about 45 degrees either way over its hips. The real speaker's source hands bend past
# 100 degrees (pose estimation), and the speaker turns by up to 75 degrees (the whole body, feet too).
WRIST_MAX_BEND = 90.0
CHEST_MAX_YAW = 50.0
CHEST_MAX_ROLL = 5.0
CLAVICLE_MAX_SWING = 15.0

# Every limit is soft (``soft_limit``): an angle is left as it is until this far inside a limit,
# then bends smoothly towards it, so a source that overshoots slows down instead of stopping dead.
# The chest's band is its whole range: the speaker turns by up to 70 degrees in the real data,
# far beyond what a chest alone turns, and a held torso is a cue of its own.
FINGER_SOFT_BAND = 10.0
WRIST_SOFT_BAND = 30.0
CHEST_SOFT_BAND = CHEST_MAX_YAW
CHEST_ROLL_SOFT_BAND = CHEST_MAX_ROLL
CLAVICLE_SOFT_BAND = 5.0
# An angle is at its limit (what the audit counts) in the last tenth of its soft band: there the limit passes
# on less than a fifth of the source's motion (tanh's slope), so the joint looks held rather than moved.
AT_LIMIT_SHARE = 0.1
# Degrees per second. The source's fingers turn by up to 130 degrees in a fifteenth of a second
# where pose estimation loses a finger, far faster than fingers move in speech; no finger angle
# of the avatar moves faster than this, so no joint snaps (60 degrees in a fifteenth of a second).
FINGER_MAX_SPEED = 450.0

MIRROR_X = np.diag([-1.0, 1.0, 1.0])
MIRROR_Z = np.diag([1.0, 1.0, -1.0])


def finger_base_frame(side: str, finger: str) -> np.ndarray:
    """(3, 3) columns x, y, z of a finger's base frame in its hand's frame; it flexes towards +z.

    For the right hand +z is the palm, so x is the thumb side; for the left, both flip.
    """
    if finger == "thumb":
        y = THUMB_DIRECTION / np.linalg.norm(THUMB_DIRECTION)
        z = THUMB_FLEXES_TOWARDS - THUMB_FLEXES_TOWARDS @ y * y
        z /= np.linalg.norm(z)
    else:
        splay = np.radians(FINGER_SPLAY[finger])
        y = np.array([np.sin(splay), np.cos(splay), 0.0])
        z = np.array([0.0, 0.0, 1.0])
    frame = np.column_stack([np.cross(y, z), y, z])
    if side == "left":
        frame = MIRROR_Z @ frame
        frame[:, 0] *= -1.0
    return frame


def knuckle(side: str, finger: str) -> np.ndarray:
    position = KNUCKLES[finger]
    return position if side == "right" else MIRROR_Z @ position


def soft_limit(angle: np.ndarray, low: float, high: float, band: float) -> np.ndarray:
    """Angles kept strictly inside (low, high), any unit: unchanged at least ``band`` inside both limits,
    bent towards the limit (tanh) beyond. Its slope is at most 1, so no step grows and none is a jump."""
    band = min(band, (high - low) / 2)
    lower, upper = low + band, high - band
    angle = np.asarray(angle, dtype=float)
    bent_up = upper + band * np.tanh((angle - upper) / band)
    bent_down = lower + band * np.tanh((angle - lower) / band)
    return np.where(angle > upper, bent_up, np.where(angle < lower, bent_down, angle))


def at_limit(limited: np.ndarray, low: float, high: float, band: float) -> np.ndarray:
    """Whether angles that ``soft_limit(..., low, high, band)`` gave lie at a limit: within ``AT_LIMIT_SHARE``
    of the band from either end of the range."""
    margin = AT_LIMIT_SHARE * min(band, (high - low) / 2)
    limited = np.asarray(limited)
    return (limited <= low + margin) | (limited >= high - margin)
