"""The reference waypoint controller of spherebot (control/README.md), in
plain Python: the estimator (gimbal attitude from the gyro, corrected by the
accelerometer and by course over ground; position by odometry, corrected by
position fixes) and the control law (speed through the drive torque via the
pendulum's pitch, heading through lean via the pendulum's tilt, commanded
with the steer torque). The same equations and gains as the Rust crate
`spherebot-control`; nothing else of the project is used.

It reads only what a real robot has:
- the gimbal IMU: gyroscope (rad/s, gimbal axes), accelerometer (specific
  force, m/s², gimbal axes; None when the IMU gives none),
- the drive encoder (drive_rate, rad/s) and the steer encoder (tilt, rad, and
  tilt_rate, rad/s),
- a position fix (x, y, m) now and then.

    law = WaypointController([(3, 0), (3, 3), (0, 3), (0, 0)])
    tau_drive, tau_steer = law.update(t, gyro, accel, drive_rate, tilt, tilt_rate, fix)
"""

import math

# Gains and limits (control/src/controller.rs, ControlConfig::default()).
RADIUS = 0.2  # arrival radius, m
MAX_DRIVE = 3.0  # N·m
MAX_STEER = 3.0  # N·m
CRUISE_SPEED, TURN_SPEED = 0.8, 0.4  # m/s
K_SPEED, MAX_SWING = 1.5, 0.4  # rad·s/m, rad
K_SWING, KD_SWING = 10.0, 2.0  # N·m, N·m·s
K_HEADING, MAX_TURN_RATE = 1.5, 1.0  # 1/s, rad/s
MIN_TURN_RADIUS = 1.2  # m
K_LEAN_FF, K_LEAN_RATE, MAX_LEAN = 0.5, 0.2, 0.6  # m, s, rad
K_LEAN, KD_LEAN = 2.0, 1.0  # 1, s
LEAN_SIGN = -1.0  # a negative lean turns left at forward speed
K_TILT, KD_TILT, MAX_TILT = 15.0, 3.0, 0.9  # N·m, N·m·s, rad
# Estimator (control/src/estimator.rs, EstimatorGains::default()).
SHELL_RADIUS, G = 0.3, 9.81
K_ACCEL, K_COURSE, K_POSITION, COURSE_MIN_SPEED = 0.5, 0.1, 0.5, 0.2


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def norm(a):
    return math.sqrt(dot(a, a))


def mul(m, v):
    return (dot(m[0], v), dot(m[1], v), dot(m[2], v))


def mul_t(m, v):
    return tuple(m[0][j] * v[0] + m[1][j] * v[1] + m[2][j] * v[2] for j in range(3))


def qmul(a, b):
    return (a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
            a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
            a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
            a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0])


def qnormalize(q):
    n = math.sqrt(sum(c * c for c in q))
    return tuple(c / n for c in q)


def qexp(r):
    """The unit quaternion of the rotation vector r."""
    a = norm(r)
    if a < 1e-12:
        return qnormalize((1.0, 0.5 * r[0], 0.5 * r[1], 0.5 * r[2]))
    s, c = math.sin(0.5 * a), math.cos(0.5 * a)
    return (c, s * r[0] / a, s * r[1] / a, s * r[2] / a)


def qmat(q):
    w, x, y, z = q
    return ((1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
            (2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
            (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)))


def wrap(a):
    """a wrapped to (-pi, pi]."""
    w = a - 2 * math.pi * round(a / (2 * math.pi))
    return w + 2 * math.pi if w <= -math.pi else w


class WaypointController:
    """Estimator, sequencer and control law. Starts at rest at (x0, y0) with
    heading0 (lean 0, swing 0): the robot's known initial pose."""

    def __init__(self, waypoints, x0=0.0, y0=0.0, heading0=0.0):
        self.waypoints = [tuple(map(float, w)) for w in waypoints]
        self.next = 0
        self.arrivals = []
        s, c = math.sin(0.5 * heading0), math.cos(0.5 * heading0)
        self.q = (c, 0.0, 0.0, s)  # gimbal attitude (gimbal axes -> world)
        self.p = [x0, y0]
        self.v = [0.0, 0.0]
        self.a = [0.0, 0.0]
        self.t = None
        self.last_fix = None
        self.est = dict(x=x0, y=y0, heading=wrap(heading0), lean=0.0, lean_rate=0.0, heading_rate=0.0, speed=0.0,
                        swing=0.0, swing_rate=0.0, tilt=0.0, tilt_rate=0.0)

    def done(self):
        return self.next >= len(self.waypoints)

    # -- the estimate ------------------------------------------------------
    def _estimate(self, t, gyro, accel, drive_rate, tilt, tilt_rate, fix):
        dt = 0.0 if self.t is None else max(t - self.t, 0.0)
        self.t = t
        rot = qmat(self.q)
        # Accelerometer: rotate the attitude to close the angle between the
        # measured specific force and the one predicted from the attitude.
        corr = (0.0, 0.0, 0.0)
        if accel is not None:
            f_pred = mul_t(rot, (self.a[0], self.a[1], G))
            nm, np_ = norm(accel), norm(f_pred)
            if nm > 0.5 * G and np_ > 0.5 * G:
                c = cross(accel, f_pred)
                corr = tuple(K_ACCEL * ci / (nm * np_) for ci in c)
        if dt > 0.0:
            w = [gyro[i] + corr[i] for i in range(3)]
            self.q = qnormalize(qmul(self.q, qexp([wi * dt for wi in w])))
        rot = qmat(self.q)
        # Odometry: the shell turns at gyro + drive_rate e_y (gimbal axes);
        # rolling without slip gives v_C = R w_S x e_Z.
        w_shell = mul(rot, (gyro[0], gyro[1] + drive_rate, gyro[2]))
        v = [SHELL_RADIUS * w_shell[1], -SHELL_RADIUS * w_shell[0]]
        if dt > 0.0:
            k = dt / (0.05 + dt)
            for i in range(2):
                self.a[i] += k * ((v[i] - self.v[i]) / dt - self.a[i])
                self.p[i] += 0.5 * (v[i] + self.v[i]) * dt
        self.v = v
        if fix is not None:
            fp = [float(fix[0]), float(fix[1])]
            # Course over ground against the odometry's course: a heading error.
            if self.last_fix is not None:
                t0, f0, p0 = self.last_fix
                span = t - t0
                df = (fp[0] - f0[0], fp[1] - f0[1])
                dp = (self.p[0] - p0[0], self.p[1] - p0[1])
                nf, ndp = math.hypot(*df), math.hypot(*dp)
                if span > 0 and nf / span > COURSE_MIN_SPEED and ndp / span > COURSE_MIN_SPEED:
                    err = wrap(math.atan2(df[1], df[0]) - math.atan2(dp[1], dp[0]))
                    self.q = qnormalize(qmul(qexp((0.0, 0.0, K_COURSE * err)), self.q))
            for i in range(2):
                self.p[i] += K_POSITION * (fp[i] - self.p[i])
            self.last_fix = (t, fp, list(self.p))
        # Posture of the axle m = R_G e_y.
        rot = qmat(self.q)
        m = (rot[0][1], rot[1][1], rot[2][1])
        heading = math.atan2(-m[0], m[1])
        lean = math.asin(max(-1.0, min(1.0, m[2])))
        w_world = mul(rot, gyro)
        sh, ch = math.sin(heading), math.cos(heading)
        l_axis = (ch, sh, 0.0)
        n_axis = cross(l_axis, m)
        cl = math.cos(lean)
        heading_rate = dot(w_world, n_axis) / cl if abs(cl) > 1e-6 else 0.0
        x_g = (rot[0][0], rot[1][0], rot[2][0])
        self.est = dict(x=self.p[0], y=self.p[1], heading=heading, lean=lean, lean_rate=dot(w_world, l_axis),
                        heading_rate=heading_rate, speed=v[0] * ch + v[1] * sh,
                        swing=math.atan2(-dot(x_g, n_axis), dot(x_g, l_axis)),
                        swing_rate=gyro[1] - heading_rate * math.sin(lean), tilt=tilt, tilt_rate=tilt_rate)

    # -- the law -----------------------------------------------------------
    def _law(self, v_ref, r_ref):
        e = self.est
        clamp = lambda x, lim: max(-lim, min(lim, x))  # noqa: E731
        # Speed: pitch the pendulum forward (swing < 0) to accelerate; servo the swing.
        swing_ref = clamp(-K_SPEED * (v_ref - e["speed"]), MAX_SWING)
        tau_d = clamp(K_SWING * (e["swing"] - swing_ref) + KD_SWING * e["swing_rate"], MAX_DRIVE)
        # Heading through lean: the lean sets the curvature (tan|u| ~ K_LEAN_FF / radius).
        lean_ref = clamp(LEAN_SIGN * (math.atan(K_LEAN_FF * r_ref / max(abs(e["speed"]), 0.2))
                                      + K_LEAN_RATE * (r_ref - e["heading_rate"])), MAX_LEAN)
        # Lean through tilt: at rest the axle leans by -tilt; lead it by the lean error.
        tilt_ref = clamp(-lean_ref - K_LEAN * (lean_ref - e["lean"]) + KD_LEAN * e["lean_rate"], MAX_TILT)
        tau_s = clamp(K_TILT * (tilt_ref - e["tilt"]) - KD_TILT * e["tilt_rate"], MAX_STEER)
        return tau_d, tau_s

    def update(self, t, gyro, accel, drive_rate, tilt, tilt_rate, fix=None):
        """The torques (tau_drive, tau_steer) for this sensor sample."""
        self._estimate(t, tuple(gyro), None if accel is None else tuple(accel), drive_rate, tilt, tilt_rate, fix)
        e = self.est
        while self.next < len(self.waypoints):
            wx, wy = self.waypoints[self.next]
            if math.hypot(wx - e["x"], wy - e["y"]) < RADIUS:
                self.arrivals.append(t)
                self.next += 1
            else:
                break
        if self.done():
            return self._law(0.0, 0.0)  # brake to rest, upright
        wx, wy = self.waypoints[self.next]
        dx, dy = wx - e["x"], wy - e["y"]
        err = wrap(math.atan2(dy, dx) - e["heading"])
        ahead = max(math.cos(err), 0.0)
        v_ref = TURN_SPEED + (CRUISE_SPEED - TURN_SPEED) * ahead * ahead
        # A waypoint inside the turning circle is first left behind on a straight line.
        reachable = math.hypot(dx, dy) >= 2 * MIN_TURN_RADIUS * abs(math.sin(err)) or math.cos(err) < -0.9
        r_ref = max(-MAX_TURN_RATE, min(MAX_TURN_RATE, K_HEADING * err)) if reachable else 0.0
        return self._law(v_ref, r_ref)


class FixClock:
    """Position fixes at `rate` Hz, the first at t = 0."""

    def __init__(self, rate):
        self.period, self.next = 1.0 / rate, 0.0

    def due(self, t):
        if t + 5e-4 >= self.next:
            while self.next <= t + 5e-4:
                self.next += self.period
            return True
        return False


def parse_waypoints(s):
    """ "x1,y1 x2,y2 …" as a list of (x, y), m."""
    return [tuple(float(v) for v in p.split(",")) for p in s.split()]


def add_run_arguments(ap, timeout_help):
    """The command-line options every example controller of this law takes."""
    ap.add_argument("--endpoint", default="tcp/127.0.0.1:7447")
    ap.add_argument("--waypoints", default="3,0 3,3 0,3 0,0")
    ap.add_argument("--fix-rate", type=float, default=10.0, help="position fixes per second")
    ap.add_argument("--duration", type=float, default=90.0, help="give up after this simulated time, s")
    ap.add_argument("--timeout", type=float, default=20.0, help=timeout_help)
