"""The client's address behind the production proxy: believed from the proxy only, counted by the enrolment limit and
by the staff-login lockout."""
from django.contrib.auth.models import User
from django.test import Client, RequestFactory

from studyapp.enrolment import client_address
from studyapp.models import Participant

from .conftest import Walker

PROXY = "127.0.0.1"  # bin/serve's nginx reaches gunicorn on loopback


def _request(remote, real_ip=None):
    headers = {} if real_ip is None else {"HTTP_X_REAL_IP": real_ip}
    return RequestFactory().get("/", REMOTE_ADDR=remote, **headers)


def test_behind_a_trusted_proxy_the_address_is_the_one_it_forwards(settings):
    settings.CLIENT_ADDRESS_HEADER, settings.TRUSTED_PROXIES = "X-Real-IP", [PROXY]
    assert client_address(_request(PROXY, "203.0.113.5")) == "203.0.113.5"
    assert client_address(_request(PROXY)) == PROXY  # a proxy that sent no header: its own


def test_a_client_reaching_the_server_directly_cannot_choose_its_address(settings):
    settings.CLIENT_ADDRESS_HEADER, settings.TRUSTED_PROXIES = "X-Real-IP", [PROXY]
    assert client_address(_request("198.51.100.7", "203.0.113.5")) == "198.51.100.7"


def test_without_a_proxy_configured_the_header_is_ignored(settings):
    settings.CLIENT_ADDRESS_HEADER = ""
    assert client_address(_request(PROXY, "203.0.113.5")) == PROXY


def test_forged_headers_from_an_untrusted_address_share_one_enrolment_limit(study, settings):
    settings.ENROLMENTS_PER_ADDRESS, settings.CLIENT_ADDRESS_HEADER = 2, "X-Real-IP"
    settings.TRUSTED_PROXIES = [PROXY]
    statuses = [Walker(study, worker=f"W-FORGED{k}", assignment=f"A{k}").client.post(
        f"/s/{study.slug}/", {"workerId": f"W-FORGED{k}", "assignmentId": f"A{k}", "hitId": "H1", "consent": "yes"},
        REMOTE_ADDR="198.51.100.7", HTTP_X_REAL_IP=f"192.0.2.{k}").status_code for k in range(3)]
    assert statuses == [302, 302, 429]
    assert not Participant.objects.filter(worker_id="W-FORGED2").exists()


def _wrong_login(username, remote, real_ip):
    return Client().post("/admin/login/?next=/dashboard/", {"username": username, "password": "wrong"},
                         REMOTE_ADDR=remote, HTTP_X_REAL_IP=real_ip)


def test_behind_the_proxy_the_login_lockout_counts_each_clients_address(db, settings):
    settings.CLIENT_ADDRESS_HEADER, settings.TRUSTED_PROXIES = "X-Real-IP", [PROXY]
    User.objects.create_user("experimenter", password="right-one", is_staff=True)
    for k in range(settings.AXES_FAILURE_LIMIT):  # a different username each time: only the address adds up
        _wrong_login(f"guess{k}", PROXY, "203.0.113.7")
    assert _wrong_login("experimenter", PROXY, "203.0.113.7").status_code == 429
    elsewhere = Client()
    response = elsewhere.post("/admin/login/?next=/dashboard/", {"username": "experimenter", "password": "right-one"},
                              REMOTE_ADDR=PROXY, HTTP_X_REAL_IP="203.0.113.8")
    assert response.status_code == 302 and elsewhere.get("/dashboard/").status_code == 200


def test_a_client_reaching_the_server_directly_cannot_escape_the_lockout_with_a_forged_header(db, settings):
    settings.CLIENT_ADDRESS_HEADER, settings.TRUSTED_PROXIES = "X-Real-IP", [PROXY]
    for k in range(settings.AXES_FAILURE_LIMIT):
        _wrong_login(f"guess{k}", "198.51.100.7", f"192.0.2.{k}")
    assert _wrong_login("someone", "198.51.100.7", "192.0.2.99").status_code == 429
