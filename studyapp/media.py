"""Serving clips with HTTP Range (206), so that Safari and iOS play them and players can seek."""
import functools
import os
import re
from pathlib import Path

from django.conf import settings
from django.http import FileResponse, Http404, HttpResponse, StreamingHttpResponse
from django.http.response import HttpResponseBase

CONTENT_TYPES = {".mp4": "video/mp4", ".webm": "video/webm", ".jpg": "image/jpeg"}
RANGE = re.compile(r"^bytes=(\d*)-(\d*)$")
CHUNK = 256 * 1024


def media_path(relative):
    root = _resolved(str(settings.MEDIA_ROOT))
    path = (root / relative).resolve()
    if not relative or root not in path.parents or not path.is_file():
        raise Http404("no such media")
    return path


@functools.lru_cache(maxsize=8)
def _resolved(root):
    """MEDIA_ROOT's real path, looked up once (half of a clip request's path checks); a root whose link later
    points elsewhere only refuses more, since each file's own path is still resolved."""
    return Path(root).resolve()


def file_size(relative):
    return os.path.getsize(media_path(relative))


def _chunks(path, start, length, allow):
    with open(path, "rb") as handle:
        handle.seek(start)
        while length > 0:
            data = handle.read(min(CHUNK, length))
            granted = allow(len(data)) if data else 0
            if granted:
                yield data[:granted]
            if granted < len(data) or not data:
                break
            length -= len(data)


def _always(count):
    return count


def serve(request, relative, cache="private, max-age=3600", allow=None) -> HttpResponseBase:
    """The file below MEDIA_ROOT, whole or the one byte range asked for; no name or date that could tell files apart.

    ``allow(count)`` is asked before each chunk is sent how many of its bytes may go: the caller's allowance of
    bytes (a trial's clip); the response ends short when it grants less."""
    path = media_path(relative)
    size = os.path.getsize(path)
    content_type = CONTENT_TYPES.get(path.suffix, "application/octet-stream")
    header = request.headers.get("Range", "").strip()
    match = RANGE.match(header) if header else None
    if header and not match:  # several ranges or another unit: the whole file is a valid answer
        match = None
    response: HttpResponseBase
    if match and (match.group(1) or match.group(2)):
        first, last = match.groups()
        if first:
            start, end = int(first), min(int(last), size - 1) if last else size - 1
        else:
            start, end = max(0, size - int(last)), size - 1
        if start >= size or start > end:
            response = HttpResponse(status=416)
            response["Content-Range"] = f"bytes */{size}"
            return response
        response = StreamingHttpResponse(_chunks(path, start, end - start + 1, allow or _always), status=206,
                                         content_type=content_type)
        response["Content-Range"] = f"bytes {start}-{end}/{size}"
        response["Content-Length"] = str(end - start + 1)
    elif allow is not None:
        response = StreamingHttpResponse(_chunks(path, 0, size, allow), content_type=content_type)
        response["Content-Length"] = str(size)
    else:
        response = FileResponse(open(path, "rb"), content_type=content_type)
        response["Content-Length"] = str(size)
    response["Accept-Ranges"] = "bytes"
    response["Cache-Control"] = cache
    response["X-Content-Type-Options"] = "nosniff"
    response.headers.pop("Content-Disposition", None)
    response.headers.pop("Last-Modified", None)
    return response
