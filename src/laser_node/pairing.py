"""Scan grouping (thesis 4.2): which scans of the robot's scanners become one combined cloud.

The scanners run unsynchronised. A scan is grouped, as it arrives, with
the nearest-in-time waiting scan of every other scanner, each within
`pair_slop` of it (for two scanners the rule of message_filters'
ApproximateTimeSynchronizer, queue of 4 per topic); until every scanner has
one, it waits. A scan goes on without the scanners it lacks when they do
not come within `single_timeout` of its arrival, or sooner, when each
scanner it lacks is overdue, its own last scan having arrived more than
`single_timeout` ago (a dead scanner is known half a period after its next
scan was due, not after the others' next scan has waited its time too,
which is 0.1 s more of driving blind at 10 Hz), so that the aligner keeps
seeing the dock while a scanner is late or dead (it does not trust such a
cloud, but it keeps its track). A scanner never heard from is not overdue:
the others' scans wait single_timeout for it, then go without it. A scan
the checks refuse (laser_node.scan.check_scan) is left out of its group.

ScanGrouping groups any number of named scanners; ScanPairing is it for the
TurtleBot's two, 'left' and 'right' (a group of two is a pair). The
scan_combiner node and the in-process loop (laser_node.sim.loop) both group
through this class, so the fast tests run the grouping that ships;
message_filters itself cannot serve the second (it reads rospy's clock) nor
publish a scan alone.

No ROS: scans are LaserScan-like objects; stamps and arrival times are
floats in seconds. The caller serialises calls (the node holds a lock).
"""
from laser_node.scan import check_scan

SIDES = ('left', 'right')
QUEUE_SIZE = 4  # scans per scanner waiting for a group: 0.4 s at 10 Hz, far beyond any pair_slop


class Release:
    """One group of scans to combine: `scans`, one per scanner in the grouping's order (None: not in
    this cloud), and `stamp` [s], the newest scan's."""
    __slots__ = ('scans', 'stamp')

    def __init__(self, scans, stamp):
        self.scans, self.stamp = tuple(scans), stamp

    @property
    def left(self):
        """The first scanner's scan (the two-scanner contract's laser_left), or None."""
        return self.scans[0]

    @property
    def right(self):
        """The second scanner's scan (laser_right), or None."""
        return self.scans[1]

    def __repr__(self):
        return 'Release(stamp=%r, scans=%r)' % (self.stamp, self.scans)


class ScanGrouping:
    """Groups the scans of the scanners `names` (their order is a Release's)."""

    def __init__(self, names, pair_slop, single_timeout):
        self.names = tuple(names)
        if len(self.names) < 2 or len(set(self.names)) != len(self.names):
            raise ValueError('a scan grouping needs two or more scanners of distinct names, got %r' % (names,))
        self.pair_slop = pair_slop
        self.single_timeout = single_timeout
        self.queues = {name: {} for name in self.names}     # stamp -> scan, waiting for a group
        self.arrivals = {name: {} for name in self.names}   # stamp -> arrival [s] of each waiting scan
        self.missing = {name: False for name in self.names}  # said to be missing, not yet back
        self.last_arrival = {name: None for name in self.names}  # [s] of each scanner's newest scan
        self.last_stamp = None
        # For the caller to say: ('missing', name, name of the scan that went without it), ('back', name),
        # ('refused', name, problem).
        self.notices = []

    def add(self, name, scan, stamp, now):
        """A scan of scanner `name` stamped `stamp` arrived at `now`: the Releases it completes (0 or 1)."""
        self.last_arrival[name] = now
        if self.missing[name]:
            self.missing[name] = False
            self.notices.append(('back', name))
        partners = self._partners(name, stamp)
        if len(partners) == len(self.names) - 1:
            return self._release(self._take(partners, {name: (scan, stamp)}))
        queue = self.queues[name]
        queue[stamp] = scan
        self.arrivals[name][stamp] = now
        while len(queue) > QUEUE_SIZE:
            oldest = min(queue)
            del queue[oldest]
            del self.arrivals[name][oldest]
        return []

    def flush(self, now):
        """The waiting scans that have waited single_timeout since their arrival, or whose lacking
        scanners are all overdue (silent single_timeout), each with the partners it has."""
        out = []
        for name in self.names:
            # Every scan that has waited its time goes, oldest first: while a scanner is dead the others'
            # stream goes on (older ones than a group already out are dropped).
            for stamp in sorted(self.arrivals[name]):
                if stamp not in self.arrivals[name]:
                    continue
                partners = self._partners(name, stamp)
                lacking = [n for n in self.names if n != name and n not in partners]
                if not (now - self.arrivals[name][stamp] > self.single_timeout
                        or all(self._overdue(n, now) for n in lacking)):
                    continue
                scan = self.queues[name].pop(stamp)
                del self.arrivals[name][stamp]
                for other in lacking:
                    if not self.missing[other]:
                        self.missing[other] = True
                        self.notices.append(('missing', other, name))
                out += self._release(self._take(partners, {name: (scan, stamp)}))
        return out

    def _overdue(self, name, now):
        heard = self.last_arrival[name]
        return heard is not None and now - heard > self.single_timeout

    def _partners(self, name, stamp):
        """{other scanner: stamp of its waiting scan nearest to `stamp`, within pair_slop}."""
        partners = {}
        for other in self.names:
            if other != name:
                near = [(abs(s - stamp), s) for s in self.queues[other] if abs(s - stamp) < self.pair_slop]
                if near:
                    partners[other] = min(near)[1]
        return partners

    def _take(self, partners, group):
        """`group` ({name: (scan, stamp)}) with the partners' scans taken out of their queues."""
        for other, stamp in partners.items():
            group[other] = (self.queues[other].pop(stamp), stamp)
            self.arrivals[other].pop(stamp, None)
        return group

    def _release(self, group):
        kept = {}
        for name in self.names:
            if name not in group:
                continue
            problem = check_scan(group[name][0])
            if problem:
                self.notices.append(('refused', name, problem))
            else:
                kept[name] = group[name]
        if not kept:
            return []
        stamp = max(s for _, s in kept.values())
        # A scan flushed alone after its group went on is old news.
        if self.last_stamp is not None and stamp <= self.last_stamp:
            return []
        self.last_stamp = stamp
        return [Release([kept[n][0] if n in kept else None for n in self.names], stamp)]

    def take_notices(self):
        notices, self.notices = self.notices, []
        return notices


class ScanPairing(ScanGrouping):
    """The TurtleBot's two scanners, 'left' and 'right' (laser_left, laser_right)."""

    def __init__(self, pair_slop, single_timeout):
        super().__init__(SIDES, pair_slop, single_timeout)
