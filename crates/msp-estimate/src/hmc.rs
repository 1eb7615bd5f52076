//! Hamiltonian (hybrid) Monte Carlo: leapfrog integration with a Metropolis correction.
//!
//! The paper's (5) draws the particles "by hybrid Monte Carlo sampling" from the predicted
//! Gaussian (6). This module is a general sampler over any [`Target`] (a log-density and its
//! gradient on `R^K`), usable on its own: unit mass matrix, `steps` leapfrog steps of size
//! `step_size`, the step jittered uniformly by `+- step_jitter` (relative) each transition so
//! that no trajectory length resonates with the target (for a Gaussian the leapfrog flow is a
//! rotation, and a fixed angle can make the chain periodic), and the Metropolis test on the
//! Hamiltonian `H = -log pi(x) + |p|^2 / 2`.
//!
//! A target whose scales differ should be whitened first (the estimator samples `u ~ N(0, I)`
//! and maps `z = mu + L u`); the defaults (`step_size = 0.5`, `steps = 3`, jitter 20 %) are
//! tuned for a unit-scale target: a trajectory then turns phase space by about `pi / 2`, which
//! makes successive draws of a standard Gaussian nearly uncorrelated.

use nalgebra::SVector;
use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::error::{EstimateError, Result};
use crate::normal::ZigguratNormal;
use crate::target::Target;

/// Settings of one HMC transition, validated on construction and deserialisation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawHmcConfig", into = "RawHmcConfig")]
pub struct HmcConfig {
    step_size: f64,
    steps: usize,
    step_jitter: f64,
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct RawHmcConfig {
    step_size: f64,
    steps: usize,
    step_jitter: f64,
}

impl Default for RawHmcConfig {
    fn default() -> Self {
        HmcConfig::default().into()
    }
}

impl From<HmcConfig> for RawHmcConfig {
    fn from(c: HmcConfig) -> Self {
        Self {
            step_size: c.step_size,
            steps: c.steps,
            step_jitter: c.step_jitter,
        }
    }
}

impl TryFrom<RawHmcConfig> for HmcConfig {
    type Error = EstimateError;
    fn try_from(r: RawHmcConfig) -> Result<Self> {
        Self::new(r.step_size, r.steps, r.step_jitter)
    }
}

impl Default for HmcConfig {
    /// `step_size = 0.5`, `steps = 3`, `step_jitter = 0.2`: tuned for a whitened (unit-scale)
    /// target, where a trajectory turns by about `pi / 2` and acceptance is about 0.99.
    fn default() -> Self {
        Self {
            step_size: 0.5,
            steps: 3,
            step_jitter: 0.2,
        }
    }
}

impl HmcConfig {
    /// Settings: leapfrog step size (in the target's units), number of leapfrog steps per
    /// transition (at least 1), relative jitter of the step size in `[0, 1)`.
    ///
    /// # Errors
    /// `OutOfRange`/`NonFinite` naming `hmc.step_size`, `hmc.steps` or `hmc.step_jitter`.
    pub fn new(step_size: f64, steps: usize, step_jitter: f64) -> Result<Self> {
        msp_types::error::check_positive("hmc.step_size", step_size)?;
        if steps == 0 {
            return Err(msp_types::Error::OutOfRange {
                field: "hmc.steps".into(),
                value: 0.0,
                requirement: "must be >= 1",
            }
            .into());
        }
        msp_types::error::check_finite("hmc.step_jitter", step_jitter)?;
        if !(0.0..1.0).contains(&step_jitter) {
            return Err(msp_types::Error::OutOfRange {
                field: "hmc.step_jitter".into(),
                value: step_jitter,
                requirement: "must lie in [0, 1)",
            }
            .into());
        }
        Ok(Self {
            step_size,
            steps,
            step_jitter,
        })
    }

    /// Nominal leapfrog step size.
    pub fn step_size(&self) -> f64 {
        self.step_size
    }

    /// Leapfrog steps per transition.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// Relative jitter of the step size: each transition of [`Hmc::step`] uses
    /// `step_size * (1 + step_jitter * (2 U - 1))`, `U ~ U[0, 1)` (the estimator's chains,
    /// [`crate::chains`], draw one such step per chain and block of transitions).
    pub fn step_jitter(&self) -> f64 {
        self.step_jitter
    }
}

/// The Hamiltonian `H(x, p) = -log pi(x) + |p|^2 / 2` (unit mass) from a log-density value.
#[inline]
pub fn hamiltonian<const K: usize>(log_density: f64, momentum: &SVector<f64, K>) -> f64 {
    -log_density + 0.5 * momentum.norm_squared()
}

/// `steps` leapfrog steps of size `step` for `H = -log pi(x) + |p|^2 / 2`, in place.
///
/// On entry `gradient` must hold `grad log pi(x)`; on exit `x`, `p` and `gradient` hold the
/// end state, and the return value is `log pi` at the end point. The map is volume-preserving
/// and time-reversible: flipping `p` and integrating again returns to the start.
pub fn leapfrog<const K: usize, T: Target<K> + ?Sized>(
    target: &T,
    x: &mut SVector<f64, K>,
    p: &mut SVector<f64, K>,
    gradient: &mut SVector<f64, K>,
    step: f64,
    steps: usize,
) -> f64 {
    let half = 0.5 * step;
    let mut log_density = f64::NAN;
    for _ in 0..steps {
        p.axpy(half, gradient, 1.0);
        x.axpy(step, p, 1.0);
        let (l, g) = target.log_density_and_gradient(x);
        log_density = l;
        *gradient = g;
        p.axpy(half, gradient, 1.0);
    }
    if steps == 0 {
        log_density = target.log_density(x);
    }
    log_density
}

/// A Hamiltonian Monte Carlo chain on `R^K`: its current state and acceptance counters.
#[derive(Debug, Clone, PartialEq)]
pub struct Hmc<const K: usize> {
    config: HmcConfig,
    position: SVector<f64, K>,
    log_density: f64,
    gradient: SVector<f64, K>,
    proposed: u64,
    accepted: u64,
    divergent: u64,
}

impl<const K: usize> Hmc<K> {
    /// A chain started at `start`.
    ///
    /// # Errors
    /// `NonFinite` when `start` is not finite; [`EstimateError::TargetNotFinite`] when the
    /// target's log-density or gradient is not finite there.
    pub fn new<T: Target<K> + ?Sized>(
        config: HmcConfig,
        target: &T,
        start: SVector<f64, K>,
    ) -> Result<Self> {
        let mut chain = Self {
            config,
            position: start,
            log_density: 0.0,
            gradient: SVector::zeros(),
            proposed: 0,
            accepted: 0,
            divergent: 0,
        };
        chain.set_position(target, start)?;
        Ok(chain)
    }

    /// A chain at the origin of [`crate::target::StandardGaussian`] (log-density 0, gradient
    /// 0): the whitened start used by the estimator, which needs no fallible check.
    pub fn at_standard_origin(config: HmcConfig) -> Self {
        Self {
            config,
            position: SVector::zeros(),
            log_density: 0.0,
            gradient: SVector::zeros(),
            proposed: 0,
            accepted: 0,
            divergent: 0,
        }
    }

    /// Moves the chain to `x` (keeps the counters).
    ///
    /// # Errors
    /// As [`Hmc::new`].
    pub fn set_position<T: Target<K> + ?Sized>(
        &mut self,
        target: &T,
        x: SVector<f64, K>,
    ) -> Result<()> {
        msp_types::error::check_all_finite("hmc.start", x.iter())?;
        let (l, g) = target.log_density_and_gradient(&x);
        if !l.is_finite() {
            return Err(EstimateError::TargetNotFinite {
                what: "log_density",
                value: l,
            });
        }
        if let Some(bad) = g.iter().find(|v| !v.is_finite()) {
            return Err(EstimateError::TargetNotFinite {
                what: "gradient",
                value: *bad,
            });
        }
        self.position = x;
        self.log_density = l;
        self.gradient = g;
        Ok(())
    }

    /// The settings.
    pub fn config(&self) -> &HmcConfig {
        &self.config
    }

    /// The current state of the chain.
    pub fn position(&self) -> &SVector<f64, K> {
        &self.position
    }

    /// `log pi` at the current state.
    pub fn log_density(&self) -> f64 {
        self.log_density
    }

    /// Fraction of proposals accepted since the last [`reset_counters`](Self::reset_counters),
    /// `None` before the first transition.
    pub fn acceptance_rate(&self) -> Option<f64> {
        (self.proposed > 0).then(|| self.accepted as f64 / self.proposed as f64)
    }

    /// Transitions proposed since the last reset.
    pub fn proposed(&self) -> u64 {
        self.proposed
    }

    /// Proposals rejected because the end point's log-density or energy was not finite.
    pub fn divergent(&self) -> u64 {
        self.divergent
    }

    /// Zeroes the acceptance counters (e.g. after burn-in).
    pub fn reset_counters(&mut self) {
        self.proposed = 0;
        self.accepted = 0;
        self.divergent = 0;
    }

    /// One HMC transition: fresh momentum `p ~ N(0, I)`, a jittered leapfrog trajectory, and
    /// the Metropolis test `accept with probability min(1, exp(H_0 - H_1))`. Returns whether
    /// the proposal was accepted. Uses `K / 2` (rounded up) random words for the momentum
    /// ([`ZigguratNormal`]) and one for the jitter and the Metropolis uniform (32 bits each).
    pub fn step<T: Target<K> + ?Sized, R: Rng + ?Sized>(
        &mut self,
        target: &T,
        rng: &mut R,
    ) -> bool {
        let mut p = SVector::<f64, K>::zeros();
        ZigguratNormal.fill(rng, p.as_mut_slice());
        let h0 = hamiltonian(self.log_density, &p);
        let bits = rng.next_u64();
        let to_unit = |b: u32| (f64::from(b) + 0.5) * (1.0 / 4_294_967_296.0);
        let jitter = self.config.step_jitter * (2.0 * to_unit(bits as u32) - 1.0);
        let u = to_unit((bits >> 32) as u32);
        let step = self.config.step_size * (1.0 + jitter);
        let mut x = self.position;
        let mut g = self.gradient;
        let l1 = leapfrog(target, &mut x, &mut p, &mut g, step, self.config.steps);
        let h1 = hamiltonian(l1, &p);
        self.proposed += 1;
        // A divergent trajectory (non-finite energy or gradient) is rejected.
        if !(h1.is_finite() && g.iter().all(|v| v.is_finite())) {
            self.divergent += 1;
            return false;
        }
        let log_ratio = h0 - h1;
        if log_ratio >= 0.0 || u.ln() < log_ratio {
            self.position = x;
            self.log_density = l1;
            self.gradient = g;
            self.accepted += 1;
            true
        } else {
            false
        }
    }

    /// Runs `iterations` transitions and discards them (burn-in), then resets the counters.
    pub fn warm_up<T: Target<K> + ?Sized, R: Rng + ?Sized>(
        &mut self,
        target: &T,
        rng: &mut R,
        iterations: usize,
    ) {
        for _ in 0..iterations {
            self.step(target, rng);
        }
        self.reset_counters();
    }

    /// Fills `out` with the chain's states, keeping every `thin`-th one (`thin` of 0 is read as
    /// 1). Allocates nothing.
    pub fn sample_into<T: Target<K> + ?Sized, R: Rng + ?Sized>(
        &mut self,
        target: &T,
        rng: &mut R,
        thin: usize,
        out: &mut [SVector<f64, K>],
    ) {
        let thin = thin.max(1);
        for slot in out.iter_mut() {
            for _ in 0..thin {
                self.step(target, rng);
            }
            *slot = self.position;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::target::StandardGaussian;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn config_validation_names_fields() {
        assert!(HmcConfig::new(0.1, 5, 0.0).is_ok());
        for (bad, field) in [
            (HmcConfig::new(0.0, 5, 0.1), "hmc.step_size"),
            (HmcConfig::new(f64::NAN, 5, 0.1), "hmc.step_size"),
            (HmcConfig::new(0.1, 0, 0.1), "hmc.steps"),
            (HmcConfig::new(0.1, 5, 1.0), "hmc.step_jitter"),
            (HmcConfig::new(0.1, 5, -0.1), "hmc.step_jitter"),
            (HmcConfig::new(0.1, 5, f64::INFINITY), "hmc.step_jitter"),
        ] {
            let e = bad.unwrap_err();
            assert!(e.to_string().contains(field), "{e}");
        }
        let c: HmcConfig = serde_json::from_str(r#"{"steps": 7}"#).unwrap();
        assert_eq!(c.steps(), 7);
        assert_eq!(c.step_size(), HmcConfig::default().step_size());
        assert!(serde_json::from_str::<HmcConfig>(r#"{"steps": 0}"#).is_err());
        assert!(serde_json::from_str::<HmcConfig>(r#"{"step": 0.1}"#).is_err());
        let back: HmcConfig = serde_json::from_str(&serde_json::to_string(&c).unwrap()).unwrap();
        assert_eq!(back, c);
    }

    #[test]
    fn bad_start_is_a_typed_error() {
        struct Cliff;
        impl Target<1> for Cliff {
            fn log_density(&self, x: &SVector<f64, 1>) -> f64 {
                if x[0] > 0.0 { -x[0] } else { f64::NEG_INFINITY }
            }
            fn gradient(&self, _x: &SVector<f64, 1>) -> SVector<f64, 1> {
                SVector::from([-1.0])
            }
        }
        let cfg = HmcConfig::default();
        assert!(matches!(
            Hmc::new(cfg, &Cliff, SVector::from([-1.0])),
            Err(EstimateError::TargetNotFinite {
                what: "log_density",
                ..
            })
        ));
        assert!(Hmc::new(cfg, &Cliff, SVector::from([f64::NAN])).is_err());
        // Proposals leaving the support are rejected, never accepted.
        let mut chain = Hmc::new(
            HmcConfig::new(2.0, 3, 0.0).unwrap(),
            &Cliff,
            SVector::from([0.1]),
        )
        .unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for _ in 0..200 {
            chain.step(&Cliff, &mut rng);
            assert!(chain.position()[0] > 0.0);
        }
        assert!(chain.divergent() > 0);
        assert!(chain.acceptance_rate().unwrap() < 1.0);
    }

    #[test]
    fn counters_and_thinning() {
        let t = StandardGaussian::<2>;
        let mut chain = Hmc::new(HmcConfig::default(), &t, SVector::zeros()).unwrap();
        assert_eq!(chain.acceptance_rate(), None);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        chain.warm_up(&t, &mut rng, 10);
        assert_eq!(chain.proposed(), 0);
        let mut out = [SVector::<f64, 2>::zeros(); 5];
        chain.sample_into(&t, &mut rng, 3, &mut out);
        assert_eq!(chain.proposed(), 15);
        assert_eq!(out[4], *chain.position());
        let rate = chain.acceptance_rate().unwrap();
        assert!(rate > 0.5 && rate <= 1.0, "{rate}");
    }
}
