"""What a simulation found: a frozen report the command prints and the bench and the tests read."""
import json
from dataclasses import asdict, dataclass

KINDS = ("page", "answer", "media", "start", "events")  # the requests whose latencies are reported


@dataclass(frozen=True)
class Latency:
    requests: int
    p50_s: float
    p99_s: float


@dataclass(frozen=True)
class Report:
    simulated: int
    reached_final_page: int  # simulated participants that reached the end of their path (loadtest.participants)
    completed: int  # participants completed (or submitted) in the database
    rows: int  # participant rows in the database for the simulated workers
    peak_active: int  # most participants in the study at once
    answers_stored: int
    trials: int
    exactly_one_answer: int  # completed participants with exactly one answer per trial
    acknowledged: int  # answers the server acknowledged
    lost: int  # acknowledged answers not stored as acknowledged
    statuses: dict  # {"200": n, "425": n, "unreachable": n, ...}
    latencies: dict  # {kind: Latency}
    failures: tuple  # "WORKER: what went wrong", one per failed simulated participant

    @property
    def server_errors(self):
        return sum(n for status, n in self.statuses.items() if status.startswith("5"))

    @property
    def ok(self):
        return not self.failures and not self.lost

    def lines(self):
        """The report as the command prints it."""
        out = [f"participants: {self.simulated} simulated, {self.reached_final_page} reached the final page, "
               f"{self.completed} completed in the database ({self.rows} rows); at most {self.peak_active} at once",
               f"answers stored: {self.answers_stored} of {self.trials} trials; completed participants with "
               f"exactly one answer per trial: {self.exactly_one_answer}",
               f"acknowledged answers: {self.acknowledged}, lost: {self.lost}",
               "requests by status: " + ", ".join(f"{s}: {n}" for s, n in sorted(self.statuses.items()))]
        for kind, latency in self.latencies.items():
            out.append(f"latency {kind:6s} p50 {1000 * latency.p50_s:.0f} ms, p99 {1000 * latency.p99_s:.0f} ms "
                       f"({latency.requests} requests)")
        return out

    def write(self, path):
        with open(path, "w") as handle:
            json.dump(asdict(self), handle, indent=1)

    @classmethod
    def read(cls, path):
        with open(path) as handle:
            fields = json.load(handle)
        fields["latencies"] = {kind: Latency(**latency) for kind, latency in fields["latencies"].items()}
        fields["failures"] = tuple(fields["failures"])
        return cls(**fields)
