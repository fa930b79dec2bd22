import pytest
from django.contrib.auth.models import User
from django.test import Client

from tests.studyapp.conftest import Walker, attentive


@pytest.fixture
def experimenter(db, client):
    client.force_login(User.objects.create_user("experimenter", password="pw", is_staff=True))
    return client


def test_staff_pages_need_a_login(study, client):
    for url in ("/dashboard/", "/dashboard/demo/", "/dashboard/demo/gallery/", "/dashboard/demo/responses.csv",
                "/dashboard/demo/study.json", "/dashboard/demo/live.json"):
        response = client.get(url)
        assert response.status_code == 302 and "/admin/login/" in response.url


def test_the_dashboard_shows_progress(study, experimenter):
    Walker(study).run(attentive)
    page = experimenter.get("/dashboard/demo/").content.decode()
    assert "Median completion time" in page and "Side balance" in page
    live = experimenter.get("/dashboard/demo/live.json").json()  # what the page draws, without a reload
    assert live["statuses"]["completed"] == 1
    assert any("ground_truth" in (s["left"], s["right"]) for s in live["per_stimulus"])  # experimenters see labels


def every_gallery_page(experimenter):
    """The gallery's pages, one after the other, joined."""
    pages, number = [], 1
    while True:
        page = experimenter.get(f"/dashboard/demo/gallery/?page={number}").content.decode()
        pages.append(page)
        if 'rel="next"' not in page:
            return "".join(pages)
        number += 1


def test_the_gallery_previews_every_stimulus_with_its_labels(study, experimenter):
    page = every_gallery_page(experimenter)
    assert page.count("<video") == study.stimuli.count()
    stimulus = study.stimuli.first()
    assert experimenter.get(f"/dashboard/demo/stimulus/{stimulus.pk}/clip.mp4").status_code == 200


def test_the_gallery_shows_each_sides_figures_with_its_condition(study, experimenter):
    page = every_gallery_page(experimenter)
    assert page.count('<table class="sides">') == study.stimuli.count()
    for stimulus in study.stimuli.all():
        for side in ("left", "right"):
            figures = stimulus.sides[side]
            assert figures["condition"] == getattr(stimulus, side)
            assert (f"<tr><td>{side}</td><td>{figures['condition']}</td><td>{figures['hand_outside_frames']} of "
                    f"{figures['frames']} frames</td><td>{figures['finger_snaps']}</td>") in page


def test_exports_download_from_the_dashboard(study, experimenter):
    Walker(study).run(attentive)
    response = experimenter.get("/dashboard/demo/responses.csv")
    assert response["Content-Type"] == "text/csv" and response.content.count(b"\n") == 8
    assert experimenter.get("/dashboard/demo/other.csv").status_code == 404
    recorded = experimenter.get("/dashboard/demo/study.json").json()
    assert recorded["equivalence_margin"] == study.equivalence_margin and recorded["study"] == "demo"


def test_the_staff_login_refuses_a_post_without_its_csrf_token(db):
    User.objects.create_user("experimenter", password="pw", is_staff=True)
    guarded = Client(enforce_csrf_checks=True)
    refused = guarded.post("/admin/login/", {"username": "experimenter", "password": "pw"})
    assert refused.status_code == 403 and "_auth_user_id" not in guarded.session
    form = guarded.get("/admin/login/")
    token = form.cookies["csrftoken"].value
    accepted = guarded.post("/admin/login/?next=/dashboard/", {"username": "experimenter", "password": "pw",
                                                              "csrfmiddlewaretoken": token})
    assert accepted.status_code == 302 and accepted.url == "/dashboard/"


def test_participant_pages_set_no_cookies(study):
    """Their answers carry a signed token instead, so there is no cookie for another site to ride on."""
    walker = Walker(study)
    walker.run(attentive)
    assert not walker.client.cookies
    assert not any(b"Set-Cookie" in received for received in walker.received[::2])


def _login(client, password):
    return client.post("/admin/login/?next=/dashboard/", {"username": "experimenter", "password": password},
                       REMOTE_ADDR="203.0.113.7")


def test_the_staff_login_locks_out_after_repeated_wrong_passwords(db, client, settings):
    User.objects.create_user("experimenter", password="right-one", is_staff=True)
    assert _login(client, "wrong").status_code == 200  # the form again, with its error
    for _ in range(settings.AXES_FAILURE_LIMIT):
        _login(client, "wrong")
    locked = _login(client, "right-one")
    assert locked.status_code == 429 and client.get("/dashboard/").status_code == 302
    # From another address the username itself is locked too.
    other = Client(REMOTE_ADDR="198.51.100.9")
    response = other.post("/admin/login/?next=/dashboard/", {"username": "experimenter", "password": "right-one"})
    assert response.status_code == 429 and other.get("/dashboard/").status_code == 302


def test_the_right_password_before_the_limit_logs_in(db, client):
    User.objects.create_user("experimenter", password="right-one", is_staff=True)
    for _ in range(2):
        _login(client, "wrong")
    assert _login(client, "right-one").status_code == 302
    assert client.get("/dashboard/").status_code == 200
