//! Drawing the particles (5) from the predicted Gaussian (6), `N(mu, Sigma)` with
//! `Sigma = L L^T`: by Hamiltonian Monte Carlo, as the paper does, or exactly.
//!
//! Both work in whitened coordinates, `z = mu + L u`. [`SamplerKind::Exact`] draws
//! `u ~ N(0, I)` directly (the Cholesky method). [`SamplerKind::Hmc`] runs one HMC chain on the
//! standard normal target ([`crate::target::StandardGaussian`], whose gradient is just `-u`):
//! started at `u = 0` (the prior mean), `burn_in` transitions discarded, then every `thin`-th
//! state kept. With the default settings (`step_size = 0.5`, 3 leapfrog steps, jitter 20 %)
//! each transition turns phase space by about `pi / 2 +- 0.3`, so successive particles are
//! nearly uncorrelated (the tests measure the chain's autocorrelation ESS and its moments).

use nalgebra::{SMatrix, SVector};
use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::error::Result;
use crate::hmc::{Hmc, HmcConfig};
use crate::normal::ZigguratNormal;
use crate::target::StandardGaussian;

/// How the particles are drawn.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SamplerKind {
    /// Exact Gaussian draws by the Cholesky factor.
    Exact,
    /// Hamiltonian Monte Carlo (the paper's "hybrid Monte Carlo sampling" of (5)).
    #[default]
    Hmc,
}

/// Sampler settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SamplerConfig {
    /// Exact or HMC.
    pub kind: SamplerKind,
    /// The HMC transition (whitened units).
    pub hmc: HmcConfig,
    /// HMC transitions discarded before the first particle.
    pub burn_in: usize,
    /// Keep every `thin`-th HMC state (at least 1).
    pub thin: usize,
}

impl Default for SamplerConfig {
    /// HMC with [`HmcConfig::default`], `burn_in = 4`, `thin = 1`.
    fn default() -> Self {
        Self {
            kind: SamplerKind::Hmc,
            hmc: HmcConfig::default(),
            burn_in: 4,
            thin: 1,
        }
    }
}

impl SamplerConfig {
    /// Checks the settings.
    ///
    /// # Errors
    /// `OutOfRange` naming `sampler.thin` when it is 0.
    pub fn validate(&self) -> Result<()> {
        if self.thin == 0 {
            return Err(msp_types::Error::OutOfRange {
                field: "sampler.thin".into(),
                value: 0.0,
                requirement: "must be >= 1",
            }
            .into());
        }
        Ok(())
    }
}

/// `mu + L u` for a lower-triangular `L` (the upper triangle is not read).
#[inline]
pub fn affine_lower<const K: usize>(
    mean: &SVector<f64, K>,
    lower: &SMatrix<f64, K, K>,
    u: &SVector<f64, K>,
) -> SVector<f64, K> {
    let mut z = *mean;
    for j in 0..K {
        let uj = u[j];
        for i in j..K {
            z[i] += lower[(i, j)] * uj;
        }
    }
    z
}

/// Exact draws `z = mu + L u`, `u ~ N(0, I)` ([`ZigguratNormal`]), into `out`.
pub fn draw_exact<const K: usize, R: Rng + ?Sized>(
    mean: &SVector<f64, K>,
    lower: &SMatrix<f64, K, K>,
    rng: &mut R,
    out: &mut [SVector<f64, K>],
) {
    for z in out.iter_mut() {
        let mut u = SVector::<f64, K>::zeros();
        ZigguratNormal.fill(rng, u.as_mut_slice());
        *z = affine_lower(mean, lower, &u);
    }
}

/// HMC draws: one chain on `N(0, I)` in whitened coordinates from `u = 0`, `burn_in`
/// transitions discarded, every `thin`-th state mapped to `z = mu + L u`. Returns the
/// acceptance rate over the kept transitions (`None` when `out` is empty).
pub fn draw_hmc<const K: usize, R: Rng + ?Sized>(
    mean: &SVector<f64, K>,
    lower: &SMatrix<f64, K, K>,
    config: &SamplerConfig,
    rng: &mut R,
    out: &mut [SVector<f64, K>],
) -> Option<f64> {
    let target = StandardGaussian::<K>;
    let mut chain = Hmc::<K>::at_standard_origin(config.hmc);
    chain.warm_up(&target, rng, config.burn_in);
    let thin = config.thin.max(1);
    for z in out.iter_mut() {
        for _ in 0..thin {
            chain.step(&target, rng);
        }
        *z = affine_lower(mean, lower, chain.position());
    }
    chain.acceptance_rate()
}

/// Draws `out.len()` particles with the configured sampler; returns the HMC acceptance rate
/// (`None` for exact draws).
pub fn draw<const K: usize, R: Rng + ?Sized>(
    mean: &SVector<f64, K>,
    lower: &SMatrix<f64, K, K>,
    config: &SamplerConfig,
    rng: &mut R,
    out: &mut [SVector<f64, K>],
) -> Option<f64> {
    match config.kind {
        SamplerKind::Exact => {
            draw_exact(mean, lower, rng, out);
            None
        }
        SamplerKind::Hmc => draw_hmc(mean, lower, config, rng, out),
    }
}

/// [`draw`] into the estimator's coordinate-major particles `z` (`u` holds the whitened
/// draws): the same random words in the same order and the same operations, so the same
/// particles bit for bit.
pub(crate) fn draw_soa<R: Rng + ?Sized>(
    mean: &SVector<f64, 6>,
    lower: &SMatrix<f64, 6, 6>,
    config: &SamplerConfig,
    rng: &mut R,
    u: &mut crate::soa::Particles,
    z: &mut crate::soa::Particles,
) -> Option<f64> {
    let rate = match config.kind {
        SamplerKind::Exact => {
            crate::soa::fill_normals(rng, u);
            None
        }
        SamplerKind::Hmc => {
            let target = StandardGaussian::<6>;
            let mut chain = Hmc::<6>::at_standard_origin(config.hmc);
            chain.warm_up(&target, rng, config.burn_in);
            let thin = config.thin.max(1);
            let n = u.len();
            let mut cols = u.columns_mut();
            for k in 0..n {
                for _ in 0..thin {
                    chain.step(&target, rng);
                }
                for (col, &v) in cols.iter_mut().zip(chain.position().iter()) {
                    col[k] = v;
                }
            }
            chain.acceptance_rate()
        }
    };
    crate::soa::map_lower(mean, lower, u, z);
    rate
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnostics::autocorrelation_ess;
    use crate::refit::{weighted_covariance, weighted_mean};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn prior() -> (SVector<f64, 6>, SMatrix<f64, 6, 6>) {
        let mean = SVector::<f64, 6>::new(0.0, 0.01, 0.08, 0.0, 0.0, -0.01);
        // Correlated: a common translation plus independent shape noise, mm scale.
        let mut cov = SMatrix::<f64, 6, 6>::zeros();
        for i in 0..6 {
            for j in 0..6 {
                if i % 2 == j % 2 {
                    cov[(i, j)] += 1e-5;
                }
            }
            cov[(i, i)] += 4e-6 * (1.0 + i as f64);
        }
        (mean, cov)
    }

    /// Mean and covariance errors of `n` draws on the generator `R`, in units of their
    /// standard errors.
    fn quality<R: Rng + SeedableRng>(kind: SamplerKind, seed: u64, n: usize) -> (f64, f64, f64) {
        let (mean, cov) = prior();
        let l = cov.cholesky().unwrap().l();
        let cfg = SamplerConfig {
            kind,
            ..SamplerConfig::default()
        };
        let mut out = vec![SVector::<f64, 6>::zeros(); n];
        let mut rng = R::seed_from_u64(seed);
        draw(&mean, &l, &cfg, &mut rng, &mut out);
        let w = vec![1.0 / n as f64; n];
        let m = weighted_mean(&out, &w);
        let c = weighted_covariance(&out, &w, &m);
        let mut worst_mean = 0.0f64;
        let mut worst_cov = 0.0f64;
        for i in 0..6 {
            worst_mean = worst_mean.max((m[i] - mean[i]).abs() / (cov[(i, i)] / n as f64).sqrt());
            for j in 0..6 {
                // Standard error of a sample covariance: sqrt((s_ii s_jj + s_ij^2) / n).
                let se = ((cov[(i, i)] * cov[(j, j)] + cov[(i, j)].powi(2)) / n as f64).sqrt();
                worst_cov = worst_cov.max((c[(i, j)] - cov[(i, j)]).abs() / se);
            }
        }
        // Autocorrelation ESS of the whitened chain, worst coordinate.
        let linv = l.try_inverse().unwrap();
        let mut ess = f64::INFINITY;
        for i in 0..6 {
            let series: Vec<f64> = out.iter().map(|z| (linv * (z - mean))[i]).collect();
            ess = ess.min(autocorrelation_ess(&series));
        }
        (worst_mean, worst_cov, ess / n as f64)
    }

    #[test]
    fn both_samplers_reproduce_the_prior_moments() {
        // On ChaCha8 and on xoshiro256++ (the strategy's generator), each with two seeds.
        type Quality = fn(SamplerKind, u64, usize) -> (f64, f64, f64);
        let runs: [(&str, Quality); 2] = [
            ("chacha8", quality::<ChaCha8Rng>),
            ("xoshiro256++", quality::<rand::rngs::Xoshiro256PlusPlus>),
        ];
        for ((generator, quality), seed, kind) in runs
            .into_iter()
            .flat_map(|g| [5u64, 6].map(move |s| (g, s)))
            .flat_map(|(g, s)| [SamplerKind::Exact, SamplerKind::Hmc].map(move |k| (g, s, k)))
        {
            let (m, c, ess) = quality(kind, seed, 20_000);
            eprintln!(
                "{generator} seed {seed} {kind:?}: worst mean error {m:.2} se, worst covariance error {c:.2} se, min ESS/n {ess:.3}"
            );
            // 36 covariance entries and 6 means: 4.5 standard errors bounds them all at once.
            assert!(m < 4.5, "{kind:?} mean off by {m} se");
            assert!(c < 4.5, "{kind:?} covariance off by {c} se");
            assert!(ess > 0.6, "{kind:?} relative ESS {ess}");
        }
    }

    #[test]
    fn hmc_acceptance_in_band_and_seeded_draws_repeat() {
        let (mean, cov) = prior();
        let l = cov.cholesky().unwrap().l();
        let cfg = SamplerConfig::default();
        let mut a = vec![SVector::<f64, 6>::zeros(); 200];
        let mut b = a.clone();
        let rate = draw(&mean, &l, &cfg, &mut ChaCha8Rng::seed_from_u64(9), &mut a).unwrap();
        draw(&mean, &l, &cfg, &mut ChaCha8Rng::seed_from_u64(9), &mut b);
        assert_eq!(a, b);
        assert!(rate > 0.9 && rate <= 1.0, "{rate}");
        draw(&mean, &l, &cfg, &mut ChaCha8Rng::seed_from_u64(10), &mut b);
        assert_ne!(a, b);
        let exact = SamplerConfig {
            kind: SamplerKind::Exact,
            ..cfg
        };
        assert_eq!(
            draw(&mean, &l, &exact, &mut ChaCha8Rng::seed_from_u64(9), &mut a),
            None
        );
        assert!(SamplerConfig { thin: 0, ..cfg }.validate().is_err());
    }

    #[test]
    fn affine_lower_ignores_the_upper_triangle() {
        let (mean, cov) = prior();
        let l = cov.cholesky().unwrap().l();
        let mut dirty = l;
        dirty[(0, 5)] = 99.0;
        let u = SVector::<f64, 6>::new(0.3, -1.0, 2.0, 0.1, -0.5, 1.5);
        let z = affine_lower(&mean, &dirty, &u);
        assert!((z - (mean + l * u)).amax() < 1e-15);
    }
}
