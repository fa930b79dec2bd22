from stimuli import tasks
from studyapp.blocks import BLOCKS, CHECK, COUNTS, DRAWS_ON
from studyapp.models import Study


def test_every_count_is_a_field_of_the_study_and_study_counts_reads_them():
    study = Study(slug="x", turing=7, match=5)
    assert list(study.counts()) == list(COUNTS)
    assert study.counts()["turing"] == 7 and study.counts()["match"] == 5
    assert study.counts()["training_turing"] == Study._meta.get_field("training_turing").default


def test_blocks_come_in_the_papers_order_and_each_count_draws_on_one_kind_of_stimulus():
    assert [b.name for b in BLOCKS] == ["training_turing", "training_match", "turing", "match"]
    assert [b.training for b in BLOCKS] == [True, True, False, False]
    assert [b.label for b in BLOCKS] == ["training, task 1", "training, task 2", "task 1", "task 2"]
    assert DRAWS_ON["attention"] == ("attention", False)
    assert len(set(DRAWS_ON.values())) == len(DRAWS_ON)


def test_the_blocks_and_their_texts_come_from_the_registry():
    assert [b.task for b in BLOCKS] == [tasks.TURING, tasks.MATCH, tasks.TURING, tasks.MATCH]
    assert CHECK is tasks.ATTENTION and not CHECK.tested
    study = Study(slug="x")
    for block in BLOCKS:
        assert study.block_text(block.name) == block.default_text != ""
        assert Study._meta.get_field(block.count_field)
    for task in tasks.TASKS:
        assert study.question(task.name) == task.question
