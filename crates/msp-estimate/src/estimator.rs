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
use std::cell::{Cell, OnceCell};

use msp_types::{
    Contact, FeatureBelief, FeatureVector, HoleFeatures, SensorFrame, feature_covariance,
};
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
use crate::soa::{self, Particles, WallContact};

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
    /// `ln L_m`, the log of the sum of the unnormalised weights (after an exact update of a
    /// camera reading, `ln N` plus the log of the likelihood's expectation under the prior,
    /// which the sum estimates).
    pub log_normaliser: f64,
    /// HMC acceptance rate of this update's draws (`None` with exact sampling, and when no
    /// particles were drawn).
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
    /// The particles of the last update, coordinate-major (the loops over particles run on
    /// this layout).
    particles: Particles,
    /// The words and normals of a block of exact draws (allocated once).
    draw_block: Box<soa::DrawBlock>,
    /// The particles as feature vectors, built from `particles` on the first call of
    /// [`Estimator::particles`] after an update (or for a user likelihood).
    particles_aos: OnceCell<Vec<FeatureVector>>,
    /// The buffer `particles_aos` is built in (allocated once, in [`Estimator::new`]).
    particles_aos_spare: Cell<Vec<FeatureVector>>,
    /// Per particle: the cosine of the force to the wall normal (wall contacts).
    cosines: Vec<f64>,
    /// The instruction set of the loops over particles.
    simd: soa::Dispatch,
    touch_log: Vec<f64>,
    vision_log: Vec<f64>,
    log_weights: Vec<f64>,
    weights: Vec<f64>,
    position: PositionLikelihood,
    force: ForceCone,
    vision: VisionLikelihood,
    /// User models and whether each has a reading this update.
    extra: Vec<(Box<dyn Likelihood + Send>, bool)>,
    /// Camera readings the exact update's gate rejected in a row, and in all.
    gated: (u32, u64),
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

/// The particles as feature vectors, built once per update in the spare buffer.
fn particles_as_vectors<'a>(
    cell: &'a OnceCell<Vec<FeatureVector>>,
    spare: &Cell<Vec<FeatureVector>>,
    particles: &Particles,
) -> &'a [FeatureVector] {
    cell.get_or_init(|| {
        let mut v = spare.take();
        particles.write_to(&mut v);
        v
    })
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
            particles: Particles::zeros(n),
            draw_block: soa::DrawBlock::new(),
            particles_aos: OnceCell::new(),
            particles_aos_spare: Cell::new(Vec::with_capacity(n)),
            cosines: vec![0.0; n],
            simd: soa::Dispatch::detect(),
            touch_log: vec![0.0; n],
            vision_log: vec![0.0; n],
            log_weights: vec![0.0; n],
            weights: vec![0.0; n],
            extra: Vec::new(),
            gated: (0, 0),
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
        particles_as_vectors(
            &self.particles_aos,
            &self.particles_aos_spare,
            &self.particles,
        )
    }

    /// The normalised weights of the last update (11) that weighted particles.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// Camera readings the exact update's outlier gate rejected: in a row (until one is
    /// taken), and since the estimator was made.
    pub fn gated_readings(&self) -> (u32, u64) {
        self.gated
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
    /// Under the Bayesian product, a camera reading with its own covariance and no contact is
    /// updated in closed form ([`crate::conjugate`]; [`crate::likelihood::VisionConfig`]'s
    /// `exact_update`), behind an outlier gate of `gate_sigmas` standard deviations; after
    /// `gate_patience` readings rejected in a row the next is taken with the prior widened
    /// to meet it ([`crate::conjugate::Gate::Widen`]). No particles are drawn then, and
    /// [`Estimator::particles`] and [`Estimator::weights`] keep the previous update's.
    ///
    /// # Errors
    /// `NonFinite`/`OutOfRange` naming the bad measurement field;
    /// [`EstimateError::NoParticleExplainsMeasurement`] when every weight is zero, or the best
    /// log-weight is below `min_log_weight` (the caller keeps its prior);
    /// [`EstimateError::ReadingOutsideGate`] for a camera reading beyond the exact update's
    /// gate (the caller keeps its prior); `NotPositiveDefinite` when the widened prior has no
    /// Cholesky factor in floating point.
    pub fn update<R: Rng + ?Sized>(
        &mut self,
        prior: &FeatureBelief,
        measurement: &Measurement,
        rng: &mut R,
    ) -> Result<Estimate> {
        measurement.validate()?;
        // (6): the random walk.
        let (predicted, lower) = prior.widened_factored(&self.sigma_delta)?;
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
        if let (Integration::Product, false, false, Some((v, sigma))) = (
            self.config.integration,
            touch,
            extra_vision,
            self.vision.image_reading(),
        ) && self.config.vision.exact_update
            && let Some(u) = {
                // A camera reading with its own Sigma alone: the product's posterior in closed
                // form (no particles drawn; as if infinitely many, equally weighted), behind an
                // outlier gate on its distance from the prediction, which widens the prior
                // after enough rejections in a row (a belief the camera keeps contradicting).
                let vision = &self.config.vision;
                let gate = if self.gated.0 >= vision.gate_patience {
                    crate::conjugate::Gate::Widen(vision.gate_sigmas)
                } else {
                    crate::conjugate::Gate::Reject(vision.gate_sigmas)
                };
                match crate::conjugate::gaussian_reading(
                    &predicted,
                    v,
                    sigma,
                    self.config.floor_std_m,
                    gate,
                ) {
                    Err(e @ EstimateError::ReadingOutsideGate { .. }) => {
                        self.gated = (self.gated.0.saturating_add(1), self.gated.1 + 1);
                        return Err(e);
                    }
                    Err(e) => return Err(e),
                    Ok(u) => {
                        self.gated.0 = 0;
                        u
                    }
                }
            }
        {
            let n = self.particles.len() as f64;
            return Ok(Estimate {
                belief: u.belief,
                effective_sample_size: n,
                max_weight: 1.0 / n,
                log_normaliser: n.ln() + u.log_evidence,
                acceptance_rate: None,
                touch: false,
                vision: true,
            });
        }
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
        // (5): the particles.
        if let Some(v) = self.particles_aos.take() {
            self.particles_aos_spare.set(v);
        }
        let acceptance_rate = sampling::draw_soa(
            self.simd,
            predicted.mean(),
            &lower,
            &self.config.sampler,
            rng,
            &mut self.draw_block,
            &mut self.particles,
        );
        let integration: Integration = self.config.integration;
        let fused = !(extra_touch || extra_vision);
        let position_reading = self.position.reading();
        let force_reading = self.force.reading();
        let n = self.particles.len();
        let mut max_log_weight = f64::NEG_INFINITY;
        if let (true, Some((x, Contact::Wall(wall)))) = (fused, position_reading) {
            // A wall contact: the touch terms of every particle in one loop over the
            // coordinate arrays; the arc cosines of the force outside the cone and the vision
            // term per particle after it.
            let (model, inv_two_var, offset) = self.position.wall_parameters();
            let cos_theta_f = self.force.cos_theta_f();
            let contact = WallContact {
                wall,
                x_end: [x[0], x[1]],
                model,
                inv_two_var,
                offset,
                force: force_reading.map(|(d, _)| ([d[0], d[1]], cos_theta_f)),
            };
            let (max, outside) = soa::wall_touch(
                self.simd,
                &contact,
                &self.particles,
                &mut self.log_weights,
                &mut self.cosines,
            );
            if has_vision {
                // The vision term joins per particle; a valid particle keeps it even when its
                // touch term is -inf, so validity is read again here.
                let [a0, a1, b0, b1, c0, c1] = self.particles.columns();
                for k in 0..n {
                    if !(b0[k] > a0[k] && b0[k] > c0[k] && a1[k] > b1[k] && b1[k] > c1[k]) {
                        self.log_weights[k] = f64::NEG_INFINITY;
                        continue;
                    }
                    let mut t = self.log_weights[k];
                    let cos = self.cosines[k];
                    if !soa::inside_cone(cos, cos_theta_f) {
                        t += self.force.outside_wall_cone(cos);
                    }
                    let v = self.vision.log_likelihood(&self.particles.get(k));
                    let l = integration.combine(Some(t), Some(v));
                    self.log_weights[k] = l;
                    // NaN never wins a comparison.
                    if l > max_log_weight {
                        max_log_weight = l;
                    }
                }
            } else if !outside {
                // Without vision (11) is the touch term itself (`t + 0` in the product: `t` is
                // never -0), and without a force outside the cone that is all.
                max_log_weight = max;
            } else {
                // An invalid particle's -inf stays; the force outside the cone is added.
                for (l, &cos) in self.log_weights[..n].iter_mut().zip(&self.cosines[..n]) {
                    if !soa::inside_cone(cos, cos_theta_f) {
                        *l += self.force.outside_wall_cone(cos);
                    }
                    let v = integration.combine(Some(*l), None);
                    *l = v;
                    if v > max_log_weight {
                        max_log_weight = v;
                    }
                }
            }
        } else {
            for i in 0..n {
                let z = &self.particles.get(i);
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
        }
        if !fused {
            let particles = particles_as_vectors(
                &self.particles_aos,
                &self.particles_aos_spare,
                &self.particles,
            );
            for (l, _) in self.extra.iter().filter(|(_, has)| *has) {
                let out = match l.channel() {
                    Channel::Touch => &mut self.touch_log,
                    Channel::Vision => &mut self.vision_log,
                };
                l.accumulate(particles, out);
            }
            for i in 0..n {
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
                particles: n,
                max_log_weight,
            });
        }
        // (11) L_m, then (12)-(15).
        let (belief, summary) = refit::normalise_and_refit_soa(
            self.simd,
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::likelihood::PositionModel;
    use crate::sampling::SamplerKind;
    use msp_types::Wall;
    use nalgebra::{Rotation2, Vector6};
    use rand::SeedableRng;
    use rand::rngs::Xoshiro256PlusPlus;

    /// The update as it was written per particle on `[FeatureVector]` (before the
    /// coordinate-major loops), for the models of `est`: the oracle the loops must match bit
    /// for bit. Returns the estimate, the particles and the weights.
    fn reference_update<R: Rng + ?Sized>(
        est: &mut Estimator,
        prior: &FeatureBelief,
        measurement: &Measurement,
        rng: &mut R,
    ) -> (Estimate, Vec<FeatureVector>, Vec<f64>) {
        let predicted = prior.widened(&est.sigma_delta).unwrap();
        let has_position = est.position.prepare(measurement, prior);
        let has_force = est.force.prepare(measurement, prior);
        let has_vision = est.vision.prepare(measurement, prior);
        let touch = has_position || has_force;
        let vision = has_vision;
        assert!(touch || vision);
        let lower = predicted.covariance().cholesky().unwrap().l();
        let n = est.config.particles;
        let mut particles = vec![FeatureVector::zeros(); n];
        let acceptance_rate = sampling::draw(
            predicted.mean(),
            &lower,
            &est.config.sampler,
            rng,
            &mut particles,
        );
        let integration = est.config.integration;
        let position_reading = est.position.reading();
        let force_reading = est.force.reading();
        let mut log_weights = vec![0.0; n];
        let mut max_log_weight = f64::NEG_INFINITY;
        for (z, lw) in particles.iter().zip(&mut log_weights) {
            if !particle::is_hole_triangle(z) {
                *lw = f64::NEG_INFINITY;
                continue;
            }
            let mut t = 0.0;
            match (position_reading, force_reading) {
                (Some((x, contact)), force) => {
                    let frames = ContactFrames::of(z, contact);
                    t += est.position.log_likelihood_frames(&frames, &x);
                    if let Some((dir, _)) = force {
                        t += est.force.log_likelihood_frames(&frames, &dir);
                    }
                }
                (None, Some(_)) => t += est.force.log_likelihood(z),
                (None, None) => {}
            }
            let v = if has_vision {
                est.vision.log_likelihood(z)
            } else {
                0.0
            };
            let l = integration.combine(touch.then_some(t), vision.then_some(v));
            *lw = l;
            if l > max_log_weight {
                max_log_weight = l;
            }
        }
        let mut weights = vec![0.0; n];
        let (belief, summary) = refit::normalise_and_refit(
            &particles,
            &log_weights,
            max_log_weight,
            &mut weights,
            est.config.floor_std_m,
        )
        .unwrap();
        let e = Estimate {
            belief,
            effective_sample_size: summary.effective_sample_size,
            max_weight: summary.max_weight,
            log_normaliser: summary.log_normaliser,
            acceptance_rate,
            touch,
            vision,
        };
        (e, particles, weights)
    }

    /// Measurements of every kind the update distinguishes: wall contacts on both walls with
    /// the force inside and outside the cone, a seat, a visible camera alone and with a
    /// contact. (A contact always has a force: a zero force fails validation.)
    fn measurements() -> Vec<Measurement> {
        let truth = HoleFeatures::new(
            Vector2::new(0.0, 0.01),
            Vector2::new(0.08, 0.0),
            Vector2::new(0.0, -0.01),
        )
        .unwrap();
        let classifier = msp_types::WallClassifier::default();
        let mut out = Vec::new();
        for wall in [Wall::Ab, Wall::Cb] {
            let (p, b) = truth.wall(wall);
            let n = truth.inward_normal(wall);
            for (s, tilt, magnitude) in [(0.6, 0.1, 5.0), (0.3, -0.25, 3.0), (0.9, 0.28, 8.0)] {
                let x_end = p + (b - p) * s - n * 0.1e-3;
                let force = Rotation2::new(tilt) * n * magnitude;
                out.push(Measurement::from_contact(x_end, force, &classifier).unwrap());
            }
            let mut outside = out[out.len() - 2];
            outside.force = Rotation2::new(0.6) * n * 5.0;
            out.push(outside);
        }
        let mut seat = out[0];
        seat.contact = Some(Contact::Seat);
        seat.x_end = *truth.b();
        out.push(seat);
        let far = Vector2::new(-0.1, 0.0);
        let mut camera = Measurement::from_vision(far, truth.to_vector());
        camera.x_end = far;
        out.push(camera);
        // A contact 32 mm from B while the camera sees (the tests set d_v = 10 mm).
        let mut both = out[0];
        both.vision = Some(truth.to_vector() + Vector6::repeat(1e-3));
        out.push(both);
        out
    }

    #[test]
    fn the_particle_loops_match_the_per_particle_code_bit_for_bit() {
        let prior = FeatureBelief::diagonal(
            FeatureVector::new(0.0, 0.011, 0.08, 0.001, 0.0, -0.009),
            FeatureVector::repeat(1e-3),
        )
        .unwrap();
        let mut cases = 0;
        // 333 particles: 84 blocks of the refit's four (an even count, every pair of blocks
        // together), a vector remainder, 5 blocks of 64 exact draws and 13 more; 337: 85
        // blocks (the last one alone).
        for (kind, count) in [
            (SamplerKind::Exact, 333),
            (SamplerKind::Hmc, 333),
            (SamplerKind::Exact, 337),
            (SamplerKind::Hmc, 337),
        ] {
            for model in [PositionModel::SumOfDistances, PositionModel::Perpendicular] {
                for integration in [Integration::Weighted, Integration::Product] {
                    for (i, m) in measurements().iter().enumerate() {
                        let mut config = EstimatorConfig {
                            particles: count,
                            integration,
                            ..EstimatorConfig::default()
                        };
                        config.sampler.kind = kind;
                        config.position.model = model;
                        config.vision.d_v_m = 0.01;
                        let mut new = Estimator::new(config).unwrap();
                        let mut old = Estimator::new(config).unwrap();
                        let seed = 100 + i as u64;
                        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
                        let got = match new.update(&prior, m, &mut rng) {
                            Ok(got) => got,
                            Err(e) => {
                                eprintln!("skipped measurement {i}: {e}");
                                continue;
                            }
                        };
                        let mut rng_ref = Xoshiro256PlusPlus::seed_from_u64(seed);
                        let (want, particles, weights) =
                            reference_update(&mut old, &prior, m, &mut rng_ref);
                        let what =
                            format!("{kind:?} {count} {model:?} {integration:?} measurement {i}");
                        // The baseline path, one particle at a time, gives the same bits.
                        let mut baseline = Estimator::new(config).unwrap();
                        baseline.simd = soa::Dispatch::scalar();
                        let mut rng_base = Xoshiro256PlusPlus::seed_from_u64(seed);
                        let base = baseline.update(&prior, m, &mut rng_base).unwrap();
                        assert_eq!(got, base, "{what}");
                        assert_eq!(new.particles(), baseline.particles(), "{what}");
                        assert_eq!(new.weights(), baseline.weights(), "{what}");
                        assert_eq!(new.particles(), &particles[..], "{what}");
                        assert_eq!(new.weights(), &weights[..], "{what}");
                        assert_eq!(got, want, "{what}");
                        // The same random words were taken.
                        assert_eq!(rng.next_u64(), rng_ref.next_u64(), "{what}");
                        cases += 1;
                    }
                }
            }
        }
        assert_eq!(cases, 4 * 2 * 2 * 11);
    }
}
