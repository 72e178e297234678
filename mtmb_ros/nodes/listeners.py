"""Who listens to a publisher, read from the graph at most every ``refresh`` seconds.

The lockstep runs thousands of steps per second: asking the graph for a topic's subscriber count at every step
cost about 5 us, building a monitoring message nobody reads much more. Nodes ask this cache instead; a
subscriber that appears mid-episode is noticed within ``refresh`` seconds.
"""

import time
from typing import Dict, Tuple, TYPE_CHECKING

if TYPE_CHECKING:
    from rclpy.publisher import Publisher


class Listeners:
    """Cached subscriber counts of publishers."""

    def __init__(self, refresh: float = 0.05) -> None:
        self.refresh = refresh
        self._seen: Dict['Publisher', Tuple[int, float]] = {}   # publisher -> (subscriber count, when it was read)

    def count(self, publisher: 'Publisher') -> int:
        """Return the subscriber count of ``publisher`` (at most ``refresh`` s old)."""
        now = time.monotonic()
        seen = self._seen.get(publisher)
        if seen is None or now - seen[1] > self.refresh:
            seen = (publisher.get_subscription_count(), now)
            self._seen[publisher] = seen
        return seen[0]

    def clear(self) -> None:
        """Read every count again at its next use."""
        self._seen.clear()
