import secrets

from django.contrib.auth.models import User
from django.core.management.base import BaseCommand, CommandError

from studyapp.blocks import ATTENTION, BLOCKS
from studyapp.importing import ManifestError, available_pairs, import_study, read_manifest
from studyapp.models import Study


class Command(BaseCommand):
    help = ("Creates (or keeps) the pilot study 'demo' from a rendered demo set, gives the staff user "
            "'experimenter' a fresh password, and prints the pilot link and the dashboard login.")

    def add_arguments(self, parser):
        parser.add_argument("manifest", help="manifest.json of the rendered demo set")
        parser.add_argument("--base-url", default="http://127.0.0.1:8000")

    def handle(self, *args, **options):
        try:
            manifest = read_manifest(options["manifest"])
        except ManifestError as error:
            raise CommandError(str(error)) from None
        keys = {s["id"] for s in manifest["stimuli"]}
        study = Study.objects.filter(slug="demo").first()
        if study and set(study.stimuli.values_list("key", flat=True)) != keys:
            study.delete()  # the set was rendered anew: start the demo study over
            study = None
        if study is None:
            available = available_pairs(manifest["stimuli"])  # every test pair, up to 3 training pairs per task
            counts = {b.count_field: min(3, available[b.count_field]) if b.training else available[b.count_field]
                      for b in BLOCKS}
            counts[ATTENTION] = min(2, available[ATTENTION])
            study = import_study("demo", options["manifest"], counts, platform="pilot", link=True)
        password = secrets.token_urlsafe(9)
        user, _ = User.objects.get_or_create(username="experimenter", defaults={"is_staff": True, "is_superuser": True})
        user.is_staff = user.is_superuser = True
        user.set_password(password)
        user.save()
        base = options["base_url"].rstrip("/")
        trials = sum(study.counts().values())
        self.stdout.write(f"demo study: {trials} trials per participant")
        self.stdout.write(f"pilot link (open it in a browser, sound on): {base}/s/demo/")
        self.stdout.write(f"dashboard: {base}/dashboard/demo/  login: experimenter / {password}")
