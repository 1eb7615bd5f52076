//! The estimator's particles as a structure of arrays, and the loops over them.
//!
//! The particles of one update live in one buffer of `6 N` values, coordinate by coordinate
//! (`A1` of every particle, then `A2`, ...), so that a loop over particles reads each
//! coordinate contiguously in whole vectors ([`Dispatch`]). Every loop here computes, per
//! particle, exactly the floating-point operations of the per-particle code it replaces
//! ([`crate::sampling::affine_lower`], [`crate::particle::WallFrame`], the position and force
//! models, [`crate::weights::weight_exp`], [`crate::refit::normalise_and_refit`]) in the same
//! order, and sums over particles in [`crate::refit::LANES`] fixed partial sums as that code
//! does, so the results are bit-identical to it on every instruction set (tested in
//! `estimator.rs`).

use msp_types::{FeatureVector, Wall};
use nalgebra::{Matrix6, Vector6};
use rand::Rng;

use pulp::{Simd, WithSimd};

use crate::normal::{PAIRS_PER_BLOCK, ZigguratNormal, draw_words};
use crate::refit::LANES;

/// The instruction set the loops over particles run with: the best the CPU offers (AVX2 on
/// x86-64-v3 machines, else the baseline), chosen at run time by pulp. Every loop computes the
/// same operations in the same order on every path (no fused multiply-add, sums in particle
/// order), so the results do not depend on the path (tested).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Dispatch(pulp::Arch);

impl Dispatch {
    /// The best instruction set of this CPU.
    pub(crate) fn detect() -> Self {
        Self(pulp::Arch::new())
    }

    /// The baseline, one particle at a time (for the tests that compare the paths).
    #[cfg(test)]
    pub(crate) fn scalar() -> Self {
        Self(pulp::Arch::Scalar)
    }

    /// Runs `op` with this instruction set.
    #[inline(always)]
    pub(crate) fn run<Op: WithSimd>(self, op: Op) -> Op::Output {
        self.0.dispatch(op)
    }
}

/// The particles, coordinate-major: coordinate `j` of particle `k` is `values[j * n + k]`.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Particles {
    n: usize,
    values: Vec<f64>,
}

impl Particles {
    /// `n` particles at the origin.
    pub(crate) fn zeros(n: usize) -> Self {
        Self {
            n,
            values: vec![0.0; 6 * n],
        }
    }

    /// The number of particles.
    pub(crate) fn len(&self) -> usize {
        self.n
    }

    /// The six coordinate columns.
    #[inline]
    pub(crate) fn columns(&self) -> [&[f64]; 6] {
        let n = self.n;
        let v = &self.values[..6 * n];
        core::array::from_fn(|j| &v[j * n..(j + 1) * n])
    }

    /// The six coordinate columns, mutably.
    #[inline]
    pub(crate) fn columns_mut(&mut self) -> [&mut [f64]; 6] {
        let n = self.n;
        let (c0, rest) = self.values[..6 * n].split_at_mut(n);
        let (c1, rest) = rest.split_at_mut(n);
        let (c2, rest) = rest.split_at_mut(n);
        let (c3, rest) = rest.split_at_mut(n);
        let (c4, c5) = rest.split_at_mut(n);
        [c0, c1, c2, c3, c4, c5]
    }

    /// Particle `k` as a feature vector.
    #[inline]
    pub(crate) fn get(&self, k: usize) -> FeatureVector {
        let n = self.n;
        FeatureVector::from_fn(|j, _| self.values[j * n + k])
    }

    /// Writes every particle into `out` (cleared first; no allocation when its capacity is
    /// at least `n`).
    pub(crate) fn write_to(&self, out: &mut Vec<FeatureVector>) {
        out.clear();
        out.extend((0..self.n).map(|k| self.get(k)));
    }

    /// The particles `zs`, coordinate-major (the inverse of [`Particles::write_to`], for the
    /// tests that compare the loops with the per-particle code).
    #[cfg(test)]
    pub(crate) fn from_vectors(zs: &[FeatureVector]) -> Self {
        let mut particles = Self::zeros(zs.len());
        for (j, col) in particles.columns_mut().into_iter().enumerate() {
            for (c, z) in col.iter_mut().zip(zs) {
                *c = z[j];
            }
        }
        particles
    }
}

/// The buffers of one block of exact draws: its random words and its normals,
/// coordinate-major. Kept between updates (in the estimator, allocated once), so that a draw
/// neither clears nor allocates them.
#[derive(Debug)]
pub(crate) struct DrawBlock {
    words: [[u8; 8]; 3 * PAIRS_PER_BLOCK],
    normals: [[f64; PAIRS_PER_BLOCK]; 6],
}

impl DrawBlock {
    /// Zeroed buffers, on the heap.
    pub(crate) fn new() -> Box<Self> {
        Box::new(Self {
            words: [[0; 8]; 3 * PAIRS_PER_BLOCK],
            normals: [[0.0; PAIRS_PER_BLOCK]; 6],
        })
    }
}

/// Exact draws `z = mu + L u`, `u ~ N(0, I)`, for every particle of `z`, drawing from `rng`
/// in exactly the order of [`crate::sampling::draw_exact`]: per block of [`PAIRS_PER_BLOCK`]
/// particles their three words each by one `fill_bytes`, then what the block's rare slow
/// paths take; each block is mapped (the operations of [`crate::sampling::affine_lower`],
/// `z_i = mu_i + L_i0 u_0 + ... + L_ii u_i` summed left to right, the lower triangle of
/// `lower` read) while its normals are in the cache (the 3 KB of `block`), so that they never
/// go through a buffer of every particle's.
pub(crate) fn draw_exact<R: Rng + ?Sized>(
    simd: Dispatch,
    mean: &Vector6<f64>,
    lower: &Matrix6<f64>,
    rng: &mut R,
    block: &mut DrawBlock,
    z: &mut Particles,
) {
    simd.run(DrawExact {
        mean,
        lower,
        rng,
        block,
        z,
    });
}

struct DrawExact<'a, R: ?Sized> {
    mean: &'a Vector6<f64>,
    lower: &'a Matrix6<f64>,
    rng: &'a mut R,
    block: &'a mut DrawBlock,
    z: &'a mut Particles,
}

impl<R: Rng + ?Sized> WithSimd for DrawExact<'_, R> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, s: S) {
        let Self {
            mean,
            lower,
            rng,
            block,
            z,
        } = self;
        let n = z.len();
        let mut z = z.columns_mut();
        let t = crate::normal::tables();
        let DrawBlock { words, normals: u } = block;
        let mut start = 0;
        while start < n {
            let len = PAIRS_PER_BLOCK.min(n - start);
            let words = draw_words(rng, words, 3 * len);
            let (words, _) = words.as_chunks::<3>();
            let [u0, u1, u2, u3, u4, u5] = &mut *u;
            for (k, w) in words.iter().enumerate() {
                (u0[k], u1[k]) = ZigguratNormal::pair(t, u64::from_le_bytes(w[0]), rng);
                (u2[k], u3[k]) = ZigguratNormal::pair(t, u64::from_le_bytes(w[1]), rng);
                (u4[k], u5[k]) = ZigguratNormal::pair(t, u64::from_le_bytes(w[2]), rng);
            }
            let block = u.each_ref().map(|c| &c[..len]);
            map_block(s, mean, lower, block, &mut z, start);
            start += len;
        }
    }
}

/// `z = mu + L u` for the particles `start ..` of the columns `z`, `u` one column per
/// coordinate: whole vectors of `S`, then the remainder one particle at a time with the same
/// lane function ([`map_lanes`]).
#[inline(always)]
pub(crate) fn map_block<S: Simd>(
    s: S,
    mean: &Vector6<f64>,
    lower: &Matrix6<f64>,
    u: [&[f64]; 6],
    z: &mut [&mut [f64]; 6],
    start: usize,
) {
    let len = u[0].len();
    let split = u.map(|c| S::as_simd_f64s(&c[..len]));
    let (u_head, u_tail) = (split.map(|c| c.0), split.map(|c| c.1));
    let [z0, z1, z2, z3, z4, z5] = z;
    let (z0h, z0t) = S::as_mut_simd_f64s(&mut z0[start..start + len]);
    let (z1h, z1t) = S::as_mut_simd_f64s(&mut z1[start..start + len]);
    let (z2h, z2t) = S::as_mut_simd_f64s(&mut z2[start..start + len]);
    let (z3h, z3t) = S::as_mut_simd_f64s(&mut z3[start..start + len]);
    let (z4h, z4t) = S::as_mut_simd_f64s(&mut z4[start..start + len]);
    let (z5h, z5t) = S::as_mut_simd_f64s(&mut z5[start..start + len]);
    for k in 0..z0h.len() {
        let v: [S::f64s; 6] = core::array::from_fn(|j| u_head[j][k]);
        let z = map_lanes(s, mean, lower, v);
        (z0h[k], z1h[k], z2h[k], z3h[k], z4h[k], z5h[k]) = (z[0], z[1], z[2], z[3], z[4], z[5]);
    }
    let scalar = pulp::Scalar::new();
    for k in 0..z0t.len() {
        let v: [f64; 6] = core::array::from_fn(|j| u_tail[j][k]);
        let z = map_lanes(scalar, mean, lower, v);
        (z0t[k], z1t[k], z2t[k], z3t[k], z4t[k], z5t[k]) = (z[0], z[1], z[2], z[3], z[4], z[5]);
    }
}

/// `z = mu + L u` on one vector of particles.
#[inline(always)]
pub(crate) fn map_lanes<S: Simd>(
    s: S,
    mean: &Vector6<f64>,
    lower: &Matrix6<f64>,
    u: [S::f64s; 6],
) -> [S::f64s; 6] {
    let mut z = u;
    for (i, zi) in z.iter_mut().enumerate() {
        let mut acc = s.splat_f64s(mean[i]);
        for (j, &uj) in u.iter().enumerate().take(i + 1) {
            acc = s.add_f64s(acc, s.mul_f64s(s.splat_f64s(lower[(i, j)]), uj));
        }
        *zi = acc;
    }
    z
}

/// The position model of a wall contact, as [`crate::likelihood::WallResidual`] reads it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum WallModel {
    /// (7)-(8): `|X - P| + |X - B| - |PB|`.
    SumOfDistances,
    /// The perpendicular distance and the overshoot beyond the segment's ends.
    Perpendicular,
}

/// What the wall-contact loop needs: the wall, the measured end point, the position model
/// with its `1 / (2 sigma^2)` and offset, and the force's unit direction with the cone's
/// `cos theta_f` when the force has a reading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct WallContact {
    pub wall: Wall,
    pub x_end: [f64; 2],
    pub model: WallModel,
    pub inv_two_var: f64,
    pub offset: f64,
    pub force: Option<([f64; 2], f64)>,
}

/// The touch term of every particle for a wall contact: `log_out[k]` gets `0 + ln p(X_end |
/// z)` for a valid hole triangle and `-inf` otherwise; `cos_out[k]` the cosine between the
/// force and the particle's inward normal (`+inf` without a force reading or for an invalid
/// particle). A particle whose cosine is not at least `cos theta_f` lies outside the friction
/// cone: its force term needs an arc cosine, which the caller adds. Returns the largest
/// `log_out` (NaN never wins) and whether any particle lies outside the cone.
pub(crate) fn wall_touch(
    simd: Dispatch,
    contact: &WallContact,
    z: &Particles,
    log_out: &mut [f64],
    cos_out: &mut [f64],
) -> (f64, bool) {
    simd.run(WallTouch {
        contact,
        z,
        log_out,
        cos_out,
    })
}

struct WallTouch<'a> {
    contact: &'a WallContact,
    z: &'a Particles,
    log_out: &'a mut [f64],
    cos_out: &'a mut [f64],
}

impl WithSimd for WallTouch<'_> {
    type Output = (f64, bool);

    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) -> Self::Output {
        let Self {
            contact,
            z,
            log_out,
            cos_out,
        } = self;
        let has_force = contact.force.is_some();
        match (contact.wall, contact.model, has_force) {
            (Wall::Ab, WallModel::SumOfDistances, true) => {
                wall_touch_in::<S, true, true, true>(simd, contact, z, log_out, cos_out)
            }
            (Wall::Ab, WallModel::SumOfDistances, false) => {
                wall_touch_in::<S, true, true, false>(simd, contact, z, log_out, cos_out)
            }
            (Wall::Ab, WallModel::Perpendicular, true) => {
                wall_touch_in::<S, true, false, true>(simd, contact, z, log_out, cos_out)
            }
            (Wall::Ab, WallModel::Perpendicular, false) => {
                wall_touch_in::<S, true, false, false>(simd, contact, z, log_out, cos_out)
            }
            (Wall::Cb, WallModel::SumOfDistances, true) => {
                wall_touch_in::<S, false, true, true>(simd, contact, z, log_out, cos_out)
            }
            (Wall::Cb, WallModel::SumOfDistances, false) => {
                wall_touch_in::<S, false, true, false>(simd, contact, z, log_out, cos_out)
            }
            (Wall::Cb, WallModel::Perpendicular, true) => {
                wall_touch_in::<S, false, false, true>(simd, contact, z, log_out, cos_out)
            }
            (Wall::Cb, WallModel::Perpendicular, false) => {
                wall_touch_in::<S, false, false, false>(simd, contact, z, log_out, cos_out)
            }
        }
    }
}

/// [`wall_touch`] for one wall (`AB` or `CB`), one model (`SOD`: sum of distances, or the
/// perpendicular one) and with or without a force reading: whole vectors of `S`, then the
/// remainder one particle at a time with the same lane function.
#[inline(always)]
fn wall_touch_in<S: Simd, const AB: bool, const SOD: bool, const FORCE: bool>(
    simd: S,
    contact: &WallContact,
    z: &Particles,
    log_out: &mut [f64],
    cos_out: &mut [f64],
) -> (f64, bool) {
    let n = z.len();
    let cols = z.columns();
    let (heads, tails): ([&[S::f64s]; 6], [&[f64]; 6]) = {
        let split = cols.map(|c| S::as_simd_f64s(&c[..n]));
        (split.map(|s| s.0), split.map(|s| s.1))
    };
    let (log_head, log_tail) = S::as_mut_simd_f64s(&mut log_out[..n]);
    let (cos_head, cos_tail) = S::as_mut_simd_f64s(&mut cos_out[..n]);
    let c = contact;
    let cos_theta_f = c.force.map_or(f64::NEG_INFINITY, |(_, ct)| ct);
    let mut max = simd.splat_f64s(f64::NEG_INFINITY);
    let mut outside = false;
    let ct = simd.splat_f64s(cos_theta_f);
    for k in 0..log_head.len() {
        let p: [S::f64s; 6] = core::array::from_fn(|j| heads[j][k]);
        let (l, cos) = wall_lane::<S, AB, SOD, FORCE>(simd, c, p);
        log_head[k] = l;
        cos_head[k] = cos;
        max = simd.select_f64s(simd.greater_than_f64s(l, max), l, max);
        // Outside the cone: not `cos >= cos theta_f` (NaN too).
        let inside = simd.greater_than_or_equal_f64s(cos, ct);
        outside |= !all_true::<S>(simd, inside);
    }
    let mut max = simd.reduce_max_f64s(max);
    let scalar = pulp::Scalar::new();
    for k in 0..log_tail.len() {
        let p: [f64; 6] = core::array::from_fn(|j| tails[j][k]);
        let (l, cos) = wall_lane::<pulp::Scalar, AB, SOD, FORCE>(scalar, c, p);
        log_tail[k] = l;
        cos_tail[k] = cos;
        if l > max {
            max = l;
        }
        outside |= !inside_cone(cos, cos_theta_f);
    }
    (max, outside)
}

/// Whether a wall's force term is 0 without an arc cosine: `cos >= cos theta_f` (false for
/// NaN, which takes the slow path as in [`crate::likelihood::ForceCone`]).
#[inline(always)]
pub(crate) fn inside_cone(cos: f64, cos_theta_f: f64) -> bool {
    cos >= cos_theta_f
}

/// Whether every lane of `mask` is set.
#[inline(always)]
fn all_true<S: Simd>(simd: S, mask: S::m64s) -> bool {
    // first_true returns the lane count when no lane is set.
    simd.first_true_m64s(simd.not_m64s(mask)) == S::F64_LANES
}

/// One vector of particles `[A1, A2, B1, B2, C1, C2]` through [`WallFrame::of`] and the
/// position model (and the force's cosine): the floating-point operations of the
/// per-particle code, in its order.
///
/// [`WallFrame::of`]: crate::particle::WallFrame::of
#[inline(always)]
fn wall_lane<S: Simd, const AB: bool, const SOD: bool, const FORCE: bool>(
    s: S,
    c: &WallContact,
    p: [S::f64s; 6],
) -> (S::f64s, S::f64s) {
    let [a0, a1, b0, b1, c0, c1] = p;
    let valid = s.and_m64s(
        s.and_m64s(s.greater_than_f64s(b0, a0), s.greater_than_f64s(b0, c0)),
        s.and_m64s(s.greater_than_f64s(a1, b1), s.greater_than_f64s(b1, c1)),
    );
    let (r0, r1) = if AB { (a0, a1) } else { (c0, c1) };
    let d0 = s.sub_f64s(b0, r0);
    let d1 = s.sub_f64s(b1, r1);
    let length = s.sqrt_f64s(s.add_f64s(s.mul_f64s(d0, d0), s.mul_f64s(d1, d1)));
    let inv = s.div_f64s(s.splat_f64s(1.0), length);
    let al0 = s.mul_f64s(d0, inv);
    let al1 = s.mul_f64s(d1, inv);
    let (n0, n1) = if AB {
        (al1, s.neg_f64s(al0))
    } else {
        (s.neg_f64s(al1), al0)
    };
    let x0 = s.splat_f64s(c.x_end[0]);
    let x1 = s.splat_f64s(c.x_end[1]);
    let offset = s.splat_f64s(c.offset);
    let zero = s.splat_f64s(0.0);
    let squared = if SOD {
        // sum_of_distances_residual_in.
        let y0 = s.add_f64s(x0, s.mul_f64s(n0, offset));
        let y1 = s.add_f64s(x1, s.mul_f64s(n1, offset));
        let e0 = s.sub_f64s(y0, r0);
        let e1 = s.sub_f64s(y1, r1);
        let g0 = s.sub_f64s(y0, b0);
        let g1 = s.sub_f64s(y1, b1);
        let to_rim = s.sqrt_f64s(s.add_f64s(s.mul_f64s(e0, e0), s.mul_f64s(e1, e1)));
        let to_b = s.sqrt_f64s(s.add_f64s(s.mul_f64s(g0, g0), s.mul_f64s(g1, g1)));
        let r = s.sub_f64s(s.add_f64s(to_rim, to_b), length);
        s.mul_f64s(r, r)
    } else {
        // perpendicular_residuals_in.
        let v0 = s.sub_f64s(x0, r0);
        let v1 = s.sub_f64s(x1, r1);
        let along = s.add_f64s(s.mul_f64s(v0, al0), s.mul_f64s(v1, al1));
        let h = s.add_f64s(s.add_f64s(s.mul_f64s(v0, n0), s.mul_f64s(v1, n1)), offset);
        let before = s.neg_f64s(along);
        let beyond = s.sub_f64s(along, length);
        // `max(x, 0)` as f64::max reads it (NaN gives 0); the sign of a zero is squared away.
        let before = s.select_f64s(s.greater_than_f64s(before, zero), before, zero);
        let beyond = s.select_f64s(s.greater_than_f64s(beyond, zero), beyond, zero);
        let e = s.add_f64s(before, beyond);
        s.add_f64s(s.mul_f64s(h, h), s.mul_f64s(e, e))
    };
    let t = s.add_f64s(
        zero,
        s.mul_f64s(s.neg_f64s(squared), s.splat_f64s(c.inv_two_var)),
    );
    let log = s.select_f64s(valid, t, s.splat_f64s(f64::NEG_INFINITY));
    let cos = if FORCE {
        let [f0, f1] = c.force.map_or([0.0, 0.0], |(f, _)| f);
        let cos = s.add_f64s(
            s.mul_f64s(s.splat_f64s(f0), n0),
            s.mul_f64s(s.splat_f64s(f1), n1),
        );
        s.select_f64s(valid, cos, s.splat_f64s(f64::INFINITY))
    } else {
        s.splat_f64s(f64::INFINITY)
    };
    (log, cos)
}

/// The unnormalised weights of pass 1 of [`crate::refit::normalise_and_refit`]:
/// `weights[k] = exp(l_k - max)` by [`crate::weights::weight_exp`], exactly 0 below
/// [`crate::weights::NEGLIGIBLE_LOG_RATIO`] (and for NaN or `-inf`).
pub(crate) fn exp_weights(
    simd: Dispatch,
    log_weights: &[f64],
    max_log_weight: f64,
    weights: &mut [f64],
) {
    simd.run(ExpWeights {
        log_weights,
        max_log_weight,
        weights,
    });
}

struct ExpWeights<'a> {
    log_weights: &'a [f64],
    max_log_weight: f64,
    weights: &'a mut [f64],
}

impl WithSimd for ExpWeights<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, s: S) {
        let n = self.log_weights.len();
        let (l_head, l_tail) = S::as_simd_f64s(self.log_weights);
        let (w_head, w_tail) = S::as_mut_simd_f64s(&mut self.weights[..n]);
        let max = s.splat_f64s(self.max_log_weight);
        // Two vectors at a time: two independent chains of the exponential's steps in one
        // iteration keep the processor busy while each waits.
        let (w_pairs, w_rest) = w_head.as_chunks_mut::<2>();
        let (l_pairs, l_rest) = l_head.as_chunks::<2>();
        for (w, l) in w_pairs.iter_mut().zip(l_pairs) {
            let d0 = s.sub_f64s(l[0], max);
            let d1 = s.sub_f64s(l[1], max);
            *w = weight_lanes_n(s, [d0, d1]);
        }
        for (w, &l) in w_rest.iter_mut().zip(l_rest) {
            *w = weight_lanes(s, s.sub_f64s(l, max));
        }
        let scalar = pulp::Scalar::new();
        for (w, &l) in w_tail.iter_mut().zip(l_tail) {
            *w = weight_lanes(scalar, l - self.max_log_weight);
        }
    }
}

/// `exp(d)` for `d > NEGLIGIBLE_LOG_RATIO`, else 0 (NaN and `-inf` too), lane by lane:
/// [`exp_lanes_n`] behind the threshold.
#[inline(always)]
pub(crate) fn weight_lanes<S: Simd>(s: S, d: S::f64s) -> S::f64s {
    let [w] = weight_lanes_n(s, [d]);
    w
}

/// [`weight_lanes`] of `N` vectors, their operations interleaved (the same on each).
#[inline(always)]
fn weight_lanes_n<S: Simd, const N: usize>(s: S, d: [S::f64s; N]) -> [S::f64s; N] {
    let threshold = s.splat_f64s(crate::weights::NEGLIGIBLE_LOG_RATIO);
    let e = exp_lanes_n(s, d);
    let mut w = e;
    for i in 0..N {
        let keep = s.greater_than_f64s(d[i], threshold);
        w[i] = s.select_f64s(keep, e[i], s.splat_f64s(0.0));
    }
    w
}

/// `exp(d)` on `[-37, 0]` (the normalised log-weights), lane by lane, the same operations on
/// every instruction set: `d = k ln 2 + r` with `k = round(d / ln 2)` (by adding and
/// subtracting `1.5 * 2^52`) and Cody and Waite's two-part `ln 2`, `exp(r)` by its Taylor
/// series to `r^13 / 13!` (for `|r| <= ln 2 / 2` the next term is below `5e-18`) in Estrin's
/// scheme (the pairs `c_k + c_{k+1} r`, then `r^2`, `r^4`, `r^8`: a quarter of Horner's
/// dependent steps), times `2^k` built in the exponent bits. Within 2 ulp of the correctly
/// rounded value (tested against libm; `tools/weight_exp_accuracy.py` against a 120-bit
/// reference on 220 005 points: 0.6 % are 2 ulp from it, the exact value within 2.05 ulp,
/// where Horner's form stayed within 1.09); `exp(0) = 1` exactly.
/// Outside `[-37, 0]` the result is unspecified. `N` vectors at a time, step by step across
/// them (the same operations on each).
#[inline(always)]
fn exp_lanes_n<S: Simd, const N: usize>(s: S, d: [S::f64s; N]) -> [S::f64s; N] {
    /// `1.5 * 2^52`: adding it rounds to an integer in the low mantissa bits.
    const MAGIC: f64 = 6_755_399_441_055_744.0;
    /// `ln 2` in two parts; the first has 10 trailing zero bits, so `k * LN2_HI` is exact.
    const LN2_HI: f64 = 6.931_457_519_531_25e-1;
    const LN2_LO: f64 = 1.428_606_820_309_417_3e-6;
    /// `c_k = 1 / k!` for `k = 0` to 13, the Taylor coefficients.
    const C: [f64; 14] = [
        1.0,
        1.0,
        0.5,
        1.0 / 6.0,
        1.0 / 24.0,
        1.0 / 120.0,
        1.0 / 720.0,
        1.0 / 5_040.0,
        1.0 / 40_320.0,
        1.0 / 362_880.0,
        1.0 / 3_628_800.0,
        1.0 / 39_916_800.0,
        1.0 / 479_001_600.0,
        1.0 / 6_227_020_800.0,
    ];
    let mut t = d;
    let mut p = d;
    for i in 0..N {
        t[i] = s.add_f64s(
            s.mul_f64s(d[i], s.splat_f64s(core::f64::consts::LOG2_E)),
            s.splat_f64s(MAGIC),
        );
        let k = s.sub_f64s(t[i], s.splat_f64s(MAGIC));
        let r = s.sub_f64s(
            s.sub_f64s(d[i], s.mul_f64s(k, s.splat_f64s(LN2_HI))),
            s.mul_f64s(k, s.splat_f64s(LN2_LO)),
        );
        let r2 = s.mul_f64s(r, r);
        let r4 = s.mul_f64s(r2, r2);
        let r8 = s.mul_f64s(r4, r4);
        // q[m] = c_{2m} + c_{2m+1} r.
        let mut q = [r; 7];
        for (m, qm) in q.iter_mut().enumerate() {
            *qm = s.add_f64s(
                s.splat_f64s(C[2 * m]),
                s.mul_f64s(s.splat_f64s(C[2 * m + 1]), r),
            );
        }
        let s0 = s.add_f64s(q[0], s.mul_f64s(q[1], r2));
        let s1 = s.add_f64s(q[2], s.mul_f64s(q[3], r2));
        let s2 = s.add_f64s(q[4], s.mul_f64s(q[5], r2));
        let t0 = s.add_f64s(s0, s.mul_f64s(s1, r4));
        let t1 = s.add_f64s(s2, s.mul_f64s(q[6], r4));
        p[i] = s.add_f64s(t0, s.mul_f64s(t1, r8));
    }
    let mut out = d;
    for i in 0..N {
        // 2^k: (k + 1023) << 52, with k the integer in t's low bits (wrapping arithmetic).
        let k_bits = s.sub_u64s(s.transmute_u64s_f64s(t[i]), s.splat_u64s(MAGIC.to_bits()));
        let scale = s.mul_u64s(
            s.add_u64s(k_bits, s.splat_u64s(1023)),
            s.splat_u64s(1 << 52),
        );
        out[i] = s.mul_f64s(p[i], s.transmute_f64s_u64s(scale));
    }
    out
}

/// The sums of the refit, as [`crate::refit::normalise_and_refit`] forms them: pass 1 the sum
/// of the unnormalised weights `e` and `sum e z`; pass 2 (after `w = e / sum`, stored back in
/// `weights`) the lower triangle of `sum w (z - mu)(z - mu)^T` and `sum w^2`, `max w`.
pub(crate) struct RefitSums {
    /// `sum e`.
    pub sum: f64,
    /// The mean `(sum e z) / sum e`.
    pub mean: Vector6<f64>,
    /// The covariance, lower triangle mirrored.
    pub cov: Matrix6<f64>,
    /// `sum w^2`.
    pub sum_sq: f64,
    /// `max w`.
    pub max_weight: f64,
}

impl RefitSums {
    /// Whether every sum is finite.
    pub(crate) fn is_finite(&self) -> bool {
        // Without early exits (they are almost always finite): one pass of bitwise ands.
        let finite = |values: &[f64]| values.iter().fold(true, |all, v| all & v.is_finite());
        finite(&[self.sum, self.sum_sq, self.max_weight])
            & finite(self.mean.as_slice())
            & finite(self.cov.as_slice())
    }
}

/// See [`RefitSums`]; `weights` holds the unnormalised `e` on entry and the normalised `w` on
/// return. `masked` keeps every zero weight's particle out of the sums; unmasked, a zero
/// weight multiplies its particle's coordinates and deviations in, which adds exact zeros
/// where those are finite (the same sums bit for bit, without the masks' work) and NaN where
/// they are not, so a caller runs unmasked first and masked again (from the same `e`) when a
/// sum comes out non-finite ([`crate::refit::normalise_and_refit_soa`]).
pub(crate) fn refit_sums(
    simd: Dispatch,
    z: &Particles,
    weights: &mut [f64],
    masked: bool,
) -> RefitSums {
    simd.run(RefitSumsOp { z, weights, masked })
}

struct RefitSumsOp<'a> {
    z: &'a Particles,
    weights: &'a mut [f64],
    masked: bool,
}

impl WithSimd for RefitSumsOp<'_> {
    type Output = RefitSums;

    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) -> RefitSums {
        if S::F64_LANES > LANES || !LANES.is_multiple_of(S::F64_LANES) {
            // Wider vectors than the partial sums (not dispatched to today).
            return match self.masked {
                true => refit_sums_in::<_, true>(pulp::Scalar::new(), self.z, self.weights),
                false => refit_sums_in::<_, false>(pulp::Scalar::new(), self.z, self.weights),
            };
        }
        match self.masked {
            true => refit_sums_in::<S, true>(simd, self.z, self.weights),
            false => refit_sums_in::<S, false>(simd, self.z, self.weights),
        }
    }
}

/// A block of [`LANES`] particles of one quantity, in `LANES / S::F64_LANES` vectors.
type Block<S> = [<S as Simd>::f64s; LANES];

/// Block `b` of `col` (particles `LANES b ..`), padded with zeros past the end.
#[inline(always)]
fn load_block<S: Simd>(s: S, col: &[f64], b: usize) -> Block<S> {
    let g = LANES / S::F64_LANES;
    let mut out = [s.splat_f64s(0.0); LANES];
    let start = b * LANES;
    if start + LANES <= col.len() {
        let (v, _) = S::as_simd_f64s(&col[start..start + LANES]);
        out[..g].copy_from_slice(v);
    } else {
        let mut pad = [0.0; LANES];
        pad[..col.len() - start].copy_from_slice(&col[start..]);
        let (v, _) = S::as_simd_f64s(&pad);
        out[..g].copy_from_slice(v);
    }
    out
}

/// The partial sums of a block combined as [`crate::refit::combine_lanes`] does.
#[inline(always)]
fn reduce_block<S: Simd>(_s: S, acc: &Block<S>) -> f64 {
    let g = LANES / S::F64_LANES;
    let mut lanes = [0.0; LANES];
    let (v, _) = S::as_mut_simd_f64s(&mut lanes);
    v.copy_from_slice(&acc[..g]);
    crate::refit::combine_lanes(lanes)
}

/// Block `b` of pass 2 of [`refit_sums_in`]: the normalised weights `w = e / sum` (stored
/// back, and summed into `sum w^2` and `max w`) and the deviations `d = z - mean`; with
/// `MASKED`, 0 where the weight is not positive (so that a zero weight adds exactly 0 whatever
/// its particle), unmasked the deviation itself (a zero weight then adds exact zeros where it
/// is finite; see [`refit_sums`]).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn prepare_block<S: Simd, const MASKED: bool>(
    s: S,
    b: usize,
    weights: &mut [f64],
    cols: &[&[f64]; 6],
    inv_v: S::f64s,
    mean_v: &[S::f64s; 6],
    acc_sq: &mut Block<S>,
    acc_max: &mut Block<S>,
) -> (Block<S>, [Block<S>; 6]) {
    let g = LANES / S::F64_LANES;
    let n = weights.len();
    let zero = s.splat_f64s(0.0);
    let mut w = load_block(s, weights, b);
    let mut positive = [s.greater_than_f64s(zero, zero); LANES];
    for v in 0..g {
        positive[v] = s.greater_than_f64s(w[v], zero);
        w[v] = s.mul_f64s(w[v], inv_v);
        acc_sq[v] = s.add_f64s(acc_sq[v], s.mul_f64s(w[v], w[v]));
        acc_max[v] = s.select_f64s(s.greater_than_f64s(w[v], acc_max[v]), w[v], acc_max[v]);
    }
    let start = b * LANES;
    if start + LANES <= n {
        let (out, _) = S::as_mut_simd_f64s(&mut weights[start..start + LANES]);
        out.copy_from_slice(&w[..g]);
    } else {
        let mut lanes = [0.0; LANES];
        let (out, _) = S::as_mut_simd_f64s(&mut lanes);
        out.copy_from_slice(&w[..g]);
        weights[start..].copy_from_slice(&lanes[..n - start]);
    }
    let mut d = [[zero; LANES]; 6];
    for (j, dj) in d.iter_mut().enumerate() {
        let zj = load_block(s, cols[j], b);
        for v in 0..g {
            let dv = s.sub_f64s(zj[v], mean_v[j]);
            dj[v] = if MASKED {
                s.select_f64s(positive[v], dv, zero)
            } else {
                dv
            };
        }
    }
    (w, d)
}

/// Pass 1 of [`refit_sums_in`]: `sum e` and `sum e z` in [`LANES`] partial sums, a zero weight
/// masked out of `sum e z` (`MASKED`) or multiplied in.
#[inline(always)]
fn first_pass<S: Simd, const MASKED: bool>(
    s: S,
    weights: &[f64],
    cols: &[&[f64]; 6],
) -> (Block<S>, [Block<S>; 6]) {
    let g = LANES / S::F64_LANES;
    let zero = s.splat_f64s(0.0);
    let mut acc_e = [zero; LANES];
    let mut acc_z = [[zero; LANES]; 6];
    for b in 0..weights.len().div_ceil(LANES) {
        let e = load_block(s, weights, b);
        let mut positive = [s.greater_than_f64s(zero, zero); LANES];
        for v in 0..g {
            if MASKED {
                positive[v] = s.greater_than_f64s(e[v], zero);
            }
            acc_e[v] = s.add_f64s(acc_e[v], e[v]);
        }
        for (acc, col) in acc_z.iter_mut().zip(cols) {
            let zj = load_block(s, col, b);
            for v in 0..g {
                let ez = s.mul_f64s(zj[v], e[v]);
                let ez = if MASKED {
                    s.select_f64s(positive[v], ez, zero)
                } else {
                    ez
                };
                acc[v] = s.add_f64s(acc[v], ez);
            }
        }
    }
    (acc_e, acc_z)
}

/// Pass 2 of [`refit_sums_in`] (see [`prepare_block`] for `MASKED`): the normalised weights
/// stored back, `sum w^2`, `max w` and the lower triangle of `sum w d d^T`.
#[inline(always)]
#[allow(clippy::type_complexity)]
fn second_pass<S: Simd, const MASKED: bool>(
    s: S,
    weights: &mut [f64],
    cols: &[&[f64]; 6],
    inv: f64,
    mean: &[f64; 6],
) -> (Block<S>, Block<S>, [[Block<S>; 6]; 6]) {
    let g = LANES / S::F64_LANES;
    let zero = s.splat_f64s(0.0);
    let blocks = weights.len().div_ceil(LANES);
    let inv_v = s.splat_f64s(inv);
    let mut mean_v = [zero; 6];
    for (v, &m) in mean_v.iter_mut().zip(mean) {
        *v = s.splat_f64s(m);
    }
    let mut acc_sq = [zero; LANES];
    let mut acc_max = [zero; LANES];
    let mut acc_cov = [[[zero; LANES]; 6]; 6];
    // (A macro, not a closure: a closure in a dispatched loop may be compiled out of line,
    // without the loop's instruction set.)
    macro_rules! prepare {
        ($b:expr) => {
            prepare_block::<S, MASKED>(
                s,
                $b,
                weights,
                cols,
                inv_v,
                &mean_v,
                &mut acc_sq,
                &mut acc_max,
            )
        };
    }
    // The 21 products of the lower triangle, written out so that every accumulator has a
    // constant place; two blocks at a time where there are two (each accumulator loaded and
    // stored once for both, its two additions in block order, as one block at a time would
    // do them).
    macro_rules! one {
        ($v:ident, $w:ident, $d:ident; $j:literal: $($i:literal)*) => {{
            let wd = s.mul_f64s($w[$v], $d[$j][$v]);
            $(acc_cov[$j][$i][$v] = s.add_f64s(acc_cov[$j][$i][$v], s.mul_f64s(wd, $d[$i][$v]));)*
        }};
    }
    macro_rules! two {
        ($v:ident, $w0:ident, $d0:ident, $w1:ident, $d1:ident; $j:literal: $($i:literal)*) => {{
            let wd0 = s.mul_f64s($w0[$v], $d0[$j][$v]);
            let wd1 = s.mul_f64s($w1[$v], $d1[$j][$v]);
            $(
                let acc = s.add_f64s(acc_cov[$j][$i][$v], s.mul_f64s(wd0, $d0[$i][$v]));
                acc_cov[$j][$i][$v] = s.add_f64s(acc, s.mul_f64s(wd1, $d1[$i][$v]));
            )*
        }};
    }
    let mut b = 0;
    while b + 1 < blocks {
        let (w0, d0) = prepare!(b);
        let (w1, d1) = prepare!(b + 1);
        for v in 0..g {
            two!(v, w0, d0, w1, d1; 0: 0 1 2 3 4 5);
            two!(v, w0, d0, w1, d1; 1: 1 2 3 4 5);
            two!(v, w0, d0, w1, d1; 2: 2 3 4 5);
            two!(v, w0, d0, w1, d1; 3: 3 4 5);
            two!(v, w0, d0, w1, d1; 4: 4 5);
            two!(v, w0, d0, w1, d1; 5: 5);
        }
        b += 2;
    }
    if b < blocks {
        let (w0, d0) = prepare!(b);
        for v in 0..g {
            one!(v, w0, d0; 0: 0 1 2 3 4 5);
            one!(v, w0, d0; 1: 1 2 3 4 5);
            one!(v, w0, d0; 2: 2 3 4 5);
            one!(v, w0, d0; 3: 3 4 5);
            one!(v, w0, d0; 4: 4 5);
            one!(v, w0, d0; 5: 5);
        }
    }
    (acc_sq, acc_max, acc_cov)
}

/// The refit's sums over every particle, [`LANES`] at a time: particle `k` in partial sum
/// `k % LANES` (a zero weight adds exactly nothing, so this is the order of
/// [`crate::refit::normalise_and_refit`] over its positive weights), the partial sums combined
/// as `(s0 + s1) + (s2 + s3)`. The last block is padded with zero weights and coordinates.
#[inline(always)]
fn refit_sums_in<S: Simd, const MASKED: bool>(
    s: S,
    z: &Particles,
    weights: &mut [f64],
) -> RefitSums {
    let n = z.len();
    let cols = z.columns();
    let cols: [&[f64]; 6] = core::array::from_fn(|j| &cols[j][..n]);
    let weights = &mut weights[..n];
    let g = LANES / S::F64_LANES;
    // Pass 1: sum e and sum e z.
    let (acc_e, acc_z) = first_pass::<S, MASKED>(s, weights, &cols);
    let sum = reduce_block(s, &acc_e);
    let inv = 1.0 / sum;
    let mut mean = [0.0; 6];
    for (m, acc) in mean.iter_mut().zip(&acc_z) {
        *m = reduce_block(s, acc) * inv;
    }
    // Pass 2: w = e / sum, then sum w^2, max w and the lower triangle of sum w d d^T.
    let (acc_sq, acc_max, acc_cov) = second_pass::<S, MASKED>(s, weights, &cols, inv, &mean);
    let sum_sq = reduce_block(s, &acc_sq);
    let max_weight = {
        let mut lanes = [0.0; LANES];
        let (v, _) = S::as_mut_simd_f64s(&mut lanes);
        v.copy_from_slice(&acc_max[..g]);
        lanes.iter().fold(0.0f64, |m, &x| m.max(x))
    };
    let mut lower = [[0.0; 6]; 6];
    for j in 0..6 {
        for i in j..6 {
            lower[j][i] = reduce_block(s, &acc_cov[j][i]);
        }
    }
    let cov = Matrix6::from_fn(|i, j| if i >= j { lower[j][i] } else { lower[i][j] });
    RefitSums {
        sum,
        mean: Vector6::from(mean),
        cov,
        sum_sq,
        max_weight,
    }
}
