"""A Kobuki base (or a mecanum one, base_type omni) driven by velocity commands.

The pipeline of a command, in the order a real base applies it:
  speed limits -> wheel dead band (the motors cannot turn a wheel slower
  than wheel_dead_band) -> acceleration limits -> wheels -> ground.
Ground speed differs from wheel speed by a constant scale error per wheel
(its effective radius is not the nominal one) and a slowly varying slip
error; the true pose integrates the ground speed, odometry integrates the
wheel speed, so odometry drifts the way a real one does. A differential base
turns about `turning_centre`, a point of the body a few mm from
base_footprint (the axle's true midpoint, where the caster lets it turn),
while its odometry, like kobuki_node's, assumes it turns about
base_footprint: a turn in place moves base_footprint on a small circle that
odometry does not see.

The mecanum base (the industrial robot) obeys linear.x, linear.y and
angular.z with limits of its own per axis (speed and acceleration; x takes
the linear rows, y the lateral ones). Its four wheels (front left, front
right, rear left, rear right) turn at vx -+ vy -+ k wz with the lever
k = (wheel_base + wheel_separation) / 2, each with its dead band, its scale
error and its slip; odometry inverts that mapping on the wheel speeds, the
ground moves by the wheels' ground speeds, so slip and scale errors make it
drift in x, y and yaw, and it turns about `turning_centre` too.

The body is a disc (robot_radius) about base_footprint and cannot enter a
wall or a box: a step that would take it deeper into one ends where it
touches, and the base stalls there (wheels and odometry stop), as a Kobuki
pushing against a wall does once its motors give up. It neither pushes the
obstacle nor slides along it; driving away is free.
"""
import math


_SLIP_BLOCK = 256
# Halvings of a blocked step to find where the body touches: 2^-16 of a 3.5 mm
# step (0.7 m/s at 200 Hz) is 0.05 um.
_TOUCH_BISECTIONS = 16
# A body this close to what it is pushed against [m] does not move at all.
_TOUCHING = 1e-6


def _arc(pose, vx, vy, wz, dt):
    """Pose after moving with a constant body twist (vx, vy, wz) for dt (exact)."""
    x, y, th = pose
    a = wz * dt
    if abs(a) < 1e-9:
        bx, by = vx * dt, vy * dt
    else:
        sa, ca = math.sin(a), math.cos(a)
        bx = (vx * sa + vy * (ca - 1.0)) / wz
        by = (vx * (1.0 - ca) + vy * sa) / wz
    c, s = math.cos(th), math.sin(th)
    # yaw is kept unwrapped so that poses can be interpolated across +-pi.
    return (x + c * bx - s * by, y + s * bx + c * by, th + a)


def free_fraction(clearance, pose, twist, dt):
    """Share of a step (twist for dt from pose) the body can move before it touches something.

    clearance(pose): distance [m] from the body's rim to the nearest obstacle,
    negative when they overlap (or any lower bound of it that is positive). A
    motion that does not take the body deeper than it already is (out of an
    overlap, along a wall) is free.
    """
    vx, vy, wz = twist
    end = clearance(_arc(pose, vx, vy, wz, dt))
    if end >= 0.0:
        return 1.0
    start = clearance(pose)
    floor = min(start, 0.0)
    if end >= floor:
        return 1.0
    if start - floor < _TOUCHING:
        return 0.0
    lo, hi = 0.0, 1.0
    for _ in range(_TOUCH_BISECTIONS):
        mid = 0.5 * (lo + hi)
        if clearance(_arc(pose, vx, vy, wz, mid * dt)) >= floor:
            lo = mid
        else:
            hi = mid
    return lo


def _clamp(value, limit):
    return max(-limit, min(limit, value))


def _ramp(current, target, max_step):
    return current + _clamp(target - current, max_step)


class Base(object):
    """Base state: true pose in world, odometry pose in odom, velocities.

    Time is the caller's: `command` and `step` take the time at which they
    act, the caller keeps them in order.
    """

    def __init__(self, cfg, pose, rng, turning_centre=(0.0, 0.0), wheel_scales=None):
        self.cfg = cfg
        self.omni = cfg['base_type'] == 'omni'
        self.turning_centre = tuple(float(v) for v in turning_centre)  # [m] in base_footprint
        # per wheel, ground / encoder speed - 1; None: exact wheels
        self.wheel_scales = tuple(float(v) for v in (wheel_scales or (0.0,) * (4 if self.omni else 2)))
        self.rng = rng
        self.half_track = 0.5 * float(cfg['wheel_separation'])
        self.lever = 0.5 * (float(cfg['wheel_base']) + float(cfg['wheel_separation']))  # mecanum k [m]
        self.pose = tuple(float(v) for v in pose)
        self.odom = (0.0, 0.0, 0.0)
        self.velocity = (0.0, 0.0, 0.0)        # wheel (encoder) body twist
        self.ground_velocity = (0.0, 0.0, 0.0)  # what the floor sees, with slip
        self.target = (0.0, 0.0, 0.0)
        self.last_command = -math.inf
        # One slip state per wheel: (left, right), or the four mecanum wheels.
        self.slip = [0.0] * (4 if self.omni else 2)
        self._slip_noise = []
        self._slip_next = 0
        self._slip_dt = None

    # ------------------------------------------------------------ inputs
    def command(self, t, vx, vy, wz):
        """A velocity command taking effect at t (the caller adds the latency)."""
        cfg = self.cfg
        if not all(math.isfinite(v) for v in (vx, vy, wz)):
            return
        vmax, wmax = float(cfg['max_linear_velocity']), float(cfg['max_angular_velocity'])
        vx, wz = _clamp(vx, vmax), _clamp(wz, wmax)
        vy = _clamp(vy, float(cfg['max_lateral_velocity'])) if self.omni else 0.0
        band = float(cfg['wheel_dead_band'])
        if self.omni:
            wheels = [0.0 if abs(w) < band else w for w in self.mecanum_wheels(vx, vy, wz)]
            vx, vy, wz = self.mecanum_twist(wheels)
        else:
            left, right = vx - wz * self.half_track, vx + wz * self.half_track
            left = 0.0 if abs(left) < band else left
            right = 0.0 if abs(right) < band else right
            vx, wz = 0.5 * (left + right), (right - left) / (2.0 * self.half_track)
        self.target = (vx, vy, wz)
        self.last_command = t

    def mecanum_wheels(self, vx, vy, wz):
        """Rim speeds [m/s] of the front left, front right, rear left, rear right wheels for a body twist."""
        k = self.lever * wz
        return (vx - vy - k, vx + vy + k, vx + vy - k, vx - vy + k)

    def mecanum_twist(self, wheels):
        """The body twist (vx, vy, wz) four mecanum rim speeds make (the inverse of mecanum_wheels)."""
        fl, fr, rl, rr = wheels
        return (0.25 * (fl + fr + rl + rr), 0.25 * (-fl + fr + rl - rr),
                0.25 * (-fl + fr - rl + rr) / self.lever)

    def timeout_time(self):
        """When the command timeout will zero the target, or None if nothing is pending."""
        if self.target == (0.0, 0.0, 0.0):
            return None
        return self.last_command + float(self.cfg['command_timeout'])

    def place(self, x, y, yaw):
        """Put the robot down at (x, y, yaw) in world, at rest. Odometry is not reset."""
        self.pose = (float(x), float(y), float(yaw))
        self.velocity = self.ground_velocity = self.target = (0.0, 0.0, 0.0)
        self.last_command = -math.inf

    # ------------------------------------------------------------ physics
    def update_slip(self, dt):
        """Draw the slip error for the next dt.

        Exact discretisation of a first-order Gauss-Markov process, so the
        drift does not depend on the step size (nor, so, on physics_rate).
        The caller calls it on a fixed time grid: the random sequence then
        does not depend on where else steps are split either.
        """
        sigma = float(self.cfg['wheel_slip_sigma'])
        if sigma <= 0.0:
            self.slip = [0.0] * len(self.slip)
            return
        if dt != self._slip_dt:
            decay = math.exp(-dt / float(self.cfg['wheel_slip_time_constant']))
            self._slip_dt, self._slip_decay = dt, decay
            self._slip_gain = sigma * math.sqrt(1.0 - decay * decay)
        if self._slip_next >= len(self._slip_noise):
            # One numpy call per _SLIP_BLOCK steps, plain floats in between: at
            # 200 Hz, numpy's per-call overhead on 2-element arrays costs more
            # than the physics.
            self._slip_noise = self.rng.normal(0.0, 1.0, (_SLIP_BLOCK, len(self.slip))).tolist()
            self._slip_next = 0
        noise = self._slip_noise[self._slip_next]
        decay, gain = self._slip_decay, self._slip_gain
        self.slip = [s * decay + gain * n for s, n in zip(self.slip, noise)]
        self._slip_next += 1

    def step(self, t, dt, clearance=None):
        """Advance by dt from time t; the target does not change within the step.

        clearance: see free_fraction; None: nothing in the way. Returns the
        share of dt the base moved for (below 1: it stalled against something).
        """
        if dt <= 0.0:
            return 1.0
        cfg = self.cfg
        timeout = self.timeout_time()
        if timeout is not None and t >= timeout - 1e-12:
            self.target = (0.0, 0.0, 0.0)
        old = self.velocity
        dv = float(cfg['max_linear_acceleration']) * dt
        dw = float(cfg['max_angular_acceleration']) * dt
        dvy = float(cfg['max_lateral_acceleration']) * dt if self.omni else dv
        new = (_ramp(old[0], self.target[0], dv), _ramp(old[1], self.target[1], dvy),
               _ramp(old[2], self.target[2], dw))
        self.velocity = new
        # Trapezoid: the velocity ramps linearly within the step.
        vx, vy, wz = (0.5 * (a + b) for a, b in zip(old, new))
        if vx == 0.0 and vy == 0.0 and wz == 0.0:
            self.ground_velocity = (0.0, 0.0, 0.0)
            return 1.0
        # The wheels move the turning centre; base_footprint, elsewhere on the
        # body, also swings about it: v = v_centre + w x (base_footprint - centre).
        cx, cy = self.turning_centre
        if self.omni:
            gx, gy, gw = self.mecanum_twist([w * (1.0 + s) * (1.0 + e) for w, s, e in zip(
                self.mecanum_wheels(vx, vy, wz), self.slip, self.wheel_scales)])
            gx, gy = gx + gw * cy, gy - gw * cx
        else:
            left = (vx - wz * self.half_track) * (1.0 + self.slip[0]) * (1.0 + self.wheel_scales[0])
            right = (vx + wz * self.half_track) * (1.0 + self.slip[1]) * (1.0 + self.wheel_scales[1])
            gx, gw = 0.5 * (left + right), (right - left) / (2.0 * self.half_track)
            gx, gy = gx + gw * cy, -gw * cx
        self.ground_velocity = (gx, gy, gw)
        share = 1.0 if clearance is None else free_fraction(clearance, self.pose, (gx, gy, gw), dt)
        self.pose = _arc(self.pose, gx, gy, gw, share * dt)
        self.odom = _arc(self.odom, vx, vy, wz, share * dt)
        if share < 1.0:
            self.velocity = self.ground_velocity = (0.0, 0.0, 0.0)
        return share
