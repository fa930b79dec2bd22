from datetime import timedelta
from html import unescape

from django.utils import timezone

from loadtest.pages import read_page
from studyapp.models import Participant
from tests.studyapp.conftest import Walker


def test_the_consent_states_the_duration_computed_from_the_counts(study):
    html = Walker(study).enter().content.decode()
    assert "about 15 minutes" not in html and f"about {study.minutes()} minutes" in html
    assert study.minutes() == 4  # 150 s of reading plus 7 trials of 1 s + 8 s: 213 s
    study.duration_minutes = 12
    study.save()
    assert "about 12 minutes" in Walker(study).enter().content.decode()


def test_a_decline_can_be_undone_from_its_page_but_not_later(study):
    walker = Walker(study, worker="WU")
    walker.enter()
    walker.consent(agree=False)
    page = read_page(walker.page().content.decode())
    assert page.kind == "declined"
    walker.post(page.action)
    participant = Participant.objects.get(worker_id="WU")
    assert participant.status == "consented" and participant.trials_total > 0
    late = Walker(study, worker="WL")
    late.enter()
    late.consent(agree=False)
    Participant.objects.filter(worker_id="WL").update(created_at=timezone.now() - timedelta(hours=1))
    assert late.post(read_page(late.page().content.decode()).action).status_code == 409
    assert Participant.objects.get(worker_id="WL").status == "declined"


def test_each_trial_names_its_part_and_the_attention_check_asks_to_follow_the_video(study, walker):
    walker.enter()
    walker.consent()
    walker.start()
    seen = []
    for trial in walker.participant.trials.order_by("index"):
        walker.pass_screens()
        html = walker.page().content.decode()
        seen.append(html.split('class="progress">')[1].split("<")[0])
        if trial.stimulus.task == "attention":
            assert "Follow the instruction in the video." in html
        walker.watch(trial.index)
        walker.answer(trial.index, "A" if trial.stimulus.target_side == "left" else "B")
    assert seen[0] == "Practice for part 1 · Video 1 of 1" and seen[1] == "Practice for part 2 · Video 1 of 1"
    assert seen[2].startswith("Part 1 of 2 · Video 1 of ") and seen[-1].startswith("Part 2 of 2 · Video ")
    blocks = [trial.block for trial in walker.participant.trials.order_by("index")]
    numbers = [(blocks[:k + 1].count(block), blocks.count(block)) for k, block in enumerate(blocks)]
    assert [label.split(" · Video ")[1] for label in seen] == [f"{n} of {total}" for n, total in numbers]


def test_a_prolific_participant_stopped_by_checks_gets_the_screened_out_code(study):
    study.platform, study.prolific_screened_out_code, study.max_attention_failures = "prolific", "SCRN42", 1
    study.save()
    walker = Walker(study, worker="PX", platform="prolific")
    html = walker.run(lambda trial: "B" if trial.stimulus.target_side == "left" else "A").content.decode()
    assert read_page(html).kind == "ended" and "SCRN42" in html


def test_the_favicon_is_served(client):
    response = client.get("/favicon.ico")
    assert response.status_code == 301 and response.url.endswith("favicon.svg")


def test_the_trial_after_a_failed_check_says_so_and_every_trial_shows_the_overall_place(study, walker):
    walker.enter()
    walker.consent()
    walker.start()
    trials = list(walker.participant.trials.order_by("index"))
    told = []
    for trial in trials:
        walker.pass_screens()
        html = walker.page().content.decode()
        assert f"Trial {trial.index + 1} of {len(trials)}</span>" in html
        told.append("did not follow the video's instruction (1 of 2: at 2, the study ends)" in unescape(html))
        walker.watch(trial.index)
        wrong = "B" if trial.stimulus.target_side == "left" else "A"
        walker.answer(trial.index, wrong if trial.stimulus.task == "attention" else "A")
    check = next(t.index for t in trials if t.stimulus.task == "attention")
    assert told == [index > check for index in range(len(trials))]


def test_the_sound_check_says_how_many_tries_what_failing_means_and_what_to_try(study, walker):
    walker.enter()
    walker.consent()
    walker.post(f"/p/{walker.token}/instructions")
    html = walker.page().content.decode()
    assert "You have 3 tries" in html and "the study ends here" in html
    assert "turn the volume up" in html and "headphones" in html
