from analysis.data import apply_exclusions


def kept(frame):
    """The test responses left of a typed frame (``simulate.responses``), as the analysis keeps them."""
    return apply_exclusions(frame)[0]
