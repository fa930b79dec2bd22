"""The PostgreSQL backend's health check: skipped for a connection used a moment ago, made for one that sat idle."""
import time

import pytest
from django.db import connection, connections

from studyapp.postgresql import base

pytestmark = [pytest.mark.skipif(connection.vendor != "postgresql", reason="the PostgreSQL backend"),
              pytest.mark.django_db(transaction=True)]


def request(work):
    """What Django does around a request: the connection's upkeep at its start and end, the view's queries between."""
    connection.close_if_unusable_or_obsolete()
    try:
        return work()
    finally:
        connection.close_if_unusable_or_obsolete()


def backend_pid():
    with connection.cursor() as cursor:
        cursor.execute("SELECT pg_backend_pid()")
        return cursor.fetchone()[0]


def cut(pid):
    """Ends the server's side of a connection, as a database restart does, and waits until it is gone."""
    other = connections.create_connection("default")
    try:
        with other.cursor() as cursor:
            cursor.execute("SELECT pg_terminate_backend(%s)", [pid])
            for _ in range(100):
                cursor.execute("SELECT count(*) FROM pg_stat_activity WHERE pid = %s", [pid])
                if cursor.fetchone()[0] == 0:
                    return
                time.sleep(0.05)
        raise AssertionError(f"backend {pid} is still there")
    finally:
        other.close()


def test_a_connection_used_a_moment_ago_is_not_checked_and_one_that_sat_idle_is(monkeypatch):
    connection.close()
    monkeypatch.setitem(connection.settings_dict, "CONN_MAX_AGE", None)  # kept, as in production (bin/test sets 0)
    checks = []
    usable = connection.is_usable
    monkeypatch.setattr(connection, "is_usable", lambda: checks.append(1) or usable())
    first = request(backend_pid)
    assert [request(backend_pid) for _ in range(3)] == [first] * 3
    assert checks == []  # no round trip of its own in a busy server's requests
    cut(first)
    connection.used_at -= base.ALIVE_BYPASS_S  # the connection sat idle, across the cut
    replaced = request(backend_pid)
    assert checks == [1] and replaced != first  # checked, found cut, and replaced before the view's query
    connection.close()
