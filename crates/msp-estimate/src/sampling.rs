//! Drawing the particles (5) from the predicted Gaussian (6), `N(mu, Sigma)` with
//! `Sigma = L L^T`: by Hamiltonian Monte Carlo, as the paper does, or exactly.
//!
//! Both work in whitened coordinates, `z = mu + L u`. [`SamplerKind::Exact`] (the default)
//! draws `u ~ N(0, I)` directly (the Cholesky method). [`SamplerKind::Hmc`] runs
//! [`crate::chains::CHAINS`] HMC chains side by side on the standard normal target
//! ([`crate::target::StandardGaussian`], whose gradient is just `-u`; [`crate::chains`]):
//! each started at `u = 0` (the prior mean), `burn_in` transitions discarded, then every
//! `thin`-th state kept, the particles taken from the chains in turn. With the default
//! settings (`step_size = 0.5`, 3 leapfrog steps, jitter 20 %, one jittered step per chain
//! and block of [`crate::chains::STEPS_PER_BLOCK`] transitions) each transition turns phase
//! space by about `pi / 2 +- 0.3`, so successive particles are nearly uncorrelated (the tests
//! measure the draws' autocorrelation ESS and their moments).
//!
//! On this target a leapfrog step is linear, `(x, p) -> M (x, p)` with the same 2 x 2 matrix
//! `M(e)` on every coordinate, so the chains apply the whole trajectory `M(e)^L` at once
//! ([`standard_leapfrog_map`]): the transition of [`crate::hmc::Hmc::step`] with
//! [`crate::hmc::leapfrog`] in exact arithmetic, rounded differently (tested against the
//! step-by-step trajectory to `1e-12`), and about six times shorter a dependency chain from
//! one state to the next. [`WhitenedChain`] is one such chain on its own, for any dimension.

use nalgebra::{SMatrix, SVector};
use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::error::Result;
use crate::hmc::HmcConfig;
use crate::normal::{PAIRS_PER_BLOCK, ZigguratNormal, draw_words};

/// How the particles are drawn.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SamplerKind {
    /// Exact Gaussian draws by the Cholesky factor (the default): the predicted belief (6) is
    /// a Gaussian whose factor the update computes anyway, so its draws are independent and
    /// cost no chain.
    #[default]
    Exact,
    /// Hamiltonian Monte Carlo (the paper's "hybrid Monte Carlo sampling" of (5)): chains
    /// whose draws are correlated (relative ESS 0.85-0.99 with four chains side by side) and
    /// cost about 1.8 times the exact ones.
    Hmc,
}

/// Sampler settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SamplerConfig {
    /// Exact (the default) or HMC (the paper's).
    pub kind: SamplerKind,
    /// The HMC transition (whitened units).
    pub hmc: HmcConfig,
    /// HMC transitions discarded before the first particle.
    pub burn_in: usize,
    /// Keep every `thin`-th HMC state (at least 1).
    pub thin: usize,
}

impl Default for SamplerConfig {
    /// Exact draws; for HMC, [`HmcConfig::default`], `burn_in = 4`, `thin = 1`.
    fn default() -> Self {
        Self {
            kind: SamplerKind::Exact,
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

/// Exact draws `z = mu + L u`, `u ~ N(0, I)` ([`ZigguratNormal`]), into `out`. The words are
/// taken a block of particles at a time: the `K / 2` words of each particle (the pairs of its
/// `u`) of a block by one `fill_bytes` (64 particles per block for the estimator's `K = 6`:
/// `3 x` [`PAIRS_PER_BLOCK`] words), then what the block's rare slow paths take; for an odd
/// `K`, a `u32` per particle for its last value.
pub fn draw_exact<const K: usize, R: Rng + ?Sized>(
    mean: &SVector<f64, K>,
    lower: &SMatrix<f64, K, K>,
    rng: &mut R,
    out: &mut [SVector<f64, K>],
) {
    let t = crate::normal::tables();
    let per = K / 2;
    let mut buffer = [[0u8; 8]; 3 * PAIRS_PER_BLOCK];
    let per_block = (buffer.len() / per.max(1)).max(1);
    for block in out.chunks_mut(per_block) {
        let words = draw_words(
            rng,
            &mut buffer,
            (per * block.len()).min(3 * PAIRS_PER_BLOCK),
        );
        for (k, z) in block.iter_mut().enumerate() {
            let mut u = SVector::<f64, K>::zeros();
            for pair in 0..per {
                // (A particle of more than 384 coordinates takes its last words one by one.)
                let word = match words.get(k * per + pair) {
                    Some(w) => u64::from_le_bytes(*w),
                    None => rng.next_u64(),
                };
                (u[2 * pair], u[2 * pair + 1]) = ZigguratNormal::pair(t, word, rng);
            }
            if K % 2 == 1 {
                u[K - 1] = rand_distr::Distribution::sample(&ZigguratNormal, rng);
            }
            *z = affine_lower(mean, lower, &u);
        }
    }
}

/// The leapfrog trajectory of `steps` steps of size `e` on the standard normal target
/// (gradient `-x`), as the matrix `[[a, b], [c, d]]` with `(x, p) -> (a x + b p, c x + d p)` on
/// every coordinate. One step (half-step kick, drift, half-step kick) is
/// `M = [[alpha, e], [gamma, alpha]]` with `alpha = 1 - e^2 / 2`, `gamma = -(e - e^3 / 4)`;
/// its determinant is 1, so `M^L = U_{L-1}(alpha) M - U_{L-2}(alpha) I` with the Chebyshev
/// polynomials of the second kind (`U_{-1} = 0`, `U_0 = 1`, `U_{k+1} = 2 alpha U_k - U_{k-1}`).
#[inline]
pub fn standard_leapfrog_map(e: f64, steps: usize) -> [f64; 4] {
    let alpha = 1.0 - 0.5 * e * e;
    let gamma = -(e - 0.25 * e * e * e);
    if steps == 0 {
        return [1.0, 0.0, 0.0, 1.0];
    }
    // (U_{L-2}, U_{L-1}).
    let (mut before, mut last) = (0.0, 1.0);
    for _ in 1..steps {
        (before, last) = (last, 2.0 * alpha * last - before);
    }
    let diagonal = last * alpha - before;
    [diagonal, last * e, last * gamma, diagonal]
}

/// One HMC chain on the standard normal `N(0, I_K)` (the whitened target of the estimator's
/// draws), with the leapfrog trajectory applied as one linear map
/// ([`standard_leapfrog_map`]). Each transition takes the random words of
/// [`crate::hmc::Hmc::step`] in its order: `K / 2` words (rounded up) of ziggurat momenta, then
/// one word for the step's jitter (low 32 bits) and the Metropolis uniform (high 32 bits).
#[derive(Debug, Clone, PartialEq)]
pub struct WhitenedChain<const K: usize> {
    config: HmcConfig,
    position: SVector<f64, K>,
    /// `|x|^2` of the position (`-2 log pi`).
    norm_squared: f64,
    proposed: u64,
    accepted: u64,
}

impl<const K: usize> WhitenedChain<K> {
    /// A chain at the origin (the prior mean).
    pub fn at_origin(config: HmcConfig) -> Self {
        Self {
            config,
            position: SVector::zeros(),
            norm_squared: 0.0,
            proposed: 0,
            accepted: 0,
        }
    }

    /// The current state.
    pub fn position(&self) -> &SVector<f64, K> {
        &self.position
    }

    /// Fraction of proposals accepted since the last [`warm_up`](Self::warm_up), `None` before
    /// the first transition.
    pub fn acceptance_rate(&self) -> Option<f64> {
        (self.proposed > 0).then(|| self.accepted as f64 / self.proposed as f64)
    }

    /// Runs `iterations` transitions, then zeroes the acceptance counters.
    pub fn warm_up<R: Rng + ?Sized>(&mut self, rng: &mut R, iterations: usize) {
        for _ in 0..iterations {
            self.step(rng);
        }
        self.proposed = 0;
        self.accepted = 0;
    }

    /// One transition: fresh momentum `p ~ N(0, I)`, the jittered trajectory, and the
    /// Metropolis test `accept with probability min(1, exp(H_0 - H_1))`, `H = (|x|^2 + |p|^2)
    /// / 2`. A non-finite end point is rejected. Returns whether the proposal was accepted.
    #[inline]
    pub fn step<R: Rng + ?Sized>(&mut self, rng: &mut R) -> bool {
        let r = self.ahead(rng);
        self.advance(&r)
    }
}

/// Transitions per block of [`WhitenedChain::run`]: their random numbers are drawn first,
/// then the chain runs through them.
const BLOCK: usize = 64;

/// One transition's random part, drawn ahead of the chain: the momentum, `|p|^2`, the
/// trajectory's `a`, `b` and the quadratic form's `a^2 + c^2`, `b^2 + d^2`, `a b + c d`, and
/// the Metropolis uniform.
#[derive(Debug, Clone, Copy)]
struct Ahead<const K: usize> {
    p: SVector<f64, K>,
    p_squared: f64,
    a: f64,
    b: f64,
    form_x: f64,
    form_p: f64,
    form_xp: f64,
    u: f64,
}

impl<const K: usize> WhitenedChain<K> {
    /// The random part of one transition, as [`WhitenedChain::step`] draws and forms it.
    #[inline(always)]
    fn ahead<R: Rng + ?Sized>(&self, rng: &mut R) -> Ahead<K> {
        let mut p = SVector::<f64, K>::zeros();
        ZigguratNormal.fill(rng, p.as_mut_slice());
        let p_squared = p.norm_squared();
        let bits = rng.next_u64();
        let to_unit = |b: u32| (f64::from(b) + 0.5) * (1.0 / 4_294_967_296.0);
        let jitter = self.config.step_jitter() * (2.0 * to_unit(bits as u32) - 1.0);
        let u = to_unit((bits >> 32) as u32);
        let step = self.config.step_size() * (1.0 + jitter);
        let [a, b, c, d] = standard_leapfrog_map(step, self.config.steps());
        Ahead {
            p,
            p_squared,
            a,
            b,
            form_x: a * a + c * c,
            form_p: b * b + d * d,
            form_xp: a * b + c * d,
            u,
        }
    }

    /// The chain's part of one transition, as [`WhitenedChain::step`] forms it.
    #[inline(always)]
    fn advance(&mut self, r: &Ahead<K>) -> bool {
        let h0 = 0.5 * self.norm_squared + 0.5 * r.p_squared;
        let x1 = self.position * r.a + r.p * r.b;
        let xp = self.position.dot(&r.p);
        let h1 = 0.5 * (r.form_x * self.norm_squared + r.form_p * r.p_squared) + r.form_xp * xp;
        self.proposed += 1;
        let log_ratio = h0 - h1;
        let u = r.u;
        let accept = u - 1.0 < log_ratio || (log_ratio >= 0.0 || u.ln() < log_ratio);
        if accept && h1.is_finite() {
            self.position = x1;
            self.norm_squared = x1.norm_squared();
            self.accepted += 1;
            true
        } else {
            false
        }
    }

    /// `burn_in` transitions (then the counters are zeroed) and `kept * thin` more, handing
    /// every `thin`-th state and its index to `keep`: the states of [`WhitenedChain::warm_up`]
    /// and [`WhitenedChain::step`] exactly, with each block's random numbers drawn before the
    /// chain runs through them (the same words in the same order), so that the chain's short
    /// loop is not interleaved with the generator's.
    pub fn run<R: Rng + ?Sized, F: FnMut(usize, &SVector<f64, K>)>(
        &mut self,
        rng: &mut R,
        burn_in: usize,
        thin: usize,
        kept: usize,
        mut keep: F,
    ) {
        let thin = thin.max(1);
        let total = burn_in + kept * thin;
        let mut block = [Ahead {
            p: SVector::zeros(),
            p_squared: 0.0,
            a: 0.0,
            b: 0.0,
            form_x: 0.0,
            form_p: 0.0,
            form_xp: 0.0,
            u: 0.0,
        }; BLOCK];
        let mut done = 0;
        while done < total {
            let len = BLOCK.min(total - done);
            for r in &mut block[..len] {
                *r = self.ahead(rng);
            }
            for r in &block[..len] {
                self.advance(r);
                done += 1;
                if done == burn_in {
                    self.proposed = 0;
                    self.accepted = 0;
                } else if done > burn_in && (done - burn_in).is_multiple_of(thin) {
                    keep((done - burn_in) / thin - 1, &self.position);
                }
            }
        }
    }
}

/// HMC draws: [`crate::chains::CHAINS`] chains side by side on `N(0, I)` in whitened
/// coordinates, each from `u = 0` with `burn_in` transitions discarded and every `thin`-th
/// state kept, particle `CHAINS r + c` chain `c`'s `r`-th ([`crate::chains`]), each mapped to
/// `z = mu + L u`. Returns the acceptance rate over the kept transitions (`None` when `out` is
/// empty).
pub fn draw_hmc<R: Rng + ?Sized>(
    mean: &SVector<f64, 6>,
    lower: &SMatrix<f64, 6, 6>,
    config: &SamplerConfig,
    rng: &mut R,
    out: &mut [SVector<f64, 6>],
) -> Option<f64> {
    let simd = crate::soa::Dispatch::detect();
    let n = out.len();
    crate::chains::run(
        simd,
        config,
        rng,
        n,
        |first: usize, x: &[[f64; crate::chains::CHAINS]; 6], count: usize| {
            for (c, z) in out[first..first + count].iter_mut().enumerate() {
                *z = affine_lower(mean, lower, &SVector::from(x.map(|xj| xj[c])));
            }
        },
    )
    .rate()
}

/// Draws `out.len()` particles with the configured sampler; returns the HMC acceptance rate
/// (`None` for exact draws).
pub fn draw<R: Rng + ?Sized>(
    mean: &SVector<f64, 6>,
    lower: &SMatrix<f64, 6, 6>,
    config: &SamplerConfig,
    rng: &mut R,
    out: &mut [SVector<f64, 6>],
) -> Option<f64> {
    match config.kind {
        SamplerKind::Exact => {
            draw_exact(mean, lower, rng, out);
            None
        }
        SamplerKind::Hmc => draw_hmc(mean, lower, config, rng, out),
    }
}

/// [`draw`] into the estimator's coordinate-major particles `z` (HMC's kept states mapped as
/// they are kept, [`crate::chains::Mapped`]; exact draws mapped a block at a time, in
/// `block`): the same random words in the same order and the same operations, so the same
/// particles bit for bit.
pub(crate) fn draw_soa<R: Rng + ?Sized>(
    simd: crate::soa::Dispatch,
    mean: &SVector<f64, 6>,
    lower: &SMatrix<f64, 6, 6>,
    config: &SamplerConfig,
    rng: &mut R,
    block: &mut crate::soa::DrawBlock,
    z: &mut crate::soa::Particles,
) -> Option<f64> {
    match config.kind {
        SamplerKind::Exact => {
            crate::soa::draw_exact(simd, mean, lower, rng, block, z);
            None
        }
        SamplerKind::Hmc => {
            let n = z.len();
            let mapped = crate::chains::Mapped {
                mean,
                lower,
                z: z.columns_mut(),
            };
            crate::chains::run(simd, config, rng, n, mapped).rate()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnostics::autocorrelation_ess;
    use crate::refit::{weighted_covariance, weighted_mean};
    use rand::{RngExt, SeedableRng};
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
        // On ChaCha8, xoshiro256++ and four xoshiro256++ streams (the strategy's generator),
        // each with two seeds.
        type Quality = fn(SamplerKind, u64, usize) -> (f64, f64, f64);
        let runs: [(&str, Quality); 3] = [
            ("chacha8", quality::<ChaCha8Rng>),
            ("xoshiro256++", quality::<rand::rngs::Xoshiro256PlusPlus>),
            ("xoshiro256++ x4", quality::<crate::Xoshiro256PlusPlusX4>),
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
        let cfg = SamplerConfig {
            kind: SamplerKind::Hmc,
            ..SamplerConfig::default()
        };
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
    fn the_composed_trajectory_is_the_leapfrog() {
        use crate::hmc::leapfrog;
        use crate::target::StandardGaussian;
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        for steps in [1usize, 3, 7] {
            for _ in 0..200 {
                let e = 0.05 + rng.random::<f64>();
                let x0 = SVector::<f64, 6>::from_fn(|_, _| 4.0 * rng.random::<f64>() - 2.0);
                let p0 = SVector::<f64, 6>::from_fn(|_, _| 4.0 * rng.random::<f64>() - 2.0);
                let (mut x, mut p, mut g) = (x0, p0, -x0);
                let l = leapfrog(&StandardGaussian::<6>, &mut x, &mut p, &mut g, e, steps);
                let [a, b, c, d] = standard_leapfrog_map(e, steps);
                assert!((x0 * a + p0 * b - x).amax() < 1e-14, "{steps} {e}");
                assert!((x0 * c + p0 * d - p).amax() < 1e-14, "{steps} {e}");
                assert!((l + 0.5 * (x0 * a + p0 * b).norm_squared()).abs() < 1e-13);
                assert!((a - d).abs() < 1e-15);
                // Symplectic: determinant 1.
                assert!((a * d - b * c - 1.0).abs() < 1e-14);
            }
        }
    }

    #[test]
    fn the_whitened_chain_decides_as_the_generic_one() {
        // The same words, momenta and test: the chains agree step by step (their states
        // differ only by rounding).
        use crate::hmc::Hmc;
        use crate::target::StandardGaussian;
        let config = HmcConfig::default();
        let mut fast = WhitenedChain::<6>::at_origin(config);
        let mut slow = Hmc::<6>::at_standard_origin(config);
        let mut rng_fast = ChaCha8Rng::seed_from_u64(12);
        let mut rng_slow = ChaCha8Rng::seed_from_u64(12);
        let target = StandardGaussian::<6>;
        for _ in 0..20_000 {
            assert_eq!(fast.step(&mut rng_fast), slow.step(&target, &mut rng_slow));
            assert!((fast.position() - slow.position()).amax() < 1e-12);
        }
        assert_eq!(rng_fast.next_u64(), rng_slow.next_u64());
        assert_eq!(fast.acceptance_rate(), slow.acceptance_rate());
    }

    #[test]
    fn the_blocked_run_is_the_chain_step_by_step() {
        for (burn_in, thin, kept) in [(0, 1, 1), (4, 1, 200), (3, 2, 63), (70, 3, 50)] {
            let config = HmcConfig::default();
            let mut blocked = WhitenedChain::<6>::at_origin(config);
            let mut single = WhitenedChain::<6>::at_origin(config);
            let mut rng_blocked = ChaCha8Rng::seed_from_u64(21);
            let mut rng_single = ChaCha8Rng::seed_from_u64(21);
            let mut states = Vec::new();
            blocked.run(&mut rng_blocked, burn_in, thin, kept, |i, x| {
                assert_eq!(i, states.len());
                states.push(*x);
            });
            single.warm_up(&mut rng_single, burn_in);
            for state in &states {
                for _ in 0..thin {
                    single.step(&mut rng_single);
                }
                assert_eq!(state, single.position());
            }
            assert_eq!(states.len(), kept);
            assert_eq!(blocked, single);
            assert_eq!(rng_blocked.next_u64(), rng_single.next_u64());
        }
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
