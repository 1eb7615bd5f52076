//! Behaviour of the whole corrector: the paper's Figs. 10 and 11, bad input, ablation
//! switches, and properties of the corrected triangle.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use msp_correct::itc::Rule2Branch;
use msp_correct::mac::MacCase;
use msp_correct::{CorrectError, Corrector, CorrectorConfig, Observation, SlideAnchor};
use msp_types::nalgebra::Vector2;
use msp_types::{Contact, Decision, FeatureVector, HoleFeatures, SensorFrame, Wall};
use proptest::prelude::*;

const ANGLE: f64 = 0.12;
const DEPTH: f64 = 0.08;

fn hole() -> HoleFeatures {
    HoleFeatures::symmetric(Vector2::new(DEPTH, 0.0), ANGLE, DEPTH).unwrap()
}

fn shape(b: [f64; 2], angle_ab: f64, depth_ab: f64, angle_cb: f64, depth_cb: f64) -> FeatureVector {
    HoleFeatures::from_shape(
        Vector2::new(b[0], b[1]),
        angle_ab,
        depth_ab,
        angle_cb,
        depth_cb,
    )
    .unwrap()
    .to_vector()
}

fn at_rest() -> Observation {
    Observation::new(Vector2::new(0.06, 0.0), Vector2::zeros())
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-12
}

/// A corrector whose histories hold the true shape once (credibility 1).
fn primed(config: CorrectorConfig) -> Corrector {
    let mut c = Corrector::with_prior(config, hole()).unwrap();
    c.step(&hole().to_vector(), &at_rest()).unwrap();
    c
}

// ---- Fig. 10 ----

#[test]
fn fig10a_an_angle_near_the_reference_is_kept_on_both_walls() {
    let mut c = primed(CorrectorConfig::default());
    // AB at 0.20 rad (far: |e| = 0.08 = nu_2), CB at 0.13 rad (near: |e| = 0.01 <= nu_1).
    let out = c
        .step(&shape([DEPTH, 0.0], 0.20, DEPTH, 0.13, DEPTH), &at_rest())
        .unwrap();
    let angle = out.trace.mac.unwrap().angle;
    assert_eq!(angle.case, MacCase::SecondTrue);
    assert!(close(angle.corrected, 0.13));
    assert!(close(out.features.wall_angle(Wall::Ab), 0.13));
    assert!(close(out.features.wall_angle(Wall::Cb), 0.13));
    // The history now holds 0.12 (p = 1) and 0.13 (p = 1): reference 0.125.
    assert!(close(c.angle_history().reference().unwrap(), 0.125));
}

#[test]
fn fig10b_no_depth_near_the_reference_gives_the_reference_depth() {
    let mut c = primed(CorrectorConfig::default());
    // Depths 70 mm and 91 mm against the reference 80 mm: both beyond nu_2 = 8 mm.
    let out = c
        .step(&shape([DEPTH, 0.0], ANGLE, 0.070, ANGLE, 0.091), &at_rest())
        .unwrap();
    let depth = out.trace.mac.unwrap().depth;
    assert_eq!(depth.case, MacCase::BothFalse);
    assert_eq!(depth.credibility, 0.9);
    assert!(close(depth.corrected, DEPTH));
    assert!(close(out.features.wall_depth(Wall::Ab), DEPTH));
    assert!(close(out.features.wall_depth(Wall::Cb), DEPTH));
    // The reference re-entered with 0.9 leaves the reference at 80 mm.
    assert!(close(c.depth_history().reference().unwrap(), DEPTH));
}

// ---- Fig. 11: a collision with BC (= CB) ----

/// Where a Fig. 11 slide starts: the previous target (Previous, which here is farther from
/// `CB` than the MAC estimate) or the MAC estimate (Corrected, the default).
fn slide_start(
    anchor: SlideAnchor,
    previous: Vector2<f64>,
    after_mac: Vector2<f64>,
) -> Vector2<f64> {
    match anchor {
        SlideAnchor::Previous => previous,
        SlideAnchor::Corrected => after_mac,
    }
}

#[test]
fn fig11a_bc_collision_with_a_shallower_estimate_slides_along_ba() {
    for anchor in [SlideAnchor::Corrected, SlideAnchor::Previous] {
        let cfg = CorrectorConfig {
            slide_anchor: anchor,
            ..CorrectorConfig::default()
        };
        let mut c = primed(cfg);
        let previous = *c.previous().unwrap().b();
        // The MAC estimate lies 1.5 mm shallower and 0.7 mm to the side (towards CB) of the
        // previous target.
        let est = shape([DEPTH - 0.0015, -0.0007], ANGLE, DEPTH, ANGLE, DEPTH);
        let obs = at_rest().with_wall(Some(Wall::Cb));
        let out = c.step(&est, &obs).unwrap();
        let r2 = out.trace.rule2.unwrap();
        assert_eq!(r2.branch, Rule2Branch::NotDeeper);
        assert_eq!(r2.slide_along, Wall::Ab);
        // Less the margin epsilon, the move from the start point is along B -> A.
        let start = slide_start(anchor, previous, *out.trace.after_mac.b());
        let b = out.target();
        let m = b - Vector2::new(previous[0], start[1]) - Vector2::new(0.0, cfg.epsilon_m);
        let ba = (out.features.a() - out.features.b()).normalize();
        assert!(
            (m.normalize() - ba).norm() < 1e-9,
            "{anchor:?}: {m:?} vs {ba:?}"
        );
        assert!(close(b[0], DEPTH - 0.0015));
        assert!(b[1] > start[1], "away from CB");
        assert!(b[1] > out.trace.after_mac.b()[1], "away from CB");
    }
}

#[test]
fn fig11b_bc_collision_with_a_deeper_estimate_slides_along_bc() {
    for anchor in [SlideAnchor::Corrected, SlideAnchor::Previous] {
        let mut c = primed(CorrectorConfig {
            slide_anchor: anchor,
            ..CorrectorConfig::default()
        });
        let previous = *c.previous().unwrap().b();
        let est = shape([DEPTH + 0.0015, -0.0007], ANGLE, DEPTH, ANGLE, DEPTH);
        let out = c.step(&est, &at_rest().with_wall(Some(Wall::Cb))).unwrap();
        let r2 = out.trace.rule2.unwrap();
        assert_eq!(r2.branch, Rule2Branch::Deeper);
        assert_eq!(r2.slide_along, Wall::Cb);
        // The move continues the direction C -> B past the start point (at the previous
        // target's depth).
        let start = slide_start(anchor, previous, *out.trace.after_mac.b());
        let m = out.target() - Vector2::new(previous[0], start[1]);
        let cb = (out.features.b() - out.features.c()).normalize();
        assert!((m.normalize() - cb).norm() < 1e-9, "{anchor:?}");
        assert!(out.target()[1] > start[1]);
        assert!(out.target()[1] > out.trace.after_mac.b()[1]);
    }
}

#[test]
fn rule2_by_default_keeps_the_estimates_lateral_coordinate() {
    // The review's case through the corrector: previous B2 = 0, an AB collision, d = 0.
    // Estimates at B2 = -3 mm and +3 mm end epsilon away from AB from where they are, not
    // both at -0.2 mm; and with the Previous anchor the -3 mm one still does not move back
    // towards AB.
    for anchor in [SlideAnchor::Corrected, SlideAnchor::Previous] {
        for b2 in [-0.003, 0.003] {
            let mut c = primed(CorrectorConfig {
                slide_anchor: anchor,
                ..CorrectorConfig::default()
            });
            assert_eq!(c.previous().unwrap().b()[1], 0.0);
            let est = shape([DEPTH, b2], ANGLE, DEPTH, ANGLE, DEPTH);
            let out = c.step(&est, &at_rest().with_wall(Some(Wall::Ab))).unwrap();
            let expected = match (anchor, b2 > 0.0) {
                (SlideAnchor::Previous, true) => -0.0002,
                _ => b2 - 0.0002,
            };
            assert!(
                (out.target()[1] - expected).abs() < 1e-12,
                "{anchor:?} {b2}: {}",
                out.target()[1]
            );
        }
    }
}

// ---- Both rules on both walls through the corrector ----

#[test]
fn rules_1_and_2_together_on_both_walls() {
    let cfg = CorrectorConfig::default();
    for (wall, sign) in [(Wall::Ab, -1.0), (Wall::Cb, 1.0)] {
        let mut c = Corrector::with_prior(cfg, hole()).unwrap();
        // First exploration: target 80 mm, end at 79.3 mm.
        let first = Observation::new(Vector2::new(DEPTH - 0.0007, 0.0), Vector2::zeros());
        c.step(&hole().to_vector(), &first).unwrap();
        // Second: the end approached at 10 mm/s to 79.5 mm (0.2 mm nearer), the estimate runs
        // 3 mm deeper: the distance grows from 0.7 to 3.5 mm, held at 80 mm; the end is 0.5 mm
        // short of it and the previous decision was Unfinish: pushed to 80.5 mm. Then
        // d = +0.5 mm: rule 2 slides along the collided wall by tan(0.12) * 0.5 mm, away from
        // it, from the MAC target's lateral 0.4 mm.
        let est = shape([DEPTH + 0.003, 0.0004], ANGLE, DEPTH, ANGLE, DEPTH);
        let obs = Observation::new(Vector2::new(DEPTH - 0.0005, 0.0), Vector2::new(0.01, 0.0))
            .with_wall(Some(wall))
            .with_previous_decision(Some(Decision::Unfinish));
        let out = c.step(&est, &obs).unwrap();
        let r1 = out.trace.rule1.unwrap();
        assert!(r1.held && r1.pushed, "{wall:?}");
        assert!((r1.gamma.unwrap() - 0.0028).abs() < 1e-12);
        let r2 = out.trace.rule2.unwrap();
        assert_eq!(r2.branch, Rule2Branch::Deeper);
        assert_eq!(r2.slide_along, wall);
        let b = out.target();
        assert!(close(b[0], DEPTH + cfg.push_forward_m));
        assert!(
            close(b[1], 0.0004 + sign * ANGLE.tan() * cfg.push_forward_m),
            "{wall:?} {b:?}"
        );
        // The next prior is the corrected triangle itself; the end is remembered.
        assert_eq!(c.previous(), Some(&out.features));
        assert_eq!(c.previous_end(), Some(&obs.end_position));
        assert_eq!(out.mean(), out.features.to_vector());
    }
}

#[test]
fn rule1_compares_the_distance_with_the_previous_explorations_end() {
    // Two explorations approaching at 5 mm/s. The end advances 5 mm (70 -> 75 mm) while the
    // estimate deepens 3 mm (80 -> 83 mm): the end-to-target distance shrinks from 10 to
    // 8 mm, so the deeper target is kept (the printed (36), gamma = b1^t - b1^{t-1}, would
    // hold it at 80 mm).
    let approaching = Vector2::new(0.005, 0.0);
    let mut c = Corrector::with_prior(CorrectorConfig::default(), hole()).unwrap();
    assert_eq!(c.previous_end(), None);
    let first = Observation::new(Vector2::new(0.070, 0.0), approaching);
    let out = c.step(&hole().to_vector(), &first).unwrap();
    // No previous end yet: no distance to compare.
    assert_eq!(out.trace.rule1.unwrap().gamma, None);
    assert_eq!(c.previous_end(), Some(&Vector2::new(0.070, 0.0)));
    let deeper = shape([DEPTH + 0.003, 0.0], ANGLE, DEPTH, ANGLE, DEPTH);
    let mut held = c.clone();
    let out = c
        .step(
            &deeper,
            &Observation::new(Vector2::new(0.075, 0.0), approaching),
        )
        .unwrap();
    let r1 = out.trace.rule1.unwrap();
    assert!(
        !r1.held && (r1.gamma.unwrap() + 0.002).abs() < 1e-12,
        "{r1:?}"
    );
    assert!(close(out.target()[0], DEPTH + 0.003));
    // The same estimate with the end advanced only 1 mm: the distance grows by 2 mm, held.
    let out = held
        .step(
            &deeper,
            &Observation::new(Vector2::new(0.071, 0.0), approaching),
        )
        .unwrap();
    let r1 = out.trace.rule1.unwrap();
    assert!(
        r1.held && (r1.gamma.unwrap() - 0.002).abs() < 1e-12,
        "{r1:?}"
    );
    assert!(close(out.target()[0], DEPTH));
    // A reset forgets the end.
    held.reset(Some(hole()));
    assert_eq!(held.previous_end(), None);
}

#[test]
fn end_velocity_is_the_approach_velocity_passed_in() {
    // from_frame takes the frame's own velocity; with_end_velocity replaces it with the
    // approach velocity at the episode's onset, which is what rule 1 reads.
    let mut frame = SensorFrame::<4, 2>::zeroed(0.0);
    frame.x_end = Vector2::new(0.071, 0.0);
    let settled = Observation::from_frame(&frame, None);
    assert_eq!(settled.end_velocity, Vector2::zeros());
    let onset = settled.with_end_velocity(Vector2::new(0.005, 0.0));
    let deeper = shape([DEPTH + 0.003, 0.0], ANGLE, DEPTH, ANGLE, DEPTH);
    for (obs, advancing) in [(settled, false), (onset, true)] {
        let mut c = Corrector::with_prior(CorrectorConfig::default(), hole()).unwrap();
        c.step(
            &hole().to_vector(),
            &Observation::new(Vector2::new(0.070, 0.0), Vector2::zeros()),
        )
        .unwrap();
        let r1 = c.step(&deeper, &obs).unwrap().trace.rule1.unwrap();
        assert_eq!((r1.advancing, r1.held), (advancing, advancing));
    }
}

#[test]
fn seat_contact_and_no_contact_leave_rule_2_idle() {
    let est = shape([DEPTH + 0.001, 0.0003], ANGLE, DEPTH, ANGLE, DEPTH);
    for contact in [None, Some(Contact::Seat)] {
        let mut c = primed(CorrectorConfig::default());
        let out = c.step(&est, &at_rest().with_contact(contact)).unwrap();
        assert!(out.trace.rule2.is_none());
        assert_eq!(out.target(), Vector2::new(DEPTH + 0.001, 0.0003));
    }
    // A wall contact from a sensor frame does reach rule 2.
    let mut frame = SensorFrame::<4, 2>::zeroed(0.0);
    frame.x_end = Vector2::new(0.06, 0.0);
    frame.contact = Some(Contact::Wall(Wall::Ab));
    let obs = Observation::from_frame(&frame, Some(Decision::Unfinish));
    assert_eq!(obs.collided, Some(Wall::Ab));
    let mut c = primed(CorrectorConfig::default());
    assert!(c.step(&est, &obs).unwrap().trace.rule2.is_some());
}

// ---- Ablation switches ----

#[test]
fn disabling_mac_keeps_the_estimate_shape_and_records_no_history() {
    let cfg = CorrectorConfig {
        enable_mac: false,
        ..CorrectorConfig::default()
    };
    let mut c = Corrector::with_prior(cfg, hole()).unwrap();
    let est = shape([DEPTH - 0.001, 0.0], 0.10, 0.075, 0.20, 0.085);
    let out = c.step(&est, &at_rest().with_wall(Some(Wall::Ab))).unwrap();
    assert!(out.trace.mac.is_none());
    assert!(c.angle_history().is_empty() && c.depth_history().is_empty());
    // The shape is the estimate's, moved with B; rule 2 slid along BC at CB's 0.2 rad.
    assert!((out.features.wall_angle(Wall::Ab) - 0.10).abs() < 1e-9);
    assert!((out.features.wall_angle(Wall::Cb) - 0.20).abs() < 1e-9);
    assert!((out.features.wall_depth(Wall::Cb) - 0.085).abs() < 1e-12);
    assert!(close(out.target()[1], -(0.2f64.tan() * 0.001) - 0.0002));
}

#[test]
fn disabling_itc_gives_the_mac_triangle_and_disabling_both_the_estimate() {
    let est = shape([DEPTH + 0.002, 0.0005], 0.13, 0.079, 0.3, 0.07);
    let obs = Observation::new(Vector2::new(DEPTH, 0.0), Vector2::new(0.01, 0.0))
        .with_wall(Some(Wall::Ab))
        .with_previous_decision(Some(Decision::Unfinish));
    let mut c = primed(CorrectorConfig {
        enable_itc: false,
        ..CorrectorConfig::default()
    });
    let out = c.step(&est, &obs).unwrap();
    assert!(out.trace.rule1.is_none() && out.trace.rule2.is_none());
    assert_eq!(out.features, out.trace.after_mac);
    assert_eq!(out.target(), Vector2::new(DEPTH + 0.002, 0.0005));
    let mut c = primed(CorrectorConfig {
        enable_itc: false,
        enable_mac: false,
        ..CorrectorConfig::default()
    });
    let out = c.step(&est, &obs).unwrap();
    assert_eq!(out.mean(), est);
}

// ---- Bad input ----

#[test]
fn nan_estimates_are_typed_errors_naming_the_element() {
    let mut c = primed(CorrectorConfig::default());
    let before = c.clone();
    let mut est = hole().to_vector();
    est[3] = f64::NAN;
    let e = c.step(&est, &at_rest()).unwrap_err();
    assert!(
        matches!(&e, CorrectError::InvalidEstimate { source: msp_types::Error::NonFinite { field, .. } } if field == "estimate[3]"),
        "{e}"
    );
    assert_eq!(c, before, "state unchanged on error");
}

#[test]
fn zero_depth_and_inverted_triangles_are_typed_errors() {
    let mut c = primed(CorrectorConfig::default());
    let before = c.clone();
    let good = hole().to_vector();
    // Zero depth on AB: A1 = B1.
    let mut zero = good;
    zero[0] = zero[2];
    // Inverted: A and C swapped (A on the -lateral side).
    let mut inverted = good;
    inverted.swap_rows(0, 4);
    inverted.swap_rows(1, 5);
    // B deeper than nothing: all on one depth.
    let mut flat = good;
    flat[4] = flat[2] + 0.01;
    for (est, what) in [
        (zero, "deeper than A"),
        (inverted, "side of B"),
        (flat, "deeper than C"),
    ] {
        let e = c.step(&est, &at_rest()).unwrap_err();
        assert!(matches!(e, CorrectError::InvalidEstimate { .. }), "{e}");
        assert!(e.to_string().contains(what), "{e} should say {what}");
    }
    assert_eq!(c, before);
}

#[test]
fn nan_observations_and_bad_configs_are_typed_errors() {
    let mut c = primed(CorrectorConfig::default());
    let obs = Observation::new(Vector2::new(0.06, f64::INFINITY), Vector2::zeros());
    let e = c.step(&hole().to_vector(), &obs).unwrap_err();
    assert!(e.to_string().contains("observation.end_position[1]"), "{e}");
    let obs = Observation::new(Vector2::zeros(), Vector2::new(f64::NAN, 0.0));
    let e = c.step(&hole().to_vector(), &obs).unwrap_err();
    assert!(matches!(e, CorrectError::InvalidObservation { .. }));
    assert!(e.to_string().contains("observation.end_velocity[0]"), "{e}");

    let e = Corrector::new(CorrectorConfig {
        nu_angle_1_rad: 0.08,
        nu_angle_2_rad: 0.08,
        ..CorrectorConfig::default()
    })
    .unwrap_err();
    assert!(matches!(
        e,
        CorrectError::MembershipOrder {
            field: "config.nu_angle",
            ..
        }
    ));
    let e = Corrector::new(CorrectorConfig {
        nu_depth_1_m: 0.01,
        nu_depth_2_m: 0.002,
        ..CorrectorConfig::default()
    })
    .unwrap_err();
    assert!(matches!(
        e,
        CorrectError::MembershipOrder {
            field: "config.nu_depth",
            ..
        }
    ));
    assert!(e.to_string().contains("nu_1 = 0.01"), "{e}");
}

#[test]
fn reset_starts_a_new_task() {
    let mut c = primed(CorrectorConfig::default());
    assert_eq!(c.steps(), 1);
    c.reset(None);
    assert!(c.angle_history().is_empty() && c.previous().is_none() && c.steps() == 0);
    let out = c.step(&hole().to_vector(), &at_rest()).unwrap();
    assert_eq!(out.trace.mac.unwrap().depth.case, MacCase::Initial);
}

// ---- Properties ----

/// A valid estimate near the hole: B within +-5 mm, angles in (0.02, 0.4) rad, depths
/// 40-120 mm.
fn estimate() -> impl Strategy<Value = FeatureVector> {
    (
        -0.005..0.005f64,
        -0.005..0.005f64,
        0.02..0.4f64,
        0.04..0.12f64,
        0.02..0.4f64,
        0.04..0.12f64,
    )
        .prop_map(|(db1, db2, a1, l1, a2, l2)| shape([DEPTH + db1, db2], a1, l1, a2, l2))
}

fn observation() -> impl Strategy<Value = Observation> {
    (
        0.06..0.085f64,
        -0.003..0.003f64,
        -0.02..0.02f64,
        0usize..4,
        0usize..3,
    )
        .prop_map(|(x1, x2, v1, w, d)| {
            Observation::new(Vector2::new(x1, x2), Vector2::new(v1, 0.0))
                .with_contact(
                    [
                        None,
                        Some(Contact::Seat),
                        Some(Contact::Wall(Wall::Ab)),
                        Some(Contact::Wall(Wall::Cb)),
                    ][w],
                )
                .with_previous_decision([None, Some(Decision::Finish), Some(Decision::Unfinish)][d])
        })
}

fn config() -> impl Strategy<Value = CorrectorConfig> {
    (any::<bool>(), any::<bool>(), any::<bool>()).prop_map(|(mac, itc, prev)| CorrectorConfig {
        enable_mac: mac,
        enable_itc: itc,
        slide_anchor: if prev {
            SlideAnchor::Previous
        } else {
            SlideAnchor::Corrected
        },
        ..CorrectorConfig::default()
    })
}

proptest! {
    #[test]
    fn prop_corrected_triangle_is_valid(
        cfg in config(),
        steps in proptest::collection::vec((estimate(), observation()), 1..12),
    ) {
        let mut c = Corrector::with_prior(cfg, hole()).unwrap();
        for (est, obs) in &steps {
            let out = c.step(est, obs).unwrap();
            let t = out.features;
            let v = out.mean();
            prop_assert!(v.iter().all(|x| x.is_finite()));
            // Re-validates: B deeper than A and C, A and C on either side of B's axis.
            prop_assert_eq!(HoleFeatures::from_vector(&v).unwrap(), t);
            prop_assert!(t.a()[1] > t.b()[1] && t.b()[1] > t.c()[1]);
            for w in [Wall::Ab, Wall::Cb] {
                let a = t.wall_angle(w);
                prop_assert!(a > 0.0 && a < core::f64::consts::FRAC_PI_2);
            }
            if let Some(m) = out.trace.mac {
                // With MAC: A and C at the one corrected depth and angle, symmetric about B.
                let l = m.depth.corrected;
                prop_assert!((t.a()[0] - (t.b()[0] - l)).abs() < 1e-12);
                prop_assert!((t.c()[0] - (t.b()[0] - l)).abs() < 1e-12);
                prop_assert!(((t.a()[1] - t.b()[1]) - (t.b()[1] - t.c()[1])).abs() < 1e-12);
                prop_assert!((t.wall_angle(Wall::Ab) - m.angle.corrected).abs() < 1e-9);
            }
            prop_assert_eq!(out.target(), *t.b());
        }
    }

    #[test]
    fn prop_reference_stays_within_the_range_of_the_history(
        steps in proptest::collection::vec((estimate(), observation()), 1..16),
    ) {
        let mut c = Corrector::new(CorrectorConfig::default()).unwrap();
        // The test's own record of every (value, credibility) entered, independent of the
        // running sums (and of their clamp to the tracked range).
        let (mut angles, mut depths) = (Vec::new(), Vec::new());
        for (est, obs) in &steps {
            let m = c.step(est, obs).unwrap().trace.mac.unwrap();
            angles.push((m.angle.corrected, m.angle.credibility));
            depths.push((m.depth.corrected, m.depth.credibility));
            for (h, entries) in [(c.angle_history(), &angles), (c.depth_history(), &depths)] {
                let lo = entries.iter().map(|e| e.0).fold(f64::INFINITY, f64::min);
                let hi = entries.iter().map(|e| e.0).fold(f64::NEG_INFINITY, f64::max);
                // (23) / (29) recomputed from the list: sum(v p) / sum(p).
                let mean = entries.iter().map(|e| e.0 * e.1).sum::<f64>()
                    / entries.iter().map(|e| e.1).sum::<f64>();
                // The property, on the independent value (within rounding of the sums).
                let tol = 1e-12 * (1.0 + lo.abs().max(hi.abs()));
                prop_assert!(lo - tol <= mean && mean <= hi + tol, "{} outside [{}, {}]", mean, lo, hi);
                // And the history's reference is that value.
                let r = h.reference().unwrap();
                prop_assert!((r - mean).abs() <= tol, "reference {} vs weighted mean {}", r, mean);
                prop_assert_eq!(h.range(), Some((lo, hi)));
            }
            // And every corrected value lies within the estimates' or the history's range.
            let lo = m.angle.estimates[0].min(m.angle.estimates[1]);
            let hi = m.angle.estimates[0].max(m.angle.estimates[1]);
            let in_estimates = lo <= m.angle.corrected && m.angle.corrected <= hi;
            prop_assert!(in_estimates || m.angle.case == MacCase::BothFalse);
        }
    }

    #[test]
    fn prop_a_history_of_identical_values_corrects_to_that_value(
        angle in 0.05..0.3f64,
        depth in 0.04..0.12f64,
        n in 1usize..10,
        est in estimate(),
        obs in observation(),
    ) {
        let mut c = Corrector::new(CorrectorConfig::default()).unwrap();
        let same = shape([DEPTH, 0.0], angle, depth, angle, depth);
        // The values the estimate really carries (tan and atan2 round-trip to within an ulp);
        // both walls of a symmetric triangle give the same ones.
        let t = HoleFeatures::from_vector(&same).unwrap();
        let (angle, depth) = (t.wall_angle(Wall::Ab), t.wall_depth(Wall::Ab));
        prop_assert_eq!((t.wall_angle(Wall::Cb), t.wall_depth(Wall::Cb)), (angle, depth));
        for _ in 0..n {
            let out = c.step(&same, &at_rest()).unwrap();
            prop_assert_eq!(out.trace.mac.unwrap().angle.corrected, angle);
            prop_assert_eq!(out.trace.mac.unwrap().depth.corrected, depth);
        }
        prop_assert_eq!(c.angle_history().reference(), Some(angle));
        prop_assert_eq!(c.depth_history().reference(), Some(depth));
        // Any further estimate is corrected to the reference or to a value within nu's
        // label boundary of it.
        let m = c.step(&est, &obs).unwrap().trace.mac.unwrap();
        prop_assert!((m.angle.corrected - angle).abs() <= 0.05 + 1e-12);
        prop_assert!((m.depth.corrected - depth).abs() <= 0.005 + 1e-12);
        if m.angle.case == MacCase::BothFalse { prop_assert_eq!(m.angle.corrected, angle); }
        if m.depth.case == MacCase::BothFalse { prop_assert_eq!(m.depth.corrected, depth); }
    }

    #[test]
    fn prop_rule2_moves_b_away_from_the_collided_wall(
        cfg in config(),
        est in estimate(),
        mut obs in observation(),
        wall_ab in any::<bool>(),
        primed_first in any::<bool>(),
    ) {
        let wall = if wall_ab { Wall::Ab } else { Wall::Cb };
        obs.collided = Some(wall);
        let cfg = CorrectorConfig { enable_itc: true, ..cfg };
        let mut c = Corrector::with_prior(cfg, hole()).unwrap();
        if primed_first {
            // A previous target off the axis (the end touched CB before).
            let off = shape([DEPTH - 0.001, -0.002], ANGLE, DEPTH, ANGLE, DEPTH);
            c.step(&off, &at_rest().with_wall(Some(Wall::Cb))).unwrap();
        }
        // Captured before the step, independent of what rule 2 reports about itself.
        let previous = *c.previous().unwrap().b();
        let out = c.step(&est, &obs).unwrap();
        let r2 = out.trace.rule2.unwrap();
        let mac2 = out.trace.after_mac.b()[1];
        let b2 = out.target()[1];
        // Signed move away from the wall (positive = away).
        let away = |from: f64| match wall {
            Wall::Ab => from - b2,
            Wall::Cb => b2 - from,
        };
        // The branch from the depths: deeper slides along the collided wall, else along the
        // other one with epsilon.
        let d = out.target()[0] - previous[0];
        let deeper = d > 0.0;
        prop_assert_eq!(r2.branch == Rule2Branch::Deeper, deeper);
        // In either anchor: never closer to the wall than the MAC target, and at least
        // epsilon away from it when the target did not go deeper.
        prop_assert!(away(mac2) >= 0.0, "{} towards the wall from the MAC target", away(mac2));
        if !deeper {
            prop_assert!(away(mac2) >= cfg.epsilon_m * (1.0 - 1e-9), "{}", away(mac2));
        }
        match cfg.slide_anchor {
            // Corrected: exactly the shift of (38)-(39) from the MAC target.
            SlideAnchor::Corrected => {
                let along = if deeper { wall } else { wall.opposite() };
                let angle = out.trace.after_mac.wall_angle(along);
                let margin = if deeper { 0.0 } else { cfg.epsilon_m };
                let expected = angle.tan() * d.abs() + margin;
                prop_assert!((away(mac2) - expected).abs() < 1e-12, "{} vs {}", away(mac2), expected);
            }
            // Previous: away from the previous target too.
            SlideAnchor::Previous => {
                prop_assert!(away(previous[1]) >= 0.0, "{}", away(previous[1]));
                if !deeper {
                    prop_assert!(away(previous[1]) >= cfg.epsilon_m * (1.0 - 1e-9));
                }
            }
        }
    }

    #[test]
    fn prop_mirrored_input_gives_the_mirrored_correction(
        cfg in config(),
        steps in proptest::collection::vec((estimate(), observation()), 1..8),
    ) {
        // Mirroring the lateral axis swaps A and C and the walls; the corrector must commute
        // with it (an independent check of the signs of (38) and the swapped (39)).
        fn mirror_v(v: &FeatureVector) -> FeatureVector {
            FeatureVector::new(v[4], -v[5], v[2], -v[3], v[0], -v[1])
        }
        let mirror_hole = HoleFeatures::from_vector(&mirror_v(&hole().to_vector())).unwrap();
        let mut c = Corrector::with_prior(cfg, hole()).unwrap();
        let mut m = Corrector::with_prior(cfg, mirror_hole).unwrap();
        for (est, obs) in &steps {
            let mut mobs = *obs;
            mobs.end_position[1] = -obs.end_position[1];
            mobs.collided = obs.collided.map(Wall::opposite);
            let a = c.step(est, obs).unwrap().mean();
            let b = m.step(&mirror_v(est), &mobs).unwrap().mean();
            let diff = (mirror_v(&a) - b).amax();
            prop_assert!(diff < 1e-12, "{} {:?} {:?}", diff, a, b);
        }
    }
}

#[test]
fn a_corrector_reports_the_config_it_was_built_with() {
    let config = CorrectorConfig {
        enable_itc: false,
        zeta_m: 3e-4,
        ..CorrectorConfig::default()
    };
    assert_ne!(config, CorrectorConfig::default());
    assert_eq!(Corrector::new(config).unwrap().config(), &config);
}
