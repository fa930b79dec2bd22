import pickle

from stimuli.errors import InputError, RenderError


def test_an_input_error_survives_the_trip_from_a_worker_process():
    error = pickle.loads(pickle.dumps(InputError("poses.txt", "value is NaN or infinite", "line 5")))
    assert (error.path, error.problem, error.where) == ("poses.txt", "value is NaN or infinite", "line 5")
    assert str(error) == "poses.txt, line 5: value is NaN or infinite"
    assert str(pickle.loads(pickle.dumps(RenderError("the head entered the picture")))) == (
        "the head entered the picture")
