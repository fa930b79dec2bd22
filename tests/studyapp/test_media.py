import http.client
import random
import time
from datetime import timedelta

import pytest
from django.utils import timezone
from scipy.stats import mannwhitneyu

from studyapp import media
from studyapp.importing import import_study
from studyapp.models import Identity, Participant, Stimulus, Trial
from tests.studyapp.conftest import COUNTS, Walker


@pytest.fixture
def media_url(study):
    walker = Walker(study)
    walker.enter()
    walker.consent()
    walker.start()
    html = walker.page().content.decode()
    walker.post_json(f"/p/{walker.token}/trial/0/start", {})
    return walker, [u for u in walker.media_urls(html) if u.endswith("clip.mp4")][0]


def test_it_serves_byte_ranges_for_safari(media_url):
    walker, url = media_url
    whole = walker.client.get(url)
    size = int(whole["Content-Length"])
    assert whole.status_code == 200 and whole["Content-Type"] == "video/mp4" and whole["Accept-Ranges"] == "bytes"
    part = walker.client.get(url, HTTP_RANGE="bytes=0-99")
    assert part.status_code == 206 and part["Content-Range"] == f"bytes 0-99/{size}"
    assert b"".join(part.streaming_content) == b"".join(whole.streaming_content)[:100]
    tail = walker.client.get(url, HTTP_RANGE="bytes=-10")
    assert tail["Content-Range"] == f"bytes {size - 10}-{size - 1}/{size}"
    assert walker.client.get(url, HTTP_RANGE=f"bytes={size + 5}-").status_code == 416


def test_media_has_caching_headers_and_nothing_that_names_it(media_url):
    walker, url = media_url
    response = walker.client.get(url)
    assert "max-age" in response["Cache-Control"]
    assert "Content-Disposition" not in response and "Last-Modified" not in response


def test_the_first_media_request_is_recorded(media_url):
    walker, url = media_url
    walker.client.get(url, HTTP_RANGE="bytes=0-1")
    assert Trial.objects.get(media_token=url.split("/")[2]).media_requested_at is not None


def test_unknown_media_is_not_found(study, client):
    assert client.get("/m/nope/clip.mp4").status_code == 404


def _time_to_headers(server, urls, rounds, rng):
    """Seconds from sending each request to its response headers, every URL once per round in a new random order."""
    host, port = server.url.split("//")[1].split(":")
    times = {url: [] for url in urls}
    for _ in range(rounds):
        for url in rng.sample(urls, len(urls)):
            connection = http.client.HTTPConnection(host, int(port), timeout=10)
            started = time.perf_counter()
            connection.request("GET", url, headers={"Range": "bytes=0-"})
            response = connection.getresponse()
            times[url].append(time.perf_counter() - started)
            assert response.status == 206
            response.read()
            connection.close()
    return times


def _by_target_side(times, sides):
    """Each clip's fastest time, by the side its target is on: as an attacker would time, the minimum of repeated
    requests, which other work on the machine only ever lengthens."""
    groups = {"left": [], "right": []}
    for url, values in times.items():
        groups[sides[url]].append(min(values))
    return groups


@pytest.fixture
def clip_urls(transactional_db, tiny_manifest, settings, tmp_path):
    """Every trial's clip URL for ten enrolled participants, with the side its target is on."""
    settings.MEDIA_ROOT = tmp_path / "media"
    study = import_study("timing", tiny_manifest, COUNTS, platform="mturk")
    now = timezone.now()
    for k in range(10):
        Participant.objects.enroll(study, Identity("mturk", worker_id=f"T{k}", assignment_id=f"A{k}"), now)
    trials = Trial.objects.filter(participant__study=study).select_related("stimulus")
    # Every clip is measured many times here: all started, with room for every request.
    trials.update(started_at=now)
    settings.MEDIA_ALLOWANCE = 100
    return {f"/m/{trial.media_token}/clip.mp4": trial.stimulus.target_side for trial in trials}


def _fastest_by_side(server, urls, sides, rng, batches, requests=5):
    """After each batch of ``requests`` per clip, every clip's fastest time so far, by its target's side."""
    times = {url: [] for url in urls}
    for _ in range(batches):
        for url, values in _time_to_headers(server, urls, requests, rng).items():
            times[url] += values
        yield _by_target_side(times, sides)


BATCHES = 4  # up to 20 requests per clip: what an attacker on a busy machine would take
TRIES = 3  # measurements, each judged by whether the same probe finds a 1-ms leak right after it


@pytest.mark.montecarlo  # hundreds of timed requests, for the false-alarm rate and the power to find a leak
def test_clip_response_times_do_not_tell_the_conditions_apart(live_server, clip_urls, monkeypatch):
    urls, rng = sorted(clip_urls), random.Random(5)
    _time_to_headers(live_server, urls, 1, rng)  # warm-up: the first request of each trial also records it
    left_files = {stimulus.mp4 for stimulus in Stimulus.objects.filter(study__slug="timing", target_side="left")}
    serve = media.serve

    def leaky(request, relative, *args, **kwargs):
        if relative in left_files:
            time.sleep(0.001)
        return serve(request, relative, *args, **kwargs)

    tries = []
    for _ in range(TRIES):
        monkeypatch.setattr(media, "serve", serve)
        *_, groups = _fastest_by_side(live_server, urls, clip_urls, rng, BATCHES)
        assert min(len(groups["left"]), len(groups["right"])) >= 20
        # A strict threshold, so that chance alone fails this one run in 10,000 (a few in 10,000 over the tries).
        assert mannwhitneyu(groups["left"], groups["right"]).pvalue > 1e-4

        # The same measurement, at the same threshold and with no more requests, finds a 1-ms difference had the
        # server one: on a quiet machine within the first batch, under heavy load in a later one. Where it does not,
        # the machine was too busy for the measurement above to show anything, and both are made again.
        monkeypatch.setattr(media, "serve", leaky)
        pvalues = []
        for leaked in _fastest_by_side(live_server, urls, clip_urls, rng, BATCHES):
            pvalues.append(mannwhitneyu(leaked["left"], leaked["right"]).pvalue)
            if pvalues[-1] < 1e-4:
                return
        tries.append(pvalues)
    pytest.fail(f"in {TRIES} tries the probe never found a 1-ms leak (p-values by batch: {tries}), so the machine was "
                "too busy for its measurements to show that the conditions take equal time")


def _body(response):
    return b"".join(response.streaming_content) if response.streaming else response.content


def test_the_clip_is_not_sent_before_play(study):
    walker = Walker(study)
    walker.enter()
    walker.consent()
    walker.start()
    url = [u for u in walker.media_urls(walker.page().content.decode()) if u.endswith("clip.mp4")][0]
    for _ in range(3):
        response = walker.client.get(url)
        assert response.status_code == 410 and b"after Play" in response.content
    trial = Trial.objects.get(media_token=url.split("/")[2])
    assert trial.media_bytes == 0 and trial.media_requested_at is None
    poster = [u for u in walker.media_urls(walker.page().content.decode()) if u.endswith("poster.jpg")][0]
    assert walker.client.get(poster).status_code == 200  # the poster shows before Play


def test_the_clip_is_sent_about_once_range_requests_included(media_url):
    walker, url = media_url
    probe = walker.client.get(url, HTTP_RANGE="bytes=0-1")  # Safari's first request
    whole = walker.client.get(url, HTTP_RANGE="bytes=0-")
    size = int(whole["Content-Range"].split("/")[1])
    assert probe.status_code == 206 and len(_body(probe)) == 2 and len(_body(whole)) == size
    tail = walker.client.get(url, HTTP_RANGE=f"bytes={size - 100}-")  # a browser's re-request of a range
    assert tail.status_code == 206 and len(_body(tail)) == 100
    trial = Trial.objects.get(media_token=url.split("/")[2])
    assert trial.media_bytes == size + 102 and trial.media_requested_at is not None
    # A second viewing (another tab, curl) gets nothing more: refused, or cut off at the allowance.
    again = walker.client.get(url)
    assert again.status_code == 410 or len(_body(again)) < size
    assert walker.client.get(url).status_code == 410
    assert Trial.objects.get(pk=trial.pk).media_bytes <= 1.25 * size


def test_the_clip_is_not_sent_after_the_answer(media_url):
    walker, url = media_url
    trial = Trial.objects.get(media_token=url.split("/")[2])
    Trial.objects.filter(pk=trial.pk).update(started_at=trial.started_at - timedelta(seconds=5))
    assert walker.answer(trial.index, "A").status_code == 200
    assert walker.client.get(url, HTTP_RANGE="bytes=0-1").status_code == 410


@pytest.mark.parametrize("order", [("clip.webm", "clip.mp4"), ("clip.mp4", "clip.webm")])
def test_one_allowance_covers_both_files_of_a_trial(study, order):
    walker = Walker(study, worker="BOTH")
    walker.enter()
    walker.consent()
    walker.start()
    html = walker.page().content.decode()
    walker.post_json(f"/p/{walker.token}/trial/0/start", {})
    urls = {u.rsplit("/", 1)[1]: u for u in walker.media_urls(html)}
    assert {"clip.mp4", "clip.webm"} <= set(urls), "the rendered set has both files"
    trial = Trial.objects.get(media_token=urls["clip.mp4"].split("/")[2])
    sizes = {"clip.mp4": media.file_size(trial.stimulus.mp4), "clip.webm": media.file_size(trial.stimulus.webm)}
    assert sizes["clip.mp4"] != sizes["clip.webm"]
    viewings = 0.0
    for name in order:  # a whole viewing of one, then of the other
        response = walker.client.get(urls[name])
        viewings += len(_body(response)) / sizes[name] if response.status_code == 200 else 0
    assert 1.0 <= viewings <= 1.25 + 1e-3, viewings
