//! Every config of msp-control is checked as it is read: an invalid value is an error naming
//! the field, an unknown field is refused, and a valid config round-trips unchanged.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use msp_control::safety::SafetyLimits;
use msp_control::{
    ApproachConfig, ExplorationConfig, FaceSearchConfig, ImpedanceParams, MspConfig,
    SlidingModeGains, SpiralParams,
};
use serde::Serialize;
use serde::de::DeserializeOwned;

/// `value` written, then read back: equal; then with `field` set to `bad`: an error that
/// names the field's config path `says`; then with an extra field: refused.
fn checked<T>(value: &T, field: &str, bad: serde_json::Value, says: &str)
where
    T: Serialize + DeserializeOwned + PartialEq + std::fmt::Debug,
{
    let json = serde_json::to_value(value).unwrap();
    assert_eq!(&serde_json::from_value::<T>(json.clone()).unwrap(), value);
    let mut broken = json.clone();
    broken[field] = bad;
    let e = serde_json::from_value::<T>(broken).unwrap_err().to_string();
    assert!(e.contains(says), "{field}: {e}");
    let mut extra = json;
    extra["no_such_field"] = serde_json::json!(1);
    let e = serde_json::from_value::<T>(extra).unwrap_err().to_string();
    assert!(e.contains("no_such_field"), "{e}");
}

#[test]
fn every_config_is_validated_as_it_is_read() {
    checked(
        &ApproachConfig::default(),
        "contact_speed_m_s",
        (-1.0).into(),
        "contact_speed_m_s",
    );
    checked(
        &ExplorationConfig::default(),
        "settle_s",
        (-1.0).into(),
        "exploration.settle_s",
    );
    checked(
        &FaceSearchConfig::default(),
        "step_m",
        (-1.0).into(),
        "step_m",
    );
    checked(
        &ImpedanceParams::<2>::experiment(),
        "b_d",
        serde_json::json!([-1.0, 1.0]),
        "b_d",
    );
    checked(
        &SlidingModeGains::<2>::paper(),
        "k_hat",
        (-1.0).into(),
        "sliding.k_hat",
    );
    checked(
        &SpiralParams::default(),
        "pitch_m",
        (-1.0).into(),
        "pitch_m",
    );
    checked(
        &MspConfig::default(),
        "retreat_m",
        (-1.0).into(),
        "msp.retreat_m",
    );
}

#[test]
fn the_safety_limits_are_validated_as_they_are_read() {
    let limits = SafetyLimits::<2, 2> {
        ft_range_n: 100.0,
        joint_lower_rad: nalgebra::Vector2::repeat(-1.0),
        joint_upper_rad: nalgebra::Vector2::repeat(1.0),
        joint_speed_rad_s: 2.0,
        end_speed_m_s: 2.0,
        jump_factor: 1.5,
        max_force_age_s: 0.01,
        torque_n_m: nalgebra::Vector2::new(10.0, 5.0),
        workspace_lower_m: nalgebra::Vector2::repeat(-0.5),
        workspace_upper_m: nalgebra::Vector2::repeat(0.5),
        command_speed_m_s: 0.1,
        contact_stiffness_n_m: Some(1e4),
        f_max_n: 10.0,
        max_rejected_frames: 3,
        hold_stiffness_n_m_rad: 50.0,
        hold_damping_n_m_s_rad: 5.0,
    };
    checked(
        &limits,
        "max_force_age_s",
        0.0.into(),
        "safety.max_force_age_s",
    );
}
