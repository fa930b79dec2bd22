"""Offline stimulus rendering: pose sequences to side-by-side avatar clips. Never imports Django."""
