"""A 2D laser scanner as its driver publishes it: timing, noise, quantisation, error codes.

The figures (field of view, beams, period, ranges, noise) are a scanner
model's: the URG-04LX by default, or one of config/scanners/ (a SICK
S300-class safety scanner, a Hokuyo UST-10LX-class one).

Noise model. The URG-04LX-UG01 datasheet gives an accuracy of +-30 mm for
60 mm..1 m and +-3 % of the range beyond. Hokuyo states these as tolerances
that practically every reading meets, so they are read here as 3 sigma:
sigma = 10 mm up to `noise_near_limit` (1 m) and 1 % of the range beyond
(continuous at 1 m). Published characterisations of the URG-04LX (Kneip et
al. 2009, Okubo et al. 2009) measured standard deviations of this order, a
few mm to ~1 cm. Setting `noise_sigma_near: 0.03, noise_fraction_far: 0.03`
reads the tolerances as 1 sigma instead (a pessimistic sensor).
"""
import numpy as np

from laser_node.sim.config import beam_count
from laser_node.sim.raycast import cast_rays, facing


class Scanner(object):
    """One scanner truly mounted at `mount` (x, y, yaw) in base_footprint, told at `told_mount`.

    Sweeps start on the scanner's own free-running clock: the first at
    `phase`, each next one `scan_time` plus a little jitter later. `cfg`
    holds its model's figures; `body` (laser_node.sim.body) hides the beams
    that cross the robot.
    """

    def __init__(self, name, frame_id, mount, cfg, rng, phase, body, told_mount=None):
        self.name = name
        self.frame_id = frame_id
        self.mount = tuple(float(v) for v in mount)
        self.told_mount = self.mount if told_mount is None else tuple(float(v) for v in told_mount)
        self.body = body
        self._last_sweep = None  # (poses, segments, one_sided, ranges) of the last ray cast (true_ranges)
        self.cfg = cfg
        self.rng = rng
        self.enabled = True
        self.n_beams = beam_count(cfg)
        self.angle_min = float(cfg['angle_min'])
        self.angle_increment = float(cfg['angle_increment'])
        # hokuyo_node reports angle_max as given, not recomputed from the count.
        self.angle_max = float(cfg['angle_max'])
        self.time_increment = float(cfg['time_increment'])
        self.scan_time = float(cfg['scan_time'])
        self.range_min = float(cfg['range_min'])
        self.range_max = float(cfg['range_max'])
        self.beam_angles = self.angle_min + self.angle_increment * np.arange(self.n_beams)
        self.beam_offsets = self.time_increment * np.arange(self.n_beams)
        # time from the first to the last beam of a sweep [s]
        self.sweep_duration = float(self.beam_offsets[-1])
        self._jitter = float(cfg['scan_jitter'])
        self.next_start = float(phase)
        self.next_end = self.next_start + self.sweep_duration

    def advance_schedule(self):
        """Move to the next sweep; returns the start time of the one just finished."""
        start = self.next_start
        period = self.scan_time + (self.rng.normal(0.0, self._jitter) if self._jitter > 0.0 else 0.0)
        self.next_start = start + period
        self.next_end = self.next_start + self.sweep_duration
        return start

    def measure(self, start, poses, segments, one_sided=None):
        """float32 ranges of a sweep starting at `start`.

        poses: (B, 3) true robot pose [x, y, yaw] in world at each beam's time.
        one_sided: per segment, True for a box side (see World).
        """
        return self.finish(self.true_ranges(poses, segments, one_sided))

    def true_ranges(self, poses, segments, one_sided=None):
        """Exact distances [m] each beam would read (+inf: no return), before the driver's noise.

        A robot standing still in an unchanged world sweeps the same rays again: the last sweep's
        ranges are reused then (read-only), so a static calibration costs its noise draws, not its
        ray casts. The result is the same array either way.
        """
        last = self._last_sweep
        if (last is not None and last[1] is segments and last[2] is one_sided
                and np.array_equal(last[0], poses)):
            return last[3]
        ranges = self._cast(poses, segments, one_sided)
        ranges.flags.writeable = False
        self._last_sweep = (np.array(poses, copy=True), segments, one_sided, ranges)
        return ranges

    def _cast(self, poses, segments, one_sided):
        cfg = self.cfg
        x, y, yaw = poses[:, 0], poses[:, 1], poses[:, 2]
        mx, my, myaw = self.mount
        c, s = np.cos(yaw), np.sin(yaw)
        origins = np.column_stack((x + c * mx - s * my, y + s * mx + c * my))
        angles = yaw + myaw + self.beam_angles
        if one_sided is not None and np.any(one_sided):
            # A side facing away from the scanner at the start and at the end of
            # the sweep faces away in between too (the origin moves ~straight).
            segments = segments[facing(segments, one_sided, origins[[0, -1]])]
        ranges = cast_rays(origins, angles, segments)
        if cfg['self_occlusion']:
            ranges = np.minimum(ranges, self.body.ray_hits(origins, angles, poses))
        return ranges

    def range_sigma(self, true_ranges):
        """Noise std. dev. [m] of each range (see the module docstring)."""
        cfg = self.cfg
        near = float(cfg['noise_near_limit'])
        return np.where(true_ranges <= near, float(cfg['noise_sigma_near']),
                        float(cfg['noise_fraction_far']) * true_ranges)

    def finish(self, true_ranges):
        """Exact ranges -> what the driver publishes: noise, quantisation, no-return codes."""
        cfg = self.cfg
        r = np.array(true_ranges, dtype=float)
        no_return = ~np.isfinite(r) | (r > self.range_max)
        r[no_return] = 0.0
        if cfg['range_noise']:
            r = r + self.rng.normal(0.0, 1.0, r.shape) * self.range_sigma(r)
        resolution = float(cfg['range_resolution'])
        r = np.round(r / resolution) * resolution
        no_return |= (r < self.range_min) | (r > self.range_max)
        if cfg['error_codes']:
            values = np.asarray(cfg['error_code_values'], dtype=float)
            weights = np.asarray(cfg['error_code_weights'], dtype=float)
            codes = self.rng.choice(values, size=int(no_return.sum()), p=weights / weights.sum())
            r[no_return] = codes
        else:
            r[no_return] = np.inf
        return r.astype(np.float32)
