//! The estimator: one Gaussian-particle-filter update per exploration, (4)-(15).
//!
//! In standard terms (Kotecha and Djuric's Gaussian particle filter): widen the prior by the
//! random walk (6), draw `N` particles from it (5), weight them by the measurement likelihoods
//! (7)-(11) alone (they were drawn from the prior, so it is not multiplied in again), and refit
//! a Gaussian from the weighted moments (13)-(15). There is no resampling step. The next prior
//! is whatever the caller hands to the next [`Estimator::update`]: in the MSP, the corrected
//! mean of (44) from msp-correct; without a correction step, the refit itself.
//!
//! The estimator owns its particle, log-weight and weight buffers, sized once in
//! [`Estimator::new`]; an update allocates nothing.

use core::fmt;

use msp_types::{FeatureBelief, FeatureVector, HoleFeatures, SensorFrame, feature_covariance};
use nalgebra::{Matrix6, Vector2};
use rand::Rng;

use crate::config::EstimatorConfig;
use crate::error::{EstimateError, Result};
use crate::integration::Integration;
use crate::likelihood::{Channel, ForceCone, Likelihood, PositionLikelihood, VisionLikelihood};
use crate::measurement::Measurement;
use crate::particle::{self, ContactFrames};
use crate::refit;
use crate::sampling;

/// The result of one update: the refit belief `N(mu_z0, Sigma_z)` of (12)-(15) and how well
/// the particles carried it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// Mean (13), the paper's `X_d0` as `[A1, A2, B1, B2, C1, C2]`, and covariance (14)-(15)
    /// about it, floored to stay symmetric positive definite.
    pub belief: FeatureBelief,
    /// Particle-weight effective sample size `1 / sum w_i^2`, in `[1, N]`.
    pub effective_sample_size: f64,
    /// The largest normalised weight.
    pub max_weight: f64,
    /// `ln L_m`, the log of the sum of the unnormalised weights.
    pub log_normaliser: f64,
    /// HMC acceptance rate of this update's draws (`None` with exact sampling).
    pub acceptance_rate: Option<f64>,
    /// Whether a touch term (contact) informed the weights.
    pub touch: bool,
    /// Whether a vision term (camera visible) informed the weights.
    pub vision: bool,
}

impl Estimate {
    /// The mean features `X_d0` of (13).
    pub fn mean(&self) -> &FeatureVector {
        self.belief.mean()
    }

    /// The estimated target `X_e = P^b` (vertex `B` of the mean).
    pub fn target(&self) -> Vector2<f64> {
        particle::b(self.belief.mean())
    }

    /// The mean as a validated triangle.
    ///
    /// # Errors
    /// `DegenerateTriangle` when the weighted mean of valid triangles is not one (possible in
    /// principle for a widely spread cloud).
    pub fn features(&self) -> Result<HoleFeatures> {
        Ok(HoleFeatures::from_vector(self.belief.mean())?)
    }
}

/// The interactive-exploration estimator of section 3.1.
pub struct Estimator {
    config: EstimatorConfig,
    sigma_delta: Matrix6<f64>,
    particles: Vec<FeatureVector>,
    touch_log: Vec<f64>,
    vision_log: Vec<f64>,
    log_weights: Vec<f64>,
    weights: Vec<f64>,
    position: PositionLikelihood,
    force: ForceCone,
    vision: VisionLikelihood,
    /// User models and whether each has a reading this update.
    extra: Vec<(Box<dyn Likelihood + Send>, bool)>,
}

impl fmt::Debug for Estimator {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Estimator")
            .field("config", &self.config)
            .field("particles", &self.particles.len())
            .field("extra_likelihoods", &self.extra.len())
            .finish_non_exhaustive()
    }
}

impl TryFrom<EstimatorConfig> for Estimator {
    type Error = EstimateError;
    fn try_from(config: EstimatorConfig) -> Result<Self> {
        Self::new(config)
    }
}

impl Estimator {
    /// An estimator with its buffers sized for `config.particles`.
    ///
    /// # Errors
    /// As [`EstimatorConfig::validate`] (for instance `estimator.particles` = 0).
    pub fn new(config: EstimatorConfig) -> Result<Self> {
        config.validate()?;
        let n = config.particles;
        let sigma_delta =
            feature_covariance(&config.random_walk_std_m, &config.translation_walk_std_m);
        Ok(Self {
            position: config.position.build()?,
            force: ForceCone::new(&config.force)?,
            vision: VisionLikelihood::new(&config.vision)?,
            config,
            sigma_delta,
            particles: vec![FeatureVector::zeros(); n],
            touch_log: vec![0.0; n],
            vision_log: vec![0.0; n],
            log_weights: vec![0.0; n],
            weights: vec![0.0; n],
            extra: Vec::new(),
        })
    }

    /// The settings.
    pub fn config(&self) -> &EstimatorConfig {
        &self.config
    }

    /// The random-walk covariance `Sigma_Delta` of (6): the per-corner part plus the shared
    /// translation ([`msp_types::feature_covariance`] of
    /// [`EstimatorConfig::random_walk_std_m`] and [`EstimatorConfig::translation_walk_std_m`]).
    pub fn sigma_delta(&self) -> &Matrix6<f64> {
        &self.sigma_delta
    }

    /// Adds a user sensor model (its [`Channel`] says which term of (11) it joins). Call before
    /// the updates: this allocates.
    pub fn add_likelihood(&mut self, likelihood: Box<dyn Likelihood + Send>) {
        self.extra.push((likelihood, false));
    }

    /// The particles of the last update (5).
    pub fn particles(&self) -> &[FeatureVector] {
        &self.particles
    }

    /// The normalised weights of the last update (11).
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// The update of a planar sensor frame (see [`Measurement::from_frame`]).
    ///
    /// Call it once per exploration, not once per control step: a camera holds its last image
    /// between captures, and scoring the same image (or the same contact) at every step would
    /// count one piece of evidence many times and collapse the covariance. The MSP strategy of
    /// msp-control takes a camera frame only when its `Vision::t_capture` is new.
    ///
    /// # Errors
    /// As [`Measurement::from_frame`] and [`Estimator::update`].
    pub fn update_frame<const N: usize, R: Rng + ?Sized>(
        &mut self,
        prior: &FeatureBelief,
        frame: &SensorFrame<N, 2>,
        rng: &mut R,
    ) -> Result<Estimate> {
        let m = Measurement::from_frame(frame)?;
        self.update(prior, &m, rng)
    }

    /// One update, (4)-(15): draw from `N(mu, Sigma + Sigma_Delta)`, weight by the
    /// likelihoods, refit.
    ///
    /// Particles that are not valid hole triangles (the prior's tails can reach them) get zero
    /// weight: the prior is truncated to the set of valid triangles.
    ///
    /// A measurement that no likelihood reads (no contact, the camera absent or occluded) has
    /// nothing to integrate: the result is the predicted prior `N(mu, Sigma + Sigma_Delta)`
    /// exactly, with no sampling (so no Monte Carlo noise), and [`Estimator::particles`] and
    /// [`Estimator::weights`] keep the previous update's.
    ///
    /// # Errors
    /// `NonFinite`/`OutOfRange` naming the bad measurement field;
    /// [`EstimateError::NoParticleExplainsMeasurement`] when every weight is zero, or the best
    /// log-weight is below `min_log_weight` (the caller keeps its prior); `NotPositiveDefinite` when the widened prior has no Cholesky factor
    /// in floating point.
    pub fn update<R: Rng + ?Sized>(
        &mut self,
        prior: &FeatureBelief,
        measurement: &Measurement,
        rng: &mut R,
    ) -> Result<Estimate> {
        measurement.validate()?;
        // (6): the random walk.
        let predicted = prior.widened(&self.sigma_delta)?;
        // (7)-(10): each sensor reads its part of the measurement.
        let has_position = self.position.prepare(measurement, prior);
        let has_force = self.force.prepare(measurement, prior);
        let has_vision = self.vision.prepare(measurement, prior);
        let mut touch = has_position || has_force;
        let mut vision = has_vision;
        let mut extra_touch = false;
        let mut extra_vision = false;
        for (l, has) in &mut self.extra {
            *has = l.prepare(measurement, prior);
            if *has {
                match l.channel() {
                    Channel::Touch => extra_touch = true,
                    Channel::Vision => extra_vision = true,
                }
            }
        }
        touch |= extra_touch;
        vision |= extra_vision;
        if !touch && !vision {
            // Nothing to integrate in (11): the posterior is the predicted prior itself. Sampling
            // and refitting it would only add Monte Carlo noise, so it is returned exactly.
            let n = self.particles.len() as f64;
            return Ok(Estimate {
                belief: predicted,
                effective_sample_size: n,
                max_weight: 1.0 / n,
                log_normaliser: 0.0,
                acceptance_rate: None,
                touch: false,
                vision: false,
            });
        }
        let lower = predicted
            .covariance()
            .cholesky()
            .ok_or_else(|| msp_types::Error::NotPositiveDefinite {
                field: "estimator.predicted_covariance".into(),
                reason: "no Cholesky factor in floating point",
            })?
            .l();
        // (5): the particles.
        let acceptance_rate = sampling::draw(
            predicted.mean(),
            &lower,
            &self.config.sampler,
            rng,
            &mut self.particles,
        );
        let integration: Integration = self.config.integration;
        let fused = !(extra_touch || extra_vision);
        let position_reading = self.position.reading();
        let mut max_log_weight = f64::NEG_INFINITY;
        let force_reading = self.force.reading();
        for i in 0..self.particles.len() {
            let z = &self.particles[i];
            if !particle::is_hole_triangle(z) {
                self.log_weights[i] = f64::NEG_INFINITY;
                continue;
            }
            // The position and force models share the particle's wall frames.
            let mut t = 0.0;
            match (position_reading, force_reading) {
                (Some((x, contact)), force) => {
                    let frames = ContactFrames::of(z, contact);
                    t += self.position.log_likelihood_frames(&frames, &x);
                    if let Some((dir, _)) = force {
                        t += self.force.log_likelihood_frames(&frames, &dir);
                    }
                }
                (None, Some(_)) => t += self.force.log_likelihood(z),
                (None, None) => {}
            }
            let v = if has_vision {
                self.vision.log_likelihood(z)
            } else {
                0.0
            };
            if fused {
                let l = integration.combine(touch.then_some(t), vision.then_some(v));
                self.log_weights[i] = l;
                // NaN never wins a comparison.
                if l > max_log_weight {
                    max_log_weight = l;
                }
            } else {
                self.log_weights[i] = 0.0;
                self.touch_log[i] = t;
                self.vision_log[i] = v;
            }
        }
        if !fused {
            for (l, _) in self.extra.iter().filter(|(_, has)| *has) {
                let out = match l.channel() {
                    Channel::Touch => &mut self.touch_log,
                    Channel::Vision => &mut self.vision_log,
                };
                l.accumulate(&self.particles, out);
            }
            for i in 0..self.particles.len() {
                let l = self.log_weights[i]
                    + integration.combine(
                        touch.then_some(self.touch_log[i]),
                        vision.then_some(self.vision_log[i]),
                    );
                self.log_weights[i] = l;
                if l > max_log_weight {
                    max_log_weight = l;
                }
            }
        }
        // `max_log_weight` is never NaN (it only grows by `>` from -inf).
        if max_log_weight < self.config.min_log_weight {
            return Err(EstimateError::NoParticleExplainsMeasurement {
                particles: self.particles.len(),
                max_log_weight,
            });
        }
        // (11) L_m, then (12)-(15).
        let (belief, summary) = refit::normalise_and_refit(
            &self.particles,
            &self.log_weights,
            max_log_weight,
            &mut self.weights,
            self.config.floor_std_m,
        )?;
        Ok(Estimate {
            belief,
            effective_sample_size: summary.effective_sample_size,
            max_weight: summary.max_weight,
            log_normaliser: summary.log_normaliser,
            acceptance_rate,
            touch,
            vision,
        })
    }
}
