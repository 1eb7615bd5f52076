//! World-level checks: physics (energy), contact, object motion, sensors, bad configs, and
//! the closed loop through `simulate`.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use msp_plant::{
    Arm4, ArmConfig, Boundary, CameraConfig, ContactConfig, ForceTorqueConfig, ObjectConfig,
    PlantError, PlatformMotion, SimulateOptions, StopReason, World, WorldConfig, planar_world,
    simulate, simulate_observed,
};
use msp_types::{
    Command, Contact, Controller, Decision, Dynamics, Robot, SensorFrame, Wall, WallClassifier,
};
use nalgebra::{Vector2, Vector4};

/// A config with ideal sensors and no camera (the camera is tested on its own).
fn quiet() -> WorldConfig {
    let mut c = WorldConfig::default();
    c.sensors.force_torque.noise_std_n = 0.0;
    c.sensors.camera.enabled = false;
    c
}

fn world_at(config: &WorldConfig, arm: Arm4, tip: Vector2<f64>) -> World<Arm4, 4> {
    let q0 = arm.posture(&tip, 0.0, true).unwrap();
    World::new(arm, config, q0).unwrap()
}

/// Torque that makes the arm push on its environment with the task force `f` at the tip.
fn push(world: &World<Arm4, 4>, f: Vector2<f64>) -> Command<4, 2> {
    let j = world.robot().jacobian(&world.truth().q);
    Command::Torque(j.transpose() * f)
}

// ---------------------------------------------------------------- physics

fn energy_drift(arm_config: ArmConfig) -> (f64, f64) {
    let mut c = quiet();
    // Contact off: the object far away from the arm.
    c.object.rim_center_m = [5.0, 5.0];
    let arm = Arm4::new(&arm_config.clone()).unwrap();
    let mut w = world_at(&c, arm, Vector2::new(0.3, 0.05));
    let q = if arm_config.gravity_m_s2 == [0.0, 0.0] {
        w.truth().q
    } else {
        Vector4::new(0.3, -0.4, 0.5, -0.3) // swinging about the hanging, stretched posture
    };
    w.set_state(q, Vector4::new(0.5, -1.0, 1.0, -1.5)).unwrap();
    let e0 = w.truth().energy.total();
    let zero = Command::Torque(Vector4::zeros());
    let mut worst: f64 = 0.0;
    let steps = (10.0 / w.dt()).round() as u64; // 10 s
    for _ in 0..steps {
        w.step(&zero).unwrap();
        worst = worst.max((w.truth().energy.total() - e0).abs());
    }
    assert_eq!(w.truth().contact, None);
    assert!((w.time() - 10.0).abs() < 1e-9);
    println!("E0 = {e0:e} J, worst |E - E0| = {worst:e} J over 10 s");
    (e0, worst)
}

#[test]
fn energy_is_conserved_over_10_s_without_gravity_friction_or_contact() {
    let (e0, worst) = energy_drift(ArmConfig::default().frictionless());
    assert!(e0 > 1e-3, "a lively start: {e0} J");
    // 2e6 symplectic steps: the energy error stays bounded (no drift), below 1e-4 relative
    // (measured 3.7e-5 at 5 us; it halves with the step).
    assert!(worst / e0 < 1e-4, "relative energy error {}", worst / e0);
}

#[test]
fn energy_is_conserved_with_gravity_in_the_vertical_plane() {
    let (e0, worst) = energy_drift(ArmConfig::vertical().frictionless());
    // Kinetic plus potential (the kinetic energy swings up to about 0.02 J): error < 1e-5 J.
    assert!(worst < 1e-5, "energy error {worst} J (E0 = {e0} J)");
}

#[test]
fn joint_friction_dissipates_energy() {
    let mut c = quiet();
    c.object.rim_center_m = [5.0, 5.0];
    let mut w = world_at(&c, Arm4::default(), Vector2::new(0.3, 0.05));
    let q = w.truth().q;
    w.set_state(q, Vector4::new(0.5, -1.0, 1.0, -1.5)).unwrap();
    let mut prev = w.truth().energy.total();
    for _ in 0..20_000 {
        w.step(&Command::Torque(Vector4::zeros())).unwrap();
        let e = w.truth().energy.total();
        assert!(e <= prev + 1e-12);
        prev = e;
    }
}

// ---------------------------------------------------------------- contact

fn wall_point(w: &World<Arm4, 4>, wall: Wall, s: f64, inside: f64) -> Vector2<f64> {
    let f = w.truth().features;
    let (p, b) = f.wall(wall);
    p + (b - p) * s + f.inward_normal(wall) * inside
}

#[test]
fn a_tool_pushed_into_a_wall_stops_at_f_over_k() {
    let c = quiet();
    let probe = planar_world(&c, 0.0).unwrap();
    let start = wall_point(&probe, Wall::Ab, 0.5, 1e-5);
    let mut w = world_at(&c, Arm4::default(), start);
    let n_in = w.truth().features.inward_normal(Wall::Ab);
    let f_push = -n_in * 5.0; // 5 N into wall AB
    for _ in 0..100_000 {
        let cmd = push(&w, f_push);
        w.step(&cmd).unwrap();
    }
    let t = w.truth();
    assert_eq!(t.contact, Some(Contact::Wall(Wall::Ab)));
    let pen = t.penetration_m;
    let expected = 5.0 / c.contact.stiffness_n_m;
    assert!(
        (pen - expected).abs() < 0.01 * expected,
        "penetration {pen} vs {expected}"
    );
    assert!(
        (t.contact_force + f_push).norm() < 0.01,
        "reaction {:?}",
        t.contact_force
    );
    assert!(t.xd_end.norm() < 1e-4);
    // The frame's contact comes from the measured force and names the same wall.
    assert_eq!(w.frame().contact, Some(Contact::Wall(Wall::Ab)));
}

#[test]
fn sliding_friction_stays_in_the_cone_and_opposes_the_motion() {
    let c = quiet();
    let probe = planar_world(&c, 0.0).unwrap();
    let start = wall_point(&probe, Wall::Cb, 0.3, 1e-5);
    let mut w = world_at(&c, Arm4::default(), start);
    let f = w.truth().features;
    let n_in = f.inward_normal(Wall::Cb);
    let (cc, b) = f.wall(Wall::Cb);
    let along = (b - cc).normalize(); // down the wall, towards B
    let mu = c.contact.friction_coefficient;
    // 5 N into the wall, 3 N along it (> mu 5 N): it slides towards B.
    let f_push = -n_in * 5.0 + along * 3.0;
    let mut sliding_steps = 0;
    for _ in 0..40_000 {
        let cmd = push(&w, f_push);
        w.step(&cmd).unwrap();
        let t = w.truth();
        if !w.contacts().touches(Boundary::Wall(Wall::Cb)) || w.contacts().len() > 1 {
            continue;
        }
        let fe = t.contact_force;
        let f_n = fe.dot(&n_in);
        let f_t = fe.dot(&along);
        assert!(f_n >= 0.0);
        assert!(
            f_t.abs() <= mu * f_n + 1e-9,
            "outside the cone: {f_t} vs {}",
            mu * f_n
        );
        let v_t = t.xd_end.dot(&along);
        if v_t.abs() > 1e-3 {
            sliding_steps += 1;
            assert!(f_t * v_t < 0.0, "friction must oppose sliding");
            assert!(
                (f_t.abs() - mu * f_n).abs() < 0.02 * f_n,
                "kinetic friction on the cone"
            );
        }
    }
    assert!(sliding_steps > 1000, "it slid: {sliding_steps}");
}

/// The world of `c` with the tool slid in by the servo to 1 mm short of `B`, then pushed with
/// a constant 7 N along the insertion axis for 100 000 steps.
fn seated_under_a_7_n_push(c: &WorldConfig) -> World<Arm4, 4> {
    let mut w = planar_world(c, 0.0).unwrap();
    let b = *w.truth().features.b();
    for _ in 0..100_000 {
        w.step(&Command::Position(b + Vector2::new(-0.001, 0.0)))
            .unwrap();
    }
    for _ in 0..100_000 {
        let cmd = push(&w, Vector2::new(7.0, 0.0));
        w.step(&cmd).unwrap();
    }
    w
}

#[test]
fn the_seated_tool_holds_the_preload_of_a_constant_push() {
    let w = seated_under_a_7_n_push(&quiet());
    let t = w.truth();
    assert_eq!(t.contact, Some(Contact::Seat));
    assert!(
        (t.axial_force_n - 7.0).abs() < 0.05,
        "preload {}",
        t.axial_force_n
    );
    assert!(t.target_distance_m < 1e-4, "at B: {}", t.target_distance_m);
    assert!(t.seated && t.finished);
    assert!(t.seated_for_s > 0.05);
    assert_eq!(w.frame().contact, Some(Contact::Seat));
}

#[test]
fn a_tool_pressed_into_a_soft_seat_is_seated_where_it_meets_the_surface() {
    // At 1e4 N/m a 7 N push sinks the tool 0.7 mm into the seat: past the 0.5 mm tolerance
    // if measured at the spring's end, seated at the surface it presses.
    let mut c = quiet();
    c.contact.stiffness_n_m = 1e4;
    let w = seated_under_a_7_n_push(&c);
    let t = w.truth();
    assert!((t.axial_force_n - 7.0).abs() < 0.05, "{}", t.axial_force_n);
    assert!(t.target_distance_m > 5e-4, "sunk {}", t.target_distance_m);
    assert!(t.seated && t.finished);
}

#[test]
fn finished_needs_the_dwell_and_the_force_window() {
    let c = quiet();
    let mut w = planar_world(&c, 0.0).unwrap();
    let b = *w.truth().features.b();
    // 3 N is below the preload: seated geometrically but never finished.
    for _ in 0..100_000 {
        w.step(&Command::Position(b + Vector2::new(0.001, 0.0)))
            .unwrap();
    }
    assert!(w.truth().target_distance_m < 5e-4);
    assert!(!w.truth().finished && !w.truth().seated);
    // 7.5 N: finished only after the dwell of 50 ms.
    let mut first_seated = None;
    let mut first_finished = None;
    for _ in 0..60_000 {
        w.step(&Command::Position(b + Vector2::new(0.0025, 0.0)))
            .unwrap();
        let t = w.truth();
        if t.seated && first_seated.is_none() {
            first_seated = Some(t.t);
        }
        if t.finished && first_finished.is_none() {
            first_finished = Some(t.t);
        }
    }
    let (s, f) = (first_seated.unwrap(), first_finished.unwrap());
    assert!((f - s - c.finish.dwell_s).abs() < 2.0 * c.dt_s, "{s} {f}");
}

#[test]
fn halving_the_step_changes_nothing() {
    let run = |dt: f64| {
        let c = WorldConfig {
            dt_s: dt,
            ..quiet()
        };
        let mut w = planar_world(&c, 0.005).unwrap();
        let b = *w.truth().features.b();
        let steps = (0.3 / dt).round() as u64;
        for _ in 0..steps {
            w.step(&Command::Position(b + Vector2::new(0.0025, 0.001)))
                .unwrap();
        }
        *w.truth()
    };
    let (a, b) = (run(5e-6), run(2.5e-6));
    assert!(
        (a.x_end - b.x_end).norm() < 2e-6,
        "{:?} vs {:?}",
        a.x_end,
        b.x_end
    );
    assert!((a.contact_force - b.contact_force).norm() < 0.05);
}

#[test]
fn the_object_moves_exactly_by_its_law() {
    let mut c = quiet();
    c.object = ObjectConfig {
        rim_center_m: [0.32, 0.0],
        motion: PlatformMotion {
            drift_m_s: [0.0, 1e-3],
            ..PlatformMotion::sinusoid(0.002, 5.0)
        },
    };
    let mut w = planar_world(&c, 0.03).unwrap();
    let b0 = Vector2::new(0.32 + 0.08, 0.0);
    for _ in 0..50_000 {
        w.step(&Command::Torque(Vector4::zeros())).unwrap();
        let t = w.truth();
        let law = Vector2::new(
            0.002 * (2.0 * core::f64::consts::PI * 5.0 * t.t).sin(),
            1e-3 * t.t,
        );
        assert!((t.object_offset - law).norm() < 1e-15);
        assert!((t.features.b() - (b0 + law)).norm() < 1e-15);
    }
}

#[test]
fn a_moving_wall_pushes_a_resting_tool() {
    // The platform moving along -x drives the hole's wall into a tool held still.
    let mut c = quiet();
    c.object.motion = PlatformMotion {
        drift_m_s: [-0.01, 0.0],
        ..PlatformMotion::default()
    };
    let probe = planar_world(&c, 0.0).unwrap();
    let start = wall_point(&probe, Wall::Ab, 0.5, 2e-4);
    let mut w = world_at(&c, Arm4::default(), start);
    let hold = Command::Position(start);
    let mut touched = false;
    for _ in 0..60_000 {
        w.step(&hold).unwrap();
        touched |= w.truth().contact == Some(Contact::Wall(Wall::Ab));
    }
    assert!(touched);
    assert!(
        w.truth().contact_force.norm() > 0.2,
        "{}",
        w.truth().contact_force.norm()
    );
}

#[test]
fn contact_episodes_record_onsets_ends_and_peaks() {
    let c = quiet();
    let probe = planar_world(&c, 0.0).unwrap();
    let inside = wall_point(&probe, Wall::Ab, 0.5, 1e-3);
    let into = wall_point(&probe, Wall::Ab, 0.5, -1e-3);
    let mut w = world_at(&c, Arm4::default(), inside);
    for (target, steps) in [
        (inside, 20_000),
        (into, 40_000),
        (inside, 40_000),
        (into, 40_000),
        (inside, 40_000),
    ] {
        for _ in 0..steps {
            w.step(&Command::Position(target)).unwrap();
        }
    }
    let e = w.episodes();
    assert_eq!(e.len(), 2, "{e:?}");
    for ep in e {
        let end = ep.end_s.unwrap();
        assert!(end > ep.start_s);
        assert!(ep.peak_force_n > 2.0 && ep.peak_force_n < 10.0, "{ep:?}");
    }
    assert!(e[0].start_s > 0.1 && e[0].start_s < 0.12, "{:?}", e[0]);
    assert!(w.open_episode().is_none());
}

// ---------------------------------------------------------------- sensors

fn stats(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let m = xs.iter().sum::<f64>() / n;
    let v = xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0);
    (m, v.sqrt())
}

#[test]
fn force_and_encoder_noise_match_their_config() {
    let mut c = quiet();
    c.sensors.force_torque = ForceTorqueConfig {
        noise_std_n: 0.2,
        bias_n: [0.3, -0.1],
        ..ForceTorqueConfig::default()
    };
    c.sensors.encoders.position_noise_std_rad = 1e-3;
    c.sensors.encoders.velocity_noise_std_rad_s = 0.01;
    c.sensors.encoders.position_bias_rad = vec![0.0, 2e-3, 0.0, -1e-3];
    c.seed = 11;
    let mut w = planar_world(&c, 0.05).unwrap();
    let n = 40_000;
    let (mut fx, mut fy, mut q1, mut qd3) = (vec![], vec![], vec![], vec![]);
    for _ in 0..n {
        let f = w.step(&Command::Torque(Vector4::zeros())).unwrap();
        let t = w.truth();
        assert_eq!(t.contact_force, Vector2::zeros());
        fx.push(f.f_e[0]);
        fy.push(f.f_e[1]);
        q1.push(f.q[1] - t.q[1]);
        qd3.push(f.qd[3] - t.qd[3]);
    }
    let se = 4.0 / (n as f64).sqrt();
    for (xs, mean, std) in [
        (&fx, 0.3, 0.2),
        (&fy, -0.1, 0.2),
        (&q1, 2e-3, 1e-3),
        (&qd3, 0.0, 0.01),
    ] {
        let (m, s) = stats(xs);
        assert!((m - mean).abs() < se * std, "mean {m} vs {mean}");
        assert!((s - std).abs() < 0.02 * std, "std {s} vs {std}");
    }
    // Same seed, same noise.
    let mut w2 = planar_world(&c, 0.05).unwrap();
    let f2 = w2.step(&Command::Torque(Vector4::zeros())).unwrap();
    let mut w3 = planar_world(&c, 0.05).unwrap();
    assert_eq!(w3.step(&Command::Torque(Vector4::zeros())).unwrap(), f2);
}

#[test]
fn latency_delays_exactly_and_rates_hold_between_samples() {
    let mut c = quiet();
    c.sensors.force_torque.latency_s = 0.001; // 200 steps
    c.sensors.force_torque.rate_hz = Some(10_000.0); // every 20 steps
    c.sensors.encoders.latency_s = 5e-5; // 10 steps
    let probe = planar_world(&c, 0.0).unwrap();
    let start = wall_point(&probe, Wall::Ab, 0.5, 1e-5);
    let mut w = world_at(&c, Arm4::default(), start);
    assert_eq!(w.sensor_timing()[1], (20, 200));
    assert_eq!(w.sensor_timing()[0], (1, 10));
    let n_in = w.truth().features.inward_normal(Wall::Ab);
    let mut force_truth = vec![w.truth().contact_force];
    let mut q_truth = vec![w.truth().q];
    for k in 1..=5_000u64 {
        let cmd = push(&w, -n_in * (2.0 + (k as f64 * 1e-3).sin()));
        let f = w.step(&cmd).unwrap();
        force_truth.push(w.truth().contact_force);
        q_truth.push(w.truth().q);
        let k = k as usize;
        // F/T: the sample taken at the latest multiple of 20 no later than k - 200.
        if k >= 200 {
            let taken = ((k - 200) / 20) * 20;
            assert_eq!(f.f_e, force_truth[taken], "step {k}");
            // The reading carries the time it was taken: its age is the latency and part of
            // a sample period.
            assert!(
                (f.t_force - w.dt() * taken as f64).abs() < 1e-12,
                "step {k}"
            );
        } else {
            assert_eq!((f.f_e, f.t_force), (Vector2::zeros(), 0.0));
        }
        if k >= 10 {
            assert_eq!(f.q, q_truth[k - 10]);
        }
    }
}

#[test]
fn the_camera_sees_until_d_v_with_its_noise_and_latency() {
    let mut c = quiet();
    c.sensors.camera = CameraConfig {
        enabled: true,
        noise_std_m: 1e-3,
        bias_m: [0.0, 0.0, 5e-4, 0.0, 0.0, 0.0],
        rate_hz: 2000.0, // every 100 steps
        latency_s: 0.0,
        occlusion_distance_m: 0.1,
        dropout_probability: 0.0,
        depth: None,
    };
    // Start 60 mm in front of the mouth (d_r = 140 mm) and approach at constant speed.
    let mut w = planar_world(&c, 0.06).unwrap();
    let b = *w.truth().features.b();
    let mut errors: Vec<Vec<f64>> = vec![vec![]; 6];
    let mut switch: Option<(f64, f64)> = None;
    let mut seen = false;
    for k in 0..80_000u64 {
        let t = k as f64 * c.dt_s;
        let target = b - Vector2::new(0.14 - 0.2 * t, 0.0); // 0.2 m/s towards B
        let f = w.step(&Command::Position(target)).unwrap();
        let truth = w.truth();
        match f.vision {
            Some(v) => {
                assert!(switch.is_none(), "vision comes back only when far again");
                seen = true;
                if (v.t_capture - f.t).abs() < 1e-12 {
                    let x = truth.features.to_vector();
                    for i in 0..6 {
                        errors[i].push(v.features[i] - x[i]);
                    }
                }
                assert!(
                    f.t - v.t_capture < 100.5 * c.dt_s,
                    "held one camera period at most"
                );
            }
            None => {
                if switch.is_none() && seen {
                    switch = Some((truth.target_distance_m, f.t));
                }
            }
        }
    }
    let (d, _) = switch.expect("the camera was occluded");
    // Occluded at the first camera frame after d_r fell to d_v (0.2 m/s * 0.5 ms = 0.1 mm).
    assert!(d <= 0.1 && d > 0.1 - 2e-4, "occluded at d_r = {d}");
    for (i, e) in errors.iter().enumerate() {
        let (m, s) = stats(e);
        let bias = if i == 2 { 5e-4 } else { 0.0 };
        assert!(e.len() > 300);
        assert!(
            (m - bias).abs() < 4.0 * 1e-3 / (e.len() as f64).sqrt(),
            "{i}: mean {m}"
        );
        assert!((s - 1e-3).abs() < 0.15e-3, "{i}: std {s}");
    }
}

#[test]
fn lost_camera_frames_are_never_delivered_and_the_rate_matches() {
    let count = |p: f64| {
        let mut c = quiet();
        c.sensors.camera = CameraConfig {
            rate_hz: 2000.0, // every 100 steps
            latency_s: 0.0,
            dropout_probability: p,
            ..CameraConfig::default()
        };
        let mut w = planar_world(&c, 0.06).unwrap();
        let hold = w.frame().x_end;
        let mut fresh = 0u32;
        let mut last = None;
        for _ in 0..200_000u64 {
            let f = w.step(&Command::Position(hold)).unwrap();
            if let Some(v) = f.vision
                && last != Some(v.t_capture)
            {
                last = Some(v.t_capture);
                fresh += 1;
                assert!(f.t - v.t_capture >= -1e-12);
            }
        }
        fresh
    };
    let all = count(0.0);
    assert_eq!(all, 2001, "one frame per 100 steps, and the one at t = 0");
    let kept = f64::from(count(0.3)) / f64::from(all);
    // 2000 Bernoulli(0.7) draws: std 0.0102.
    assert!((kept - 0.7).abs() < 0.04, "kept {kept}");
    assert_eq!(count(1.0), 0);
    let mut bad = quiet();
    bad.sensors.camera.dropout_probability = 1.5;
    let e = planar_world(&bad, 0.06).err().unwrap().to_string();
    assert!(e.contains("dropout_probability"), "{e}");
}

#[test]
fn camera_latency_delays_the_reading() {
    let mut c = quiet();
    c.sensors.camera.enabled = true;
    c.sensors.camera.latency_s = 0.033;
    let mut w = planar_world(&c, 0.06).unwrap();
    let mut checked = 0;
    for _ in 0..40_000 {
        let f = w.step(&Command::Torque(Vector4::zeros())).unwrap();
        if let Some(v) = f.vision {
            let age = f.t - v.t_capture;
            assert!(
                (0.033 - 1e-9..0.033 + 1.0 / 30.0 + 1e-9).contains(&age),
                "age {age}"
            );
            checked += 1;
        }
    }
    assert!(checked > 1000);
    let [_, _, (period, latency)] = w.sensor_timing();
    assert_eq!((period, latency), (6667, 6600));
}

#[test]
fn the_frame_contact_comes_from_the_measured_force() {
    // A biased F/T sensor in free space: the classifier believes what it measures.
    let mut c = quiet();
    c.sensors.force_torque.bias_n = [-3.0, 0.2];
    let mut w = planar_world(&c, 0.05).unwrap();
    let f = w.step(&Command::Torque(Vector4::zeros())).unwrap();
    assert_eq!(w.truth().contact, None);
    assert_eq!(f.contact, Some(Contact::Seat));
    c.sensors.force_torque.bias_n = [-0.5, -2.0];
    c.classifier = WallClassifier::new(0.5, 0.3).unwrap();
    let mut w = planar_world(&c, 0.05).unwrap();
    let f = w.step(&Command::Torque(Vector4::zeros())).unwrap();
    assert_eq!(f.contact, Some(Contact::Wall(Wall::Ab)));
}

// ---------------------------------------------------------------- bad configs

#[test]
fn bad_configs_give_typed_errors_naming_the_field() {
    let field_of = |e: PlantError| match e {
        PlantError::InvalidConfig { field, .. } => field,
        PlantError::ImpossibleWorkpiece { field, .. } => field.to_owned(),
        PlantError::WrongLength { field, .. } => field,
        other => panic!("unexpected {other}"),
    };
    let arm = Arm4::default();
    let q0 = Vector4::zeros();
    let mut c = quiet();
    c.dt_s = 0.0;
    assert_eq!(
        field_of(World::new(arm.clone(), &c, q0).unwrap_err()),
        "dt_s"
    );
    c.dt_s = -1e-6;
    assert_eq!(
        field_of(World::new(arm.clone(), &c, q0).unwrap_err()),
        "dt_s"
    );
    let mut c = quiet();
    c.workpiece.tool_tip_diameter_m = 0.05;
    assert_eq!(
        field_of(World::new(arm.clone(), &c, q0).unwrap_err()),
        "tool_tip_diameter_m"
    );
    let mut c = quiet();
    c.contact = ContactConfig {
        damping_n_s_m: -1.0,
        ..ContactConfig::default()
    };
    assert_eq!(
        field_of(World::new(arm.clone(), &c, q0).unwrap_err()),
        "contact.damping_n_s_m"
    );
    let mut c = quiet();
    c.sensors.force_torque.rate_hz = Some(1e7);
    assert_eq!(
        field_of(World::new(arm.clone(), &c, q0).unwrap_err()),
        "sensors.force_torque.rate_hz"
    );
    let mut c = quiet();
    c.sensors.force_torque.latency_s = 1000.0; // 2e8 samples in flight at every step
    assert_eq!(
        field_of(World::new(arm.clone(), &c, q0).unwrap_err()),
        "sensors.force_torque.latency_s"
    );
    // 1 s at every 5 us step is 2e5 samples: over the 1e5 bound (about 14 MB of samples).
    let mut c = quiet();
    c.sensors.force_torque.latency_s = 1.0;
    assert_eq!(
        field_of(World::new(arm.clone(), &c, q0).unwrap_err()),
        "sensors.force_torque.latency_s"
    );
    let mut c = quiet();
    c.sensors.force_torque.latency_s = 0.4;
    assert!(
        World::new(arm.clone(), &c, q0).is_ok(),
        "0.4 s of latency is within the bound"
    );
    let mut c = quiet();
    c.sensors.camera.noise_std_m = -1.0;
    assert_eq!(
        field_of(World::new(arm.clone(), &c, q0).unwrap_err()),
        "sensors.camera.noise_std_m"
    );
    let mut bad_arm = ArmConfig::default();
    bad_arm.links[0].mass_kg = -0.06;
    assert_eq!(
        field_of(Arm4::new(&bad_arm).unwrap_err()),
        "arm.links[0].mass_kg"
    );
    let e = World::new(arm.clone(), &quiet(), Vector4::new(f64::NAN, 0.0, 0.0, 0.0)).unwrap_err();
    assert_eq!(field_of(e), "q0[0]");
    // From a JSON config: validated as it is read, the error naming the field.
    for (json, field) in [
        (
            r#"{"dt_s": 1e-5, "workpiece": {"hole_top_diameter_m": 0.01}}"#,
            "hole_top_diameter_m",
        ),
        (r#"{"dt_s": -1e-5}"#, "dt_s"),
        (
            r#"{"contact": {"stiffness_n_m": -1}}"#,
            "contact.stiffness_n_m",
        ),
        (
            r#"{"sensors": {"camera": {"dropout_probability": 2}}}"#,
            "sensors.camera.dropout_probability",
        ),
        (
            r#"{"sensors": {"encoders": {"position_noise_std_rad": -1}}}"#,
            "sensors.encoders.position_noise_std_rad",
        ),
        (r#"{"finish": {"dwell_s": -1}}"#, "finish.dwell_s"),
        (
            r#"{"sensors": {"force_torque": {"rate_hz": 1e9}}}"#,
            "sensors.force_torque.rate_hz",
        ),
    ] {
        let e = serde_json::from_str::<WorldConfig>(json)
            .unwrap_err()
            .to_string();
        assert!(e.contains(field), "{json}: {e}");
    }
    assert!(serde_json::from_str::<WorldConfig>(r#"{"dt": 1e-5}"#).is_err());
    assert!(serde_json::from_str::<WorldConfig>(r#"{"contact": {"k": 1}}"#).is_err());
    // Valid defaults round-trip, and the default validates.
    let json = serde_json::to_string(&WorldConfig::default()).unwrap();
    assert_eq!(
        serde_json::from_str::<WorldConfig>(&json).unwrap(),
        WorldConfig::default()
    );
    WorldConfig::default().validate().unwrap();
    // The encoders' bias length needs the robot: World::new checks it.
    let c: WorldConfig =
        serde_json::from_str(r#"{"sensors": {"encoders": {"position_bias_rad": [0.1]}}}"#).unwrap();
    assert_eq!(
        field_of(World::new(arm.clone(), &c, q0).unwrap_err()),
        "sensors.encoders.position_bias_rad"
    );
    // A non-finite command.
    let mut w = planar_world(&quiet(), 0.02).unwrap();
    let e = w
        .step(&Command::Torque(Vector4::new(0.0, f64::NAN, 0.0, 0.0)))
        .unwrap_err();
    assert!(e.to_string().contains("command.torque[1]"), "{e}");
    assert!(
        w.step(&Command::Position(Vector2::new(f64::INFINITY, 0.0)))
            .is_err()
    );
}

#[test]
fn a_far_too_large_step_is_reported_as_divergence() {
    let c = WorldConfig {
        dt_s: 0.05,
        ..quiet()
    };
    let mut w = planar_world(&c, 0.0).unwrap();
    let b = *w.truth().features.b();
    let mut failed = false;
    for _ in 0..10_000 {
        match w.step(&Command::Position(b + Vector2::new(0.01, 0.0))) {
            Ok(_) => {}
            Err(PlantError::Diverged { .. }) => {
                failed = true;
                break;
            }
            Err(e) => panic!("{e}"),
        }
    }
    assert!(failed);
}

// ---------------------------------------------------------------- closed loop

/// The test's own inverse kinematics: damped least squares on the arm's forward kinematics.
fn ik(arm: &Arm4, mut q: Vector4<f64>, target: Vector2<f64>) -> Vector4<f64> {
    for _ in 0..200 {
        let e = target - arm.end_position(&q);
        if e.norm() < 1e-12 {
            break;
        }
        let j = arm.jacobian(&q);
        let jjt = j * j.transpose() + nalgebra::Matrix2::identity() * 1e-8;
        q += j.transpose() * jjt.try_inverse().unwrap() * e;
    }
    q
}

/// A joint-space PD to a fixed joint target, reporting Finish once it holds within 0.1 mm.
struct JointPd {
    target: Vector4<f64>,
    x_target: Vector2<f64>,
    kp: f64,
    kd: f64,
    finish_when_held: bool,
    decision: Option<Decision>,
    period_s: f64,
}

impl Controller<4, 2> for JointPd {
    type Error = msp_types::Error;
    fn step(&mut self, frame: &SensorFrame<4, 2>) -> Result<Command<4, 2>, Self::Error> {
        frame.validate()?;
        if self.finish_when_held
            && (frame.x_end - self.x_target).norm() < 1e-4
            && frame.xd_end.norm() < 1e-3
        {
            self.decision = Some(Decision::Finish);
        }
        Ok(Command::Torque(
            (self.target - frame.q) * self.kp - frame.qd * self.kd,
        ))
    }
    fn decision(&self) -> Option<Decision> {
        self.decision
    }
    fn period_s(&self) -> f64 {
        self.period_s
    }
}

#[test]
fn a_joint_pd_brings_the_end_to_a_free_space_point_and_holds_it() {
    let mut c = WorldConfig::default();
    c.sensors.camera.enabled = false;
    c.sensors.encoders.position_noise_std_rad = 1e-6;
    let mut w = planar_world(&c, 0.02).unwrap();
    let x_target = Vector2::new(0.27, 0.015);
    let q_target = ik(w.robot(), w.truth().q, x_target);
    assert!((w.robot().end_position(&q_target) - x_target).norm() < 1e-10);
    let mut pd = JointPd {
        target: q_target,
        x_target,
        kp: 2.0,
        kd: 0.15,
        finish_when_held: false,
        decision: None,
        period_s: 1e-4, // 10 kHz control: 20 plant steps
    };
    let options = SimulateOptions {
        trace_every_steps: 200,
        trace_capacity: 10_000,
    };
    let rec = simulate(&mut w, &mut pd, 1.5, &options).unwrap();
    assert_eq!(rec.stop, StopReason::Duration);
    assert_eq!(rec.steps, 300_000);
    assert_eq!(rec.control_steps, 15_000);
    assert_eq!(rec.trace.len(), 1500);
    assert!(rec.episodes.is_empty(), "free space");
    // Held for the last half second within 0.1 mm.
    for s in rec.trace.iter().filter(|s| s.t > 1.0) {
        assert!(
            (s.x_end - x_target).norm() < 1e-4,
            "t = {}: {:?}",
            s.t,
            s.x_end
        );
    }
    assert!(rec.truth.xd_end.norm() < 1e-3);
}

#[test]
fn simulate_stops_when_the_controller_decides_finish() {
    let mut w = planar_world(&quiet(), 0.02).unwrap();
    let x_target = Vector2::new(0.29, 0.0);
    let q_target = ik(w.robot(), w.truth().q, x_target);
    let mut pd = JointPd {
        target: q_target,
        x_target,
        kp: 2.0,
        kd: 0.15,
        finish_when_held: true,
        decision: None,
        period_s: 5e-6,
    };
    let rec = simulate(&mut w, &mut pd, 5.0, &SimulateOptions::default()).unwrap();
    assert_eq!(rec.stop, StopReason::Finished);
    assert!(rec.truth.t < 5.0);
    assert!((rec.truth.x_end - x_target).norm() < 2e-4);
    assert!(simulate(&mut w, &mut pd, -1.0, &SimulateOptions::default()).is_err());
    // A period that is not a whole number of plant steps is refused, never rounded.
    for period in [0.0, 2e-6, 7.5e-6, f64::NAN, f64::INFINITY] {
        pd.period_s = period;
        let e = simulate(&mut w, &mut pd, 1.0, &SimulateOptions::default()).unwrap_err();
        assert!(e.to_string().contains("controller.period_s"), "{e}");
    }
    pd.period_s = 1e-5;
    assert!(simulate(&mut w, &mut pd, 0.01, &SimulateOptions::default()).is_ok());
}

#[test]
fn simulate_observed_sees_the_controller_at_every_trace_sample() {
    let mut w = planar_world(&quiet(), 0.02).unwrap();
    let x_target = Vector2::new(0.29, 0.0);
    let q_target = ik(w.robot(), w.truth().q, x_target);
    let mut pd = JointPd {
        target: q_target,
        x_target,
        kp: 2.0,
        kd: 0.15,
        finish_when_held: false,
        decision: None,
        period_s: 5e-6,
    };
    let mut seen: Vec<(f64, f64)> = Vec::new();
    let rec = simulate_observed(
        &mut w,
        &mut pd,
        0.3,
        &SimulateOptions::default(),
        |world, c| seen.push((world.time(), c.x_target[0])),
    )
    .unwrap();
    assert_eq!(seen.len(), rec.trace.len());
    for (s, (t, x)) in rec.trace.iter().zip(&seen) {
        assert_eq!(s.t, *t, "observed on the trace's clock");
        assert_eq!(*x, 0.29);
    }
}

#[test]
fn the_dynamics_the_world_integrates_obey_newton() {
    // One step from rest under a torque: q'' = M^-1 tau exactly (no contact, no gravity).
    let c = quiet();
    let mut w = planar_world(&c, 0.03).unwrap();
    let q = w.truth().q;
    let tau = Vector4::new(1e-3, -2e-3, 5e-4, 1e-4);
    w.step(&Command::Torque(tau)).unwrap();
    let qdd = w.robot().mass_matrix(&q).cholesky().unwrap().solve(&tau);
    assert!((w.truth().q - (q + qdd * c.dt_s * c.dt_s)).norm() < 1e-18);
    // The momentum gained is tau dt.
    let p = w.robot().mass_matrix(&w.truth().q) * w.truth().qd;
    assert!((p - tau * c.dt_s).norm() < 1e-18);
}

#[test]
fn a_servo_insertion_stays_far_from_singularities() {
    let mut w = planar_world(&quiet(), 0.02).unwrap();
    let b = *w.truth().features.b();
    let mut sigma_min = f64::INFINITY;
    for k in 0..300_000u64 {
        // Approach the mouth, then go down the axis to 2.5 mm past B.
        let s = (k as f64 / 200_000.0).min(1.0);
        let target = b + Vector2::new(-0.1 + 0.1025 * s, 0.0);
        w.step(&Command::Position(target)).unwrap();
        if k % 1000 == 0 {
            let sv = w.robot().jacobian(&w.truth().q).singular_values();
            sigma_min = sigma_min.min(sv.min());
        }
    }
    assert!(w.truth().finished, "{:?}", w.truth());
    assert!(
        sigma_min > 0.05,
        "smallest singular value of J: {sigma_min}"
    );
}

#[test]
fn the_world_is_generic_over_the_joint_count() {
    use msp_plant::{Link, PlanarArm};
    let config = ArmConfig {
        links: vec![
            Link::rod(0.2, 0.08, 1e-3),
            Link::rod(0.16, 0.06, 1e-3),
            Link::rod(0.1, 0.1, 1e-3),
        ],
        ..ArmConfig::default()
    };
    let arm = PlanarArm::<3>::new(&config).unwrap();
    let q0 = arm.posture(&Vector2::new(0.3, 0.0), 0.0, true).unwrap();
    let mut w = World::new(arm, &quiet(), q0).unwrap();
    let b = *w.truth().features.b();
    for _ in 0..200_000 {
        w.step(&Command::Position(b + Vector2::new(0.0025, 0.0)))
            .unwrap();
    }
    assert!(w.truth().finished);
    assert_eq!(w.frame().q.len(), 3);
}

#[test]
fn a_depth_camera_s_features_are_fitted_from_its_images_until_the_tool_hides_the_hole() {
    use msp_plant::DepthCameraConfig;
    let mut c = quiet();
    let mouth = nalgebra::Vector2::from(c.object.rim_center_m);
    c.sensors.camera = CameraConfig {
        rate_hz: 100.0, // every 2000 steps
        latency_s: 0.0,
        depth: Some(DepthCameraConfig::kinect_default(mouth)),
        ..CameraConfig::default()
    };
    // From 150 mm in front of the mouth to 60 mm inside it, along the axis.
    let mut w = planar_world(&c, 0.15).unwrap();
    let start = w.frame().x_end;
    let (mut seen, mut hidden) = (0, 0);
    let mut errors = Vec::new();
    let mut last_t = -1.0;
    for k in 0..=600_000u64 {
        let t = k as f64 * c.dt_s;
        let target = start + nalgebra::Vector2::new(0.21 * (t / 1.2).min(1.0), 0.0);
        let f = w.step(&Command::Position(target)).unwrap();
        if k % 2000 != 1999 {
            continue;
        }
        match f.vision {
            Some(v) if v.t_capture != last_t => {
                last_t = v.t_capture;
                seen += 1;
                errors.push((v.features - w.truth().features.to_vector()).amax());
            }
            _ => hidden += 1,
        }
    }
    errors.sort_by(f64::total_cmp);
    let q = |p: f64| errors[((errors.len() - 1) as f64 * p) as usize];
    eprintln!(
        "{seen} frames with features (the largest component's error: median {:.3} mm, 90th percentile {:.3} mm, worst {:.3} mm), {hidden} without; the tool ended {:.0} mm into the hole",
        q(0.5) * 1e3,
        q(0.9) * 1e3,
        q(1.0) * 1e3,
        (w.truth().x_end[0] - mouth[0]) * 1e3
    );
    assert!(seen > 50 && hidden > 10, "{seen} {hidden}");
    assert!(q(0.5) < 1e-3 && q(0.9) < 5e-3, "{} {}", q(0.5), q(0.9));
}
