from loadtest.listen import count_tones
from loadtest.pages import read_page
from studyapp import soundcheck
from studyapp.models import Participant
from tests.studyapp.conftest import Walker


def test_the_audio_holds_the_count_a_listener_hears():
    for count in range(soundcheck.FEWEST, soundcheck.MOST + 1):
        for seed in range(5):
            assert count_tones(soundcheck.tones_wav(count, [seed, 0])) == count


def test_the_audio_is_one_length_whatever_the_count():
    lengths = {len(soundcheck.tones_wav(count, [1, 0])) for count in range(soundcheck.FEWEST, soundcheck.MOST + 1)}
    assert len(lengths) == 1


def arrive(study, worker):
    walker = Walker(study, worker=worker)
    walker.enter()
    walker.consent()
    walker.post(f"/p/{walker.token}/instructions")
    return walker


def test_a_wrong_count_gets_new_tones_and_three_end_the_participation(study):
    walker = arrive(study, "WS1")
    for _ in range(soundcheck.ATTEMPTS):
        page = read_page(walker.page().content.decode())
        assert page.kind == "soundcheck"
        heard = count_tones(walker.get(page.audio).content)
        walker.post(page.action, {"count": heard + 1})
    participant = Participant.objects.get(worker_id="WS1")
    assert participant.status == "flagged" and participant.sound_check_passed is False
    assert participant.sound_check_attempts == soundcheck.ATTEMPTS
    ended = walker.page().content.decode()
    assert read_page(ended).kind == "ended" and "return the HIT" in ended


def test_the_right_count_leads_to_the_first_block_screen(study):
    walker = arrive(study, "WS2")
    page = read_page(walker.page().content.decode())
    walker.post(page.action, {"count": count_tones(walker.get(page.audio).content)})
    assert read_page(walker.page().content.decode()).kind == "block"
    participant = Participant.objects.get(worker_id="WS2")
    assert participant.sound_check_passed and participant.sound_check_attempts == 1
    assert walker.get(page.audio).status_code == 404  # nothing left to check


def test_a_count_that_is_not_a_number_is_refused_and_not_counted(study):
    walker = arrive(study, "WS3")
    page = read_page(walker.page().content.decode())
    assert walker.post(page.action, {"count": "three"}).status_code == 400
    assert Participant.objects.get(worker_id="WS3").sound_check_attempts == 0


def test_a_silent_study_has_no_sound_check(study):
    study.sound_check = False
    study.save()
    walker = arrive(study, "WS4")
    assert read_page(walker.page().content.decode()).kind == "block"
