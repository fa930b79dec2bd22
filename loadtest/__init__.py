"""Load tests of the study server: simulated participants that use a running server's real HTTP interface.

Never imported by the web process; the `simulate_participants` command and `bench/soak.py` drive it.
"""
