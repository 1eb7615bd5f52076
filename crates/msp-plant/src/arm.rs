//! The planar serial arm of section 5.1.1 (`n = 4` in (57)): closed-form Lagrangian dynamics.
//!
//! Joint `i` sits at the end of link `i - 1` (joint 0 at the base origin), every joint turns
//! about the normal of the plane, and `q = 0` stretches the arm along the base x axis. The
//! tool is the last link; the end `X_end` is its tip (a point, section 2).
//!
//! **Dynamics.** With absolute link angles `theta_j = q_0 + ... + q_j` (`theta = S q`, `S` the
//! lower-triangular matrix of ones) the kinetic energy of the chain is
//! `T = 1/2 sum_jk K_jk cos(theta_j - theta_k) theta'_j theta'_k` with the constant
//! coefficients `K_jj = m_j c_j^2 + I_j + l_j^2 sum_{i>j} m_i` and, for `j < k`,
//! `K_jk = l_j (m_k c_k + l_k sum_{i>k} m_i)`. Lagrange's equations give
//! `H(theta) = [K_jk cos(theta_j - theta_k)]` and, from its Christoffel symbols,
//! `C^theta_jk = K_jk sin(theta_j - theta_k) theta'_k`; in joint coordinates
//! `M = S^T H S`, `C = S^T C^theta S` (so `M-dot - 2C = S^T (H-dot - 2 C^theta) S` is skew),
//! and `G = S^T G^theta` with `G^theta_j = w_j (g_x sin theta_j - g_y cos theta_j)`,
//! `w_j = m_j c_j + l_j sum_{i>j} m_i`. Everything is O(N^2) on the stack: no allocation.

use nalgebra::{SMatrix, SVector, Vector2};
use serde::{Deserialize, Serialize};

use msp_types::memo::LastValue;
use msp_types::{Dynamics, Robot};

use crate::error::{PlantError, Result, finite, non_negative, positive};

/// One link of the arm and the joint at its base.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Link {
    /// Length from this link's joint to the next joint (the tool tip for the last link), m.
    pub length_m: f64,
    /// Mass, kg.
    pub mass_kg: f64,
    /// Centre of mass, measured along the link from its joint, m.
    pub com_m: f64,
    /// Moment of inertia about the centre of mass, normal to the plane, kg m^2.
    pub inertia_kg_m2: f64,
    /// Viscous friction of the joint at the link's base, N m s/rad (part of `D` in (57)).
    #[serde(default)]
    pub viscous_n_m_s: f64,
    /// Coulomb friction of that joint, N m, smoothed as `f_c tanh(q' / v_c)` (part of `D`).
    #[serde(default)]
    pub coulomb_n_m: f64,
}

impl Link {
    /// A uniform slender rod of the given length and mass: centre of mass at mid-length,
    /// inertia `m l^2 / 12`, with viscous joint friction `viscous_n_m_s`.
    pub fn rod(length_m: f64, mass_kg: f64, viscous_n_m_s: f64) -> Self {
        Self {
            length_m,
            mass_kg,
            com_m: 0.5 * length_m,
            inertia_kg_m2: mass_kg * length_m * length_m / 12.0,
            viscous_n_m_s,
            coulomb_n_m: 0.0,
        }
    }
}

/// The arm's parameters, as read from a config file. [`PlanarArm::new`] validates them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ArmConfig {
    /// Links from the base out; the last one is the tool.
    pub links: Vec<Link>,
    /// Gravity acceleration in the base frame, m/s^2 (zero: the arm moves in a horizontal
    /// plane; see [`ArmConfig::vertical`]).
    pub gravity_m_s2: [f64; 2],
    /// Velocity scale `v_c` of the smoothed Coulomb friction, rad/s.
    pub coulomb_velocity_rad_s: f64,
}

impl Default for ArmConfig {
    /// The default 4-DOF arm (links of 140, 120, 80 mm and a 120 mm tool, 60, 50, 40 and
    /// 100 g, uniform rods, viscous joint friction `1e-3` N m s/rad), in a horizontal plane.
    ///
    /// Why these values: the paper gives no arm, but its sliding-mode gains (67)-(68) were
    /// tuned for `M-bar = diag(0.005, 0.0015, 0.0015, 0.01)` kg m^2 (69). This small light arm
    /// has, at the insertion postures in front of the hole, `M(q)` diagonals of about
    /// `(0.006..0.011, 0.004..0.006, 0.0017, 0.0005)` kg m^2: the same order and nearly the same
    /// trace as `M-bar`. No serial arm can match `M-bar` entry by entry, since `M_jj` (the
    /// inertia of everything outboard of joint `j` about that joint) decreases outward while
    /// `M-bar` puts its largest entry last; the sliding mode absorbs the rest, as (60) intends.
    /// The lengths let the tip sweep the whole 80 mm hole of workpiece 1 with the elbow bent
    /// between about 85 and 145 degrees, far from the stretched and folded singularities.
    fn default() -> Self {
        Self {
            links: vec![
                Link::rod(0.14, 0.06, 1e-3),
                Link::rod(0.12, 0.05, 1e-3),
                Link::rod(0.08, 0.04, 1e-3),
                Link::rod(0.12, 0.10, 1e-3),
            ],
            gravity_m_s2: [0.0, 0.0],
            coulomb_velocity_rad_s: 0.01,
        }
    }
}

impl ArmConfig {
    /// Standard gravity, m/s^2.
    pub const G0: f64 = 9.81;

    /// The default arm in a vertical plane with the insertion pointing down: gravity
    /// `(9.81, 0)` m/s^2 along the base x axis, the insertion direction.
    pub fn vertical() -> Self {
        Self {
            gravity_m_s2: [Self::G0, 0.0],
            ..Self::default()
        }
    }

    /// The same arm with all joint friction removed.
    pub fn frictionless(mut self) -> Self {
        for l in &mut self.links {
            l.viscous_n_m_s = 0.0;
            l.coulomb_n_m = 0.0;
        }
        self
    }
}

/// A planar serial arm with `N` revolute joints, implementing the kinematics
/// ([`Robot<N, 2>`]) and the true dynamics ([`Dynamics<N>`]) of (57).
///
/// It keeps the sines and cosines of the last joint position it was asked about, so that
/// the models of one state share them (the same values bit for bit); that memo makes it
/// `Send` but not `Sync`: give each thread its own arm (it is `Clone`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "ArmConfig", into = "ArmConfig")]
pub struct PlanarArm<const N: usize> {
    links: [Link; N],
    gravity: Vector2<f64>,
    coulomb_velocity: f64,
    /// `K_jk` of the module docs (inertias on the diagonal).
    k: SMatrix<f64, N, N>,
    /// `w_j = m_j c_j + l_j sum_{i>j} m_i` (first moment of mass carried by link `j`).
    w: [f64; N],
    /// The link angles' cosines and sines at the last `q` asked about: the models a plant
    /// or control step evaluates at one state (`M`, `C`, `G`, the end, `J`, `J-dot`) take the
    /// `N` sines and cosines once (evaluated afresh they were a fifth of the matrix's time).
    trig: LastValue<N, [(f64, f64); N]>,
}

/// The 4-DOF arm of the simulations.
pub type Arm4 = PlanarArm<4>;

impl<const N: usize> TryFrom<ArmConfig> for PlanarArm<N> {
    type Error = PlantError;
    fn try_from(c: ArmConfig) -> Result<Self> {
        Self::new(&c)
    }
}

impl<const N: usize> From<PlanarArm<N>> for ArmConfig {
    fn from(a: PlanarArm<N>) -> Self {
        a.config()
    }
}

impl Default for PlanarArm<4> {
    /// The arm of [`ArmConfig::default`].
    fn default() -> Self {
        // The default config is valid by construction (checked by a test); rebuild the
        // precomputed terms without the fallible path.
        let c = ArmConfig::default();
        let links = [c.links[0], c.links[1], c.links[2], c.links[3]];
        Self::from_links(
            links,
            Vector2::new(c.gravity_m_s2[0], c.gravity_m_s2[1]),
            0.01,
        )
    }
}

impl<const N: usize> PlanarArm<N> {
    /// Builds and validates the arm.
    ///
    /// # Errors
    /// [`PlantError::WrongLength`] unless there are exactly `N >= 1` links;
    /// [`PlantError::InvalidConfig`] naming e.g. `arm.links[2].mass_kg` when a length or mass
    /// is not positive, an inertia or friction is negative, a centre of mass lies outside
    /// `[0, length]`, or a value is not finite.
    pub fn new(config: &ArmConfig) -> Result<Self> {
        if N == 0 || config.links.len() != N {
            return Err(PlantError::WrongLength {
                field: "arm.links".into(),
                expected: N,
                got: config.links.len(),
            });
        }
        for (i, l) in config.links.iter().enumerate() {
            let f = |name: &str| format!("arm.links[{i}].{name}");
            positive(&f("length_m"), l.length_m)?;
            positive(&f("mass_kg"), l.mass_kg)?;
            non_negative(&f("com_m"), l.com_m)?;
            if l.com_m > l.length_m {
                return Err(PlantError::InvalidConfig {
                    field: f("com_m"),
                    value: l.com_m,
                    requirement: "the centre of mass must lie on the link, in [0, length_m]",
                });
            }
            non_negative(&f("inertia_kg_m2"), l.inertia_kg_m2)?;
            non_negative(&f("viscous_n_m_s"), l.viscous_n_m_s)?;
            non_negative(&f("coulomb_n_m"), l.coulomb_n_m)?;
        }
        finite("arm.gravity_m_s2[0]", config.gravity_m_s2[0])?;
        finite("arm.gravity_m_s2[1]", config.gravity_m_s2[1])?;
        positive("arm.coulomb_velocity_rad_s", config.coulomb_velocity_rad_s)?;
        let links: [Link; N] = core::array::from_fn(|i| config.links[i]);
        Ok(Self::from_links(
            links,
            Vector2::new(config.gravity_m_s2[0], config.gravity_m_s2[1]),
            config.coulomb_velocity_rad_s,
        ))
    }

    fn from_links(links: [Link; N], gravity: Vector2<f64>, coulomb_velocity: f64) -> Self {
        // Mass outboard of link j: sum_{i>j} m_i.
        let mut outboard = [0.0; N];
        let mut acc = 0.0;
        for j in (0..N).rev() {
            outboard[j] = acc;
            acc += links[j].mass_kg;
        }
        let w: [f64; N] = core::array::from_fn(|j| {
            links[j].mass_kg * links[j].com_m + links[j].length_m * outboard[j]
        });
        let mut k = SMatrix::<f64, N, N>::zeros();
        for j in 0..N {
            let lj = &links[j];
            k[(j, j)] = lj.mass_kg * lj.com_m * lj.com_m
                + lj.inertia_kg_m2
                + lj.length_m * lj.length_m * outboard[j];
            for kk in (j + 1)..N {
                let v = lj.length_m * w[kk];
                k[(j, kk)] = v;
                k[(kk, j)] = v;
            }
        }
        Self {
            links,
            gravity,
            coulomb_velocity,
            k,
            w,
            trig: LastValue::default(),
        }
    }

    /// The parameters back as a config (what `--describe` of the `dynamics` example prints).
    pub fn config(&self) -> ArmConfig {
        ArmConfig {
            links: self.links.to_vec(),
            gravity_m_s2: [self.gravity[0], self.gravity[1]],
            coulomb_velocity_rad_s: self.coulomb_velocity,
        }
    }

    /// The links, base first.
    pub fn links(&self) -> &[Link; N] {
        &self.links
    }

    /// Gravity acceleration in the base frame, m/s^2.
    pub fn gravity_vector(&self) -> Vector2<f64> {
        self.gravity
    }

    /// Total length (the reach when stretched), m.
    pub fn reach(&self) -> f64 {
        self.links.iter().map(|l| l.length_m).sum()
    }

    /// `(cos theta_j, sin theta_j)` of the absolute link angles `theta_j = q_0 + ... + q_j`,
    /// from the memo when `q` is the last one asked about (bit for bit).
    #[inline]
    fn absolute(&self, q: &SVector<f64, N>) -> [(f64, f64); N] {
        self.trig.get_or(core::array::from_fn(|j| q[j]), || {
            let mut th = 0.0;
            core::array::from_fn(|j| {
                th += q[j];
                let (s, c) = th.sin_cos();
                (c, s)
            })
        })
    }

    /// Absolute angular velocities `theta'_j = q'_0 + ... + q'_j`.
    #[inline]
    fn absolute_rates(qd: &SVector<f64, N>) -> [f64; N] {
        let mut acc = 0.0;
        core::array::from_fn(|j| {
            acc += qd[j];
            acc
        })
    }

    /// `S^T A S` for an `N x N` matrix given in absolute coordinates: entry `(a, b)` is the
    /// sum of `A_jk` over `j >= a`, `k >= b`.
    #[inline]
    fn to_joint(a: &SMatrix<f64, N, N>) -> SMatrix<f64, N, N> {
        let mut r = *a;
        // Suffix sums along columns, then along rows.
        for j in 0..N {
            for b in (0..N.saturating_sub(1)).rev() {
                r[(j, b)] += r[(j, b + 1)];
            }
        }
        for a in (0..N.saturating_sub(1)).rev() {
            for b in 0..N {
                r[(a, b)] += r[(a + 1, b)];
            }
        }
        r
    }

    /// `S^T v` for a vector in absolute coordinates: suffix sums.
    #[inline]
    fn vec_to_joint(mut v: SVector<f64, N>) -> SVector<f64, N> {
        for a in (0..N.saturating_sub(1)).rev() {
            v[a] += v[a + 1];
        }
        v
    }

    /// The position of every joint (base first) and of the tool tip, in the base frame.
    pub fn joint_positions(&self, q: &SVector<f64, N>) -> Vec<Vector2<f64>> {
        let cs = self.absolute(q);
        let mut p = Vector2::zeros();
        let mut out = Vec::with_capacity(N + 1);
        out.push(p);
        for (c, l) in cs.iter().zip(&self.links) {
            p += Vector2::new(c.0, c.1) * l.length_m;
            out.push(p);
        }
        out
    }

    /// Potential energy `V(q) = -sum_i m_i g . p_ci`, J (zero in a horizontal plane).
    pub fn potential_energy(&self, q: &SVector<f64, N>) -> f64 {
        if self.gravity == Vector2::zeros() {
            return 0.0;
        }
        let cs = self.absolute(q);
        let mut v = 0.0;
        for (c, w) in cs.iter().zip(&self.w) {
            v -= w * (self.gravity[0] * c.0 + self.gravity[1] * c.1);
        }
        v
    }

    /// Kinetic energy `1/2 q'^T M(q) q'`, J.
    pub fn kinetic_energy(&self, q: &SVector<f64, N>, qd: &SVector<f64, N>) -> f64 {
        0.5 * qd.dot(&(self.mass_matrix(q) * qd))
    }

    /// A joint posture with the tool tip at `tip`: links `2..N` lie along the absolute angle
    /// `tool_angle_rad` (0: pointing along the base x axis, the insertion direction) and the
    /// first two links solve the two-link inverse kinematics for the wrist, elbow bent
    /// clockwise (`elbow_up = false`, the elbow on the -y side) or anticlockwise.
    ///
    /// # Errors
    /// [`PlantError::Unreachable`] when `N < 2`, the wrist is out of the two-link reach, or the
    /// target is not finite.
    pub fn posture(
        &self,
        tip: &Vector2<f64>,
        tool_angle_rad: f64,
        elbow_up: bool,
    ) -> Result<SVector<f64, N>> {
        let unreachable = |reason| PlantError::Unreachable {
            x: tip[0],
            y: tip[1],
            reason,
        };
        if N < 2 {
            return Err(unreachable("the posture solver needs at least two joints"));
        }
        if !(tip[0].is_finite() && tip[1].is_finite() && tool_angle_rad.is_finite()) {
            return Err(unreachable("the target is not finite"));
        }
        let outer: f64 = self.links[2..].iter().map(|l| l.length_m).sum();
        let wrist = tip - Vector2::new(tool_angle_rad.cos(), tool_angle_rad.sin()) * outer;
        let (l1, l2) = (self.links[0].length_m, self.links[1].length_m);
        let r2 = wrist.norm_squared();
        let c2 = (r2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2);
        if !(-1.0..=1.0).contains(&c2) {
            return Err(unreachable(
                "the wrist lies outside the first two links' reach",
            ));
        }
        let mut q2 = c2.acos();
        if !elbow_up {
            q2 = -q2;
        }
        let q1 = wrist[1].atan2(wrist[0]) - (l2 * q2.sin()).atan2(l1 + l2 * q2.cos());
        let mut q = SVector::<f64, N>::zeros();
        q[0] = q1;
        q[1] = q2;
        if N > 2 {
            q[2] = tool_angle_rad - q1 - q2;
        }
        Ok(q)
    }
}

impl<const N: usize> Robot<N, 2> for PlanarArm<N> {
    /// Its own `M(q)`: the arm's description carries its links' masses and inertias.
    fn model_inertia(&self, q: &SVector<f64, N>) -> Option<SMatrix<f64, N, N>> {
        Some(Dynamics::mass_matrix(self, q))
    }

    /// `X_end = sum_j l_j (cos theta_j, sin theta_j)`.
    fn end_position(&self, q: &SVector<f64, N>) -> Vector2<f64> {
        let cs = self.absolute(q);
        let mut p = Vector2::zeros();
        for (c, l) in cs.iter().zip(&self.links) {
            p += Vector2::new(c.0, c.1) * l.length_m;
        }
        p
    }

    /// Column `k` is `sum_{j>=k} l_j (-sin theta_j, cos theta_j)`.
    fn jacobian(&self, q: &SVector<f64, N>) -> SMatrix<f64, 2, N> {
        let cs = self.absolute(q);
        let mut jac = SMatrix::<f64, 2, N>::zeros();
        let (mut x, mut y) = (0.0, 0.0);
        for k in (0..N).rev() {
            let l = self.links[k].length_m;
            x -= l * cs[k].1;
            y += l * cs[k].0;
            jac[(0, k)] = x;
            jac[(1, k)] = y;
        }
        jac
    }

    /// Column `k` is `-sum_{j>=k} l_j (cos theta_j, sin theta_j) theta'_j`.
    fn jacobian_dot(&self, q: &SVector<f64, N>, qd: &SVector<f64, N>) -> SMatrix<f64, 2, N> {
        let cs = self.absolute(q);
        let thd = Self::absolute_rates(qd);
        let mut jd = SMatrix::<f64, 2, N>::zeros();
        let (mut x, mut y) = (0.0, 0.0);
        for k in (0..N).rev() {
            let l = self.links[k].length_m * thd[k];
            x -= l * cs[k].0;
            y -= l * cs[k].1;
            jd[(0, k)] = x;
            jd[(1, k)] = y;
        }
        jd
    }

    /// `J q'`, computed without forming `J`.
    fn end_velocity(&self, q: &SVector<f64, N>, qd: &SVector<f64, N>) -> Vector2<f64> {
        let cs = self.absolute(q);
        let thd = Self::absolute_rates(qd);
        let mut v = Vector2::zeros();
        for j in 0..N {
            v += Vector2::new(-cs[j].1, cs[j].0) * (self.links[j].length_m * thd[j]);
        }
        v
    }
}

impl<const N: usize> Dynamics<N> for PlanarArm<N> {
    /// `M = S^T [K_jk cos(theta_j - theta_k)] S` (module docs).
    fn mass_matrix(&self, q: &SVector<f64, N>) -> SMatrix<f64, N, N> {
        let cs = self.absolute(q);
        let mut h = SMatrix::<f64, N, N>::zeros();
        for j in 0..N {
            h[(j, j)] = self.k[(j, j)];
            for k in (j + 1)..N {
                let v = self.k[(j, k)] * (cs[j].0 * cs[k].0 + cs[j].1 * cs[k].1);
                h[(j, k)] = v;
                h[(k, j)] = v;
            }
        }
        Self::to_joint(&h)
    }

    /// `C = S^T [K_jk sin(theta_j - theta_k) theta'_k] S`, from the Christoffel symbols of
    /// `H`, so that `M-dot - 2C` is skew-symmetric.
    fn coriolis_matrix(&self, q: &SVector<f64, N>, qd: &SVector<f64, N>) -> SMatrix<f64, N, N> {
        let cs = self.absolute(q);
        let thd = Self::absolute_rates(qd);
        let mut c = SMatrix::<f64, N, N>::zeros();
        for j in 0..N {
            for k in 0..N {
                if j != k {
                    let s = cs[j].1 * cs[k].0 - cs[j].0 * cs[k].1;
                    c[(j, k)] = self.k[(j, k)] * s * thd[k];
                }
            }
        }
        Self::to_joint(&c)
    }

    /// `C q' = S^T [sum_k K_jk sin(theta_j - theta_k) theta'_k^2]`.
    fn coriolis_torque(&self, q: &SVector<f64, N>, qd: &SVector<f64, N>) -> SVector<f64, N> {
        let cs = self.absolute(q);
        let thd = Self::absolute_rates(qd);
        let mut v = SVector::<f64, N>::zeros();
        for j in 0..N {
            let mut acc = 0.0;
            for k in 0..N {
                if j != k {
                    let s = cs[j].1 * cs[k].0 - cs[j].0 * cs[k].1;
                    acc += self.k[(j, k)] * s * thd[k] * thd[k];
                }
            }
            v[j] = acc;
        }
        Self::vec_to_joint(v)
    }

    /// `G = dV/dq = S^T [w_j (g_x sin theta_j - g_y cos theta_j)]`.
    fn gravity(&self, q: &SVector<f64, N>) -> SVector<f64, N> {
        if self.gravity == Vector2::zeros() {
            return SVector::zeros();
        }
        let cs = self.absolute(q);
        let v = SVector::<f64, N>::from_fn(|j, _| {
            self.w[j] * (self.gravity[0] * cs[j].1 - self.gravity[1] * cs[j].0)
        });
        Self::vec_to_joint(v)
    }

    /// `D_i = b_i q'_i + f_c,i tanh(q'_i / v_c)` (viscous plus smoothed Coulomb).
    fn friction(&self, _q: &SVector<f64, N>, qd: &SVector<f64, N>) -> SVector<f64, N> {
        SVector::<f64, N>::from_fn(|i, _| {
            let l = &self.links[i];
            let mut d = l.viscous_n_m_s * qd[i];
            if l.coulomb_n_m > 0.0 {
                d += l.coulomb_n_m * (qd[i] / self.coulomb_velocity).tanh();
            }
            d
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix4, Vector4};
    use proptest::prelude::*;

    fn arm() -> Arm4 {
        let mut c = ArmConfig {
            gravity_m_s2: [3.0, -9.0],
            ..ArmConfig::default()
        };
        c.links[1].coulomb_n_m = 0.01;
        Arm4::new(&c).unwrap()
    }

    /// Kinetic energy summed link by link from the velocities of the centres of mass: an
    /// independent computation of `1/2 q'^T M q'`.
    fn kinetic_by_links(a: &Arm4, q: &Vector4<f64>, qd: &Vector4<f64>) -> f64 {
        let (mut th, mut thd) = (0.0, 0.0);
        let mut v_joint = Vector2::zeros();
        let mut t = 0.0;
        for (j, l) in a.links().iter().enumerate() {
            th += q[j];
            thd += qd[j];
            let e_perp = Vector2::new(-th.sin(), th.cos());
            let v_com = v_joint + e_perp * (l.com_m * thd);
            t += 0.5 * l.mass_kg * v_com.norm_squared() + 0.5 * l.inertia_kg_m2 * thd * thd;
            v_joint += e_perp * (l.length_m * thd);
        }
        t
    }

    fn state() -> impl Strategy<Value = (Vector4<f64>, Vector4<f64>)> {
        (
            proptest::array::uniform4(-3.2f64..3.2),
            proptest::array::uniform4(-5.0f64..5.0),
        )
            .prop_map(|(q, qd)| (Vector4::from(q), Vector4::from(qd)))
    }

    #[test]
    fn default_config_is_valid_and_matches_default_arm() {
        let a = Arm4::new(&ArmConfig::default()).unwrap();
        assert_eq!(a, Arm4::default());
        assert!((a.reach() - 0.46).abs() < 1e-12);
    }

    #[test]
    fn stretched_arm_lies_along_x() {
        let a = arm();
        let q = Vector4::zeros();
        assert!((a.end_position(&q) - Vector2::new(0.46, 0.0)).norm() < 1e-15);
        let p = a.joint_positions(&Vector4::new(core::f64::consts::FRAC_PI_2, 0.0, 0.0, 0.0));
        assert!((p[1] - Vector2::new(0.0, 0.14)).norm() < 1e-12);
        assert!((p[4] - Vector2::new(0.0, 0.46)).norm() < 1e-12);
    }

    #[test]
    fn the_arm_model_carries_its_own_mass_matrix() {
        let a = Arm4::default();
        let q = Vector4::new(-0.5, 1.4, -1.1, 0.2);
        assert_eq!(a.model_inertia(&q), Some(a.mass_matrix(&q)));
    }

    #[test]
    fn mass_matrix_of_the_default_arm_is_of_the_order_of_m_bar() {
        let a = Arm4::default();
        for x in [0.30, 0.34, 0.40] {
            let q = a.posture(&Vector2::new(x, 0.0), 0.0, true).unwrap();
            let m = a.mass_matrix(&q);
            println!(
                "x = {x}: q = {:?}, diag M = {:?}",
                q.as_slice(),
                m.diagonal().as_slice()
            );
            for (i, lo, hi) in [
                (0, 3e-3, 2e-2),
                (1, 1e-3, 1e-2),
                (2, 1e-3, 3e-3),
                (3, 3e-4, 1e-3),
            ] {
                assert!(
                    (lo..hi).contains(&m[(i, i)]),
                    "x={x} M[{i}{i}]={}",
                    m[(i, i)]
                );
            }
        }
    }

    #[test]
    fn posture_reaches_the_target_with_the_tool_aligned() {
        let a = Arm4::default();
        for (x, y, ang, up) in [
            (0.32, 0.0, 0.0, true),
            (0.38, 0.01, 0.1, false),
            (0.2, -0.1, -0.3, true),
        ] {
            let q = a.posture(&Vector2::new(x, y), ang, up).unwrap();
            assert!((a.end_position(&q) - Vector2::new(x, y)).norm() < 1e-12);
            assert!((q.sum() - ang).abs() < 1e-12, "the tool's absolute angle");
            assert_eq!(q[1] > 0.0, up);
        }
        assert!(matches!(
            a.posture(&Vector2::new(0.9, 0.0), 0.0, true),
            Err(PlantError::Unreachable { .. })
        ));
        assert!(a.posture(&Vector2::new(f64::NAN, 0.0), 0.0, true).is_err());
    }

    #[test]
    fn bad_arm_configs_name_the_field() {
        let mut c = ArmConfig::default();
        c.links[2].mass_kg = -0.1;
        let e = Arm4::new(&c).unwrap_err();
        assert!(
            matches!(e, PlantError::InvalidConfig { ref field, value, .. } if field == "arm.links[2].mass_kg" && value == -0.1),
            "{e}"
        );
        let mut c = ArmConfig::default();
        c.links[0].com_m = 0.5;
        assert!(
            matches!(Arm4::new(&c), Err(PlantError::InvalidConfig { ref field, .. }) if field == "arm.links[0].com_m")
        );
        let mut c = ArmConfig::default();
        c.links[3].inertia_kg_m2 = f64::NAN;
        assert!(Arm4::new(&c).is_err());
        let mut c = ArmConfig::default();
        c.links[1].length_m = 0.0;
        assert!(Arm4::new(&c).is_err());
        let mut c = ArmConfig::default();
        c.gravity_m_s2[1] = f64::INFINITY;
        assert!(Arm4::new(&c).is_err());
        let c = ArmConfig::default();
        assert!(matches!(
            PlanarArm::<3>::new(&c),
            Err(PlantError::WrongLength {
                expected: 3,
                got: 4,
                ..
            })
        ));
        // Through serde.
        let json = r#"{"links":[{"length_m":0.1,"mass_kg":-1,"com_m":0.05,"inertia_kg_m2":0}]}"#;
        let e = serde_json::from_str::<PlanarArm<1>>(json)
            .unwrap_err()
            .to_string();
        assert!(e.contains("arm.links[0].mass_kg"), "{e}");
        assert!(serde_json::from_str::<ArmConfig>(r#"{"gravity": [0, 0]}"#).is_err());
        let back: Arm4 = serde_json::from_str(&serde_json::to_string(&arm()).unwrap()).unwrap();
        let q = Vector4::new(0.1, 0.2, 0.3, 0.4);
        assert!((back.mass_matrix(&q) - arm().mass_matrix(&q)).amax() < 1e-15);
    }

    #[test]
    fn one_link_pendulum_closed_form() {
        let c = ArmConfig {
            links: vec![Link::rod(0.2, 0.5, 0.0)],
            gravity_m_s2: [0.0, -9.81],
            coulomb_velocity_rad_s: 0.01,
        };
        let a = PlanarArm::<1>::new(&c).unwrap();
        let q = nalgebra::Vector1::new(0.3);
        let m = a.mass_matrix(&q)[(0, 0)];
        assert!((m - 0.5 * 0.04 / 3.0).abs() < 1e-15, "m l^2 / 3");
        let g = a.gravity(&q)[0];
        assert!((g - 0.5 * 9.81 * 0.1 * 0.3f64.cos()).abs() < 1e-14);
    }

    #[test]
    fn friction_opposes_motion() {
        let a = arm();
        let qd = Vector4::new(1.0, -2.0, 0.0, 0.5);
        let d = a.friction(&Vector4::zeros(), &qd);
        for i in 0..4 {
            assert!(d[i] * qd[i] >= 0.0);
        }
        assert!((d[1] - (-2e-3 - 0.01 * (200f64).tanh())).abs() < 1e-12);
    }

    /// Every model at `q`, evaluated on `a` (whose memo may hold another state).
    fn models(a: &Arm4, q: &Vector4<f64>, qd: &Vector4<f64>) -> Vec<f64> {
        let mut out = Vec::new();
        out.extend(a.mass_matrix(q).iter());
        out.extend(a.coriolis_matrix(q, qd).iter());
        out.extend(a.coriolis_torque(q, qd).iter());
        out.extend(a.gravity(q).iter());
        out.extend(a.end_position(q).iter());
        out.extend(a.end_velocity(q, qd).iter());
        out.extend(a.jacobian(q).iter());
        out.extend(a.jacobian_dot(q, qd).iter());
        out.push(a.potential_energy(q));
        out
    }

    #[test]
    fn the_trig_memo_answers_for_its_own_state_only() {
        // A vertical arm, so that gravity and the potential read the angles too.
        let a = Arm4::new(&ArmConfig::vertical()).unwrap();
        let qd = Vector4::new(0.3, -0.2, 0.1, 0.4);
        let states = [
            Vector4::new(0.1, 0.2, -0.3, 0.4),
            // Two units in the last place away: a memo keyed coarser would answer stale.
            Vector4::new(0.1, 0.2, -0.3, 0.4 + 1e-16),
            Vector4::new(0.0, 0.0, 0.0, 0.0),
            Vector4::new(0.1, 0.2, -0.3, 0.4),
        ];
        for q in &states {
            let fresh = models(&Arm4::new(&ArmConfig::vertical()).unwrap(), q, &qd);
            let memo = models(&a, q, &qd);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&memo), bits(&fresh), "at {q}");
        }
        // The memo is no part of the arm's equality.
        assert_eq!(a, Arm4::new(&ArmConfig::vertical()).unwrap());
    }

    proptest! {
        #[test]
        fn prop_the_memo_gives_a_fresh_arms_values((q, qd) in state(), (q2, qd2) in state()) {
            let a = arm();
            let _ = models(&a, &q2, &qd2);
            let bits = |v: Vec<f64>| v.into_iter().map(f64::to_bits).collect::<Vec<_>>();
            prop_assert_eq!(bits(models(&a, &q, &qd)), bits(models(&arm(), &q, &qd)));
        }

        #[test]
        fn prop_mass_matrix_is_spd_and_gives_the_kinetic_energy((q, qd) in state()) {
            let a = arm();
            let m = a.mass_matrix(&q);
            prop_assert!((m - m.transpose()).amax() < 1e-15);
            prop_assert!(m.cholesky().is_some());
            let ev = m.symmetric_eigenvalues();
            prop_assert!(ev.min() > 0.0);
            let t = 0.5 * qd.dot(&(m * qd));
            let t_ref = kinetic_by_links(&a, &q, &qd);
            prop_assert!((t - t_ref).abs() <= 1e-12 * (1.0 + t_ref), "{t} vs {t_ref}");
        }

        #[test]
        fn prop_m_dot_minus_two_c_is_skew((q, qd) in state()) {
            let a = arm();
            let h = 1e-6;
            let m_dot = (a.mass_matrix(&(q + qd * h)) - a.mass_matrix(&(q - qd * h))) / (2.0 * h);
            let n: Matrix4<f64> = m_dot - a.coriolis_matrix(&q, &qd) * 2.0;
            prop_assert!((n + n.transpose()).amax() < 1e-8, "{}", (n + n.transpose()).amax());
            // And C q' from the matrix equals the direct torque.
            let c1 = a.coriolis_matrix(&q, &qd) * qd;
            let c2 = a.coriolis_torque(&q, &qd);
            prop_assert!((c1 - c2).amax() < 1e-14);
        }

        #[test]
        fn prop_coriolis_matches_lagrange_equations((q, qd) in state()) {
            // C q' = M-dot q' - dT/dq (Lagrange), by finite differences of the kinetic energy.
            let a = arm();
            let h = 1e-6;
            let m_dot = (a.mass_matrix(&(q + qd * h)) - a.mass_matrix(&(q - qd * h))) / (2.0 * h);
            let mut dtdq = Vector4::zeros();
            for i in 0..4 {
                let mut e = Vector4::zeros();
                e[i] = h;
                dtdq[i] = (a.kinetic_energy(&(q + e), &qd) - a.kinetic_energy(&(q - e), &qd)) / (2.0 * h);
            }
            let c_ref = m_dot * qd - dtdq;
            let c = a.coriolis_torque(&q, &qd);
            prop_assert!((c - c_ref).amax() < 1e-7 * (1.0 + c_ref.amax()), "{c} vs {c_ref}");
        }

        #[test]
        fn prop_jacobian_and_its_derivative_match_finite_differences((q, qd) in state()) {
            let a = arm();
            let h = 1e-6;
            let j = a.jacobian(&q);
            for i in 0..4 {
                let mut e = Vector4::zeros();
                e[i] = h;
                let col = (a.end_position(&(q + e)) - a.end_position(&(q - e))) / (2.0 * h);
                prop_assert!((col - j.column(i)).amax() < 1e-9);
            }
            let jd_ref = (a.jacobian(&(q + qd * h)) - a.jacobian(&(q - qd * h))) / (2.0 * h);
            prop_assert!((a.jacobian_dot(&q, &qd) - jd_ref).amax() < 1e-7);
            prop_assert!((a.end_velocity(&q, &qd) - j * qd).amax() < 1e-14);
        }

        #[test]
        fn prop_gravity_is_the_gradient_of_the_potential((q, _qd) in state()) {
            let a = arm();
            let h = 1e-6;
            let g = a.gravity(&q);
            for i in 0..4 {
                let mut e = Vector4::zeros();
                e[i] = h;
                let d = (a.potential_energy(&(q + e)) - a.potential_energy(&(q - e))) / (2.0 * h);
                prop_assert!((d - g[i]).abs() < 1e-8, "{d} vs {}", g[i]);
            }
        }
    }
}
