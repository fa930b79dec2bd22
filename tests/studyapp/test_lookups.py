"""Each compiled lookup gives what its queryset gives, in one query, in any thread, and refuses what it cannot run."""
import threading

import pytest
from django.db import OperationalError, connection, connections, transaction

from studyapp.importing import import_study
from studyapp.lookups import Lookup
from studyapp.models import CURRENT_TRIAL, PARTICIPANT_BY_PUBLIC_ID, Participant, Study, Trial
from studyapp.trials import LOCKED_ANSWER, LOCKED_EVENTS
from studyapp.views import STUDY_BY_SLUG, TRIAL_BY_MEDIA_TOKEN, TRIAL_BY_TOKEN
from tests.studyapp.conftest import COUNTS, Walker


def loaded(instance):
    """The instance's loaded fields, and those of the related instances select_related filled, by name."""
    fields = {f.attname: getattr(instance, f.attname) for f in instance._meta.concrete_fields
              if f.attname not in instance.get_deferred_fields()}
    for name, related in instance._state.fields_cache.items():
        fields[name] = loaded(related)
    return fields


@pytest.fixture
def walked(study):
    """Two participants: one part-way (two trials answered), one who only consented."""
    walker = Walker(study)
    walker.answer_first(2)
    other = Walker(study, worker="W2", assignment="A2")
    other.enter()
    other.consent()
    return walker.participant, other.participant


def cases(participants):
    yield STUDY_BY_SLUG, (participants[0].study.slug,)
    for participant in participants:
        yield PARTICIPANT_BY_PUBLIC_ID, (participant.public_id,)
        for trial in Trial.objects.filter(participant=participant):
            yield CURRENT_TRIAL, (participant.pk, trial.index)
            yield LOCKED_EVENTS, (trial.pk,)
            yield LOCKED_ANSWER, (trial.pk,)
            yield TRIAL_BY_TOKEN, (participant.public_id, trial.index)
            yield TRIAL_BY_MEDIA_TOKEN, (trial.media_token,)


def test_every_lookup_gives_what_its_queryset_gives(walked, django_assert_num_queries):
    """Inside the test's transaction, as the locking ones run."""
    checked = 0
    for lookup, values in cases(walked):
        expected = lookup.queryset(*values).get()
        with django_assert_num_queries(1):
            found = lookup.first(*values)
        assert type(found) is type(expected) and loaded(found) == loaded(expected), (lookup, values)
        annotations = lookup.queryset(*values).query.annotations
        assert {a: getattr(found, a) for a in annotations} == {a: getattr(expected, a) for a in annotations}
        assert found.get_deferred_fields() == expected.get_deferred_fields()
        checked += 1
    assert checked == 1 + 2 + 5 * Trial.objects.count()
    assert loaded(PARTICIPANT_BY_PUBLIC_ID.first(walked[0].public_id))["study"]["title"] == Study.objects.get().title


def test_values_no_row_has_give_none(walked):
    participant = walked[0]
    assert STUDY_BY_SLUG.first("no-such-study") is None
    assert PARTICIPANT_BY_PUBLIC_ID.first("no-such-participant") is None
    assert CURRENT_TRIAL.first(participant.pk, participant.trials_total) is None
    assert TRIAL_BY_TOKEN.first(walked[1].public_id, participant.trials_total) is None
    assert TRIAL_BY_MEDIA_TOKEN.first("") is None


def test_a_value_of_another_type_is_refused(walked):
    with pytest.raises(TypeError, match="takes a str"):
        PARTICIPANT_BY_PUBLIC_ID.first(walked[0].pk)
    with pytest.raises(TypeError, match="takes a int"):
        CURRENT_TRIAL.first(walked[0].pk, "0")


def test_a_queryset_that_transforms_its_value_is_refused(walked):
    lookup = Lookup(lambda worker: Participant.objects.filter(worker_id__icontains=worker)[:1], "\x00worker")
    with pytest.raises(ValueError, match="0 times among the query's parameters"):
        lookup.first("W1")


@pytest.mark.django_db(transaction=True)
def test_each_thread_runs_its_own_compiled_query(tiny_manifest, settings, tmp_path):
    settings.MEDIA_ROOT = tmp_path / "media"
    study = import_study("threads", tiny_manifest, COUNTS, platform="mturk")
    participants = []
    for k in range(4):
        walker = Walker(study, worker=f"T{k}", assignment=f"A{k}")
        walker.enter()
        walker.consent()
        participants.append(walker.participant)
    found, errors = {}, []

    def look(participant):
        try:
            for _ in range(20):
                found.setdefault(participant.public_id, set()).add(
                    PARTICIPANT_BY_PUBLIC_ID.first(participant.public_id).worker_id)
        except Exception as error:  # noqa: BLE001 - reported by the assertion below
            errors.append(error)
        finally:
            connection.close()

    threads = [threading.Thread(target=look, args=(p,)) for p in participants]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert not errors
    assert found == {p.public_id: {p.worker_id} for p in participants}


@pytest.mark.skipif(connection.vendor != "postgresql", reason="row locks: SQLite's transaction locks the whole file")
@pytest.mark.django_db(transaction=True)
def test_the_answers_lookup_locks_the_trial_and_its_participant(walked):
    """The answer takes both rows' locks in its one query: another answer of the same participant waits for it."""
    participant = walked[0]
    trial = Trial.objects.get(participant=participant, index=participant.trials_answered)
    rows = ((Participant._meta.db_table, participant.pk), (Trial._meta.db_table, trial.pk))
    other = connections.create_connection("default")

    def lock_free(table, pk):
        try:
            with other.cursor() as cursor:
                cursor.execute(f"SELECT 1 FROM {table} WHERE id = %s FOR UPDATE NOWAIT", [pk])
            return True
        except OperationalError:  # psycopg's LockNotAvailable
            return False

    try:
        with transaction.atomic():
            LOCKED_ANSWER.first(trial.pk)
            assert [lock_free(*row) for row in rows] == [False, False]
        assert [lock_free(*row) for row in rows] == [True, True]
    finally:
        other.close()
