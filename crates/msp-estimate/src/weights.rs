//! Particle weights: normalisation by `L_m` of (11) in log space, and the effective sample size.

use crate::error::{EstimateError, Result};

/// Log-weights more than this below the largest (a ratio under `2^-52`, machine epsilon) get
/// weight exactly 0, without calling `exp`: each would change the normaliser `L_m >= 1` (after
/// subtracting the maximum) by less than one unit in the last place. The comparison also maps
/// NaN and `-inf` to 0.
pub const NEGLIGIBLE_LOG_RATIO: f64 = -36.04365338911715;

/// A log-weight ratio `d = l_i - max` as a weight: `exp(d)` for `d > NEGLIGIBLE_LOG_RATIO`,
/// else exactly 0 (NaN and `-inf` too). The exponential is the crate's own polynomial (within
/// 2 ulp of the correctly rounded value, `exp(0) = 1` exactly), the same operations as the
/// estimator's vectorised loop on every instruction set, so a weight does not depend on the
/// machine's libm or on the instruction set.
#[inline]
pub fn weight_exp(d: f64) -> f64 {
    crate::soa::weight_lanes(pulp::Scalar::new(), d)
}

/// What the normalised weights look like.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WeightSummary {
    /// Effective sample size `1 / sum w_i^2`, in `[1, N]`.
    pub effective_sample_size: f64,
    /// The largest normalised weight.
    pub max_weight: f64,
    /// `ln L_m`: the log of the sum of the unnormalised weights (the log marginal likelihood of
    /// the measurement under the prior, up to the likelihoods' constants).
    pub log_normaliser: f64,
}

/// Turns log-weights into normalised weights `w_i = exp(l_i) / L_m` in `weights` (the same
/// length; the exponential of [`weight_exp`]), subtracting the largest log-weight first so nothing overflows. NaN log-weights
/// count as zero weight, and so do those below [`NEGLIGIBLE_LOG_RATIO`] relative to the largest.
///
/// # Errors
/// [`EstimateError::NoParticleExplainsMeasurement`] when no log-weight is finite (every weight
/// is zero or non-finite) or the slices are empty; `weights` is then unspecified.
pub fn normalise(log_weights: &[f64], weights: &mut [f64]) -> Result<WeightSummary> {
    let max = log_weights
        .iter()
        .copied()
        .filter(|l| !l.is_nan())
        .fold(f64::NEG_INFINITY, f64::max);
    if !max.is_finite() || log_weights.len() != weights.len() {
        return Err(EstimateError::NoParticleExplainsMeasurement {
            particles: log_weights.len(),
            max_log_weight: if log_weights.iter().all(|l| l.is_nan()) && !log_weights.is_empty() {
                f64::NAN
            } else {
                max
            },
        });
    }
    let mut sum = 0.0;
    for (w, &l) in weights.iter_mut().zip(log_weights) {
        let e = weight_exp(l - max);
        *w = e;
        sum += e;
    }
    // sum >= 1 (the maximum contributes exp(0)).
    let inv = 1.0 / sum;
    let mut sum_sq = 0.0;
    let mut max_weight = 0.0f64;
    for w in weights.iter_mut() {
        *w *= inv;
        sum_sq += *w * *w;
        max_weight = max_weight.max(*w);
    }
    Ok(WeightSummary {
        effective_sample_size: 1.0 / sum_sq,
        max_weight,
        log_normaliser: max + sum.ln(),
    })
}

/// Effective sample size `(sum w)^2 / sum w^2` of any non-negative weights (`1 / sum w^2` when
/// they are normalised); 0 when all are zero.
pub fn effective_sample_size(weights: &[f64]) -> f64 {
    let (s, s2) = weights
        .iter()
        .fold((0.0, 0.0), |(s, s2), &w| (s + w, s2 + w * w));
    if s2 > 0.0 { s * s / s2 } else { 0.0 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalises_in_log_space_without_overflow() {
        let logs = [-1000.0, -1001.0, f64::NEG_INFINITY, -1000.0];
        let mut w = [0.0; 4];
        let s = normalise(&logs, &mut w).unwrap();
        let e = (-1.0f64).exp();
        let z = 2.0 + e;
        assert!((w[0] - 1.0 / z).abs() < 1e-15);
        assert!((w[1] - e / z).abs() < 1e-15);
        assert_eq!(w[2], 0.0);
        assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        assert!((s.effective_sample_size - effective_sample_size(&w)).abs() < 1e-12);
        assert!((s.max_weight - 1.0 / z).abs() < 1e-15);
        assert!((s.log_normaliser - (-1000.0 + z.ln())).abs() < 1e-9);
    }

    #[test]
    fn the_weight_exponential_is_within_two_ulp_of_libm() {
        assert_eq!(weight_exp(0.0), 1.0);
        assert_eq!(weight_exp(-0.0), 1.0);
        assert_eq!(weight_exp(NEGLIGIBLE_LOG_RATIO), 0.0);
        assert_eq!(weight_exp(f64::NEG_INFINITY), 0.0);
        assert_eq!(weight_exp(f64::NAN), 0.0);
        let mut worst = 0.0f64;
        let n = 200_000;
        for i in 0..=n {
            // The whole range, and the neighbourhood of each multiple of ln 2 / 2 (the range
            // reduction's switch points).
            let d = NEGLIGIBLE_LOG_RATIO * (i as f64 / n as f64) * (1.0 - 1e-12);
            for x in [
                d,
                (d / std::f64::consts::LN_2 * 2.0).round() * std::f64::consts::LN_2 / 2.0,
            ] {
                if x > NEGLIGIBLE_LOG_RATIO {
                    let want = x.exp();
                    let ulp = (want.next_up() - want).abs();
                    worst = worst.max((weight_exp(x) - want).abs() / ulp);
                }
            }
        }
        eprintln!("weight_exp: worst error {worst:.2} ulp against libm");
        assert!(worst <= 2.0, "{worst} ulp");
    }

    #[test]
    fn negligible_ratio_is_machine_epsilon() {
        assert!((NEGLIGIBLE_LOG_RATIO.exp() - f64::EPSILON).abs() < 1e-28);
        let mut w = [0.0; 3];
        normalise(
            &[
                0.0,
                NEGLIGIBLE_LOG_RATIO + 1e-9,
                NEGLIGIBLE_LOG_RATIO - 1e-9,
            ],
            &mut w,
        )
        .unwrap();
        assert!(w[1] > 0.0 && w[2] == 0.0);
    }

    #[test]
    fn uniform_and_single_particle_ess() {
        let mut w = [0.0; 8];
        let s = normalise(&[0.5; 8], &mut w).unwrap();
        assert!((s.effective_sample_size - 8.0).abs() < 1e-12);
        let mut logs = [f64::NEG_INFINITY; 8];
        logs[3] = -5.0;
        logs[5] = f64::NAN;
        let s = normalise(&logs, &mut w).unwrap();
        assert_eq!(s.effective_sample_size, 1.0);
        assert_eq!(w[3], 1.0);
        assert_eq!(w[5], 0.0);
    }

    #[test]
    fn nothing_explains_the_measurement() {
        let mut w = [0.0; 3];
        for logs in [
            [f64::NEG_INFINITY; 3],
            [f64::NAN; 3],
            [f64::NAN, f64::NEG_INFINITY, f64::NAN],
        ] {
            assert!(matches!(
                normalise(&logs, &mut w),
                Err(EstimateError::NoParticleExplainsMeasurement { particles: 3, .. })
            ));
        }
        assert!(normalise(&[], &mut []).is_err());
        assert!(normalise(&[0.0, 0.0], &mut w).is_err(), "length mismatch");
        assert_eq!(effective_sample_size(&[0.0; 4]), 0.0);
        // A positive infinity is not a usable weight either.
        assert!(normalise(&[f64::INFINITY, 0.0, 0.0], &mut w).is_err());
    }
}
