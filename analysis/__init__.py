"""Tests of the study's two hypotheses on the exported responses. Pure Python; never imports Django."""
