import pytest

from studyapp.models import Trial
from tests.studyapp.conftest import Walker


@pytest.fixture
def media_url(study):
    walker = Walker(study)
    walker.enter()
    walker.consent()
    walker.start()
    html = walker.page().content.decode()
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
