from django.core.management.base import BaseCommand, CommandError

from stimuli.cli import RENDER_CLIP_HELP, REPORTED_ERRORS, add_render_clip_arguments, run_render_clip


class Command(BaseCommand):
    help = RENDER_CLIP_HELP + " The same command as python -m stimuli render-clip."

    def add_arguments(self, parser):
        add_render_clip_arguments(parser)

    def handle(self, *args, **options):
        try:
            run_render_clip(options, self.stdout.write)
        except REPORTED_ERRORS as error:
            raise CommandError(str(error), returncode=2) from None
