from pathlib import Path

from django.core.management.base import BaseCommand, CommandError

from ._render_options import add_render_options, render_settings


class Command(BaseCommand):
    help = ("Renders the study's stimulus set (task-1, task-2, training and attention-check clips, "
            "each in both left/right orders) from a source CSV into OUT_DIR with its manifest.json.")

    def add_arguments(self, parser):
        parser.add_argument("source", help="CSV with columns speaker,fragment,condition,poses,audio")
        parser.add_argument("out_dir", help="folder for media/, contact sheets and manifest.json")
        parser.add_argument("--workers", type=int, default=None, help="render processes (default: one per core)")
        parser.add_argument("--seed", type=int, default=1, help="seed for every random choice (default 1)")
        parser.add_argument("--stride", type=float, default=None,
                            help="seconds between window starts (default: the clip length, no overlap)")
        parser.add_argument("--training", type=int, default=3, help="windows kept for training pairs (default 3)")
        parser.add_argument("--attention", type=int, default=2, help="attention-check pairs (default 2)")
        parser.add_argument("--silent", action="store_true", help="allow rows without audio (silent clips)")
        parser.add_argument("--no-webm", action="store_true", help="skip the VP9/Opus WebM fallback")
        add_render_options(parser)

    def handle(self, *args, **options):
        from tqdm import tqdm

        from stimuli.build import build_stimulus_set
        from stimuli.errors import InputError

        settings = render_settings(options, webm=not options["no_webm"])
        if options["workers"] is not None and options["workers"] < 1:
            raise CommandError(f"--workers must be at least 1, not {options['workers']}")
        if options["stride"] is not None and options["stride"] <= 0:
            raise CommandError(f"--stride must be positive, not {options['stride']}")
        bar = tqdm(desc="rendering", unit="clip", disable=options["verbosity"] == 0)
        try:
            summary = build_stimulus_set(
                options["source"], Path(options["out_dir"]), settings, seed=options["seed"],
                stride=options["stride"], training_windows=options["training"],
                attention_pairs=options["attention"], workers=options["workers"], silent=options["silent"],
                progress=bar.update)
        except InputError as error:
            raise CommandError(str(error)) from None
        finally:
            bar.close()
        out = Path(options["out_dir"]).resolve()
        self.stdout.write(f"{summary.stimuli} stimuli ({summary.rendered} rendered, {summary.reused} reused) "
                          f"in {summary.seconds:.1f} s")
        self.stdout.write(f"clips:          {out / 'media'}")
        self.stdout.write(f"contact sheets: {', '.join(str(p.resolve()) for p in summary.sheets)}")
        self.stdout.write(f"manifest:       {summary.manifest.resolve()}")
        if summary.hand_outside_stimuli:
            self.stdout.write(self.style.WARNING(
                f"{summary.hand_outside_stimuli} stimuli have a hand outside the picture in some frames "
                "(hands raised above chin height leave through the top edge; see hand_outside_frames)"))
