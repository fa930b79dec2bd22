import json

from django.contrib.auth.models import User
from django.core.management import call_command

from studyapp.models import Study


def test_it_creates_the_demo_study_with_every_test_pair_and_a_staff_login(db, tiny_manifest, settings, tmp_path,
                                                                          capsys):
    settings.MEDIA_ROOT = tmp_path / "media"
    pairs = {}
    for stimulus in json.loads(tiny_manifest.read_text())["stimuli"]:
        pairs.setdefault((stimulus["task"], stimulus["training"]), set()).add(stimulus["pair"])
    call_command("demo_study", str(tiny_manifest))
    study = Study.objects.get(slug="demo")
    assert study.counts() == {
        "training_turing": min(3, len(pairs[("turing", True)])), "training_match": min(3, len(pairs[("match", True)])),
        "turing": len(pairs[("turing", False)]), "match": len(pairs[("match", False)]),
        "attention": min(2, len(pairs[("attention", False)]))}
    out = capsys.readouterr().out
    assert f"demo study: {sum(study.counts().values())} trials per participant" in out
    assert "http://127.0.0.1:8000/s/demo/" in out and User.objects.get(username="experimenter").is_staff
    call_command("demo_study", str(tiny_manifest))  # run again: the same study is kept
    assert Study.objects.get(slug="demo").pk == study.pk
