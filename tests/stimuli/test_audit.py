import copy
import json

import pytest

from stimuli import cli
from stimuli.audit import CUES, FIGURES, AuditError, audit_entries, audit_set
from stimuli.clip import RenderSettings
from tests.conftest import SET_OPTIONS, SET_SETTINGS

SETTINGS = RenderSettings(**SET_SETTINGS)


@pytest.fixture(scope="module")
def rendered(rendered_set):
    """The session's real rendered set (1-s clips of two fragments): source, OUT_DIR, summary, manifest."""
    return (rendered_set.source, rendered_set.out, rendered_set.summary,
            json.loads(rendered_set.manifest.read_text()))


@pytest.mark.renders_set
def test_every_entry_has_both_sides_figures_with_the_condition_shown_there(rendered):
    _, _, _, manifest = rendered
    for entry in manifest["stimuli"]:
        assert "hand_outside_frames" not in entry
        for side in ("left", "right"):
            figures = entry["sides"][side]
            assert figures["condition"] == entry[side] and figures["frames"] == SETTINGS.frame_count
            assert set(FIGURES) <= set(figures)


@pytest.mark.renders_set
def test_the_audit_sums_each_conditions_sides(rendered):
    _, out, summary, manifest = rendered
    audit = audit_set(out)
    assert audit == summary.audit and audit.stimuli == len(manifest["stimuli"]) == 26
    shown = [entry[side] for entry in manifest["stimuli"] for side in ("left", "right")]
    sides = {name: shown.count(name) for name in audit.conditions}
    assert {name: c.sides for name, c in audit.conditions.items()} == sides
    assert set(sides) == {"ground_truth", "gan", "still"} and sum(sides.values()) == 52
    for name, condition in audit.conditions.items():
        shown = [e["sides"][s] for e in manifest["stimuli"] for s in ("left", "right") if e[s] == name]
        for key in FIGURES:
            assert getattr(condition, key) == sum(figures[key] for figures in shown), (name, key)
        assert condition.seconds == pytest.approx(len(shown) * SETTINGS.seconds)
    # The sums compare something: the head framing keeps the hands in, but both motions reach some limit.
    for name in ("ground_truth", "gan"):
        assert any(getattr(audit.conditions[name], cue.key) for cue in CUES), name


@pytest.mark.renders_set
def test_it_warns_exactly_where_a_condition_differs_from_ground_truth_beyond_the_tolerance(rendered):
    _, out, _, manifest = rendered
    audit = audit_set(out)
    truth, gan = audit.conditions["ground_truth"], audit.conditions["gan"]
    expected = {cue.key for cue in CUES if cue.differs(gan.rate(cue), truth.rate(cue))}
    assert {w.cue.key for w in audit.warnings} == expected
    assert all(w.condition == "gan" for w in audit.warnings)  # never the still figure of the attention checks

    entries = copy.deepcopy(manifest["stimuli"])
    gan_sides = [e["sides"][s] for e in entries for s in ("left", "right") if e[s] == "gan"]
    truth_snaps = truth.rate(CUES[1])
    wanted = 2 * truth_snaps + 2  # the largest rate within the tolerance, per 12 s
    seconds = len(gan_sides) * SETTINGS.seconds
    for figures in gan_sides:
        figures["finger_snaps"] = 0
    gan_sides[0]["finger_snaps"] = int(wanted * seconds / 12.0)
    assert "finger_snaps" not in {w.cue.key for w in audit_entries(entries, SETTINGS.fps).warnings}
    gan_sides[0]["finger_snaps"] += 1
    warned = [w for w in audit_entries(entries, SETTINGS.fps).warnings if w.cue.key == "finger_snaps"]
    assert len(warned) == 1 and warned[0].value > wanted
    assert "(tolerance at most 2 x the other's + 2 per 12 s)" in warned[0].message

    frames = len(gan_sides) * SETTINGS.frame_count
    for figures in gan_sides:
        figures["hand_outside_frames"] = 0
    inside = int((truth.rate(CUES[0]) + 0.02) * frames)  # the most frames within +-2 points of ground truth
    gan_sides[0]["hand_outside_frames"] = min(inside, SETTINGS.frame_count)
    gan_sides[1]["hand_outside_frames"] = inside - gan_sides[0]["hand_outside_frames"]
    assert "hand_outside_frames" not in {w.cue.key for w in audit_entries(entries, SETTINGS.fps).warnings}
    gan_sides[1]["hand_outside_frames"] += 1
    warned = [w for w in audit_entries(entries, SETTINGS.fps).warnings if w.cue.key == "hand_outside_frames"]
    assert len(warned) == 1 and "(tolerance +-2 percentage points)" in warned[0].message


@pytest.mark.renders_set
def test_python_m_stimuli_audit_prints_the_table_and_writes_the_json(rendered, capsys, tmp_path):
    _, out, _, _ = rendered
    assert cli.main(["audit", str(out), "--json", str(tmp_path / "audit.json")]) == 0
    printed = capsys.readouterr().out
    assert "audit of 26 stimuli" in printed and "ground_truth" in printed and "gan" in printed
    written = json.loads((tmp_path / "audit.json").read_text())
    assert set(written["conditions"]) == {"ground_truth", "gan", "still"}
    assert {"frames", "hand_outside_frames", "finger_snaps"} <= set(written["conditions"]["gan"])
    assert [w["message"] for w in written["warnings"]] == [w.message for w in audit_set(out).warnings]
    for warning in written["warnings"]:
        assert f"warning: {warning['message']}" in printed and warning["tolerance"] in warning["message"]


@pytest.mark.renders_set
def test_render_set_closes_with_the_same_audit(rendered_set, capsys, tmp_path):
    out = rendered_set.copy_to(tmp_path / "out")
    size = [f"--{name}={SET_SETTINGS[name]:g}" for name in ("seconds", "width", "height")]
    arguments = ["render-set", str(rendered_set.source), str(out), *size, "--stride", f"{SET_OPTIONS['stride']:g}",
                 "--training", str(SET_OPTIONS["training_windows"]), "--attention", str(SET_OPTIONS["attention_pairs"]),
                 "--workers", "1"]
    assert cli.main(arguments) == 0
    printed = capsys.readouterr().out
    assert "26 stimuli (0 rendered, 26 reused)" in printed
    assert "\n".join(audit_set(out).lines()) in printed


def test_a_folder_without_a_manifest_is_one_message(tmp_path, capsys):
    assert cli.main(["audit", str(tmp_path)]) == 2
    assert capsys.readouterr().err == f"error: {tmp_path / 'manifest.json'}: no manifest (render the set with " \
                                      "render-set first)\n"


def test_a_manifest_without_per_side_figures_is_refused(tmp_path):
    (tmp_path / "manifest.json").write_text(json.dumps({"settings": {"fps": 30}, "stimuli": [
        {"id": "a", "left": "ground_truth", "right": "gan", "hand_outside_frames": 4}]}))
    with pytest.raises(AuditError, match="written before per-side figures were recorded"):
        audit_set(tmp_path)


def real_sides(condition, path, stage, settings, stride_s=4.0):
    """Each 12-s window (every ``stride_s``) of a real pose file as one side's figures, as a render counts them."""
    from stimuli.clip import Excerpt, pose_for, snap_step
    from stimuli.cues import side_cues
    from stimuli.readers import load_motion

    framing, body = stage.framing, stage.body
    sides, start = [], 0.0
    while start + settings.seconds <= load_motion(str(path)).duration_s - 0.1:
        excerpt = Excerpt(str(path), start)
        pose = pose_for(excerpt, settings)
        outside = 0
        for frame in range(settings.frame_count):
            hands = framing.project(body.pose(pose, frame, framing.offsets[0], body.hand_rows)[0].astype(float))
            outside += bool(((hands < 0) | (hands >= [framing.width, framing.height])).any())
        sides.append({"condition": condition, **side_cues(pose, settings.frame_count, outside,
                                                         snap_step(excerpt, settings)).to_dict()})
        start += stride_s
    return sides


def test_on_the_real_data_no_condition_differs_from_ground_truth_beyond_the_tolerances(stage):
    """Every 12-s window of every fragment, both conditions, in the default framing: the limits hold the generated
    motion at them as often as the real one (within the audit's tolerances), and hands stay in the picture."""
    from tests.conftest import FRAGMENTS, gt, prediction

    settings = RenderSettings()
    sides = [side for fragment in FRAGMENTS for condition, path in (("ground_truth", gt(fragment)),
                                                                    ("gan", prediction(fragment)))
             for side in real_sides(condition, path, stage, settings)]
    entries = [{"id": str(k), "sides": {"left": left, "right": right}}
               for k, (left, right) in enumerate(zip(sides[::2], sides[1::2]))]
    audit = audit_entries(entries, settings.fps)
    assert set(audit.conditions) == {"ground_truth", "gan"} and audit.conditions["gan"].sides >= 6
    assert audit.warnings == ()
    for figures in audit.conditions.values():
        assert figures.rate(CUES[0]) <= 0.05  # hands outside the picture in at most 5 % of frames
    # Not vacuous: the real speaker's wrists do reach their limit.
    assert audit.conditions["ground_truth"].wrist_limit_frames > 0
