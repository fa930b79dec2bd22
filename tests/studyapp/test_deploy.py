"""The production recipe (bin/serve: Debian's nginx in front of gunicorn), started for real on loopback."""
import threading
import time
import urllib.error
import urllib.request

import pytest

from loadtest.percentiles import percentile
from loadtest.recipe import Served, healthz_latencies, slow_clients

SLOW_CLIENTS = 32

pytestmark = pytest.mark.servers


def test_slow_clients_do_not_delay_the_server_behind_nginx(tmp_path):
    with Served(tmp_path) as served:
        stop = threading.Event()
        slow_clients(served.port, SLOW_CLIENTS, stop)
        time.sleep(1.0)  # every slow connection open and trickling
        try:
            latencies = healthz_latencies(served.port)
        finally:
            stop.set()
        assert percentile(latencies, 99) < 0.25, sorted(latencies)[-5:]


def test_nginx_sets_its_own_request_id_names_no_version_and_debug_is_off(tmp_path):
    with Served(tmp_path) as served:
        request = urllib.request.Request(f"http://127.0.0.1:{served.port}/healthz", headers={"X-Request-ID": "mine"})
        with urllib.request.urlopen(request, timeout=5) as response:
            assert response.status == 200
            assert response.headers["X-Request-ID"] != "mine"  # nginx's own id for the request
            assert "nginx/" not in response.headers.get("Server", "")
        with pytest.raises(urllib.error.HTTPError) as error:
            urllib.request.urlopen(f"http://127.0.0.1:{served.port}/no-such-page/", timeout=5)
        assert error.value.code == 404 and b"URLconf" not in error.value.read()  # DEBUG is off
