"""Options both render commands share, and turning them into RenderSettings."""


def add_render_options(parser):
    parser.add_argument("--seconds", type=float, default=12.0, help="clip length (default 12)")
    parser.add_argument("--width", type=int, default=1000, help="frame width in pixels (default 1000)")
    parser.add_argument("--height", type=int, default=360, help="frame height in pixels (default 360)")
    parser.add_argument("--fps", type=int, default=30, help="video frame rate (default 30)")


def render_settings(options, webm=True):
    from django.core.management.base import CommandError

    from stimuli.clip import RenderSettings

    for name in ("seconds", "width", "height", "fps"):
        if options[name] <= 0:
            raise CommandError(f"--{name} must be positive, not {options[name]}")
    for name in ("width", "height"):
        if options[name] % 2:
            raise CommandError(f"--{name} must be even for yuv420p video, not {options[name]}")
    return RenderSettings(width=options["width"], height=options["height"], fps=options["fps"],
                          seconds=options["seconds"], webm=webm)
