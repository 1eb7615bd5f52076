//! The MSP strategy's exploration logic on scripted sensor frames: when explorations happen,
//! what they record, the safety retreat, and that only a settled contact can decide Finish.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;
use common::Stage;
use msp_control::{
    CartesianController, Compliance, ControlError, ImpedanceParams, InnerLoop, MspConfig,
    MspController, PliabilityModel, Trigger,
};
use msp_types::{
    Contact, Controller, Decision, FeatureBelief, HoleFeatures, SensorFrame, TaskSpec, Wall,
    WallClassifier,
};
use nalgebra::{Vector2, Vector6};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const DT: f64 = 1e-3;

fn hole() -> HoleFeatures {
    HoleFeatures::symmetric(Vector2::new(0.08, 0.0), 0.1244, 0.08).unwrap()
}

/// The strategy on a stage at the true hole with `config`, or its construction error.
fn try_msp(config: MspConfig) -> Result<MspController<Stage, ChaCha8Rng, 2>, ControlError> {
    let x0 = Vector2::new(0.0, 0.0);
    let model = PliabilityModel::new(ImpedanceParams::simulation(), 40.0, DT, x0).unwrap();
    let inner = CartesianController::new(
        Stage,
        Compliance::Impedance(model),
        InnerLoop::PositionServo,
        x0,
        Vector2::zeros(),
    )
    .unwrap();
    let initial = FeatureBelief::diagonal(hole().to_vector(), Vector6::repeat(1e-3)).unwrap();
    MspController::new(
        inner,
        config,
        TaskSpec::default(),
        initial,
        ChaCha8Rng::seed_from_u64(3),
    )
}

fn msp(config: MspConfig) -> MspController<Stage, ChaCha8Rng, 2> {
    try_msp(config).unwrap()
}

fn frame(t: f64, x: Vector2<f64>, f: Vector2<f64>) -> SensorFrame<2, 2> {
    let mut fr = SensorFrame::zeroed(t);
    fr.q = x;
    fr.x_end = x;
    fr.f_e = f;
    fr.contact = WallClassifier::default().classify(&f).unwrap();
    fr
}

/// A point on wall AB of the true hole at depth `d` and the wall's normal force `magnitude`.
fn on_wall_ab(d: f64, magnitude: f64) -> (Vector2<f64>, Vector2<f64>) {
    let h = hole();
    let (a, b) = h.wall(Wall::Ab);
    let p = a + (b - a) * (d / h.wall_depth(Wall::Ab));
    (p, h.inward_normal(Wall::Ab) * magnitude)
}

#[test]
fn a_held_wall_contact_gives_a_touch_then_a_settled_exploration() {
    let mut c = msp(MspConfig::default());
    let (p, f) = on_wall_ab(0.04, 4.0);
    let mut t = 0.0;
    for _ in 0..10 {
        c.step(&frame(t, p - Vector2::new(0.001, 0.0), Vector2::zeros()))
            .unwrap();
        t += DT;
    }
    assert_eq!(c.explorations(), 0, "free motion explores nothing");
    for _ in 0..120 {
        c.step(&frame(t, p, f)).unwrap();
        t += DT;
    }
    let log = c.log();
    assert_eq!(log.len(), 2, "{log:?}");
    assert_eq!(log[0].trigger, Trigger::Touch(Contact::Wall(Wall::Ab)));
    assert!(
        (log[0].t - 0.015).abs() < 1.5 * DT,
        "first touch after the 5 ms delay: {}",
        log[0].t
    );
    assert_eq!(log[1].trigger, Trigger::Settled(Contact::Wall(Wall::Ab)));
    // 50 ms after the filtered axial force came within its tolerance of the held force (the
    // 5 ms low-pass reaches it about 7 ms after the onset).
    assert!(
        log[1].t >= 0.06
            && log[1].t <= 0.06 + 2.0 * MspConfig::default().exploration.force_filter_s,
        "settled 50 ms after the filtered force: {}",
        log[1].t
    );
    // Far from the target with a wall force: Unfinish; the estimate ran and was corrected.
    assert!(
        log.iter()
            .all(|r| r.decision.decision() == Decision::Unfinish)
    );
    assert!(
        log.iter()
            .all(|r| r.estimate.is_some() && r.corrected.is_some())
    );
    assert_eq!(c.decision(), Some(Decision::Unfinish));
}

#[test]
fn a_sliding_contact_explores_every_min_move() {
    let mut c = msp(MspConfig::default());
    let mut t: f64 = 0.0;
    // Slide 5 mm of depth along AB at 20 mm/s under a 3 N normal force.
    let mut d = 0.03;
    while d < 0.035 {
        let (p, f) = on_wall_ab(d, 3.0 + 0.4 * ((t * 200.0).sin()));
        let mut fr = frame(t, p, f);
        fr.xd_end = Vector2::new(0.02, -0.02 * 0.1244f64.tan());
        c.step(&fr).unwrap();
        t += DT;
        d += 0.02 * DT;
    }
    assert!(
        c.log()
            .iter()
            .all(|r| matches!(r.trigger, Trigger::Touch(_))),
        "a moving contact never settles"
    );
    let touches = c.log().len();
    // 5 mm of depth is 5.04 mm along the wall: one touch at onset and about one per 0.5 mm.
    assert!((9..=11).contains(&touches), "{touches} touches");
    let gaps: Vec<f64> = c
        .log()
        .windows(2)
        .map(|w| (w[1].x_end - w[0].x_end).norm())
        .collect();
    assert!(gaps.iter().all(|g| *g >= 5e-4 - 1e-9), "{gaps:?}");
}

#[test]
fn an_overload_is_explored_then_retreated_from() {
    let mut c = msp(MspConfig::default());
    let (p, f) = on_wall_ab(0.05, 12.0);
    c.step(&frame(0.0, p, Vector2::zeros())).unwrap();
    c.step(&frame(DT, p, f)).unwrap();
    assert_eq!(c.retreats(), 1);
    assert_eq!(
        c.log()[0].trigger,
        Trigger::Overload(Contact::Wall(Wall::Ab))
    );
    let back = *c.inner().target();
    assert!(
        (back - (p - Vector2::new(2e-3, 0.0))).norm() < 1e-12,
        "retreat target {back:?}"
    );
    // Still overloaded: no second retreat, no exploration.
    c.step(&frame(2.0 * DT, p, f)).unwrap();
    assert_eq!((c.retreats(), c.explorations()), (1, 1));
    // Released: the corrected target is back.
    c.step(&frame(
        3.0 * DT,
        p - Vector2::new(2e-3, 0.0),
        Vector2::zeros(),
    ))
    .unwrap();
    assert!((c.inner().target() - back).norm() > 1e-4);
}

#[test]
fn only_a_settled_seat_at_the_target_decides_finish() {
    let mut c = msp(MspConfig::default());
    let b = *hole().target();
    let seat = Vector2::new(-7.0, 0.05);
    let mut t = 0.0;
    // A short seat-like bounce decides nothing.
    for _ in 0..3 {
        c.step(&frame(t, b, seat)).unwrap();
        t += DT;
    }
    for _ in 0..30 {
        c.step(&frame(t, b, Vector2::zeros())).unwrap();
        t += DT;
    }
    assert!(
        c.log()
            .iter()
            .all(|r| r.decision.decision() == Decision::Unfinish)
    );
    // Held: Touch (Unfinish whatever the masses), then Settled -> Finish.
    for _ in 0..200 {
        c.step(&frame(t, b, seat)).unwrap();
        t += DT;
        if c.decision() == Some(Decision::Finish) {
            break;
        }
    }
    let last = c.log().last().unwrap();
    assert_eq!(last.trigger, Trigger::Settled(Contact::Seat));
    assert_eq!(c.decision(), Some(Decision::Finish), "{:?}", c.log());
    assert!(last.decision.m_finish() > 0.7);
    let touches_before: Vec<_> = c.log()[..c.log().len() - 1]
        .iter()
        .map(|r| r.decision.decision())
        .collect();
    assert!(touches_before.iter().all(|d| *d == Decision::Unfinish));
    // Finished: the next period releases the tool and retracts it 20 mm along the axis.
    let at_finish = *c.inner().target();
    c.step(&frame(t, b, seat)).unwrap();
    let back = *c.inner().target();
    assert!(
        (back - (b - Vector2::new(0.02, 0.0))).norm() < 1e-12,
        "{back:?}"
    );
    assert!((at_finish - back).norm() > 0.019);
    assert_eq!(c.decision(), Some(Decision::Finish), "the decision stands");
}

#[test]
fn a_stall_in_free_space_is_an_exploration() {
    let mut c = msp(MspConfig::default());
    let p = Vector2::new(0.01, 0.0);
    for n in 0..260 {
        c.step(&frame(n as f64 * DT, p, Vector2::zeros())).unwrap();
    }
    assert_eq!(c.log().len(), 1);
    assert_eq!(c.log()[0].trigger, Trigger::Stall);
}

#[test]
fn bad_frames_and_configs_are_errors() {
    let mut c = msp(MspConfig::default());
    let mut f = frame(0.0, Vector2::zeros(), Vector2::zeros());
    f.f_e[1] = f64::NAN;
    let e = c.step(&f).unwrap_err();
    assert!(e.to_string().contains("frame.f_e[1]"), "{e}");
    let mut cfg = MspConfig::default();
    cfg.exploration.contact_off_n = 3.0;
    let e = try_msp(cfg).err().unwrap();
    assert!(e.to_string().contains("exploration.contact_off_n"), "{e}");
}

#[test]
fn a_force_rising_through_the_preload_decides_only_after_holding_in_range() {
    let mut c = msp(MspConfig::default());
    let b = *hole().target();
    let mut t = 0.0;
    let mut crossed = None;
    // The axial push rises from 5.2 N to 5.7 N over 100 ms (inside the settling tolerance of
    // its start, 10 % of 5.2 N, so the contact counts as settled from 50 ms on, above the
    // preload but short of the range), then holds. In range means 0.5 N inside
    // (F_preload, F_max): above 5.5 N.
    let margin = MspConfig::default().exploration.preload_margin_n;
    assert_eq!(margin, 0.5);
    for n in 0..400 {
        let f = 5.2 + (0.5 * n as f64 / 100.0).min(0.5);
        if f > 5.0 + margin && crossed.is_none() {
            crossed = Some(t);
        }
        c.step(&frame(t, b, Vector2::new(-f, 0.0))).unwrap();
        t += DT;
    }
    let crossed = crossed.unwrap();
    let settled: Vec<_> = c
        .log()
        .iter()
        .filter(|r| matches!(r.trigger, Trigger::Settled(_)))
        .collect();
    assert!(!settled.is_empty(), "{:?}", c.log());
    // The first settled exploration comes short of the range (a verdict of Unfinish, though
    // the force is above the preload); the one that can finish comes once the force has held
    // inside the range for 50 ms.
    let finishing: Vec<_> = settled
        .iter()
        .filter(|r| -r.f_e[0] > 5.0 + margin)
        .collect();
    assert_eq!(finishing.len(), 1, "{settled:?}");
    assert!(
        finishing[0].t >= crossed + 0.05 - 1e-9,
        "decided at {} before the force held above the preload for 50 ms (crossed at {crossed})",
        finishing[0].t
    );
    assert_eq!(
        settled[0].decision.decision(),
        Decision::Unfinish,
        "short of the range"
    );
}

/// A seated tool's frames at 1 kHz: the seat force with Gaussian noise of `noise_n` on each
/// component and a bias of `bias_n` (a tare that left an offset), drawn from `seed`.
fn noisy_seat(c: &mut MspController<Stage, ChaCha8Rng, 2>, noise_n: f64, bias_n: f64, seed: u64) {
    use rand_distr::{Distribution, Normal};
    let b = *hole().target();
    let normal = Normal::new(0.0, noise_n).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for n in 0..300 {
        let f = Vector2::new(
            -6.5 + bias_n + normal.sample(&mut rng),
            bias_n + normal.sample(&mut rng),
        );
        c.step(&frame(n as f64 * DT, b, f)).unwrap();
        if c.decision() == Some(Decision::Finish) {
            break;
        }
    }
}

#[test]
fn a_seat_under_force_sensor_noise_and_bias_settles_and_decides_promptly() {
    // The settling test reads the low-passed axial force with a relative tolerance, so 0.3 N
    // of noise at 1 kHz (with 0.5 N of bias) does not keep restarting the window: the seat
    // decides within 50 ms of dwell plus the filter's rise and the first touch's spacing.
    for seed in 0..20 {
        let mut c = msp(MspConfig::default());
        noisy_seat(&mut c, 0.3, 0.5, seed);
        assert_eq!(
            c.decision(),
            Some(Decision::Finish),
            "seed {seed}: {:?}",
            c.log()
        );
        let last = c.log().last().unwrap();
        assert_eq!(last.trigger, Trigger::Settled(Contact::Seat));
        assert!(last.t <= 0.1, "seed {seed}: decided at {} s", last.t);
    }
    // The negative control: the same noise with no filter restarts the window at almost every
    // sample, and the seat does not decide within the 0.3 s.
    let mut config = MspConfig::default();
    config.exploration.force_filter_s = 0.0;
    config.exploration.settle_relative = 0.0;
    config.exploration.settle_tolerance_n = 0.1;
    let mut c = msp(config);
    noisy_seat(&mut c, 0.3, 0.5, 0);
    assert_ne!(c.decision(), Some(Decision::Finish));
}

#[test]
fn the_corrections_steer_the_target_and_leave_the_prior_to_the_filter() {
    use msp_control::CorrectionPlacement;
    let (p, f) = on_wall_ab(0.04, 4.0);
    let run = |placement| {
        let mut c = msp(MspConfig {
            placement,
            ..MspConfig::default()
        });
        for n in 0..40 {
            c.step(&frame(n as f64 * DT, p, f)).unwrap();
        }
        let r = *c.log().first().unwrap();
        (r, *c.belief().mean())
    };
    let (r, prior) = run(CorrectionPlacement::Target);
    let estimate = r.estimate.unwrap();
    assert_eq!(
        prior.as_slice(),
        &estimate[..],
        "the refit is the next prior"
    );
    let target = Vector2::new(r.corrected.unwrap()[2], r.corrected.unwrap()[3]);
    assert_eq!(r.target, target, "the corrected target is commanded");
    let (r, prior) = run(CorrectionPlacement::Prior);
    assert_eq!(
        prior.as_slice(),
        &r.corrected.unwrap()[..],
        "as printed (44)"
    );
    assert_ne!(r.corrected, r.estimate, "the corrections moved something");
}

#[test]
fn the_tare_removes_the_sensor_offset_measured_in_free_space() {
    use rand_distr::{Distribution, Normal};
    let mut c = msp(MspConfig::default());
    let bias = Vector2::new(0.5, -0.4);
    let normal = Normal::new(0.0, 0.3).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut noisy =
        |f: Vector2<f64>| f + bias + Vector2::new(normal.sample(&mut rng), normal.sample(&mut rng));
    let start = Vector2::new(0.0, 0.0);
    for n in 0..30 {
        c.step(&frame(n as f64 * DT, start, noisy(Vector2::zeros())))
            .unwrap();
    }
    // 20 samples of 0.3 N noise: the offset within 4 standard errors (0.27 N).
    let offset = *c.tare_offset();
    assert!(
        (offset - bias).amax() < 4.0 * 0.3 / 20f64.sqrt(),
        "{offset:?}"
    );
    assert_eq!(c.explorations(), 0);
    // A contact at the first frame is no offset: the tare ends with nothing measured.
    let mut d = msp(MspConfig::default());
    let b = *hole().target();
    d.step(&frame(0.0, b, Vector2::new(-6.5, 0.0))).unwrap();
    d.step(&frame(DT, b, Vector2::new(-6.5, 0.0))).unwrap();
    assert_eq!(d.tare_offset(), &Vector2::zeros());
}

/// A seated tool's frames at 1 kHz for 0.3 s: an axial push of `mean_n` with Gaussian noise of
/// `noise_n`, drawn from `seed`; whether it decided Finish.
fn seat_decides(config: MspConfig, mean_n: f64, noise_n: f64, seed: u64) -> bool {
    use rand_distr::{Distribution, Normal};
    let mut c = msp(config);
    let b = *hole().target();
    let normal = Normal::new(0.0, noise_n).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for n in 0..300 {
        let f = Vector2::new(-mean_n + normal.sample(&mut rng), 0.0);
        c.step(&frame(n as f64 * DT, b, f)).unwrap();
    }
    c.decision() == Some(Decision::Finish)
}

#[test]
fn a_noisy_reading_must_hold_the_range_by_three_standard_deviations_of_its_ripple() {
    // 0.5 N of noise: the margin is 1.5 N, so a mean of 6.0 N (1 N above the preload, twice
    // the fixed margin) never decides, and 7.0 N does.
    for seed in 0..5 {
        assert!(
            !seat_decides(MspConfig::default(), 6.0, 0.5, seed),
            "{seed}"
        );
        assert!(seat_decides(MspConfig::default(), 7.0, 0.5, seed), "{seed}");
    }
    // The negative control: without the ripple term the 6.0 N seat decides.
    let mut config = MspConfig::default();
    config.exploration.ripple_sigmas = 0.0;
    assert!(seat_decides(config, 6.0, 0.5, 0));
}

#[test]
fn a_finish_needs_an_estimate_of_b_credible_against_the_initial_belief() {
    // The default gate (3 standard deviations) lets a seat at the believed B finish; a gate
    // so narrow that any update of the estimate leaves it never does.
    assert!(seat_decides(MspConfig::default(), 6.5, 0.05, 0));
    let narrow = MspConfig {
        finish_gate_sigmas: 1e-6,
        ..MspConfig::default()
    };
    assert!(!seat_decides(narrow, 6.5, 0.05, 0));
    for bad in [0.0, -1.0, f64::NAN] {
        let config = MspConfig {
            finish_gate_sigmas: bad,
            ..MspConfig::default()
        };
        let e = try_msp(config).err().unwrap();
        assert!(e.to_string().contains("msp.finish_gate_sigmas"), "{e}");
    }
}

/// Frames of a tool at rest at the start while the camera sees the hole move `amplitude_m`
/// at 5 Hz along the insertion axis (1 mm of noise, 30 Hz, 33 ms late), until `until_s`;
/// returns the time the hold ended (if it did), the largest distance the command moved from
/// the start while holding, and the farthest it went towards the hole after.
fn hold_on_a_moving_hole(
    config: MspConfig,
    amplitude_m: f64,
    camera: bool,
    until_s: f64,
) -> (Option<f64>, f64, f64) {
    use rand_distr::{Distribution, Normal};
    let mut c = msp(config);
    let normal = Normal::new(0.0, 1e-3).unwrap();
    let w = core::f64::consts::TAU * 5.0;
    let (mut ended, mut moved, mut after) = (None, 0.0f64, 0.0f64);
    for k in 0..(until_s / DT) as usize {
        let t = k as f64 * DT;
        let mut f = frame(t, Vector2::zeros(), Vector2::zeros());
        let capture = ((t - 0.033) * 30.0).floor() / 30.0;
        if camera && capture >= 0.0 {
            let shift = Vector2::new(amplitude_m * (w * capture).sin(), 0.0);
            let mut features = hole().translated(&shift).to_vector();
            let mut r = ChaCha8Rng::seed_from_u64((capture * 1e4) as u64);
            for v in features.iter_mut() {
                *v += normal.sample(&mut r);
            }
            f.vision = Some(msp_types::Vision::new(capture, features));
        }
        let command = c.step(&f).unwrap();
        let x = match command {
            msp_types::Command::Position(x) => x,
            other => panic!("a position servo: {other:?}"),
        };
        if c.holding() {
            moved = moved.max(x.norm());
        } else {
            ended.get_or_insert(t);
            after = after.max(x[0]);
        }
    }
    (ended, moved, after)
}

#[test]
fn on_a_moving_hole_the_tool_waits_for_the_motion_before_it_sets_off() {
    let with = |observe_max_s: f64| {
        let mut config = MspConfig {
            motion: Some(msp_control::MotionConfig {
                observe_max_s,
                ..msp_control::MotionConfig::platform(5.0, 3e-3)
            }),
            ..MspConfig::default()
        };
        // The camera's noise, as the motion model weighs its frames.
        config.estimator.vision.sigma_v_m = 1e-3;
        config
    };
    // 3 mm at 5 Hz: the fit's velocity must be known to 8 mm/s, which takes a few tens of
    // frames; meanwhile the command moves with the object (within its 3 mm) and no further
    // (no desired force pushes it), then sets off towards the hole.
    let (ended, moved, after) = hold_on_a_moving_hole(with(1.5), 3e-3, true, 2.0);
    let ended = ended.expect("the hold ends");
    assert!(ended > 0.3 && ended < 1.5, "ended at {ended} s");
    assert!(moved < 3.5e-3, "the command moved {moved} m while holding");
    assert!(after > 0.02, "then went {after} m towards the hole");
    // Without a camera there is nothing to wait for: the hold ends after the 0.1 s gap.
    let (ended, _, _) = hold_on_a_moving_hole(with(1.5), 3e-3, false, 1.0);
    assert!((ended.unwrap() - 0.1).abs() < 2e-3, "{ended:?}");
    // Capped: a fit that cannot converge in time (observe at most 0.2 s).
    let (ended, _, _) = hold_on_a_moving_hole(with(0.2), 3e-3, true, 1.0);
    assert!((ended.unwrap() - 0.2).abs() < 2e-3, "{ended:?}");
    // Off (the paper's robot): no hold at all.
    let (ended, _, _) = hold_on_a_moving_hole(with(0.0), 3e-3, true, 0.01);
    assert_eq!(ended, Some(0.0));
    // A static object has no hold either.
    let mut c = msp(MspConfig::default());
    c.step(&frame(0.0, Vector2::zeros(), Vector2::zeros()))
        .unwrap();
    assert!(!c.holding());
}
