//! The fusion decision of the paper's 3.2: why two sources, and how the threshold and the
//! reliability factors act.
#![cfg(test)]

use msp_evidence::EvidenceError;
use msp_evidence::decision::{
    Assessment, Decider, Decision, DecisionConfig, FINISH, ForceReading, Ramp,
};
use msp_evidence::fuzzy::FeatureCombination;

fn decider() -> Decider {
    Decider::new(DecisionConfig::default()).unwrap()
}

/// Within 0.3 mm of the target on both axes (on the full-membership plateau of 0.5 mm).
const AT_TARGET: [f64; 2] = [0.0003, -0.0002];
/// 18 mm short of the target, the unfinished case of 5.2.2.
const FAR: [f64; 2] = [0.018, 0.0];
/// A seated contact: above the preload, below the maximum, pushing straight back along the
/// insertion axis.
const SEATED: ForceReading = ForceReading {
    magnitude_n: 6.0,
    angle_rad: 0.05,
};

/// An axial force of `magnitude_n` newtons.
fn axial(magnitude_n: f64) -> ForceReading {
    ForceReading {
        magnitude_n,
        angle_rad: 0.0,
    }
}

/// The masses below are exact up to a few roundings of numbers at most 1.
const EXACT: f64 = 1e-15;

/// Asserts the fused masses and the conflict of an assessment.
fn assert_fused(a: &Assessment, finish: f64, unfinish: f64, either: f64, conflict: f64) {
    let fused = a.fused.unwrap();
    let got = [fused.finish, fused.unfinish, fused.either, a.conflict];
    let want = [finish, unfinish, either, conflict];
    for (g, w) in got.iter().zip(want) {
        assert!((g - w).abs() < EXACT, "got {got:?}, want {want:?}");
    }
}

/// Both sources sure of Finish, each discounted to {F: 0.9, Θ: 0.1}: F = 1 - 0.1², Θ = 0.1²,
/// no conflict.
fn assert_agreeing_finish(a: &Assessment) {
    assert_eq!(a.decision, Decision::Finish, "{a:?}");
    assert_fused(a, 0.99, 0.0, 0.01, 0.0);
}

/// One source sure of Finish and the other sure of Unfinish: {F: 0.9, Θ: 0.1} ⊕
/// {U: 0.9, Θ: 0.1} has κ = 0.81 and F = U = 0.09 / 0.19, Θ = 0.01 / 0.19.
fn assert_opposite_certainties(a: &Assessment) {
    assert_eq!(a.decision, Decision::Unfinish, "{a:?}");
    assert_fused(a, 0.09 / 0.19, 0.09 / 0.19, 0.01 / 0.19, 0.81);
}

/// What one source alone would decide: its own BPA against the threshold.
fn alone(d: &Decider, m: &msp_evidence::MassFunction) -> Decision {
    if m.mass(FINISH) >= d.config().finish_threshold {
        Decision::Finish
    } else {
        Decision::Unfinish
    }
}

#[test]
fn both_sources_agree_on_finish() {
    let a = decider().decide(&AT_TARGET, SEATED).unwrap();
    assert_agreeing_finish(&a);
    // Each source after discounting.
    for source in [a.position, a.force] {
        assert_eq!(source.finish, 0.9);
        assert_eq!(source.unfinish, 0.0);
        assert!((source.either - 0.1).abs() < EXACT);
    }
}

#[test]
fn a_seated_tool_decides_finish() {
    // Within 0.2 mm of the target, 6-8 N along the axis, less than 0.1 rad off it.
    let d = decider();
    for error in [[0.0002, 0.0], [0.0002, -0.0002], [-0.0001, 0.0002]] {
        for magnitude_n in [6.0, 7.0, 8.0] {
            for angle_rad in [0.0, 0.05, -0.09] {
                let force = ForceReading {
                    magnitude_n,
                    angle_rad,
                };
                assert_agreeing_finish(&d.decide(&error, force).unwrap());
            }
        }
    }
}

#[test]
fn position_alone_would_say_finish_at_the_target_without_a_seat() {
    // "The operating tool reaches the target position but is not installed solidly."
    let d = decider();
    assert_eq!(
        alone(&d, &d.position_bpa(&AT_TARGET).unwrap()),
        Decision::Finish
    );
    // A light touch, a force just short of the preload, and a push against a wall (the
    // force far off the axis): the force source is sure of Unfinish in each.
    let readings = [
        axial(1.0),
        axial(4.9),
        ForceReading {
            magnitude_n: 6.0,
            angle_rad: 1.2,
        },
    ];
    for force in readings {
        assert_eq!(d.force_finish(force).unwrap(), 0.0);
        assert_opposite_certainties(&d.decide(&AT_TARGET, force).unwrap());
    }
}

#[test]
fn force_alone_would_say_finish_on_a_contact_that_looks_like_a_seat() {
    // "An interaction during operation creates a contact force similar to the expected one":
    // the same force as the seated one, 18 mm from the target.
    let d = decider();
    assert_eq!(alone(&d, &d.force_bpa(SEATED).unwrap()), Decision::Finish);
    assert_eq!(d.position_finish(&FAR).unwrap(), 0.0);
    assert_opposite_certainties(&d.decide(&FAR, SEATED).unwrap());
}

#[test]
fn finish_only_inside_the_open_force_interval_of_3() {
    // F_preload < F_e < F_max with the defaults 5 N and 10 N: at the target, along the axis,
    // every force at or outside the bounds has no Finish membership and decides Unfinish.
    let d = decider();
    for magnitude_n in [
        0.0, 2.5, 2.8, 3.0, 4.0, 4.9, 5.0, 10.0, 10.5, 12.0, 14.0, 15.0,
    ] {
        assert_eq!(
            d.force_finish(axial(magnitude_n)).unwrap(),
            0.0,
            "{magnitude_n} N"
        );
        assert_opposite_certainties(&d.decide(&[0.0, 0.0], axial(magnitude_n)).unwrap());
    }
    // Just inside the bounds the force source is still 90 % Unfinish (μ_F = 0.1): the
    // conflict κ = 0.9 · 0.9 · 0.9 / 1.1 = 0.66 exceeds its bound.
    for magnitude_n in [5.1, 9.9] {
        let a = d.decide(&[0.0, 0.0], axial(magnitude_n)).unwrap();
        assert_eq!(a.decision, Decision::Unfinish, "{magnitude_n} N");
        assert!((a.conflict - 0.729 / 1.1).abs() < 1e-12, "{a:?}");
    }
    for magnitude_n in [6.0, 7.5, 9.0] {
        assert_agreeing_finish(&d.decide(&[0.0, 0.0], axial(magnitude_n)).unwrap());
    }
}

#[test]
fn a_depth_error_of_a_few_millimetres_decides_unfinish() {
    // A seated-looking force with the tool 1 mm (the paper's accuracy bound) or more from
    // the target, on either axis: the position source is sure of Unfinish.
    let d = decider();
    for error in [[0.001, 0.0], [0.0025, 0.0], [-0.0028, 0.0], [0.0, 0.0025]] {
        assert_eq!(d.position_finish(&error).unwrap(), 0.0, "{error:?}");
        assert_opposite_certainties(&d.decide(&error, SEATED).unwrap());
    }
    // Half way down the ramp, 0.75 mm: μ_F = 0.5.
    assert!((d.position_finish(&[0.00075, 0.0]).unwrap() - 0.5).abs() < 1e-12);
}

#[test]
fn a_force_0_55_rad_off_the_axis_decides_unfinish() {
    // 6 N at 0.55 rad on the 0.25-0.6 rad ramp: μ_F = 1/7, the force source is
    // {F: 1/8, U: 3/4, Θ: 1/8}, discounted {F: 0.1125, U: 0.675, Θ: 0.2125}. Against the
    // position source's {F: 0.9, Θ: 0.1}: κ = 0.9 · 0.675 = 0.6075, and normalising it away
    // leaves F = 0.30375 / 0.3925 = 0.774, above the threshold 0.7. The conflict bound
    // decides Unfinish.
    let off_axis = ForceReading {
        magnitude_n: 6.0,
        angle_rad: 0.55,
    };
    let a = decider().decide(&[0.0, 0.0], off_axis).unwrap();
    assert_eq!(a.decision, Decision::Unfinish);
    let total = 1.0 - 0.6075;
    assert_fused(&a, 0.30375 / total, 0.0675 / total, 0.02125 / total, 0.6075);
    // Without the bound, the failure 5.2.2 describes: Finish.
    let unbounded = Decider::new(DecisionConfig {
        max_conflict: 1.0,
        ..DecisionConfig::default()
    })
    .unwrap();
    assert_eq!(
        unbounded.decide(&[0.0, 0.0], off_axis).unwrap().decision,
        Decision::Finish
    );
}

#[test]
fn a_lateral_error_alone_is_enough_for_unfinish() {
    // Depth on target, 5 mm off laterally: position says Unfinish (not L = 0).
    let d = decider();
    let m = d.position_bpa(&[0.0, 0.005]).unwrap();
    assert_eq!(m.mass(FINISH), 0.0);
    assert_opposite_certainties(&d.decide(&[0.0, 0.005], SEATED).unwrap());
}

/// Position half-met (0.75 mm on the 0.5-1 mm ramp: μ_F = 0.5), force three-quarters met
/// (angle 0.3375 rad on the 0.25-0.6 rad ramp: μ_F = 0.75).
fn marginal(d: &Decider) -> Assessment {
    let force = ForceReading {
        magnitude_n: 7.0,
        angle_rad: 0.3375,
    };
    d.decide(&[0.00075, 0.0], force).unwrap()
}

#[test]
fn the_threshold_of_5_2_2_refuses_a_weak_finish() {
    // Discounted sources {F: 0.3, U: 0.3, Θ: 0.4} and {F: 0.54, U: 0.18, Θ: 0.28}: κ = 0.216
    // (within the bound), F = 0.462 / 0.784 = 0.589 > U = 0.21 / 0.784. The paper's rule
    // (greatest mass, threshold 0) decides Finish on this weak majority; the default
    // threshold 0.7 does not.
    let a = marginal(&decider());
    assert_eq!(a.decision, Decision::Unfinish);
    let (fused, total) = (a.fused.unwrap(), 0.784);
    let want = [0.462 / total, 0.21 / total, 0.112 / total, 0.216];
    let got = [fused.finish, fused.unfinish, fused.either, a.conflict];
    for (g, w) in got.iter().zip(want) {
        // The memberships of 0.75 mm and 0.3375 rad carry a rounding of their own.
        assert!((g - w).abs() < 1e-12, "got {got:?}, want {want:?}");
    }

    let paper = Decider::new(DecisionConfig {
        finish_threshold: 0.0,
        ..DecisionConfig::default()
    })
    .unwrap();
    assert_eq!(marginal(&paper).decision, Decision::Finish);
}

#[test]
fn full_reliability_allows_total_conflict_which_decides_unfinish() {
    let d = Decider::new(DecisionConfig {
        position_reliability: 1.0,
        force_reliability: 1.0,
        ..DecisionConfig::default()
    })
    .unwrap();
    let a = d.decide(&FAR, SEATED).unwrap();
    assert_eq!(a.decision, Decision::Unfinish);
    assert_eq!(a.fused, None);
    assert_eq!(a.conflict, 1.0);
    // With the default reliabilities the same readings conflict by 0.9 · 0.9, not totally.
    let conflict = decider().decide(&FAR, SEATED).unwrap().conflict;
    assert!((conflict - 0.81).abs() < EXACT, "{conflict}");
}

#[test]
fn minimum_feature_combination() {
    let d = Decider::new(DecisionConfig {
        features: FeatureCombination::Minimum,
        ..DecisionConfig::default()
    })
    .unwrap();
    // Two axes each half-met: min gives 0.5, the product 0.25.
    let half = [0.00075, 0.00075];
    assert!((d.position_finish(&half).unwrap() - 0.5).abs() < 1e-12);
    assert!((decider().position_finish(&half).unwrap() - 0.25).abs() < 1e-12);
}

#[test]
fn force_readings_from_vectors() {
    // Insertion along +axis 1; the seated reaction points back along -axis 1.
    let seated = ForceReading::from_vectors(&[-6.0, 0.0], &[1.0, 0.0]).unwrap();
    assert_eq!(seated.magnitude_n, 6.0);
    assert_eq!(seated.angle_rad, 0.0);
    let wall = ForceReading::from_vectors(&[0.0, 5.0], &[2.0, 0.0]).unwrap();
    assert!((wall.angle_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
    let none = ForceReading::from_vectors(&[0.0, 0.0], &[1.0, 0.0]).unwrap();
    assert_eq!(none.magnitude_n, 0.0);
    assert!(matches!(
        ForceReading::from_vectors(&[1.0, 0.0], &[0.0, 0.0]),
        Err(EvidenceError::ZeroVector { .. })
    ));
    assert!(matches!(
        ForceReading::from_vectors(&[1.0], &[1.0, 0.0]),
        Err(EvidenceError::LengthMismatch { .. })
    ));
    assert!(matches!(
        ForceReading::from_vectors(&[f64::NAN, 0.0], &[1.0, 0.0]),
        Err(EvidenceError::NotFinite { field, .. }) if field == "force_n[0]"
    ));
    assert!(matches!(
        ForceReading::from_vectors(&[1.0, 0.0], &[1.0, f64::INFINITY]),
        Err(EvidenceError::NotFinite { field, .. }) if field == "insertion_axis[1]"
    ));
}

#[test]
fn bad_inputs_are_typed_errors() {
    let d = decider();
    let nan = d.decide(&[f64::NAN, 0.0], SEATED).unwrap_err();
    assert!(
        matches!(&nan, EvidenceError::NotFinite { field, .. } if field == "position_error_m[0]")
    );
    assert!(matches!(
        d.decide(&[0.0, f64::INFINITY], SEATED),
        Err(EvidenceError::NotFinite { .. })
    ));
    assert!(matches!(
        d.decide(&[0.0], SEATED),
        Err(EvidenceError::LengthMismatch {
            expected: 2,
            actual: 1,
            ..
        })
    ));
    let bad_force = [
        (-1.0, 0.0),
        (f64::NAN, 0.0),
        (f64::INFINITY, 0.0),
        (5.0, f64::NAN),
        (5.0, 4.0),
    ];
    for (magnitude_n, angle_rad) in bad_force {
        let r = d.decide(
            &AT_TARGET,
            ForceReading {
                magnitude_n,
                angle_rad,
            },
        );
        assert!(r.is_err(), "{magnitude_n} {angle_rad}");
    }
    // A negative angle is the same direction on the other side of the axis.
    let mirrored = ForceReading {
        magnitude_n: 6.0,
        angle_rad: -0.05,
    };
    assert_eq!(
        d.decide(&AT_TARGET, mirrored).unwrap(),
        d.decide(&AT_TARGET, SEATED).unwrap()
    );
}

#[test]
fn configs_are_validated() {
    let with = |f: fn(&mut DecisionConfig)| {
        let mut c = DecisionConfig::default();
        f(&mut c);
        Decider::new(c)
    };
    assert!(matches!(
        with(|c| c.position_tolerance_m[1] = Ramp { nu1: 0.003, nu2: 0.003 }),
        Err(EvidenceError::InvalidRamp { field, .. }) if field == "position_tolerance_m[1]"
    ));
    assert!(matches!(
        with(|c| c.force_angle_rad = Ramp {
            nu1: 0.6,
            nu2: 0.25
        }),
        Err(EvidenceError::InvalidRamp { .. })
    ));
    assert!(matches!(
        with(|c| c.force_angle_rad.nu2 = 4.0),
        Err(EvidenceError::OutOfRange { .. })
    ));
    assert!(matches!(
        with(|c| c.position_tolerance_m[0].nu1 = f64::NAN),
        Err(EvidenceError::NotFinite { .. })
    ));
    assert!(matches!(
        with(|c| c.position_tolerance_m.clear()),
        Err(EvidenceError::Empty { .. })
    ));
    assert!(matches!(
        with(|c| c.force_magnitude_n.max_n = 4.0),
        Err(EvidenceError::InvalidRamp { .. })
    ));
    assert!(matches!(
        with(|c| c.force_magnitude_n.max_n = f64::INFINITY),
        Err(EvidenceError::NotFinite { field, .. }) if field == "force_magnitude_n.max_n"
    ));
    assert!(matches!(
        with(|c| c.force_magnitude_n.preload_n = -1.0),
        Err(EvidenceError::OutOfRange { field, .. }) if field == "force_magnitude_n.preload_n"
    ));
    // The membership must be 0 at and below the preload and at and above the maximum: the
    // plateau's ends lie strictly inside (preload_n, max_n), the two edges are proper ramps.
    let edge = |f: fn(&mut DecisionConfig), names: &str, nu1: f64, nu2: f64| {
        let err = with(f).unwrap_err();
        let field = format!("force_magnitude_n ({names})");
        assert_eq!(
            err.to_string(),
            format!("{field}: nu1 = {nu1} must be below nu2 = {nu2}")
        );
        assert_eq!(err, EvidenceError::InvalidRamp { field, nu1, nu2 });
    };
    let rising = "preload_n, full_from_n";
    let falling = "full_to_n, max_n";
    edge(|c| c.force_magnitude_n.full_from_n = 5.0, rising, 5.0, 5.0);
    edge(|c| c.force_magnitude_n.full_from_n = 2.5, rising, 5.0, 2.5);
    edge(
        |c| c.force_magnitude_n.full_to_n = 10.0,
        falling,
        10.0,
        10.0,
    );
    edge(
        |c| c.force_magnitude_n.full_to_n = 15.0,
        falling,
        15.0,
        10.0,
    );
    edge(|c| c.force_magnitude_n.max_n = 9.0, falling, 9.0, 9.0);
    assert!(matches!(
        with(|c| c.force_magnitude_n.full_to_n = 5.5),
        Err(EvidenceError::OutOfRange { field, .. }) if field == "force_magnitude_n.full_to_n"
    ));
    // A triangle (one full point) is a valid band.
    assert!(
        with(|c| {
            c.force_magnitude_n.full_from_n = 7.5;
            c.force_magnitude_n.full_to_n = 7.5;
        })
        .is_ok()
    );
    for bad in [-0.1, 1.1, f64::NAN] {
        let defaults = DecisionConfig::default;
        let configs = [
            DecisionConfig {
                position_reliability: bad,
                ..defaults()
            },
            DecisionConfig {
                force_reliability: bad,
                ..defaults()
            },
            DecisionConfig {
                finish_threshold: bad,
                ..defaults()
            },
            DecisionConfig {
                max_conflict: bad,
                ..defaults()
            },
        ];
        for c in configs {
            assert!(Decider::new(c).is_err());
        }
    }
}

#[test]
fn configs_read_from_json_with_defaults() {
    let c: DecisionConfig = serde_json::from_str("{}").unwrap();
    assert_eq!(c, DecisionConfig::default());
    let c: DecisionConfig = serde_json::from_str(
        r#"{"finish_threshold": 0.8, "features": "minimum",
            "position_tolerance_m": [{"nu1": 0.0005, "nu2": 0.002}]}"#,
    )
    .unwrap();
    assert_eq!(c.finish_threshold, 0.8);
    assert_eq!(c.position_tolerance_m.len(), 1);
    let d = Decider::new(c).unwrap();
    assert!(d.decide(&[0.0001], SEATED).is_ok());
    assert!(serde_json::from_str::<DecisionConfig>(r#"{"threshold": 0.8}"#).is_err());
    let c: DecisionConfig = serde_json::from_str(
        r#"{"max_conflict": 0.3, "force_magnitude_n":
            {"preload_n": 5, "full_from_n": 5.5, "full_to_n": 9.5, "max_n": 10}}"#,
    )
    .unwrap();
    assert_eq!(c.max_conflict, 0.3);
    assert_eq!(c.force_magnitude_n.full_from_n, 5.5);
    // The band names its corners; the old names of corners outside (3) are refused.
    let old = r#"{"force_magnitude_n": {"zero_below_n": 2.5, "preload_n": 5,
        "max_n": 10, "zero_above_n": 15}}"#;
    assert!(serde_json::from_str::<DecisionConfig>(old).is_err());
    // Validated on deserialisation: an invalid value is an error naming the field.
    for (json, field) in [
        (r#"{"finish_threshold": 1.5}"#, "finish_threshold"),
        (r#"{"max_conflict": -0.1}"#, "max_conflict"),
        (r#"{"force_reliability": 2}"#, "force_reliability"),
        (r#"{"position_tolerance_m": []}"#, "position_tolerance_m"),
        (
            r#"{"position_tolerance_m": [{"nu1": 0.002, "nu2": 0.001}]}"#,
            "position_tolerance_m[0]",
        ),
        (
            r#"{"force_angle_rad": {"nu1": 0.1, "nu2": 4}}"#,
            "force_angle_rad",
        ),
    ] {
        let e = serde_json::from_str::<DecisionConfig>(json)
            .unwrap_err()
            .to_string();
        assert!(e.contains(field), "{json}: {e}");
    }
    // Valid defaults round-trip.
    let json = serde_json::to_string(&DecisionConfig::default()).unwrap();
    assert_eq!(
        serde_json::from_str::<DecisionConfig>(&json).unwrap(),
        DecisionConfig::default()
    );
    assert!(DecisionConfig::default().validate().is_ok());
    // The assessment is a plain serde value too, for logs.
    let a = decider().decide(&AT_TARGET, SEATED).unwrap();
    let json = serde_json::to_string(&a).unwrap();
    assert!(json.contains(r#""decision":"Finish""#), "{json}");
}

#[test]
fn decisions_have_the_wire_form_of_msp_types() {
    // msp-types' `Decision` serialises as its variant names; this crate's must match.
    for (decision, json) in [
        (Decision::Finish, r#""Finish""#),
        (Decision::Unfinish, r#""Unfinish""#),
    ] {
        assert_eq!(serde_json::to_string(&decision).unwrap(), json);
        assert_eq!(serde_json::from_str::<Decision>(json).unwrap(), decision);
    }
    assert!(serde_json::from_str::<Decision>(r#""finish""#).is_err());
}

#[test]
fn a_force_reading_measures_its_angle_against_an_axis_of_any_length() {
    use msp_evidence::decision::ForceReading;
    // The environment pushing the tool straight back along an axis of length 2: angle 0.
    let r = ForceReading::from_vectors(&[-3.0, 0.0], &[2.0, 0.0]).unwrap();
    assert!((r.magnitude_n - 3.0).abs() < 1e-12 && r.angle_rad.abs() < 1e-12);
    // 45 degrees off it, the axis of length 0.5.
    let r = ForceReading::from_vectors(&[-1.0, 1.0], &[0.5, 0.0]).unwrap();
    assert!(
        (r.angle_rad - core::f64::consts::FRAC_PI_4).abs() < 1e-12,
        "{r:?}"
    );
    // No force: pi/2 by definition, never NaN.
    let r = ForceReading::from_vectors(&[0.0, 0.0], &[1.0, 0.0]).unwrap();
    assert_eq!(r.angle_rad, core::f64::consts::FRAC_PI_2);
}

#[test]
fn a_decider_reports_its_config_and_decisions_print_their_names() {
    use msp_evidence::decision::{Decider, DecisionConfig};
    let config = DecisionConfig {
        max_conflict: 0.25,
        ..DecisionConfig::default()
    };
    assert_ne!(config, DecisionConfig::default());
    assert_eq!(Decider::new(config.clone()).unwrap().config(), &config);
    assert_eq!(msp_evidence::Decision::Finish.to_string(), "Finish");
    assert_eq!(msp_evidence::Decision::Unfinish.to_string(), "Unfinish");
}

#[test]
fn a_tie_of_finish_and_unfinish_is_no_finish_even_by_the_greatest_mass() {
    // The paper's rule of the greatest mass (threshold 0) with the conflict bound off: one
    // source sure of Finish, the other sure of Unfinish, fuse to F = U; a tie is not a
    // greatest mass, so no Finish.
    let d = Decider::new(DecisionConfig {
        finish_threshold: 0.0,
        max_conflict: 1.0,
        ..DecisionConfig::default()
    })
    .unwrap();
    let tie = d.decide(&AT_TARGET, axial(12.0)).unwrap();
    assert_opposite_certainties(&tie);
    // And a Finish mass one step above the tie decides Finish under the same rule.
    let d_lean = Decider::new(DecisionConfig {
        finish_threshold: 0.0,
        max_conflict: 1.0,
        force_reliability: 0.89,
        ..DecisionConfig::default()
    })
    .unwrap();
    assert_eq!(
        d_lean.decide(&AT_TARGET, axial(12.0)).unwrap().decision,
        Decision::Finish
    );
}
