import math

from loadtest.percentiles import percentile


def test_it_takes_the_nearest_rank():
    values = [0.5, 0.1, 0.4, 0.2, 0.3]
    assert percentile(values, 0) == 0.1 and percentile(values, 50) == 0.3 and percentile(values, 100) == 0.5
    assert percentile(list(range(1, 101)), 99) == 99


def test_no_values_give_nan():
    assert math.isnan(percentile([], 50))
