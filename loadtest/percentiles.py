"""Percentiles of latencies, by the nearest rank."""


def percentile(values, q):
    """The q-th percentile (0-100) of values, nearest rank; NaN when there are none."""
    values = sorted(values)
    if not values:
        return float("nan")
    return values[min(len(values) - 1, int(round(q / 100 * (len(values) - 1))))]
