"""A clock for judging how long a clip has played that a jump of the server's wall clock cannot move.

With each Play the trial stores the wall clock's offset from the host's monotonic clock (and which boot of which host
it was). At the answer the offset is read again: a change means the wall clock was set (NTP stepping it, an operator,
a VM resumed), and the change is taken out of the elapsed time. Monotonic time is the same in every process of one
host, so any gunicorn worker can judge a start another recorded; on another host or after a reboot the offsets are
not comparable and the wall clock alone decides, as it does for trials started before this was stored.
"""
import time
from dataclasses import dataclass
from pathlib import Path

BOOT_ID = Path("/proc/sys/kernel/random/boot_id")


def _boot():
    try:
        return BOOT_ID.read_text().strip()[:36]
    except OSError:  # not Linux: a monotonic clock whose boot cannot be told is never compared
        return ""


_THIS_BOOT = _boot()

# time.time() and time.monotonic() are read one after the other, so two readings differ by the microseconds (under load,
# milliseconds) between the calls even when nobody set the clock; a step this small cannot matter to a response time.
NOISE_S = 0.05


@dataclass(frozen=True)
class Reading:
    """The wall clock minus the monotonic clock, in seconds, on the boot named."""

    boot: str
    offset_s: float

    def jump_since(self, earlier: "Reading | None") -> float:
        """How far the wall clock was set forward (negative: back) since ``earlier``; 0 when they can't be compared."""
        if earlier is None or not self.boot or self.boot != earlier.boot:
            return 0.0
        jump = self.offset_s - earlier.offset_s
        return jump if abs(jump) > NOISE_S else 0.0


def read() -> Reading:
    return Reading(_THIS_BOOT, time.time() - time.monotonic())
