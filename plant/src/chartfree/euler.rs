//! The Euler outputs (heading, lean, spin and their rates) of the shell's
//! orientation as a continuous branch of the chart R_S = Rz(heading)·Rx(lean)·Ry(spin),
//! tracked over the integrator's steps on its interpolant (docs/model.md, "No
//! singularity").
//!
//! Every orientation has two branches, (h, u, s) and (h + π, π − u, s + π).
//! The tracker carries the branch σ (+1 where cos(lean) > 0 on the reported
//! branch, −1 on the other) and the last reported angles, which hold the
//! windings (multiples of 2π). On the axle m = R_S·e_y, with horizontal part
//! m_h (|m_h| = |cos lean|):
//!
//! * heading = atan2(−σ m_x, σ m_y), lean = atan2(m_z, σ|m_h|) and
//!   spin = atan2(l_h·R_S e_z, l_h·R_S e_x) with l_h = (cos h, sin h, 0)
//!   (row 0 of Rz(h)ᵀR_S = Rx(lean)Ry(spin) is (cos s, 0, sin s) whatever the
//!   lean, so the spin is defined even with the axle vertical), each moved
//!   by the multiple of 2π nearest to its last value;
//! * over each step, the minimum of |m_h| on the interpolant is found; where
//!   it is below [`EXACT_PASS`] (1e-8) the instant is evaluated, and from
//!   there the heading is **held** (an exact pass: the horizontal axle
//!   direction is lost) until |m_h| reaches [`DECIDE`] (1e-6) again; the
//!   branch is then the one whose σ·m_h points along the held heading. For a
//!   crossing this changes the branch (the lean runs through ±π/2, heading
//!   and spin stay continuous); for a start on the pole (lean0 = ±π/2) it
//!   picks the branch the motion goes to;
//! * otherwise the step is bisected on the interpolant until each piece
//!   moves heading, lean and spin by less than [`MAX_PIECE`] (0.5 rad) (near a
//!   pole, or for a long piece, each piece is also checked at its midpoint,
//!   so that a turn by 2π cannot pass for none); on a near pass the heading
//!   then swings by about π, as the Euler-coordinate solution does;
//! * rates by the chart formulas, with ω_S in B axes (ω_l, ω_m, ω_n):
//!   lean_rate = ω_l, heading_rate = ω_n / cos(lean) (0 where
//!   |cos lean| < [`COS_LEAN_RATE`]), spin_rate = ω_m − heading_rate·sin(lean).

use serde::{Deserialize, Serialize};

use super::dual::{Dual, Scalar};
use super::model::{rotation, rotation_t};

/// min |m_h| on a step below which a pass is exact.
pub const EXACT_PASS: f64 = 1e-8;
/// |m_h| from which, after an exact pass, the horizontal axle direction is
/// trusted again to choose the branch.
pub const DECIDE: f64 = 1e-6;
/// Largest change of heading, lean or spin on one tracked piece, rad.
pub const MAX_PIECE: f64 = 0.5;
/// |cos lean| below which heading_rate is reported as 0.
pub const COS_LEAN_RATE: f64 = 1e-8;
/// Deepest bisection of one step (2⁻⁶⁰ of the step).
const MAX_DEPTH: u32 = 60;

const TAU: f64 = std::f64::consts::TAU;

/// What tracking one step found.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepTrack {
    /// Smallest |m_h| found on the step: searched where a pass is possible,
    /// else the smallest of the step's ends and middle.
    pub min_mh: f64,
    /// Where it was, s.
    pub t_min: f64,
    /// True if it was below [`EXACT_PASS`] (an exact pass).
    pub exact_pass: bool,
    /// Orientations evaluated on the interpolant.
    pub evaluations: u32,
}

/// The tracker's history: branch, pass state and the last reported angles
/// (which carry the windings). Serializable (serde, or [`EulerTracker::to_bytes`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EulerTracker {
    /// The reported branch has cos(lean) < 0.
    inverted: bool,
    /// Inside an exact pass: heading held until |m_h| ≥ [`DECIDE`].
    pending: bool,
    /// Last reported heading, rad.
    heading: f64,
    /// Last reported lean, rad.
    lean: f64,
    /// Last reported spin, rad.
    spin: f64,
}

/// Magic number of a serialized tracker: "SBET".
pub const TRACKER_MAGIC: [u8; 4] = *b"SBET";
/// Version of the serialized tracker layout.
pub const TRACKER_VERSION: u32 = 1;
/// Length of a serialized tracker, bytes.
pub const TRACKER_LEN: usize = 4 + 4 + 4 + 3 * 8;

/// A serialized tracker could not be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum TrackerBytesError {
    /// Wrong length.
    #[error("Euler tracker state has {got} bytes, expected {TRACKER_LEN}")]
    Length {
        /// Bytes given.
        got: usize,
    },
    /// Not a tracker state.
    #[error("not a spherebot Euler tracker state (bad magic number)")]
    Magic,
    /// Another layout version.
    #[error("Euler tracker state version {0} is not supported (this build reads version {TRACKER_VERSION})")]
    Version(u32),
    /// Unknown flag bits.
    #[error("Euler tracker state has unknown flags {0:#x}")]
    Flags(u32),
    /// A non-finite angle.
    #[error("Euler tracker state holds a non-finite angle")]
    NonFinite,
}

/// Orientation quantities at one point.
struct Axle {
    r: [[f64; 3]; 3],
    m: [f64; 3],
    mh: f64,
}

fn axle(q: [f64; 4]) -> Axle {
    let r = rotation(q);
    let m = [r[0][1], r[1][1], r[2][1]];
    Axle { r, m, mh: (m[0] * m[0] + m[1] * m[1]).sqrt() }
}

/// raw + the multiple of 2π nearest to `prev`.
#[inline]
fn unwrap(raw: f64, prev: f64) -> f64 {
    raw + TAU * ((prev - raw) / TAU).round()
}

impl EulerTracker {
    /// Start from the given angles (initial conditions): they are reported
    /// as given, on the branch of the sign of cos(lean0); with the axle
    /// vertical (|cos lean0| < [`EXACT_PASS`]) the heading is held until the
    /// motion leaves the pole.
    pub fn new(heading0: f64, lean0: f64, spin0: f64) -> Self {
        let c = lean0.cos();
        EulerTracker { inverted: c < 0.0, pending: c.abs() < EXACT_PASS, heading: heading0, lean: lean0, spin: spin0 }
    }

    /// Start on the principal branch (|lean| ≤ π/2) of an orientation.
    pub fn from_quaternion(q: [f64; 4]) -> Self {
        let seed = EulerTracker { inverted: false, pending: false, heading: 0.0, lean: 0.0, spin: 0.0 };
        let a = axle(q);
        if a.mh < EXACT_PASS {
            let mut t = seed;
            t.pending = true;
            return t.candidate(&a);
        }
        seed.candidate(&a)
    }

    /// (heading, lean, spin), rad, continuous.
    pub fn angles(&self) -> [f64; 3] {
        [self.heading, self.lean, self.spin]
    }

    /// True on the branch with cos(lean) < 0.
    pub fn inverted(&self) -> bool {
        self.inverted
    }

    /// True inside an exact pass (heading held).
    pub fn pending(&self) -> bool {
        self.pending
    }

    /// The windings: round(angle / 2π) of heading, lean and spin.
    pub fn windings(&self) -> [i64; 3] {
        [self.heading, self.lean, self.spin].map(|a| (a / TAU).round() as i64)
    }

    /// (heading_rate, lean_rate, spin_rate), rad/s, from the shell's angular
    /// velocity in world axes, by the chart formulas at the reported angles.
    pub fn rates(&self, omega: [f64; 3]) -> [f64; 3] {
        let (sh, ch) = self.heading.sin_cos();
        let (su, cu) = self.lean.sin_cos();
        let wl = ch * omega[0] + sh * omega[1];
        let wm = -sh * cu * omega[0] + ch * cu * omega[1] + su * omega[2];
        let wn = sh * su * omega[0] - ch * su * omega[1] + cu * omega[2];
        let hr = if cu.abs() < COS_LEAN_RATE { 0.0 } else { wn / cu };
        [hr, wl, wm - hr * su]
    }

    /// The tracker moved to orientation `q` without tracking a step: the
    /// branch, pass state and windings stay those of `self` (the last
    /// completed step), the angles are those of `q` on that branch, each
    /// unwrapped next to its last value. This is what Model Exchange reports
    /// between completed integrator steps, where the master shows the FMU
    /// only its own evaluation points.
    pub fn follow(&self, q: [f64; 4]) -> EulerTracker {
        self.candidate(&axle(q))
    }

    /// The Euler outputs (heading, lean, spin, heading_rate, lean_rate,
    /// spin_rate) at orientation `q` and shell angular velocity `omega`
    /// (world axes) on dual numbers: the values are those of
    /// [`Self::follow`] and [`Self::rates`], the derivative parts their
    /// exact images (the unwrapping adds a constant; a held heading inside
    /// an exact pass has zero derivative, and so has heading_rate where it
    /// is reported as 0).
    pub fn follow_dual<const N: usize>(&self, q: [Dual<N>; 4], omega: [Dual<N>; 3]) -> [Dual<N>; 6] {
        let next = self.follow(q.map(|v| v.re));
        let r = rotation_t(q);
        let m = [r[0][1], r[1][1], r[2][1]];
        let mh = (m[0] * m[0] + m[1] * m[1]).sqrt();
        let sig = if next.inverted { -1.0 } else { 1.0 };
        let with_re = |mut d: Dual<N>, re: f64| {
            d.re = re;
            d
        };
        let (heading, ch, sh) = if next.pending {
            let (s, c) = next.heading.sin_cos();
            (Dual::<N>::cst(next.heading), Dual::<N>::cst(c), Dual::<N>::cst(s))
        } else {
            let h = atan2_dual(m[0] * (-sig), m[1] * sig);
            (with_re(h, next.heading), m[1] * sig / mh, m[0] * (-sig) / mh)
        };
        let lean = with_re(atan2_dual(m[2], mh * sig), next.lean);
        let sx = ch * r[0][0] + sh * r[1][0];
        let sz = ch * r[0][2] + sh * r[1][2];
        let spin = with_re(atan2_dual(sz, sx), next.spin);
        let (shd, chd) = heading.sin_cos();
        let (su, cu) = lean.sin_cos();
        let [w0, w1, w2] = omega;
        let wl = chd * w0 + shd * w1;
        let wm = -(shd * cu * w0) + chd * cu * w1 + su * w2;
        let wn = shd * su * w0 - chd * su * w1 + cu * w2;
        let hr = if cu.re.abs() < COS_LEAN_RATE { Dual::cst(0.0) } else { wn / cu };
        [heading, lean, spin, hr, wl, wm - hr * su]
    }

    /// The tracker moved to an orientation close to the current one.
    fn candidate(&self, a: &Axle) -> EulerTracker {
        let (m, mh, r) = (a.m, a.mh, &a.r);
        let mut next = *self;
        let sig_old = if self.inverted { -1.0 } else { 1.0 };
        let (sig, ch, sh);
        if self.pending || mh < EXACT_PASS {
            let (sh0, ch0) = self.heading.sin_cos();
            sig = if mh >= EXACT_PASS {
                // The branch whose σ·m_h points along the held heading (−sin h, cos h).
                if -sh0 * m[0] + ch0 * m[1] >= 0.0 {
                    1.0
                } else {
                    -1.0
                }
            } else {
                sig_old
            };
            if mh >= DECIDE {
                next.pending = false;
                next.heading = unwrap((-sig * m[0]).atan2(sig * m[1]), self.heading);
                ch = sig * m[1] / mh;
                sh = -sig * m[0] / mh;
            } else {
                next.pending = true;
                ch = ch0;
                sh = sh0;
            }
        } else {
            sig = sig_old;
            next.heading = unwrap((-sig * m[0]).atan2(sig * m[1]), self.heading);
            ch = sig * m[1] / mh;
            sh = -sig * m[0] / mh;
        }
        next.inverted = sig < 0.0;
        next.lean = unwrap(m[2].atan2(sig * mh), self.lean);
        let sx = ch * r[0][0] + sh * r[1][0];
        let sz = ch * r[0][2] + sh * r[1][2];
        next.spin = unwrap(sz.atan2(sx), self.spin);
        next
    }

    fn small_move(&self, b: &EulerTracker) -> bool {
        (b.heading - self.heading).abs() < MAX_PIECE
            && (b.lean - self.lean).abs() < MAX_PIECE
            && (b.spin - self.spin).abs() < MAX_PIECE
    }

    /// Move the tracker from `ta` (where it is) to `tb` on the interpolant.
    #[allow(clippy::too_many_arguments)] // one recursive helper: the piece's ends and the shared counters
    fn walk(
        &mut self,
        ta: f64,
        qa: [f64; 4],
        tb: f64,
        qb: [f64; 4],
        f: &mut impl FnMut(f64) -> [f64; 4],
        depth: u32,
        evals: &mut u32,
    ) {
        let ab = axle(qb);
        let cand = self.candidate(&ab);
        if depth >= MAX_DEPTH || tb <= ta {
            *self = cand;
            return;
        }
        let na = (qa[0] * qa[0] + qa[1] * qa[1] + qa[2] * qa[2] + qa[3] * qa[3]).sqrt();
        let nb = (qb[0] * qb[0] + qb[1] * qb[1] + qb[2] * qb[2] + qb[3] * qb[3]).sqrt();
        let cos_half = (qa[0] * qb[0] + qa[1] * qb[1] + qa[2] * qb[2] + qa[3] * qb[3]).abs() / (na * nb);
        // Far from the pole and a short rotation (< 0.2 rad): no angle can turn
        // by 2π on the piece, so its end values decide.
        let safe = !self.pending && ab.mh >= 0.3 && axle(qa).mh >= 0.3 && cos_half > 0.995_004_165;
        let tm = 0.5 * (ta + tb);
        if safe {
            if self.small_move(&cand) {
                *self = cand;
                return;
            }
        } else if tm > ta && tm < tb {
            let qm = f(tm);
            *evals += 1;
            let cm = self.candidate(&axle(qm));
            let cb = cm.candidate(&ab);
            if self.small_move(&cand) && self.small_move(&cm) && cm.small_move(&cb) && cb == cand {
                *self = cb;
                return;
            }
            self.walk(ta, qa, tm, qm, f, depth + 1, evals);
            self.walk(tm, qm, tb, qb, f, depth + 1, evals);
            return;
        } else {
            *self = cand;
            return;
        }
        let qm = f(tm);
        *evals += 1;
        self.walk(ta, qa, tm, qm, f, depth + 1, evals);
        self.walk(tm, qm, tb, qb, f, depth + 1, evals);
    }

    /// Minimum of |m_h| on [t0, t1]: 8 samples, then golden-section search
    /// on |m_h|² around the smallest where the samples cannot exclude a
    /// value near zero.
    fn pass_search(f: &mut impl FnMut(f64) -> [f64; 4], t0: f64, t1: f64, evals: &mut u32) -> (f64, f64) {
        const K: usize = 8;
        let mut ts = [0.0; K + 1];
        let mut ms = [[0.0; 3]; K + 1];
        let mut mh = [0.0; K + 1];
        for k in 0..=K {
            ts[k] = if k == K { t1 } else { t0 + (t1 - t0) * k as f64 / K as f64 };
            let a = axle(f(ts[k]));
            *evals += 1;
            ms[k] = a.m;
            mh[k] = a.mh;
        }
        let mut kmin = 0;
        let mut chord: f64 = 0.0;
        for k in 0..=K {
            if mh[k] < mh[kmin] {
                kmin = k;
            }
            if k < K {
                let d = [ms[k + 1][0] - ms[k][0], ms[k + 1][1] - ms[k][1], ms[k + 1][2] - ms[k][2]];
                chord = chord.max((d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt());
            }
        }
        if mh[kmin] > 2.0 * chord + EXACT_PASS {
            return (ts[kmin], mh[kmin]);
        }
        let (mut a, mut b) = (ts[kmin.saturating_sub(1)], ts[(kmin + 1).min(K)]);
        let g = |t: f64, f: &mut dyn FnMut(f64) -> [f64; 4]| {
            let q = f(t);
            let r = rotation(q);
            r[0][1] * r[0][1] + r[1][1] * r[1][1]
        };
        const INV_PHI: f64 = 0.618_033_988_749_894_8;
        let mut c = b - INV_PHI * (b - a);
        let mut d = a + INV_PHI * (b - a);
        let (mut fc, mut fd) = (g(c, f), g(d, f));
        *evals += 2;
        for _ in 0..90 {
            if b - a <= 4.0 * f64::EPSILON * t1.abs().max(1.0) {
                break;
            }
            if fc < fd {
                b = d;
                d = c;
                fd = fc;
                c = b - INV_PHI * (b - a);
                fc = g(c, f);
            } else {
                a = c;
                c = d;
                fc = fd;
                d = a + INV_PHI * (b - a);
                fd = g(d, f);
            }
            *evals += 1;
        }
        let (mut t_best, mut f_best) = if fc < fd { (c, fc) } else { (d, fd) };
        if mh[kmin] * mh[kmin] <= f_best {
            t_best = ts[kmin];
            f_best = mh[kmin] * mh[kmin];
        }
        (t_best, f_best.sqrt())
    }

    /// Track one step [t0, t1] given the shell quaternion on the step's
    /// interpolant (`orientation(t)`, any non-zero norm); the tracker must
    /// be at t0, and is at t1 afterwards.
    pub fn advance(&mut self, t0: f64, t1: f64, mut orientation: impl FnMut(f64) -> [f64; 4]) -> StepTrack {
        let mut evals = 0u32;
        let q0 = orientation(t0);
        let q1 = orientation(t1);
        let qm = orientation(0.5 * (t0 + t1));
        evals += 3;
        let (a0, am, a1) = (axle(q0), axle(qm), axle(q1));
        let dist = |a: &Axle, b: &Axle| {
            let d = [a.m[0] - b.m[0], a.m[1] - b.m[1], a.m[2] - b.m[2]];
            (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
        };
        // |m_h| is 1-Lipschitz in m: far from the pole compared with the axle's
        // motion over the step, no pass is possible and no search is needed.
        let low = a0.mh.min(am.mh).min(a1.mh);
        let (t_min, min_mh) = if low > 2.0 * (dist(&a0, &am) + dist(&am, &a1)) + 1e-3 {
            let t = if low == a0.mh {
                t0
            } else if low == am.mh {
                0.5 * (t0 + t1)
            } else {
                t1
            };
            (t, low)
        } else {
            Self::pass_search(&mut orientation, t0, t1, &mut evals)
        };
        let exact = min_mh < EXACT_PASS;
        if exact && t_min > t0 && t_min < t1 {
            let qs = orientation(t_min);
            evals += 1;
            self.walk(t0, q0, t_min, qs, &mut orientation, 0, &mut evals);
            self.walk(t_min, qs, t1, q1, &mut orientation, 0, &mut evals);
        } else {
            self.walk(t0, q0, t1, q1, &mut orientation, 0, &mut evals);
        }
        StepTrack { min_mh, t_min, exact_pass: exact, evaluations: evals }
    }

    /// Little-endian bytes: magic, version, flags (bit 0 inverted, bit 1
    /// pending), heading, lean, spin.
    pub fn to_bytes(&self) -> [u8; TRACKER_LEN] {
        let mut b = [0u8; TRACKER_LEN];
        b[0..4].copy_from_slice(&TRACKER_MAGIC);
        b[4..8].copy_from_slice(&TRACKER_VERSION.to_le_bytes());
        let flags = self.inverted as u32 | (self.pending as u32) << 1;
        b[8..12].copy_from_slice(&flags.to_le_bytes());
        for (k, v) in [self.heading, self.lean, self.spin].iter().enumerate() {
            b[12 + 8 * k..20 + 8 * k].copy_from_slice(&v.to_le_bytes());
        }
        b
    }

    /// Read bytes written by [`EulerTracker::to_bytes`].
    pub fn from_bytes(b: &[u8]) -> Result<Self, TrackerBytesError> {
        if b.len() != TRACKER_LEN {
            return Err(TrackerBytesError::Length { got: b.len() });
        }
        if b[0..4] != TRACKER_MAGIC {
            return Err(TrackerBytesError::Magic);
        }
        let u = |i: usize| u32::from_le_bytes(b[i..i + 4].try_into().expect("4 bytes"));
        let f = |i: usize| f64::from_le_bytes(b[i..i + 8].try_into().expect("8 bytes"));
        if u(4) != TRACKER_VERSION {
            return Err(TrackerBytesError::Version(u(4)));
        }
        let flags = u(8);
        if flags & !3 != 0 {
            return Err(TrackerBytesError::Flags(flags));
        }
        let t = EulerTracker {
            inverted: flags & 1 != 0,
            pending: flags & 2 != 0,
            heading: f(12),
            lean: f(20),
            spin: f(28),
        };
        if !(t.heading.is_finite() && t.lean.is_finite() && t.spin.is_finite()) {
            return Err(TrackerBytesError::NonFinite);
        }
        Ok(t)
    }
}

/// atan2(a, b) on dual numbers.
fn atan2_dual<const N: usize>(a: Dual<N>, b: Dual<N>) -> Dual<N> {
    let r2 = a.re * a.re + b.re * b.re;
    let mut eps = [0.0; N];
    for (k, e) in eps.iter_mut().enumerate() {
        *e = (b.re * a.eps[k] - a.re * b.eps[k]) / r2;
    }
    Dual::new(a.re.atan2(b.re), eps)
}
