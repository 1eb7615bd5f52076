//! The Gaussian refit (12)-(15) of the weighted particles.
//!
//! (13) `mu_z0 = sum_i w_i z_i`; (14)-(15) `Sigma = A A^T` with columns
//! `A_i = sqrt(w_i) (z_i - mu)`, i.e. `Sigma = sum_i w_i (z_i - mu)(z_i - mu)^T`. The
//! covariance is centred on the weighted mean `mu_z0` of (13) (the brief's reading of (15):
//! consistent moments; the corrected mean arrives only after msp-correct). It is computed in
//! two passes (mean, then centred products) so that coordinates of about 0.08 m do not cancel
//! spreads of micrometres.
//!
//! The result is kept symmetric positive definite by a floor on its spread: every eigenvalue
//! below `floor_std^2` is raised to `floor_std^2` (so no direction is narrower than
//! `floor_std`), the others are left alone. With few particles carrying weight (down to one)
//! the refit is still a valid belief: the floor is then the whole covariance.

use msp_types::error::check_positive;
use nalgebra::{SMatrix, SVector};

use crate::error::Result;

/// The weighted mean (13) of `particles` with normalised `weights` (extra items of the longer
/// slice are ignored).
pub fn weighted_mean<const K: usize>(
    particles: &[SVector<f64, K>],
    weights: &[f64],
) -> SVector<f64, K> {
    let mut mean = SVector::<f64, K>::zeros();
    for (z, &w) in particles.iter().zip(weights) {
        if w > 0.0 {
            mean.axpy(w, z, 1.0);
        }
    }
    mean
}

/// The weighted covariance (14)-(15) about `mean`: `sum_i w_i (z_i - mean)(z_i - mean)^T`,
/// exactly symmetric.
pub fn weighted_covariance<const K: usize>(
    particles: &[SVector<f64, K>],
    weights: &[f64],
    mean: &SVector<f64, K>,
) -> SMatrix<f64, K, K> {
    let mut cov = SMatrix::<f64, K, K>::zeros();
    for (z, &w) in particles.iter().zip(weights) {
        if w > 0.0 {
            let d = z - mean;
            // Lower triangle only, mirrored below.
            for j in 0..K {
                let wd = w * d[j];
                for i in j..K {
                    cov[(i, j)] += wd * d[i];
                }
            }
        }
    }
    for j in 0..K {
        for i in (j + 1)..K {
            cov[(j, i)] = cov[(i, j)];
        }
    }
    cov
}

/// Raises every eigenvalue of the symmetric `cov` below `floor_std^2` to `floor_std^2`; the
/// result is symmetric positive definite. When `cov - floor_std^2 I` already has a Cholesky
/// factor (every eigenvalue above the floor) `cov` is returned as it is, without an
/// eigen-decomposition. Non-finite input is returned unchanged (the caller's validation
/// reports it).
///
/// # Errors
/// `OutOfRange`/`NonFinite` naming `refit.floor_std_m` when `floor_std` is not positive.
pub fn floor_covariance<const K: usize>(
    cov: &SMatrix<f64, K, K>,
    floor_std: f64,
) -> Result<SMatrix<f64, K, K>> {
    check_positive("refit.floor_std_m", floor_std)?;
    let floor = floor_std * floor_std;
    let sym = (cov + cov.transpose()) * 0.5;
    if !sym.iter().all(|v| v.is_finite()) {
        return Ok(sym);
    }
    let shifted = sym - SMatrix::<f64, K, K>::identity() * floor;
    if shifted.cholesky().is_some() {
        return Ok(sym);
    }
    let (values, vectors) = symmetric_eigen(&sym);
    let mut out = SMatrix::<f64, K, K>::zeros();
    for k in 0..K {
        let v = vectors.column(k);
        out += v * v.transpose() * values[k].max(floor);
    }
    Ok((out + out.transpose()) * 0.5)
}

/// Eigenvalues and orthonormal eigenvectors (columns) of a symmetric matrix by the cyclic
/// Jacobi method: generic in `K`, allocation-free, accurate to round-off for the small
/// matrices of this crate. Only the symmetric part of `m` is used.
pub fn symmetric_eigen<const K: usize>(
    m: &SMatrix<f64, K, K>,
) -> (SVector<f64, K>, SMatrix<f64, K, K>) {
    let mut a = (m + m.transpose()) * 0.5;
    let mut v = SMatrix::<f64, K, K>::identity();
    for _sweep in 0..50 {
        let mut off = 0.0;
        for j in 0..K {
            for i in (j + 1)..K {
                off += a[(i, j)] * a[(i, j)];
            }
        }
        let scale = a.iter().map(|x| x * x).sum::<f64>();
        if off <= f64::EPSILON * f64::EPSILON * scale || off == 0.0 {
            break;
        }
        for p in 0..K {
            for q in (p + 1)..K {
                let apq = a[(p, q)];
                if apq == 0.0 {
                    continue;
                }
                // Rotation that zeroes a[p][q] (Golub and Van Loan, 8.4).
                let tau = (a[(q, q)] - a[(p, p)]) / (2.0 * apq);
                let t = tau.signum() / (tau.abs() + (1.0 + tau * tau).sqrt());
                let t = if tau == 0.0 { 1.0 } else { t };
                let c = 1.0 / (1.0 + t * t).sqrt();
                let s = t * c;
                for k in 0..K {
                    let akp = a[(k, p)];
                    let akq = a[(k, q)];
                    a[(k, p)] = c * akp - s * akq;
                    a[(k, q)] = s * akp + c * akq;
                }
                for k in 0..K {
                    let apk = a[(p, k)];
                    let aqk = a[(q, k)];
                    a[(p, k)] = c * apk - s * aqk;
                    a[(q, k)] = s * apk + c * aqk;
                }
                for k in 0..K {
                    let vkp = v[(k, p)];
                    let vkq = v[(k, q)];
                    v[(k, p)] = c * vkp - s * vkq;
                    v[(k, q)] = s * vkp + c * vkq;
                }
            }
        }
    }
    (SVector::from_fn(|i, _| a[(i, i)]), v)
}

/// Normalisation (11) and refit (12)-(15) fused into two passes over the particles, as the
/// estimator runs them: pass 1 forms `e_i = exp(l_i - max)`, `L = sum e_i` and `sum e_i z_i`;
/// pass 2 stores `w_i = e_i / L` in `weights` and accumulates the centred covariance and
/// `sum w_i^2`. `max_log_weight` must be the largest of `log_weights` (NaN entries count as zero
/// weight). The result equals [`crate::weights::normalise`] followed by [`refit`] up to
/// rounding: every sum over particles runs in [`LANES`] partial sums (particle `i` in partial
/// `i % LANES`, combined as `(s0 + s1) + (s2 + s3)`), the order of the estimator's vectorised
/// loops, which give the same result bit for bit.
///
/// # Errors
/// [`crate::EstimateError::NoParticleExplainsMeasurement`] when `max_log_weight` is not finite
/// or the slices differ in length; otherwise as [`refit`].
pub fn normalise_and_refit<const K: usize>(
    particles: &[SVector<f64, K>],
    log_weights: &[f64],
    max_log_weight: f64,
    weights: &mut [f64],
    floor_std: f64,
) -> Result<(msp_types::Gaussian<K>, crate::weights::WeightSummary)> {
    let n = particles.len();
    if !max_log_weight.is_finite() || log_weights.len() != n || weights.len() != n || n == 0 {
        return Err(crate::EstimateError::NoParticleExplainsMeasurement {
            particles: log_weights.len(),
            max_log_weight,
        });
    }
    // Every sum over particles is kept in LANES partial sums, particle i in partial i % LANES,
    // combined as (s0 + s1) + (s2 + s3): the order of the estimator's vectorised loops.
    let mut sum = [0.0; LANES];
    let mut first = [SVector::<f64, K>::zeros(); LANES];
    for (i, ((z, &l), w)) in particles
        .iter()
        .zip(log_weights)
        .zip(weights.iter_mut())
        .enumerate()
    {
        // Negligible ratios (and NaN, -inf) are exactly 0, as in `weights::normalise`.
        let e = crate::weights::weight_exp(l - max_log_weight);
        *w = e;
        if e > 0.0 {
            sum[i % LANES] += e;
            first[i % LANES] += z * e;
        }
    }
    let sum = combine_lanes(sum);
    let inv = 1.0 / sum;
    let mean = SVector::<f64, K>::from_fn(|j, _| combine_lanes(first.map(|f| f[j])) * inv);
    let mut cov = [SMatrix::<f64, K, K>::zeros(); LANES];
    let mut sum_sq = [0.0; LANES];
    let mut max_weight = 0.0f64;
    for (i, (z, w)) in particles.iter().zip(weights.iter_mut()).enumerate() {
        if *w > 0.0 {
            *w *= inv;
            let wv = *w;
            sum_sq[i % LANES] += wv * wv;
            max_weight = max_weight.max(wv);
            let d = z - mean;
            // Lower triangle only, mirrored below (measured faster than nalgebra's `ger`).
            let c = &mut cov[i % LANES];
            for j in 0..K {
                let wd = wv * d[j];
                for i in j..K {
                    c[(i, j)] += wd * d[i];
                }
            }
        }
    }
    let sum_sq = combine_lanes(sum_sq);
    let mut cov = SMatrix::<f64, K, K>::from_fn(|i, j| combine_lanes(cov.map(|c| c[(i, j)])));
    for j in 0..K {
        for i in (j + 1)..K {
            cov[(j, i)] = cov[(i, j)];
        }
    }
    let belief = floored_gaussian(mean, &cov, floor_std)?;
    Ok((
        belief,
        crate::weights::WeightSummary {
            effective_sample_size: 1.0 / sum_sq,
            max_weight,
            log_normaliser: max_log_weight + sum.ln(),
        },
    ))
}

/// The number of partial sums the refit's sums over particles run in (see
/// [`normalise_and_refit`]): four, whatever the instruction set.
pub const LANES: usize = 4;

/// The partial sums combined in a fixed order, `(s0 + s1) + (s2 + s3)`.
#[inline]
pub(crate) fn combine_lanes(s: [f64; LANES]) -> f64 {
    (s[0] + s[1]) + (s[2] + s[3])
}

/// [`normalise_and_refit`] on the estimator's coordinate-major particles, with the same
/// operations in the same order (so a bit-identical result), whole vectors of particles at a
/// time.
#[inline]
pub(crate) fn normalise_and_refit_soa(
    simd: crate::soa::Dispatch,
    particles: &crate::soa::Particles,
    log_weights: &[f64],
    max_log_weight: f64,
    weights: &mut [f64],
    floor_std: f64,
) -> Result<(msp_types::Gaussian<6>, crate::weights::WeightSummary)> {
    let n = particles.len();
    if !max_log_weight.is_finite() || log_weights.len() != n || weights.len() != n || n == 0 {
        return Err(crate::EstimateError::NoParticleExplainsMeasurement {
            particles: log_weights.len(),
            max_log_weight,
        });
    }
    crate::soa::exp_weights(simd, log_weights, max_log_weight, weights);
    let mut sums = crate::soa::refit_sums(simd, particles, weights, false);
    if !sums.is_finite() {
        // A particle of zero weight with a non-finite coordinate, or a deviation from the
        // mean that overflows, came in unmasked (as NaN): the masked sums, from the same
        // weights again, are the per-particle code's.
        crate::soa::exp_weights(simd, log_weights, max_log_weight, weights);
        sums = crate::soa::refit_sums(simd, particles, weights, true);
    }
    let belief = floored_gaussian(sums.mean, &sums.cov, floor_std)?;
    Ok((
        belief,
        crate::weights::WeightSummary {
            effective_sample_size: 1.0 / sums.sum_sq,
            max_weight: sums.max_weight,
            log_normaliser: max_log_weight + sums.sum.ln(),
        },
    ))
}

/// The refit belief (12): mean (13) and floored covariance (14)-(15).
///
/// # Errors
/// `refit.floor_std_m` out of range, or a non-finite result (non-finite particles with
/// weight).
pub fn refit<const K: usize>(
    particles: &[SVector<f64, K>],
    weights: &[f64],
    floor_std: f64,
) -> Result<msp_types::Gaussian<K>> {
    let mean = weighted_mean(particles, weights);
    let cov = weighted_covariance(particles, weights, &mean);
    floored_gaussian(mean, &cov, floor_std)
}

/// `N(mean, floor_covariance(cov))` (the refit's (12) with the floor of (14)-(15)) for a
/// symmetric `cov`: where every eigenvalue is above `floor_std^2` one Cholesky factorisation
/// both checks that and validates the belief (`Gaussian::new_above`); otherwise the
/// eigenvalues are raised as [`floor_covariance`] raises them. The same belief and the same
/// errors as [`floor_covariance`] followed by `Gaussian::new` (tested), up to one theoretical
/// case: a factor of `cov - floor_std^2 I` implies one of `cov` in exact arithmetic, which
/// rounding could in principle contradict for a matrix at the edge of definiteness, where
/// `Gaussian::new` alone would have refused `cov`.
#[inline]
pub(crate) fn floored_gaussian<const K: usize>(
    mean: SVector<f64, K>,
    cov: &SMatrix<f64, K, K>,
    floor_std: f64,
) -> Result<msp_types::Gaussian<K>> {
    check_positive("refit.floor_std_m", floor_std)?;
    let floor = floor_std * floor_std;
    if floor.is_finite()
        && let Some(belief) = msp_types::Gaussian::new_above(mean, *cov, floor)?
    {
        return Ok(belief);
    }
    let cov = floor_covariance(cov, floor_std)?;
    Ok(msp_types::Gaussian::new(mean, cov)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix2, Vector2};

    /// The estimator's loops give the per-particle refit's bits with and without non-finite
    /// particles of zero weight (the loops' unmasked first pass then falls back to the masked
    /// sums), on the detected path and the baseline one.
    #[test]
    fn the_particle_loops_refit_as_the_per_particle_code_with_non_finite_particles() {
        use crate::soa::{Dispatch, Particles};
        for n in [1usize, 7, 9, 333] {
            for bad in [
                None,
                Some(f64::INFINITY),
                Some(f64::NEG_INFINITY),
                Some(f64::NAN),
            ] {
                let zs: Vec<SVector<f64, 6>> = (0..n)
                    .map(|k| {
                        SVector::<f64, 6>::from_fn(|j, _| ((k * 7 + j * 3) % 11) as f64 * 1e-3)
                    })
                    .collect();
                let mut logs: Vec<f64> = (0..n).map(|k| -(((k * 5) % 13) as f64) * 0.7).collect();
                let mut zs = zs;
                if let Some(v) = bad
                    && n > 1
                {
                    // A particle off the support: a non-finite coordinate and zero weight.
                    zs[n / 2][3] = v;
                    logs[n / 2] = f64::NEG_INFINITY;
                }
                let max = logs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                let mut want_w = vec![0.0; n];
                let want = normalise_and_refit(&zs, &logs, max, &mut want_w, 1e-6).unwrap();
                let particles = Particles::from_vectors(&zs);
                for simd in [Dispatch::detect(), Dispatch::scalar()] {
                    let mut w = vec![0.0; n];
                    let got = normalise_and_refit_soa(simd, &particles, &logs, max, &mut w, 1e-6)
                        .unwrap();
                    assert_eq!(got.0, want.0, "{n} {bad:?}");
                    assert_eq!(got.1, want.1, "{n} {bad:?}");
                    assert_eq!(
                        w.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                        want_w.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                        "{n} {bad:?}"
                    );
                }
            }
        }
    }

    /// A zero-weight particle whose deviation from the mean overflows (finite coordinates,
    /// `1e308` against a heavy particle at `-1e308`): the loops' unmasked sums come out NaN
    /// and the masked ones give the per-particle code's result, `Ok` or the same error.
    #[test]
    fn the_particle_loops_refit_as_the_per_particle_code_when_a_deviation_overflows() {
        use crate::soa::{Dispatch, Particles};
        for n in [2usize, 9] {
            let mut zs: Vec<SVector<f64, 6>> = (0..n)
                .map(|k| SVector::<f64, 6>::from_fn(|j, _| ((k + j) % 5) as f64 * 1e-3))
                .collect();
            let mut logs = vec![-50.0; n];
            zs[0][3] = -1e308;
            logs[0] = 0.0;
            zs[1][3] = 1e308;
            logs[1] = f64::NEG_INFINITY;
            let mut want_w = vec![0.0; n];
            let want = normalise_and_refit(&zs, &logs, 0.0, &mut want_w, 1e-6);
            let particles = Particles::from_vectors(&zs);
            for simd in [Dispatch::detect(), Dispatch::scalar()] {
                let mut w = vec![0.0; n];
                let got = normalise_and_refit_soa(simd, &particles, &logs, 0.0, &mut w, 1e-6);
                assert_eq!(format!("{got:?}"), format!("{want:?}"), "{n}");
                assert_eq!(
                    w.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                    want_w.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                    "{n}"
                );
            }
            if n == 2 {
                assert!(want.is_ok(), "{want:?}");
            }
        }
    }

    #[test]
    fn moments_match_the_paper_form_a_a_transpose() {
        let zs = [
            Vector2::new(1.0, 2.0),
            Vector2::new(3.0, -1.0),
            Vector2::new(0.5, 0.5),
        ];
        let w = [0.2, 0.5, 0.3];
        let mean = weighted_mean(&zs, &w);
        assert!((mean - Vector2::new(0.2 + 1.5 + 0.15, 0.4 - 0.5 + 0.15)).amax() < 1e-15);
        // (15): A with columns sqrt(w_i) (z_i - mu); (14): A A^T.
        let mut a = nalgebra::Matrix2x3::zeros();
        for i in 0..3 {
            a.set_column(i, &((zs[i] - mean) * w[i].sqrt()));
        }
        let cov = weighted_covariance(&zs, &w, &mean);
        assert!((cov - a * a.transpose()).amax() < 1e-14);
        assert_eq!(cov[(0, 1)], cov[(1, 0)]);
    }

    #[test]
    fn two_pass_keeps_micrometre_spreads_at_large_offsets() {
        let base = Vector2::new(0.08, -0.011);
        let zs = [
            base + Vector2::new(1e-6, 0.0),
            base - Vector2::new(1e-6, 0.0),
        ];
        let cov = weighted_covariance(&zs, &[0.5, 0.5], &weighted_mean(&zs, &[0.5, 0.5]));
        assert!((cov[(0, 0)] - 1e-12).abs() < 1e-20, "{}", cov[(0, 0)]);
    }

    #[test]
    fn floor_raises_only_small_eigenvalues() {
        let big = Matrix2::new(4e-6, 1e-6, 1e-6, 3e-6);
        assert_eq!(floor_covariance(&big, 50e-6).unwrap(), big);
        // Rank one: the null direction gets exactly the floor, the other keeps its spread.
        let v = Vector2::new(0.6, 0.8);
        let r1 = v * v.transpose() * 1e-6;
        let f = floor_covariance(&r1, 50e-6).unwrap();
        assert!(f.cholesky().is_some());
        let n = Vector2::new(-0.8, 0.6);
        assert!(((n.transpose() * f * n)[0] - 2.5e-9).abs() < 1e-15);
        assert!(((v.transpose() * f * v)[0] - 1e-6).abs() < 1e-15);
        // Zero and negative-definite matrices become the floor.
        let z = floor_covariance(&Matrix2::zeros(), 1e-3).unwrap();
        assert!((z - Matrix2::identity() * 1e-6).amax() < 1e-18);
        let neg = floor_covariance(&(-Matrix2::identity()), 1e-3).unwrap();
        assert!((neg - Matrix2::identity() * 1e-6).amax() < 1e-18);
        assert!(floor_covariance(&big, 0.0).is_err());
        assert!(floor_covariance(&big, f64::NAN).is_err());
    }

    #[test]
    fn jacobi_eigen_reconstructs() {
        let mut m = SMatrix::<f64, 6, 6>::from_fn(|i, j| ((i * 7 + j * 3) % 5) as f64 - 2.0);
        m = m * m.transpose() * 1e-6 + SMatrix::<f64, 6, 6>::identity() * 1e-9;
        let (l, v) = symmetric_eigen(&m);
        assert!((v.transpose() * v - SMatrix::<f64, 6, 6>::identity()).amax() < 1e-12);
        let rec = v * SMatrix::<f64, 6, 6>::from_diagonal(&l) * v.transpose();
        assert!((rec - m).amax() < 1e-12 * m.amax());
        let mut sorted: Vec<f64> = l.iter().copied().collect();
        sorted.sort_by(f64::total_cmp);
        // Trace and determinant agree with the eigenvalues.
        assert!((l.sum() - m.trace()).abs() < 1e-12 * m.trace());
        assert!(sorted[0] > 0.0);
        let d = Matrix2::new(2.0, 0.0, 0.0, 1.0);
        let (l2, _) = symmetric_eigen(&d);
        assert_eq!(l2, Vector2::new(2.0, 1.0));
    }

    #[test]
    fn fused_normalise_and_refit_agrees_with_the_separate_steps() {
        let zs: Vec<Vector2<f64>> = (0..50)
            .map(|i| {
                Vector2::new(
                    0.08 + 1e-4 * (i as f64).sin(),
                    1e-4 * (i as f64 * 0.7).cos(),
                )
            })
            .collect();
        let logs: Vec<f64> = (0..50)
            .map(|i| {
                if i % 7 == 0 {
                    f64::NEG_INFINITY
                } else {
                    -((i % 5) as f64) * 3.0
                }
            })
            .collect();
        let max = logs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let mut w1 = vec![0.0; 50];
        let mut w2 = vec![0.0; 50];
        let (g, s) = normalise_and_refit(&zs, &logs, max, &mut w1, 1e-6).unwrap();
        let s2 = crate::weights::normalise(&logs, &mut w2).unwrap();
        let g2 = refit(&zs, &w2, 1e-6).unwrap();
        for (a, b) in w1.iter().zip(&w2) {
            assert!((a - b).abs() < 1e-15);
        }
        assert!((g.mean() - g2.mean()).amax() < 1e-15);
        assert!((g.covariance() - g2.covariance()).amax() < 1e-20);
        assert!((s.effective_sample_size - s2.effective_sample_size).abs() < 1e-9);
        assert_eq!(s.max_weight, s2.max_weight);
        assert!((s.log_normaliser - s2.log_normaliser).abs() < 1e-12);
        let mut w = vec![0.0; 50];
        assert!(normalise_and_refit(&zs, &logs, f64::NEG_INFINITY, &mut w, 1e-6).is_err());
        assert!(normalise_and_refit(&zs, &logs[..10], max, &mut w, 1e-6).is_err());
    }

    #[test]
    fn one_particle_with_all_the_weight() {
        let zs = [Vector2::new(1.0, 2.0), Vector2::new(3.0, -1.0)];
        let g = refit(&zs, &[0.0, 1.0], 1e-4).unwrap();
        assert_eq!(*g.mean(), zs[1]);
        assert!((g.covariance() - Matrix2::identity() * 1e-8).amax() < 1e-20);
        let bad = [Vector2::new(f64::NAN, 0.0), Vector2::new(1.0, 0.0)];
        assert!(refit(&bad, &[0.5, 0.5], 1e-4).is_err());
    }
}
