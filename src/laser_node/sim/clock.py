"""Simulated time paced against the wall clock, `speed_factor` x real time.

When the machine cannot keep up the simulated clock slows down rather than
jumps: a jump would let physics run ahead of the nodes that command it.
"""
import threading


class PacedClock(object):
    """Maps wall time [s] to simulated time [s since start].

    `max_lag`: how far [simulated s] the simulation may fall behind its
    schedule before the schedule is moved back (the clock slows down).
    """

    def __init__(self, wall_now, speed_factor=1.0, max_lag=0.1):
        if speed_factor <= 0.0:
            raise ValueError('speed_factor must be positive')
        self.speed_factor = float(speed_factor)
        self.max_lag = float(max_lag)
        self._lock = threading.Lock()
        self._wall0 = float(wall_now)
        self._sim0 = 0.0
        self._done = 0.0

    def now(self, wall_now):
        """Simulated time of an event (a message received) at wall time `wall_now`.

        Never beyond what `target` will allow: while the loop stalls, the
        schedule runs ahead, and an input stamped with it would take effect
        late once the schedule is moved back.
        """
        with self._lock:
            wanted = self._sim0 + (wall_now - self._wall0) * self.speed_factor
            return max(self._done, min(wanted, self._done + self.max_lag))

    def target(self, wall_now):
        """Time to simulate up to now; slows the schedule when too far behind it."""
        with self._lock:
            wanted = self._sim0 + (wall_now - self._wall0) * self.speed_factor
            if wanted - self._done > self.max_lag:
                # Re-anchor: from here on the schedule starts where we are.
                self._sim0 = self._done + self.max_lag
                self._wall0 = wall_now
                wanted = self._sim0
            return max(wanted, self._done)

    def reached(self, sim_time):
        """The simulation has been advanced to `sim_time`."""
        with self._lock:
            self._done = max(self._done, float(sim_time))

    def wall_at(self, sim_time):
        """Wall time at which the schedule reaches `sim_time`."""
        with self._lock:
            return self._wall0 + (float(sim_time) - self._sim0) / self.speed_factor

# Simulated seconds per wall second that a docking run can use on the
# 2-core reference machine with the whole pipeline running (measured in
# bench/results_simulator.md; test_simulator_ros.py checks that the physics
# gives the same results at it as at 1.0).
RECOMMENDED_SPEED_FACTOR = 3.0
