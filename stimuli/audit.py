"""The audit of a rendered set: per condition, the figures of every side that shows it (``stimuli.cues``),
and a warning wherever a condition differs from ground truth, by more than the cue's tolerance, in
something that is not the motion's quality: hands leaving the picture, fingers snapping, joints held at a
limit. In a Turing test any of these is a cue the renderer hands the participant.

Every side of every stimulus counts once (both orders of a pair, so each clip twice, for every condition
alike). The still figure of the attention checks is listed but not compared: it differs on purpose.
"""
import json
from dataclasses import dataclass
from pathlib import Path

from .cues import FINGER_ANGLES
from .pairs import SIDES
from .tasks import GROUND_TRUTH, STILL

SNAP_PERIOD_S = 12.0  # snaps are counted per this long, the paper's clip length


class AuditError(ValueError):
    """A set that cannot be audited; the message names the file and what is wrong."""


@dataclass(frozen=True)
class Cue:
    """One figure compared between conditions: a share of frames (``within`` its absolute tolerance), or, for
    snaps, a rate per ``SNAP_PERIOD_S`` that may be at most ``factor`` times the other's plus ``plus``."""

    key: str
    words: str
    within: float = 0.0
    factor: float = 0.0
    plus: float = 0.0

    @property
    def tolerance(self) -> str:
        if self.factor:
            return f"at most {self.factor:g} x the other's + {self.plus:g} per {SNAP_PERIOD_S:g} s"
        return f"+-{100 * self.within:g} percentage points"

    def shown(self, value: float) -> str:
        return f"{value:.1f} per {SNAP_PERIOD_S:g} s" if self.factor else f"{100 * value:.1f} %"

    def differs(self, value: float, reference: float) -> bool:
        if self.factor:
            low, high = sorted((value, reference))
            return high > self.factor * low + self.plus
        return abs(value - reference) > self.within


CUES = (
    Cue("hand_outside_frames", "frames with a hand outside the picture", within=0.02),
    Cue("finger_snaps", "finger snaps", factor=2.0, plus=2.0),
    Cue("finger_limit_angle_frames", "finger angles at a limit", within=0.05),
    Cue("wrist_limit_frames", "frames with a wrist bent to its limit", within=0.05),
    Cue("chest_turn_limit_frames", "frames with the chest turned to its limit", within=0.05),
)
FIGURES = ("frames",) + tuple(cue.key for cue in CUES)


@dataclass(frozen=True)
class ConditionFigures:
    """One condition's figures summed over every side that shows it; ``seconds`` of video."""

    condition: str
    sides: int
    seconds: float
    frames: int
    hand_outside_frames: int
    finger_snaps: int
    finger_limit_angle_frames: int
    wrist_limit_frames: int
    chest_turn_limit_frames: int

    def rate(self, cue: Cue) -> float:
        """The cue's figure as its tolerance reads it: snaps per ``SNAP_PERIOD_S``, else a share of frames
        (of finger-angle frames for the fingers)."""
        count = getattr(self, cue.key)
        if cue.factor:
            return count * SNAP_PERIOD_S / self.seconds if self.seconds else 0.0
        per = self.frames * (FINGER_ANGLES if cue.key == "finger_limit_angle_frames" else 1)
        return count / per if per else 0.0

    def to_dict(self) -> dict:
        return {"sides": self.sides, "seconds": self.seconds, **{k: getattr(self, k) for k in FIGURES},
                "rates": {cue.key: self.rate(cue) for cue in CUES}}


@dataclass(frozen=True)
class AuditWarning:
    condition: str
    cue: Cue
    value: float
    ground_truth: float

    @property
    def message(self) -> str:
        return (f"{self.condition} differs from {GROUND_TRUTH} in {self.cue.words}: {self.cue.shown(self.value)} "
                f"against {self.cue.shown(self.ground_truth)} (tolerance {self.cue.tolerance})")

    def to_dict(self) -> dict:
        return {"condition": self.condition, "cue": self.cue.key, "value": self.value,
                "ground_truth": self.ground_truth, "tolerance": self.cue.tolerance, "message": self.message}


@dataclass(frozen=True)
class Audit:
    stimuli: int
    conditions: dict[str, ConditionFigures]
    warnings: tuple[AuditWarning, ...]

    def to_dict(self) -> dict:
        return {"stimuli": self.stimuli, "reference": GROUND_TRUTH,
                "tolerances": {cue.key: cue.tolerance for cue in CUES},
                "conditions": {name: c.to_dict() for name, c in self.conditions.items()},
                "warnings": [w.to_dict() for w in self.warnings]}

    def lines(self) -> list[str]:
        """The table, one line per condition (the warnings are ``warnings``' messages)."""
        header = (f"{'condition':<16}{'sides':>6}{'hand out':>10}{'snaps/12s':>11}{'fingers':>9}{'wrists':>8}"
                  f"{'chest':>8}   (share of frames at a limit: fingers, wrists, chest turn)")
        rows = [f"audit of {self.stimuli} stimuli, each side counted apart:", header]
        for name, c in self.conditions.items():
            rates = [c.rate(cue) for cue in CUES]
            rows.append(f"{name:<16}{c.sides:>6}{100 * rates[0]:>9.1f}%{rates[1]:>11.1f}{100 * rates[2]:>8.1f}%"
                        f"{100 * rates[3]:>7.1f}%{100 * rates[4]:>7.1f}%")
        if GROUND_TRUTH not in self.conditions:
            rows.append(f"no {GROUND_TRUTH} side in the set: nothing to compare against")
        return rows


def audit_entries(entries: list[dict], fps: float) -> Audit:
    """The audit of manifest entries (each with its ``sides``), rendered at ``fps`` frames a second."""
    sums: dict[str, dict] = {}
    for entry in entries:
        for side in SIDES:
            figures = (entry.get("sides") or {}).get(side)
            if figures is None:
                raise AuditError(f"stimulus {entry.get('id')}: no figures for its {side} side")
            total = sums.setdefault(figures["condition"], dict.fromkeys(("sides",) + FIGURES, 0))
            total["sides"] += 1
            for key in FIGURES:
                total[key] += figures[key]
    conditions = {name: ConditionFigures(condition=name, seconds=total["frames"] / fps, **total)
                  for name, total in sorted(sums.items(), key=lambda item: (item[0] != GROUND_TRUTH, item[0]))}
    warnings = []
    reference = conditions.get(GROUND_TRUTH)
    for name, figures in conditions.items():
        if reference is None or name in (GROUND_TRUTH, STILL):
            continue
        for cue in CUES:
            value, truth = figures.rate(cue), reference.rate(cue)
            if cue.differs(value, truth):
                warnings.append(AuditWarning(name, cue, value, truth))
    return Audit(stimuli=len(entries), conditions=conditions, warnings=tuple(warnings))


def audit_set(out_dir: str | Path) -> Audit:
    """The audit of the set in OUT_DIR, from its manifest.json."""
    path = Path(out_dir) / "manifest.json"
    try:
        manifest = json.loads(path.read_text())
        entries, fps = manifest["stimuli"], manifest["settings"]["fps"]
    except FileNotFoundError:
        raise AuditError(f"{path}: no manifest (render the set with render-set first)") from None
    except (ValueError, KeyError, TypeError) as error:
        raise AuditError(f"{path}: not a stimulus set's manifest ({error})") from None
    if any("sides" not in entry for entry in entries):
        raise AuditError(f"{path}: written before per-side figures were recorded; render the set again")
    try:
        return audit_entries(entries, fps)
    except AuditError as error:
        raise AuditError(f"{path}: {error}") from None
