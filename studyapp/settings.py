"""Settings: every value from an environment variable, with defaults that run with no setup (SQLite)."""
import os
from pathlib import Path
from typing import Any

BASE_DIR = Path(__file__).resolve().parent.parent


def envbool(name, default):
    return os.getenv(name, str(default)).strip().lower() in ("1", "true", "yes", "on")


def envlist(name, default):
    return [v.strip() for v in os.getenv(name, default).split(",") if v.strip()]


# Off unless set: a deployment that forgets it must not show Django's debug pages. Development sets DEBUG=1
# (bin/demo, the tests).
DEBUG = envbool("DEBUG", False)
DEV_SECRET_KEY = "dev-only-insecure-key-change-me"
SECRET_KEY = os.getenv("SECRET_KEY", DEV_SECRET_KEY)
if not DEBUG and SECRET_KEY == DEV_SECRET_KEY:
    from django.core.exceptions import ImproperlyConfigured

    raise ImproperlyConfigured("DEBUG is off but SECRET_KEY is the development default: set SECRET_KEY "
                               "(or DEBUG=1 for development)")
ALLOWED_HOSTS = envlist("ALLOWED_HOSTS", "localhost,127.0.0.1,[::1]")

INSTALLED_APPS = [
    "django.contrib.admin",
    "django.contrib.auth",
    "django.contrib.contenttypes",
    "django.contrib.sessions",
    "django.contrib.messages",
    "django.contrib.staticfiles",
    "axes",
    "studyapp",
]

MIDDLEWARE = [
    "studyapp.requestlog.RequestIdMiddleware",
    "django.middleware.security.SecurityMiddleware",
    "whitenoise.middleware.WhiteNoiseMiddleware",
    "django.contrib.sessions.middleware.SessionMiddleware",
    "django.middleware.common.CommonMiddleware",
    "django.middleware.csrf.CsrfViewMiddleware",
    "django.contrib.auth.middleware.AuthenticationMiddleware",
    "django.contrib.messages.middleware.MessageMiddleware",
    "django.middleware.clickjacking.XFrameOptionsMiddleware",
    "axes.middleware.AxesMiddleware",
]

# Every 500 (with its traceback) and every refusal of the study's rules reach stderr with the request id,
# whatever DEBUG says; Django's own 4xx warnings are left out (their paths carry participant tokens).
LOGGING = {
    "version": 1,
    "disable_existing_loggers": False,
    "filters": {"request_id": {"()": "studyapp.requestlog.RequestIdFilter"}},
    "formatters": {"plain": {"format": "%(asctime)s %(levelname)s [%(request_id)s] %(name)s: %(message)s"}},
    "handlers": {"stderr": {"class": "logging.StreamHandler", "stream": "ext://sys.stderr", "filters": ["request_id"],
                            "formatter": "plain"}},
    "loggers": {
        "django.request": {"handlers": ["stderr"], "level": "ERROR", "propagate": False},
        "studyapp": {"handlers": ["stderr"], "level": os.getenv("LOG_LEVEL", "INFO"), "propagate": False},
        "axes": {"handlers": ["stderr"], "level": "WARNING", "propagate": False},
    },
}

# Staff logins: django-axes locks out an address, and a username, after AXES_FAILURE_LIMIT wrong passwords.
AUTHENTICATION_BACKENDS = ["axes.backends.AxesStandaloneBackend", "django.contrib.auth.backends.ModelBackend"]
AXES_FAILURE_LIMIT = int(os.getenv("AXES_FAILURE_LIMIT", "5"))
AXES_COOLOFF_TIME = float(os.getenv("AXES_COOLOFF_HOURS", "1"))
AXES_LOCKOUT_PARAMETERS = ["ip_address", "username"]
AXES_RESET_ON_SUCCESS = True
AXES_CLIENT_IP_CALLABLE = "studyapp.enrolment.client_address"  # behind bin/serve, the client's, not nginx's

ROOT_URLCONF = "studyapp.urls"
WSGI_APPLICATION = "studyapp.wsgi.application"

TEMPLATES = [{
    "BACKEND": "django.template.backends.django.DjangoTemplates",
    "DIRS": [BASE_DIR / "templates"],
    "APP_DIRS": True,
    "OPTIONS": {"context_processors": [
        "django.template.context_processors.request",
        "django.contrib.auth.context_processors.auth",
        "django.contrib.messages.context_processors.messages",
    ]},
}]

# Connections are kept between requests: opening one costs more than the queries of a page
# (SQLite re-reads its schema and runs the PRAGMAs below on every new connection).
conn_max_age = int(os.getenv("DB_CONN_MAX_AGE", "60"))
DATABASES: dict[str, Any] = {"default": {
    "ENGINE": "studyapp.sqlite3",  # Django's, creating the file's folder on first connection
    "CONN_MAX_AGE": conn_max_age,
    "CONN_HEALTH_CHECKS": True,
    "NAME": os.getenv("SQLITE_PATH", str(BASE_DIR / "var" / "db.sqlite3")),
    # IMMEDIATE takes the write lock when a transaction begins, so two requests
    # allocating stimuli at once are serialised instead of both reading stale counts.
    "OPTIONS": {"transaction_mode": "IMMEDIATE", "timeout": 20,
                "init_command": "PRAGMA journal_mode=WAL; PRAGMA synchronous=NORMAL;"},
    # A file, as in production, so that tests with concurrent connections see real locking.
    "TEST": {"NAME": os.getenv("SQLITE_TEST_PATH", str(BASE_DIR / "var" / "test.sqlite3"))},
}}

if os.getenv("DATABASE_URL"):  # e.g. postgres://user:password@host:5432/name for real deployments
    import dj_database_url

    DATABASES = {"default": dj_database_url.parse(os.environ["DATABASE_URL"], conn_max_age=conn_max_age,
                                                  conn_health_checks=True)}
    if DATABASES["default"]["ENGINE"] == "django.db.backends.postgresql":
        DATABASES["default"]["ENGINE"] = "studyapp.postgresql"  # Django's, skipping a just-used connection's check

LANGUAGE_CODE = "en-us"
TIME_ZONE = "UTC"
USE_I18N = True
USE_TZ = True

STATIC_URL = "static/"
STORAGES = {
    "default": {"BACKEND": "django.core.files.storage.FileSystemStorage"},
    "staticfiles": {"BACKEND": "whitenoise.storage.CompressedStaticFilesStorage"},
}
STATIC_ROOT = Path(os.getenv("STATIC_ROOT", BASE_DIR / "var" / "static"))
WHITENOISE_USE_FINDERS = envbool("WHITENOISE_USE_FINDERS", DEBUG)  # production: collectstatic
MEDIA_ROOT = Path(os.getenv("MEDIA_ROOT", BASE_DIR / "var" / "media"))
ANALYSIS_ROOT = Path(os.getenv("ANALYSIS_ROOT", BASE_DIR / "var" / "analyses"))  # the console's analysis runs
DEFAULT_AUTO_FIELD = "django.db.models.BigAutoField"
LOGIN_URL = "admin:login"

# The study's own settings.
# The public address links are built on; empty: the host a request came to (links.site_url).
SITE_URL = os.getenv("SITE_URL", "").rstrip("/")
PARTICIPANT_TOKEN_MAX_AGE = int(os.getenv("PARTICIPANT_TOKEN_MAX_AGE", str(14 * 24 * 3600)))
EXPORT_KEY = os.getenv("EXPORT_KEY", SECRET_KEY)
ABANDON_AFTER_MINUTES = int(os.getenv("ABANDON_AFTER_MINUTES", "60"))
ANSWER_TOLERANCE_S = float(os.getenv("ANSWER_TOLERANCE_S", "0.25"))
# How much of its clip a trial may be sent, in files' worth: room for a browser's re-requests, not a second viewing.
MEDIA_ALLOWANCE = float(os.getenv("MEDIA_ALLOWANCE", "1.25"))
# New participants from one address in a window: far above what a real batch sends (each worker has their own
# address; a lab behind one NAT sends a few), far below a script's forged enrolments. 0 turns the limit off.
ENROLMENTS_PER_ADDRESS = int(os.getenv("ENROLMENTS_PER_ADDRESS", "30"))
ENROLMENT_WINDOW_MINUTES = int(os.getenv("ENROLMENT_WINDOW_MINUTES", "10"))
# The request header a proxy in front (deploy/nginx.conf) puts the client's address in, believed only from the
# proxies' own addresses (TRUSTED_PROXIES); empty: the connection's address.
CLIENT_ADDRESS_HEADER = os.getenv("CLIENT_ADDRESS_HEADER", "")
TRUSTED_PROXIES = envlist("TRUSTED_PROXIES", "127.0.0.1,::1")
MTURK_FRAME_ANCESTORS = "https://worker.mturk.com https://workersandbox.mturk.com https://www.mturk.com"

# Behind an HTTPS proxy (e.g. nginx setting X-Forwarded-Proto), for real deployments.
if envbool("BEHIND_HTTPS_PROXY", False):
    SECURE_PROXY_SSL_HEADER = ("HTTP_X_FORWARDED_PROTO", "https")
    USE_X_FORWARDED_HOST = True
if not DEBUG:
    SECURE_SSL_REDIRECT = envbool("SECURE_SSL_REDIRECT", True)
    SESSION_COOKIE_SECURE = CSRF_COOKIE_SECURE = True
    SECURE_HSTS_SECONDS = int(os.getenv("SECURE_HSTS_SECONDS", "31536000"))
    SECURE_HSTS_INCLUDE_SUBDOMAINS = True
    SECURE_HSTS_PRELOAD = True
CSRF_TRUSTED_ORIGINS = envlist("CSRF_TRUSTED_ORIGINS", "")
SECURE_CONTENT_TYPE_NOSNIFF = True
SECURE_REFERRER_POLICY = "same-origin"
