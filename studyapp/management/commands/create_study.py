from django.core.management.base import BaseCommand, CommandError

from studyapp.importing import ManifestError, import_study


class Command(BaseCommand):
    help = "Creates a study from a rendered stimulus set's manifest.json and prints the participant URL."

    def add_arguments(self, parser):
        parser.add_argument("name", help="the study's name (a slug: letters, digits, - and _)")
        parser.add_argument("manifest", help="manifest.json written by render_stimuli")
        parser.add_argument("--training-turing", type=int, default=3)
        parser.add_argument("--training-match", type=int, default=3)
        parser.add_argument("--turing", type=int, default=20)
        parser.add_argument("--match", type=int, default=10)
        parser.add_argument("--attention", type=int, default=2)
        parser.add_argument("--platform", choices=["mturk", "prolific", "pilot"], default="pilot")
        parser.add_argument("--link", action="store_true", help="hard-link (or symlink) media instead of copying")

    def handle(self, *args, **options):
        from django.utils.text import slugify

        if slugify(options["name"]) != options["name"]:
            raise CommandError(f"the name must be a slug (letters, digits, - and _), not {options['name']!r}")
        counts = {k: options[k] for k in ("training_turing", "training_match", "turing", "match", "attention")}
        if any(v < 0 for v in counts.values()):
            raise CommandError("counts must not be negative")
        try:
            study = import_study(options["name"], options["manifest"], counts, options["platform"], options["link"])
        except ManifestError as error:
            raise CommandError(str(error)) from None
        self.stdout.write(f"study {study.slug}: {study.stimuli.count()} stimuli, {study.platform}; "
                          f"each participant gets {sum(counts.values())} trials")
        self.stdout.write(f"participant URL: {study.participant_url()}")
