"""Load tests of the study server: simulated participants that use a running server's real HTTP interface.

One module per concept: ``mp4`` (a clip's duration from its header), ``client`` (one participant's HTTP
client and the tally of what every client saw), ``pages`` (a page's data-page marker and the trial's URLs),
``participants`` (a participant's path, with faults), ``oracle`` (the answers, from the database),
``simulation`` (a whole run and its ``report.Report``), ``server`` (gunicorn on loopback), ``percentiles`` and ``cli``
(the command line: ``python -m loadtest``, also ``manage.py simulate_participants``). Never imported by the web
process; the command line and ``bench/soak.py`` drive it.
"""
