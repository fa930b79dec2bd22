"""The tests' settings: the project's, in development mode (DEBUG is off unless set). Set in the environment, so
that the manage.py and server subprocesses the tests start get it too."""
import os

os.environ.setdefault("DEBUG", "1")
# The test client and the simulated participants all come from loopback: the tests of the limit set their own.
os.environ.setdefault("ENROLMENTS_PER_ADDRESS", "0")

from studyapp.settings import *  # noqa: E402, F403

# A staff password hashed at the production work factor costs ~0.5 s of CPU per login attempt; the tests check who
# may log in and when they are locked out, not the hash's strength (Django's own advice for test settings).
PASSWORD_HASHERS = ["django.contrib.auth.hashers.MD5PasswordHasher"]
