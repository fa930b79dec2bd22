"""What the commands share: finding the study an argument names."""
from django.core.management.base import CommandError

from studyapp.models import Study


def study_named(slug):
    study = Study.objects.filter(slug=slug).first()
    if study is None:
        raise CommandError(f"no study named {slug!r}")
    return study
