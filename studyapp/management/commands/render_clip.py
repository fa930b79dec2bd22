from pathlib import Path

from django.core.management.base import BaseCommand, CommandError

from ._render_options import add_render_options, render_settings


class Command(BaseCommand):
    help = "Renders one side-by-side clip (MP4 and a JPEG poster, optionally a WebM) from two pose files."

    def add_arguments(self, parser):
        parser.add_argument("--left", required=True, help="pose file (.txt, .npz or .bvh) for the left avatar")
        parser.add_argument("--right", required=True, help="pose file for the right avatar")
        sound = parser.add_mutually_exclusive_group(required=True)
        sound.add_argument("--audio", help="WAV file with the speech")
        sound.add_argument("--silent", action="store_true", help="a clip without sound")
        parser.add_argument("--out", required=True, help="output .mp4 path")
        parser.add_argument("--start", type=float, default=0.0, help="start in seconds in every input (default 0)")
        parser.add_argument("--webm", action="store_true", help="also write a VP9/Opus WebM beside the MP4")
        add_render_options(parser)

    def handle(self, *args, **options):
        from stimuli.audio import read_audio_info
        from stimuli.clip import ClipSpec, Excerpt, check_motion_covers, load_motion, render_clip
        from stimuli.errors import InputError
        from stimuli.scene import Stage

        settings = render_settings(options, webm=options["webm"])
        out = Path(options["out"])
        if out.suffix.lower() != ".mp4":
            raise CommandError(f"--out must end in .mp4, not {out.name!r}")
        if options["start"] < 0:
            raise CommandError(f"--start must not be negative, not {options['start']}")
        start, seconds = options["start"], settings.seconds
        try:
            for side in ("left", "right"):
                check_motion_covers(load_motion(options[side]), start, seconds)
            if options["audio"]:
                info = read_audio_info(options["audio"])
                if info.duration_s + 0.5 < start + seconds:
                    raise InputError(options["audio"], f"audio lasts {info.duration_s:.2f} s; the clip needs "
                                     f"{start + seconds:.2f} s")
            spec = ClipSpec(Excerpt(options["left"], start), Excerpt(options["right"], start),
                            Excerpt(options["audio"], start) if options["audio"] else None)
            stage = Stage(settings.framing)
            try:
                result = render_clip(stage, spec, settings, out, out.with_suffix(".webm") if options["webm"] else None)
            finally:
                stage.close()
        except InputError as error:
            raise CommandError(str(error)) from None
        written = [result.mp4, result.webm, result.poster]
        self.stdout.write(f"wrote {', '.join(str(p) for p in written if p)} "
                          f"({result.frame_count} frames; a hand outside the picture in {result.hand_outside_frames})")
