"""The links the experimenter hands out: built on SITE_URL, else on the host a request came to."""
from django.conf import settings

LOCAL = "http://127.0.0.1:8000"  # runserver's address: a command run with neither SITE_URL nor a request


def site_url(request=None) -> str:
    """Scheme and host, no trailing slash: SITE_URL when set, else the request's, else LOCAL."""
    if settings.SITE_URL:
        return settings.SITE_URL
    if request is not None:
        return request.build_absolute_uri("/").rstrip("/")
    return LOCAL


def site_url_warning() -> str:
    """Why the links may be dead, for the dashboard; empty when nothing is wrong."""
    if settings.SITE_URL or settings.DEBUG:
        return ""
    return ("SITE_URL is not set: links are built from the address this page was opened at, which participants "
            "may not reach (behind a proxy, or on another name). Set SITE_URL to the public address.")
