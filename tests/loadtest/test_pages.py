"""read_page against the real participant pages is in tests/studyapp/test_participant_flow.py; here, what it refuses."""
import pytest

from loadtest.pages import read_page


def test_a_page_without_a_marker_is_refused_rather_than_guessed():
    with pytest.raises(ValueError, match="data-page"):
        read_page("<html><body><h1>Thank you!</h1></body></html>")
