"""The gallery: filters, pages, the checked mark and the contact sheet."""
import io
import re

import pytest
from django.contrib.admin.models import LogEntry
from django.contrib.auth.models import User
from PIL import Image

from studyapp import gallery
from studyapp.media import media_path


@pytest.fixture
def experimenter(db, client):
    client.force_login(User.objects.create_user("experimenter", password="pw", is_staff=True))
    return client


def keys(page):
    return re.findall(r'data-key="([^"]+)"', page.content.decode())


def test_the_gallery_filters_by_task_practice_speaker_system_and_side(study, experimenter):
    for query, expected in [
        ({"task": "turing"}, study.stimuli.filter(task="turing")),
        ({"task": "match", "training": "no", "side": "left"},
         study.stimuli.filter(task="match", training=False, target_side="left")),
        ({"speaker": "gruber", "training": "yes"}, study.stimuli.filter(speaker="gruber", training=True)),
    ]:
        shown = keys(experimenter.get("/dashboard/demo/gallery/", query))
        assert sorted(shown) == sorted(expected.values_list("key", flat=True)) and shown
    systems = gallery.choices(study)["system"]
    shown = keys(experimenter.get("/dashboard/demo/gallery/", {"system": systems[0], "task": "turing"}))
    assert shown and all(s.system == systems[0] for s in study.stimuli.filter(key__in=shown))
    refused = experimenter.get("/dashboard/demo/gallery/", {"task": "nonsense"})
    assert refused.status_code == 400 and "task must be one of" in refused.content.decode()


def test_the_gallery_pages_its_stimuli(study, experimenter):
    first = keys(experimenter.get("/dashboard/demo/gallery/"))
    second = keys(experimenter.get("/dashboard/demo/gallery/", {"page": "2"}))
    assert len(first) == gallery.PER_PAGE and len(first) + len(second) == study.stimuli.count()
    assert not set(first) & set(second)


def test_a_stimulus_is_marked_checked_and_the_filters_are_kept(study, experimenter):
    stimulus = study.stimuli.filter(task="turing").first()
    response = experimenter.post("/dashboard/demo/checked", {"stimulus": stimulus.pk, "mark": "yes",
                                                             "task": "turing", "page": "1", "side": "nowhere"})
    assert response.status_code == 302 and response.url == f"/dashboard/demo/gallery/?page=1#stimulus-{stimulus.pk}"
    stimulus.refresh_from_db()
    assert stimulus.checked_at and stimulus.checked_by == "experimenter"
    assert LogEntry.objects.get(object_id=str(stimulus.pk)).change_message == "Marked as checked."
    marked = experimenter.get("/dashboard/demo/gallery/", {"checked": "yes"})
    assert keys(marked) == [stimulus.key] and "checked by experimenter" in marked.content.decode()
    experimenter.post("/dashboard/demo/checked", {"stimulus": stimulus.pk, "mark": "no", "task": "turing"})
    stimulus.refresh_from_db()
    assert stimulus.checked_at is None
    assert experimenter.post("/dashboard/demo/checked", {"stimulus": "x"}).status_code == 404


def test_the_contact_sheet_stacks_the_pages_rows(study, experimenter):
    stimuli = list(study.stimuli.filter(task="match", training=False))
    assert all(s.contact for s in stimuli)  # imported with the set
    response = experimenter.get("/dashboard/demo/gallery/contact.png", {"task": "match", "training": "no"})
    assert response["Content-Type"] == "image/png"
    sheet = Image.open(io.BytesIO(response.content))
    rows = [Image.open(media_path(s.contact)) for s in stimuli]
    assert sheet.height == sum(r.height for r in rows) and sheet.width == max(r.width for r in rows)
    assert experimenter.get(f"/dashboard/demo/stimulus/{stimuli[0].pk}/contact.png")["Content-Type"] == "image/png"
