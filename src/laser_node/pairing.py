"""Scan pairing (thesis 4.2): which left and right scans become one combined cloud.

The two scanners run unsynchronised at 10 Hz. A scan is paired, as it
arrives, with the nearest-in-time scan of the other scanner that is waiting
and lies within `pair_slop` (the rule of message_filters'
ApproximateTimeSynchronizer for two topics, queue of 4 per topic). A scan
goes on alone when its partner does not come within `single_timeout` of its
arrival, or sooner, when the other scanner's own last scan arrived more than
`single_timeout` ago (it is overdue: a dead scanner is known half a period
after its next scan was due, not after the other's next scan has waited its
time too, which is 0.1 s more of driving blind), so that the aligner keeps
seeing the dock while one scanner is late
or dead (it does not trust such a cloud, but it keeps its track). A scan
the checks refuse (laser_node.scan.check_scan) is left out of its pair.
The scan_combiner node and the in-process loop (laser_node.sim.loop) both
pair through this class, so the fast tests run the pairing that ships;
message_filters itself cannot serve the second (it reads rospy's clock) nor
publish a scan alone.

No ROS: scans are LaserScan-like objects; stamps and arrival times are
floats in seconds. The caller serialises calls (the node holds a lock).
"""
from collections import namedtuple

from laser_node.scan import check_scan

SIDES = ('left', 'right')
OTHER = {'left': 'right', 'right': 'left'}
QUEUE_SIZE = 4  # scans per scanner waiting for a partner: 0.4 s at 10 Hz, far beyond any pair_slop

# left, right: the scans (either may be None: a scan alone); stamp [s]: the newer scan's.
Release = namedtuple('Release', 'left right stamp')


class ScanPairing:
    def __init__(self, pair_slop, single_timeout):
        self.pair_slop = pair_slop
        self.single_timeout = single_timeout
        self.queues = {side: {} for side in SIDES}     # stamp -> scan, waiting for a partner
        self.arrivals = {side: {} for side in SIDES}   # stamp -> arrival [s] of each waiting scan
        self.missing = {side: False for side in SIDES}  # said to be missing, not yet back
        self.last_arrival = {side: None for side in SIDES}  # [s] of each scanner's newest scan
        self.last_stamp = None
        # For the caller to say: ('missing', side, other side), ('back', side), ('refused', side, problem).
        self.notices = []

    def add(self, side, scan, stamp, now):
        """A scan of `side` stamped `stamp` arrived at `now`: the Releases it completes (0 or 1)."""
        other = OTHER[side]
        self.last_arrival[side] = now
        if self.missing[side]:
            self.missing[side] = False
            self.notices.append(('back', side))
        partners = [(abs(s - stamp), s) for s in self.queues[other] if abs(s - stamp) < self.pair_slop]
        if partners:
            partner = min(partners)[1]
            mate = self.queues[other].pop(partner)
            self.arrivals[other].pop(partner, None)
            pair = {side: (scan, stamp), other: (mate, partner)}
            return self._release(pair['left'], pair['right'])
        queue = self.queues[side]
        queue[stamp] = scan
        self.arrivals[side][stamp] = now
        while len(queue) > QUEUE_SIZE:
            oldest = min(queue)
            del queue[oldest]
            del self.arrivals[side][oldest]
        return []

    def flush(self, now):
        """The scans whose partner has not come within single_timeout of their arrival, or whose
        other scanner is overdue (its last scan single_timeout ago), each alone."""
        out = []
        for side in SIDES:
            other = OTHER[side]
            heard = self.last_arrival[other]
            overdue = heard is not None and now - heard > self.single_timeout
            # Every scan that has waited its time goes alone, oldest first: while a scanner is dead the
            # other's stream goes on (older ones than a pair already out are dropped).
            for stamp in sorted(s for s, arrived in self.arrivals[side].items()
                                if overdue or now - arrived > self.single_timeout):
                scan = self.queues[side].pop(stamp)
                del self.arrivals[side][stamp]
                if not self.missing[other]:
                    self.missing[other] = True
                    self.notices.append(('missing', other, side))
                out += self._release((scan, stamp) if side == 'left' else None,
                                     (scan, stamp) if side == 'right' else None)
        return out

    def _release(self, left, right):
        kept = {}
        for side, item in (('left', left), ('right', right)):
            if item is None:
                continue
            problem = check_scan(item[0])
            if problem:
                self.notices.append(('refused', side, problem))
            else:
                kept[side] = item
        if not kept:
            return []
        stamp = max(s for _, s in kept.values())
        # A scan flushed alone after its partner went on is old news.
        if self.last_stamp is not None and stamp <= self.last_stamp:
            return []
        self.last_stamp = stamp
        return [Release(kept.get('left', (None,))[0], kept.get('right', (None,))[0], stamp)]

    def take_notices(self):
        notices, self.notices = self.notices, []
        return notices
