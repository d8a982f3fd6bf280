//! Today's Euler-angle equations of motion (Kane's method with the bodies'
//! velocity Jacobians), in the chart (u, v, φ, α, β). **The test oracle:** the
//! plant integrates the singularity-free state of [`crate::chartfree`]; these
//! equations are kept, compiled and tested, to check it in the regular region
//! (same accelerations, same trajectories) and as the benchmark's baseline
//! ([`HeldOracle`], integrated by the generic [`crate::chartfree::ode`]). They
//! break down where cos(lean) = 0 ([`Singular`]).

use nalgebra::{Matrix3, Matrix5, SMatrix, Vector3, Vector5};

use crate::chartfree::ode::OdeSystem;
use crate::params::Params;
use crate::state::{ix, Inputs, Outputs, N_STATES};

type Mat35 = SMatrix<f64, 3, 5>;

/// |cos(lean)| below which the coordinates are taken as singular (docs/model.md).
pub const COS_LEAN_MIN: f64 = 1e-9;

/// The dynamics could not be evaluated at a state (the chart's singularity,
/// or an overflow).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("the Euler-angle equations cannot be evaluated at lean = {lean} rad")]
pub struct Singular {
    /// Lean angle, rad.
    pub lean: f64,
}

/// Velocity Jacobians of the three bodies at one state, and the
/// velocity-product ("bias") accelerations, so that for every body
/// velocity = J·w and acceleration = J·ẇ + b, with w = (u̇, v̇, φ̇, α̇, β̇).
///
/// Frames: `jc`/`bc` (centre C) in the heading frame H = Rz(φ); `js`/`bs`
/// (shell spin) in B; `jg`/`bg` in the gimbal frame; `jp`/`bp` (pendulum
/// angular) and `jv`/`bv` (pendulum centre of mass) in the pendulum frame.
/// `q` rotates pendulum-frame components into H: a^H = q·a^P.
#[derive(Debug, Clone, Copy)]
pub struct Kinematics {
    /// Speeds w.
    pub w: Vector5<f64>,
    /// Centre C, H frame.
    pub jc: Mat35,
    /// Bias acceleration of C, H frame.
    pub bc: Vector3<f64>,
    /// Shell angular velocity, B frame.
    pub js: Mat35,
    /// Bias angular acceleration of the shell, B frame.
    pub bs: Vector3<f64>,
    /// Gimbal angular velocity, gimbal frame.
    pub jg: Mat35,
    /// Bias angular acceleration of the gimbal, gimbal frame.
    pub bg: Vector3<f64>,
    /// Pendulum angular velocity, pendulum frame.
    pub jp: Mat35,
    /// Bias angular acceleration of the pendulum, pendulum frame.
    pub bp: Vector3<f64>,
    /// Pendulum centre-of-mass velocity, pendulum frame.
    pub jv: Mat35,
    /// Bias acceleration of the pendulum's centre of mass, pendulum frame.
    pub bv: Vector3<f64>,
    /// Rotation from pendulum-frame to H-frame components.
    pub q: Matrix3<f64>,
    /// sin u, cos u, sin α, cos α, sin β, cos β.
    pub trig: [f64; 6],
}

/// The model: parameters plus the equations of motion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Model {
    p: Params,
}

impl Model {
    /// A model with these parameters (validate them first).
    pub fn new(p: Params) -> Self {
        Model { p }
    }

    /// The parameters.
    pub fn params(&self) -> &Params {
        &self.p
    }

    /// Jacobians and bias accelerations at state `y` (order of [`crate::State::to_array`]).
    pub fn kinematics(&self, y: &[f64; N_STATES]) -> Kinematics {
        let (r, l) = (self.p.R, self.p.l);
        let (su, cu) = y[ix::LEAN].sin_cos();
        let (sa, ca) = y[ix::SWING].sin_cos();
        let (sb, cb) = y[ix::TILT].sin_cos();
        let (ud, vd, pd, ad, bd) =
            (y[ix::LEAN_RATE], y[ix::SPIN_RATE], y[ix::HEADING_RATE], y[ix::SWING_RATE], y[ix::TILT_RATE]);
        let w = Vector5::new(ud, vd, pd, ad, bd);

        // Centre C (H frame): v_C = R (v̇ cos u, −u̇, 0).
        #[rustfmt::skip]
        let jc = Mat35::new(
            0.0, r * cu, 0.0, 0.0, 0.0,
            -r,  0.0,    0.0, 0.0, 0.0,
            0.0, 0.0,    0.0, 0.0, 0.0,
        );
        let bc = Vector3::new(r * ud * (pd - vd * su), r * pd * vd * cu, 0.0);

        // Shell (B frame): ω_S = (u̇, φ̇ sin u + v̇, φ̇ cos u).
        #[rustfmt::skip]
        let js = Mat35::new(
            1.0, 0.0, 0.0, 0.0, 0.0,
            0.0, 1.0, su,  0.0, 0.0,
            0.0, 0.0, cu,  0.0, 0.0,
        );
        let bs = Vector3::new(-vd * pd * cu, pd * ud * cu, ud * (vd - pd * su));

        // Gimbal (own frame): ω_G = Ry(α)ᵀ (u̇, φ̇ sin u + α̇, φ̇ cos u).
        #[rustfmt::skip]
        let jg = Mat35::new(
            ca,  0.0, -cu * sa, 0.0, 0.0,
            0.0, 0.0, su,       1.0, 0.0,
            sa,  0.0, cu * ca,  0.0, 0.0,
        );
        let bg = Vector3::new(
            -ad * ud * sa + pd * ud * su * sa - pd * ad * cu * ca,
            pd * ud * cu,
            ad * ud * ca - pd * ud * su * ca - pd * ad * cu * sa,
        );
        let og = jg * w;

        // Pendulum (own frame): ω_P = Rx(β)ᵀ (ω_G + β̇ e_x).
        let mut jp = Mat35::zeros();
        for k in 0..5 {
            jp[(0, k)] = jg[(0, k)];
            jp[(1, k)] = cb * jg[(1, k)] + sb * jg[(2, k)];
            jp[(2, k)] = -sb * jg[(1, k)] + cb * jg[(2, k)];
        }
        jp[(0, 4)] += 1.0;
        let bp = Vector3::new(
            bg.x,
            cb * bg.y + sb * bg.z + bd * (-og.y * sb + og.z * cb),
            -sb * bg.y + cb * bg.z - bd * (og.y * cb + og.z * sb),
        );
        let op = jp * w;

        // Rotation pendulum frame -> H: Rx(u) Ry(α) Rx(β).
        #[rustfmt::skip]
        let q = Matrix3::new(
            ca,       sa * sb,                 sa * cb,
            su * sa,  cu * cb - su * ca * sb,  -cu * sb - su * ca * cb,
            -cu * sa, su * cb + cu * ca * sb,  -su * sb + cu * ca * cb,
        );

        // Pendulum centre of mass (pendulum frame): v = qᵀ v_C + ω_P × r, r = (0, 0, −l).
        // qᵀ·J_C uses only J_C's two non-zeros: column u̇ is −R·(row 1 of q),
        // column v̇ is R cos u·(row 0 of q).
        let mut jv = Mat35::zeros();
        for i in 0..3 {
            jv[(i, 0)] = -r * q[(1, i)];
            jv[(i, 1)] = r * cu * q[(0, i)];
        }
        for k in 0..5 {
            jv[(0, k)] -= l * jp[(1, k)];
            jv[(1, k)] += l * jp[(0, k)];
        }
        // ω × (ω × r) with r = (0, 0, −l): (−l ωx ωz, −l ωy ωz, l (ωx² + ωy²)).
        let bv = Vector3::new(
            q[(0, 0)] * bc.x + q[(1, 0)] * bc.y - l * bp.y - l * op.x * op.z,
            q[(0, 1)] * bc.x + q[(1, 1)] * bc.y + l * bp.x - l * op.y * op.z,
            q[(0, 2)] * bc.x + q[(1, 2)] * bc.y + l * (op.x * op.x + op.y * op.y),
        );

        Kinematics { w, jc, bc, js, bs, jg, bg, jp, bp, jv, bv, q, trig: [su, cu, sa, ca, sb, cb] }
    }

    /// Generalized inertia M (5×5, symmetric) and right-hand side f, so that M·ẇ = f.
    ///
    /// This is the hot path of the plant, so it works on the upper triangle
    /// and skips the Jacobian entries that are structurally zero (J_C has two
    /// non-zeros, the shell's J three); it computes exactly
    /// M = Σ m Jvᵀ Jv + Jωᵀ I Jω and f = Q − Σ [m Jvᵀ b_v + Jωᵀ (I b_ω + ω × I ω)].
    pub fn mass_and_forces(&self, k: &Kinematics, inp: Inputs) -> (Matrix5<f64>, Vector5<f64>) {
        let (m, f) = self.mass_and_forces_raw(k, inp);
        let mut mm = Matrix5::zeros();
        for i in 0..5 {
            for j in i..5 {
                mm[(i, j)] = m[i][j];
                mm[(j, i)] = m[i][j];
            }
        }
        (mm, Vector5::from_column_slice(&f))
    }

    #[inline(always)]
    fn mass_and_forces_raw(&self, k: &Kinematics, inp: Inputs) -> ([[f64; 5]; 5], [f64; 5]) {
        let p = &self.p;
        let m_c = p.m_shell + p.m_gimbal;
        let r = p.R;
        let [su, cu, sa, ca, sb, cb] = k.trig;
        let w = &k.w;
        let mut m = [[0.0f64; 5]; 5];
        let mut f = [0.0f64; 5];

        // Centre C, mass m_shell + m_gimbal: v = (R cos u · v̇, −R u̇, 0).
        m[0][0] += m_c * r * r;
        m[1][1] += m_c * r * r * cu * cu;
        f[0] -= m_c * (-r) * k.bc.y;
        f[1] -= m_c * r * cu * k.bc.x;

        // Shell spin, isotropic: rows (1,0,0,0,0), (0,1,su,0,0), (0,0,cu,0,0).
        let is = p.I_shell;
        m[0][0] += is;
        m[1][1] += is;
        m[1][2] += is * su;
        m[2][2] += is;
        f[0] -= is * k.bs.x;
        f[1] -= is * k.bs.y;
        f[2] -= is * (su * k.bs.y + cu * k.bs.z);

        // Gimbal and pendulum: full rows with diagonal weights.
        let ig = [p.I_gimbal_x, p.I_gimbal_y, p.I_gimbal_z];
        let ip = [p.I_pendulum_x, p.I_pendulum_y, p.I_pendulum_z];
        let og = k.jg * w;
        let op = k.jp * w;
        let tg = Vector3::new(ig[0] * k.bg.x, ig[1] * k.bg.y, ig[2] * k.bg.z)
            + og.cross(&Vector3::new(ig[0] * og.x, ig[1] * og.y, ig[2] * og.z));
        let tp = Vector3::new(ip[0] * k.bp.x, ip[1] * k.bp.y, ip[2] * k.bp.z)
            + op.cross(&Vector3::new(ip[0] * op.x, ip[1] * op.y, ip[2] * op.z));
        let mp = p.m_pendulum;
        let bvm = k.bv * mp;
        // The gimbal's rows have no v̇ or β̇ entries, the pendulum's angular
        // rows no v̇ entry (structural zeros, skipped).
        for row in 0..3 {
            add_row::<{ 1 << 0 | 1 << 2 | 1 << 3 }>(&mut m, &mut f, &k.jg, row, ig[row], tg[row]);
            add_row::<{ 1 << 0 | 1 << 2 | 1 << 3 | 1 << 4 }>(&mut m, &mut f, &k.jp, row, ip[row], tp[row]);
            add_row::<0b11111>(&mut m, &mut f, &k.jv, row, mp, bvm[row]);
        }

        // Generalized active forces: gravity on the pendulum, motors, damping.
        let mgl = p.m_pendulum * p.g * p.l;
        let drive = inp.tau_drive - p.damping_drive * (w[1] - w[3]);
        let steer = inp.tau_steer - p.damping_steer * w[4];
        f[0] += -mgl * (cu * sb + su * ca * cb);
        f[1] += drive;
        f[3] += -drive - mgl * cu * sa * cb;
        f[4] += steer - mgl * (su * cb + cu * ca * sb);
        (m, f)
    }

    /// Solve M·ẇ = f for ẇ (M symmetric positive definite, upper triangle
    /// used) by an unrolled Cholesky factorization; `None` if M is not
    /// positive definite (which happens only at the lean singularity).
    #[inline(always)]
    #[allow(clippy::needless_range_loop)] // index loops read as the textbook factorization
    fn solve(m: &[[f64; 5]; 5], f: &[f64; 5]) -> Option<Vector5<f64>> {
        let mut l = [[0.0f64; 5]; 5];
        for j in 0..5 {
            let mut d = m[j][j];
            for k in 0..j {
                d -= l[j][k] * l[j][k];
            }
            if d.is_nan() || d <= 0.0 {
                return None;
            }
            let dj = d.sqrt();
            l[j][j] = dj;
            let inv = 1.0 / dj;
            for i in j + 1..5 {
                let mut s = m[j][i];
                for k in 0..j {
                    s -= l[i][k] * l[j][k];
                }
                l[i][j] = s * inv;
            }
        }
        let mut z = [0.0f64; 5];
        for i in 0..5 {
            let mut s = f[i];
            for k in 0..i {
                s -= l[i][k] * z[k];
            }
            z[i] = s / l[i][i];
        }
        let mut x = [0.0f64; 5];
        for i in (0..5).rev() {
            let mut s = z[i];
            for k in i + 1..5 {
                s -= l[k][i] * x[k];
            }
            x[i] = s / l[i][i];
        }
        Some(Vector5::from_column_slice(&x))
    }

    /// Accelerations ẇ = (ü, v̈, φ̈, α̈, β̈) at state `y` under inputs `inp`.
    pub fn accelerations(&self, y: &[f64; N_STATES], inp: Inputs) -> Result<(Kinematics, Vector5<f64>), Singular> {
        let k = self.kinematics(y);
        if k.trig[1].is_nan() || k.trig[1].abs() < COS_LEAN_MIN {
            return Err(Singular { lean: y[ix::LEAN] });
        }
        let (m, f) = self.mass_and_forces_raw(&k, inp);
        let wd = Self::solve(&m, &f).ok_or(Singular { lean: y[ix::LEAN] })?;
        if !wd.iter().all(|v| v.is_finite()) {
            return Err(Singular { lean: y[ix::LEAN] });
        }
        Ok((k, wd))
    }

    /// The state derivative ẏ (order of [`crate::State::to_array`]).
    #[inline]
    pub fn derivative(&self, y: &[f64; N_STATES], inp: Inputs) -> Result<[f64; N_STATES], Singular> {
        let (k, wd) = self.accelerations(y, inp)?;
        Ok(self.assemble(y, k.trig[1], &wd))
    }

    /// The state derivative and the contact force (world frame) together.
    pub fn derivative_and_contact(
        &self,
        y: &[f64; N_STATES],
        inp: Inputs,
    ) -> Result<([f64; N_STATES], [f64; 3]), Singular> {
        let (k, wd) = self.accelerations(y, inp)?;
        Ok((self.assemble(y, k.trig[1], &wd), self.contact_from(y, &k, &wd)))
    }

    #[inline(always)]
    fn assemble(&self, y: &[f64; N_STATES], cu: f64, wd: &Vector5<f64>) -> [f64; N_STATES] {
        let r = self.p.R;
        let (su_phi, cu_phi) = y[ix::HEADING].sin_cos();
        let (ud, vd) = (y[ix::LEAN_RATE], y[ix::SPIN_RATE]);
        [
            r * (ud * su_phi + vd * cu_phi * cu),
            r * (-ud * cu_phi + vd * su_phi * cu),
            y[ix::LEAN_RATE],
            y[ix::SPIN_RATE],
            y[ix::HEADING_RATE],
            y[ix::SWING_RATE],
            y[ix::TILT_RATE],
            wd[0],
            wd[1],
            wd[2],
            wd[3],
            wd[4],
        ]
    }

    fn contact_from(&self, y: &[f64; N_STATES], k: &Kinematics, wd: &Vector5<f64>) -> [f64; 3] {
        let p = &self.p;
        let a_c = k.jc * wd + k.bc;
        let a_p = k.q * (k.jv * wd + k.bv);
        let f_h = a_c * (p.m_shell + p.m_gimbal) + a_p * p.m_pendulum;
        let (sp, cp) = y[ix::HEADING].sin_cos();
        [cp * f_h.x - sp * f_h.y, sp * f_h.x + cp * f_h.y, f_h.z + p.total_mass() * p.g]
    }

    /// Ground force on the shell at the contact point, world frame, N.
    pub fn contact_force(&self, y: &[f64; N_STATES], inp: Inputs) -> Result<[f64; 3], Singular> {
        Ok(self.derivative_and_contact(y, inp)?.1)
    }

    /// Total energy T + P (docs/model.md), J.
    pub fn energy(&self, y: &[f64; N_STATES]) -> f64 {
        let p = &self.p;
        let k = self.kinematics(y);
        let w = &k.w;
        let vc = k.jc * w;
        let os = k.js * w;
        let og = k.jg * w;
        let op = k.jp * w;
        let vp = k.jv * w;
        let ig = Vector3::new(p.I_gimbal_x, p.I_gimbal_y, p.I_gimbal_z);
        let ip = Vector3::new(p.I_pendulum_x, p.I_pendulum_y, p.I_pendulum_z);
        let t = 0.5
            * ((p.m_shell + p.m_gimbal) * vc.norm_squared()
                + p.I_shell * os.norm_squared()
                + og.dot(&ig.component_mul(&og))
                + p.m_pendulum * vp.norm_squared()
                + op.dot(&ip.component_mul(&op)));
        t + p.m_pendulum * p.g * (self.pendulum_position(y)[2] - p.R)
    }

    /// Power into the system by the motors less the damping losses, W (docs/model.md's dE/dt).
    pub fn power(&self, y: &[f64; N_STATES], inp: Inputs) -> f64 {
        let rel = y[ix::SPIN_RATE] - y[ix::SWING_RATE];
        let bd = y[ix::TILT_RATE];
        inp.tau_drive * rel + inp.tau_steer * bd - self.p.damping_drive * rel * rel - self.p.damping_steer * bd * bd
    }

    /// Pendulum centre of mass, world frame, m.
    pub fn pendulum_position(&self, y: &[f64; N_STATES]) -> [f64; 3] {
        let (l, r) = (self.p.l, self.p.R);
        let (su, cu) = y[ix::LEAN].sin_cos();
        let (sa, ca) = y[ix::SWING].sin_cos();
        let (sb, cb) = y[ix::TILT].sin_cos();
        let (sp, cp) = y[ix::HEADING].sin_cos();
        // q·(0, 0, −l) in H.
        let h = [-l * sa * cb, l * (cu * sb + su * ca * cb), l * (su * sb - cu * ca * cb)];
        [y[ix::X] + cp * h[0] - sp * h[1], y[ix::Y] + sp * h[0] + cp * h[1], r + h[2]]
    }

    /// Every public output at state `y` with inputs `inp` in force.
    pub fn outputs(&self, y: &[f64; N_STATES], inp: Inputs) -> Result<Outputs, Singular> {
        let (yd, f) = self.derivative_and_contact(y, inp)?;
        let pp = self.pendulum_position(y);
        let qt = shell_quaternion(y[ix::HEADING], y[ix::LEAN], y[ix::SPIN]);
        // The outputs added with the singularity-free state, from the same state mapped into it.
        let c = crate::chartfree::QuatModel::new(self.p)
            .outputs(&crate::chartfree::model::from_chart(y), inp)
            .map_err(|_| Singular { lean: y[ix::LEAN] })?;
        Ok(Outputs {
            x: y[ix::X],
            y: y[ix::Y],
            heading: y[ix::HEADING],
            lean: y[ix::LEAN],
            spin: y[ix::SPIN],
            swing: y[ix::SWING],
            tilt: y[ix::TILT],
            heading_rate: y[ix::HEADING_RATE],
            lean_rate: y[ix::LEAN_RATE],
            spin_rate: y[ix::SPIN_RATE],
            swing_rate: y[ix::SWING_RATE],
            tilt_rate: y[ix::TILT_RATE],
            vx: yd[ix::X],
            vy: yd[ix::Y],
            q_w: qt[0],
            q_x: qt[1],
            q_y: qt[2],
            q_z: qt[3],
            pendulum_x: pp[0],
            pendulum_y: pp[1],
            pendulum_z: pp[2],
            energy: self.energy(y),
            contact_fx: f[0],
            contact_fy: f[1],
            contact_fz: f[2],
            tau_drive: inp.tau_drive,
            tau_steer: inp.tau_steer,
            drive_angle: c.drive_angle,
            drive_rate: c.drive_rate,
            shell_wx: c.shell_wx,
            shell_wy: c.shell_wy,
            shell_wz: c.shell_wz,
            imu_wx: c.imu_wx,
            imu_wy: c.imu_wy,
            imu_wz: c.imu_wz,
            imu_ax: c.imu_ax,
            imu_ay: c.imu_ay,
            imu_az: c.imu_az,
        })
    }
}

/// Hamilton quaternion (w, x, y, z) of Rz(heading)·Rx(lean)·Ry(spin), the
/// product of the three half-angle quaternions in that order.
pub fn shell_quaternion(heading: f64, lean: f64, spin: f64) -> [f64; 4] {
    let (sz, cz) = (0.5 * heading).sin_cos();
    let (sx, cx) = (0.5 * lean).sin_cos();
    let (sy, cy) = (0.5 * spin).sin_cos();
    // qz ⊗ qx = (cz cx, cz sx, sz sx, sz cx); then ⊗ qy = (cy, 0, sy, 0).
    let (a0, a1, a2, a3) = (cz * cx, cz * sx, sz * sx, sz * cx);
    [a0 * cy - a2 * sy, a1 * cy - a3 * sy, a0 * sy + a2 * cy, a3 * cy + a1 * sy]
}

/// Add weight·J[row]ᵀ J[row] to the upper triangle of `m` and subtract
/// J[row]ᵀ·force from `f`, over the columns set in the bit mask `COLS`
/// (the others are structurally zero in that row).
#[inline(always)]
fn add_row<const COLS: u8>(m: &mut [[f64; 5]; 5], f: &mut [f64; 5], j: &Mat35, row: usize, weight: f64, force: f64) {
    let r = [j[(row, 0)], j[(row, 1)], j[(row, 2)], j[(row, 3)], j[(row, 4)]];
    for a in 0..5 {
        if COLS & (1 << a) == 0 {
            continue;
        }
        let wa = weight * r[a];
        for b in a..5 {
            if COLS & (1 << b) != 0 {
                m[a][b] += wa * r[b];
            }
        }
        f[a] -= r[a] * force;
    }
}

/// The oracle with its inputs held, as an [`OdeSystem`] of the 12 chart
/// states (for tests and the benchmark's baseline; not used by the plant).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeldOracle {
    /// The Euler-angle model.
    pub model: Model,
    /// The inputs in force.
    pub inputs: Inputs,
}

impl OdeSystem<N_STATES> for HeldOracle {
    type Error = Singular;

    fn rhs(&self, y: &[f64; N_STATES]) -> Result<[f64; N_STATES], Singular> {
        self.model.derivative(y, self.inputs)
    }
}
