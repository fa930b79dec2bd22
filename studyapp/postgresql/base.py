"""Django's PostgreSQL backend, checking a kept connection's health only where it sat idle.

Django's health check (CONN_HEALTH_CHECKS) sends ``SELECT 1`` before the first query of every request: under load a
round trip in every request, each one a wait for the interpreter lock on return. A connection used less than
ALIVE_BYPASS_S ago has just answered, so its check is skipped, as HikariCP does (its aliveBypassWindowMs); one that
sat idle, across a database restart say, is still checked before its request uses it.
"""
import time

from django.db.backends.postgresql import base

ALIVE_BYPASS_S = 0.5


class DatabaseWrapper(base.DatabaseWrapper):
    used_at = float("-inf")

    def close_if_health_check_failed(self):
        now = time.monotonic()
        if self.connection is not None and now - self.used_at < ALIVE_BYPASS_S:
            self.health_check_done = True
        super().close_if_health_check_failed()
        self.used_at = now
