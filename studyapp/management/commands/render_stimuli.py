from django.core.management.base import BaseCommand, CommandError

from stimuli.cli import RENDER_SET_HELP, REPORTED_ERRORS, add_render_set_arguments, run_render_set


class Command(BaseCommand):
    help = RENDER_SET_HELP + " The same command as python -m stimuli render-set."

    def add_arguments(self, parser):
        add_render_set_arguments(parser)

    def handle(self, *args, **options):
        try:
            run_render_set(options, self.stdout.write, lambda warning: self.stdout.write(self.style.WARNING(warning)),
                           progress_bar=options["verbosity"] > 0)
        except REPORTED_ERRORS as error:
            raise CommandError(str(error), returncode=2) from None
