from django.core.management.base import BaseCommand, CommandError

from stimuli.cli import MAKE_SOURCE_HELP, REPORTED_ERRORS, add_make_source_arguments, run_make_source


class Command(BaseCommand):
    help = MAKE_SOURCE_HELP + " The same command as python -m stimuli make-source."

    def add_arguments(self, parser):
        add_make_source_arguments(parser)

    def handle(self, *args, **options):
        try:
            run_make_source(options, self.stdout.write, lambda warning: self.stderr.write(self.style.WARNING(warning)))
        except REPORTED_ERRORS as error:
            raise CommandError(str(error), returncode=2) from None
