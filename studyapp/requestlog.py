"""Every request gets an id (the proxy's X-Request-ID, or a new one), sent back in the response and written on
every log line the request causes, so that a 500's traceback or a refused answer can be matched to its request."""
import contextvars
import logging
import re
import secrets

REQUEST_ID = contextvars.ContextVar("request_id", default="-")
SAFE_ID = re.compile(r"^[A-Za-z0-9._-]{1,64}$")


class RequestIdMiddleware:
    def __init__(self, get_response):
        self.get_response = get_response

    def __call__(self, request):
        given = request.headers.get("X-Request-ID", "")
        request_id = given if SAFE_ID.match(given) else secrets.token_hex(8)
        reset = REQUEST_ID.set(request_id)
        try:
            response = self.get_response(request)
        finally:
            REQUEST_ID.reset(reset)
        response["X-Request-ID"] = request_id
        return response


class RequestIdFilter(logging.Filter):
    def filter(self, record):
        record.request_id = REQUEST_ID.get()
        return True
