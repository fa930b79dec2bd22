"""``python -m loadtest`` as a management command, for deployments that run everything through manage.py."""
from django.core.management.base import BaseCommand, CommandError

from loadtest import cli


class Command(BaseCommand):
    help = cli.DESCRIPTION

    def add_arguments(self, parser):
        cli.add_arguments(parser)

    def handle(self, *args, **options):
        try:
            report = cli.run(options, self.stdout.write)
        except cli.UsageError as error:
            raise CommandError(str(error)) from None
        problem = cli.failed(report)
        if problem:
            raise CommandError(problem)
