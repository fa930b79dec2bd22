import re

from django.conf import settings
from django.core.management.base import BaseCommand, CommandError

from studyapp.blocks import COUNTS
from studyapp.importing import ManifestError, check_motions, check_windows, import_study
from studyapp.models import Study


class Command(BaseCommand):
    help = "Creates a study from a rendered stimulus set's manifest.json and prints the participant URL."

    def add_arguments(self, parser):
        parser.add_argument("name", help="the study's name (a slug: letters, digits, - and _)")
        parser.add_argument("manifest", help="manifest.json written by render_stimuli, or the folder holding it")
        for count in COUNTS:
            parser.add_argument(f"--{count.replace('_', '-')}", type=int, default=Study.default(count))
        parser.add_argument("--platform", choices=["mturk", "prolific", "pilot"], default="pilot")
        parser.add_argument("--margin", type=float, default=Study.default("equivalence_margin"),
                            help="task 1's equivalence margin, fixed before data collection (default 0.05: ±5 pp)")
        parser.add_argument("--margin-note", default="",
                            help="why this margin: recorded with the study and quoted in the analysis report")
        parser.add_argument("--screened-out-code", default="",
                            help="Prolific: the completion code, as set on Prolific, for participants the study stops "
                                 "(failed sound or attention checks); without it they are asked to return the study")
        parser.add_argument("--link", action="store_true",
                            help="hard-link media instead of copying (copied where a hard link is impossible)")

    def handle(self, *args, **options):
        from django.utils.text import slugify

        if slugify(options["name"]) != options["name"]:
            raise CommandError(f"the name must be a slug (letters, digits, - and _), not {options['name']!r}")
        counts = {count: options[count] for count in COUNTS}
        if not 0 < options["margin"] < 0.5:
            raise CommandError(f"--margin must lie between 0 and 0.5, not {options['margin']}")
        screened_out = options["screened_out_code"].strip()
        if screened_out and options["platform"] != "prolific":
            raise CommandError("--screened-out-code is Prolific's: give it with --platform prolific only")
        if not re.fullmatch(r"[A-Za-z0-9]{0,40}", screened_out):
            raise CommandError(f"--screened-out-code must be letters and digits, at most 40, not {screened_out!r}")
        try:
            study = import_study(options["name"], options["manifest"], counts, options["platform"], options["link"])
        except ManifestError as error:
            raise CommandError(str(error)) from None
        study.equivalence_margin, study.margin_justification = options["margin"], options["margin_note"].strip()
        study.prolific_screened_out_code = screened_out
        study.save(update_fields=["equivalence_margin", "margin_justification", "prolific_screened_out_code"])
        self.stdout.write(f"study {study.slug}: {study.stimuli.count()} stimuli, {study.platform}; "
                          f"each participant gets {sum(counts.values())} trials")
        # A window heard again nearly always repeats a motion too: the motions' warning, which says what would
        # avoid both, is the one to act on; the windows' only where every motion is fresh.
        motions = check_motions(study)
        if motions.repeats:
            self.stdout.write(self.style.WARNING(_fresh_motions_warning(motions)))
        elif (windows := check_windows(study)).repeats:
            self.stdout.write(self.style.WARNING(
                f"warning: the set is too small for each participant to meet every window (speech heard) once: up "
                f"to {windows.repeats} trials per participant repeat one (marked window_seen in the export); "
                f"speaker {windows.speaker} has {windows.fewest} windows, and {windows.needed} windows per speaker "
                f"would avoid it"))
        if study.platform == "prolific" and not screened_out:
            self.stdout.write(self.style.WARNING(
                "warning: no --screened-out-code: participants stopped by failed checks will be asked to return the "
                "study on Prolific instead of being given a code; set the study's screened-out completion code on "
                "Prolific and give it here (or later in the admin, under Completion)"))
        self.stdout.write(f"participant URL: {study.participant_url()}")
        if not settings.SITE_URL:
            self.stdout.write(self.style.WARNING(
                "warning: SITE_URL is not set, so this link names this machine; set SITE_URL to the public address "
                "(the dashboard shows the link as the browser reached the server)"))


def _fresh_motions_warning(check):
    def listing(per_speaker):
        return ", ".join(f"{speaker} {n}" for speaker, n in sorted(per_speaker.items())) or "none"

    fewer = (" or fewer test trials: " + " ".join(f"--{name.replace('_', '-')} {n}" for name, n in check.fewer.items())
             if check.fewer else "")
    return (f"warning: the set cannot give every participant fresh motions: up to {check.repeats} trials per "
            f"participant show a motion met in an earlier trial (marked motion_seen in the export, left out of the "
            f"analysis by default). Fresh motions take, per speaker, {check.practice_needed} practice windows that "
            f"do not overlap in time (render-set --training {check.practice_needed * max(1, len(check.test))}; the "
            f"set has {listing(check.practice)}) and {check.test_needed} such test windows of every system (the set "
            f"has {listing(check.test)}): render more fragments (or shorter clips),{fewer or ' or use fewer trials'}")
