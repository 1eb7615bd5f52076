//! The controller's modes as RTDE reports them: `robot_mode`, `safety_mode` and
//! `runtime_state`, with the codes of UR's RTDE guide.
//!
//! A client moves the arm only while [`RobotMode::Running`], [`SafetyMode::Normal`] (or
//! [`SafetyMode::Reduced`]) hold and the speed slider stands at 100 %; [`Modes::motion_allowed`]
//! says which of these fails.

/// `robot_mode` (`INT32`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RobotMode {
    /// -1: no controller.
    NoController,
    /// 0: the arm is disconnected.
    Disconnected,
    /// 1: the safety configuration waits for confirmation.
    ConfirmSafety,
    /// 2: booting.
    Booting,
    /// 3: powered off.
    PowerOff,
    /// 4: powered on (brakes not yet released).
    PowerOn,
    /// 5: idle: powered, brakes engaged.
    Idle,
    /// 6: backdrive (brakes released, motors off).
    Backdrive,
    /// 7: running: the arm follows programs.
    Running,
    /// 8: updating the joints' firmware.
    UpdatingFirmware,
    /// A code the guide does not list.
    Unknown(i32),
}

impl RobotMode {
    /// The mode of code `c`.
    pub fn from_code(c: i32) -> Self {
        match c {
            -1 => Self::NoController,
            0 => Self::Disconnected,
            1 => Self::ConfirmSafety,
            2 => Self::Booting,
            3 => Self::PowerOff,
            4 => Self::PowerOn,
            5 => Self::Idle,
            6 => Self::Backdrive,
            7 => Self::Running,
            8 => Self::UpdatingFirmware,
            c => Self::Unknown(c),
        }
    }

    /// The code RTDE sends.
    pub fn code(self) -> i32 {
        match self {
            Self::NoController => -1,
            Self::Disconnected => 0,
            Self::ConfirmSafety => 1,
            Self::Booting => 2,
            Self::PowerOff => 3,
            Self::PowerOn => 4,
            Self::Idle => 5,
            Self::Backdrive => 6,
            Self::Running => 7,
            Self::UpdatingFirmware => 8,
            Self::Unknown(c) => c,
        }
    }

    /// The name the dashboard server gives (`robotmode` answers `Robotmode: <name>`).
    pub fn dashboard_name(self) -> &'static str {
        match self {
            Self::NoController => "NO_CONTROLLER",
            Self::Disconnected => "DISCONNECTED",
            Self::ConfirmSafety => "CONFIRM_SAFETY",
            Self::Booting => "BOOTING",
            Self::PowerOff => "POWER_OFF",
            Self::PowerOn => "POWER_ON",
            Self::Idle => "IDLE",
            Self::Backdrive => "BACKDRIVE",
            Self::Running => "RUNNING",
            Self::UpdatingFirmware => "UPDATING_FIRMWARE",
            Self::Unknown(_) => "UNKNOWN",
        }
    }
}

/// `safety_mode` (`INT32`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SafetyMode {
    /// 1: normal.
    Normal,
    /// 2: reduced (the reduced safety limits hold; motion allowed).
    Reduced,
    /// 3: a protective stop (a collision, a limit): the arm stopped.
    ProtectiveStop,
    /// 4: recovery (a joint outside its limits).
    Recovery,
    /// 5: a safeguard stop (a safety input).
    SafeguardStop,
    /// 6: an emergency stop from the system (an external input).
    SystemEmergencyStop,
    /// 7: an emergency stop from the robot (its button).
    RobotEmergencyStop,
    /// 8: a safety violation.
    Violation,
    /// 9: a fault of the safety system.
    Fault,
    /// 10: validating the joints' ids.
    ValidateJointId,
    /// 11: undefined.
    Undefined,
    /// 12: a safeguard stop in automatic mode.
    AutomaticModeSafeguardStop,
    /// 13: a stop from the three-position enabling device.
    ThreePositionEnablingStop,
    /// A code the guide does not list.
    Unknown(i32),
}

impl SafetyMode {
    /// The mode of code `c`.
    pub fn from_code(c: i32) -> Self {
        match c {
            1 => Self::Normal,
            2 => Self::Reduced,
            3 => Self::ProtectiveStop,
            4 => Self::Recovery,
            5 => Self::SafeguardStop,
            6 => Self::SystemEmergencyStop,
            7 => Self::RobotEmergencyStop,
            8 => Self::Violation,
            9 => Self::Fault,
            10 => Self::ValidateJointId,
            11 => Self::Undefined,
            12 => Self::AutomaticModeSafeguardStop,
            13 => Self::ThreePositionEnablingStop,
            c => Self::Unknown(c),
        }
    }

    /// The code RTDE sends.
    pub fn code(self) -> i32 {
        match self {
            Self::Normal => 1,
            Self::Reduced => 2,
            Self::ProtectiveStop => 3,
            Self::Recovery => 4,
            Self::SafeguardStop => 5,
            Self::SystemEmergencyStop => 6,
            Self::RobotEmergencyStop => 7,
            Self::Violation => 8,
            Self::Fault => 9,
            Self::ValidateJointId => 10,
            Self::Undefined => 11,
            Self::AutomaticModeSafeguardStop => 12,
            Self::ThreePositionEnablingStop => 13,
            Self::Unknown(c) => c,
        }
    }

    /// The name the dashboard server gives (`safetystatus` answers `Safetystatus: <name>`).
    pub fn dashboard_name(self) -> &'static str {
        match self {
            Self::Normal => "NORMAL",
            Self::Reduced => "REDUCED",
            Self::ProtectiveStop => "PROTECTIVE_STOP",
            Self::Recovery => "RECOVERY",
            Self::SafeguardStop => "SAFEGUARD_STOP",
            Self::SystemEmergencyStop => "SYSTEM_EMERGENCY_STOP",
            Self::RobotEmergencyStop => "ROBOT_EMERGENCY_STOP",
            Self::Violation => "VIOLATION",
            Self::Fault => "FAULT",
            Self::ValidateJointId => "VALIDATE_JOINT_ID",
            Self::Undefined => "UNDEFINED_SAFETY_MODE",
            Self::AutomaticModeSafeguardStop => "AUTOMATIC_MODE_SAFEGUARD_STOP",
            Self::ThreePositionEnablingStop => "SYSTEM_THREE_POSITION_ENABLING_STOP",
            Self::Unknown(_) => "UNKNOWN",
        }
    }

    /// Whether the arm may move in this mode (normal or reduced).
    pub fn allows_motion(self) -> bool {
        matches!(self, Self::Normal | Self::Reduced)
    }
}

/// `runtime_state` (`UINT32`): the program's state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RuntimeState {
    /// 0: stopping.
    Stopping,
    /// 1: stopped.
    Stopped,
    /// 2: playing.
    Playing,
    /// 3: pausing.
    Pausing,
    /// 4: paused.
    Paused,
    /// 5: resuming.
    Resuming,
    /// A code the guide does not list.
    Unknown(u32),
}

impl RuntimeState {
    /// The state of code `c`.
    pub fn from_code(c: u32) -> Self {
        match c {
            0 => Self::Stopping,
            1 => Self::Stopped,
            2 => Self::Playing,
            3 => Self::Pausing,
            4 => Self::Paused,
            5 => Self::Resuming,
            c => Self::Unknown(c),
        }
    }

    /// The code RTDE sends.
    pub fn code(self) -> u32 {
        match self {
            Self::Stopping => 0,
            Self::Stopped => 1,
            Self::Playing => 2,
            Self::Pausing => 3,
            Self::Paused => 4,
            Self::Resuming => 5,
            Self::Unknown(c) => c,
        }
    }
}

/// What the controller reports of its modes in one cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Modes {
    /// `robot_mode`.
    pub robot: RobotMode,
    /// `safety_mode`.
    pub safety: SafetyMode,
    /// `speed_scaling`: the speed slider times any scaling the controller applies, 0 to 1.
    pub speed_scaling: f64,
}

/// Why the arm may not move now.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum MotionBlocked {
    /// The arm is not running (powered off, idle, booting, ...).
    #[error("the robot is not running (robot_mode {})", .0.dashboard_name())]
    NotRunning(RobotMode),
    /// A stop of the safety system (protective, safeguard, emergency) or a fault.
    #[error("the safety system stopped the arm (safety_mode {})", .0.dashboard_name())]
    Safety(SafetyMode),
    /// The speed slider or the controller's scaling is below 100 %: the servo would follow
    /// the commands late, which the strategy's force loop does not allow for.
    #[error("the speed scaling is {0:.3}, below 1 (set the speed slider to 100 %)")]
    SpeedScaled(f64),
}

impl Modes {
    /// `Ok` when the arm may follow the strategy's commands: running, in a normal or
    /// reduced safety mode, at full speed (a scaling within 1e-3 of 1).
    ///
    /// # Errors
    /// [`MotionBlocked`] with the first condition that fails, in the order above.
    pub fn motion_allowed(&self) -> Result<(), MotionBlocked> {
        if self.robot != RobotMode::Running {
            return Err(MotionBlocked::NotRunning(self.robot));
        }
        if !self.safety.allows_motion() {
            return Err(MotionBlocked::Safety(self.safety));
        }
        if self.speed_scaling.is_nan() || self.speed_scaling < 1.0 - 1e-3 {
            return Err(MotionBlocked::SpeedScaled(self.speed_scaling));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_code_round_trips_and_unknown_codes_are_kept() {
        for c in -3..20 {
            assert_eq!(RobotMode::from_code(c).code(), c);
            assert_eq!(SafetyMode::from_code(c).code(), c);
        }
        for c in 0..20 {
            assert_eq!(RuntimeState::from_code(c).code(), c);
        }
        assert_eq!(RobotMode::from_code(7), RobotMode::Running);
        assert_eq!(SafetyMode::from_code(3), SafetyMode::ProtectiveStop);
        assert_eq!(RuntimeState::from_code(2), RuntimeState::Playing);
        assert!(matches!(RobotMode::from_code(42), RobotMode::Unknown(42)));
    }

    #[test]
    fn motion_needs_running_a_normal_safety_mode_and_full_speed() {
        let ok = Modes {
            robot: RobotMode::Running,
            safety: SafetyMode::Normal,
            speed_scaling: 1.0,
        };
        assert_eq!(ok.motion_allowed(), Ok(()));
        let reduced = Modes {
            safety: SafetyMode::Reduced,
            ..ok
        };
        assert_eq!(reduced.motion_allowed(), Ok(()));
        let idle = Modes {
            robot: RobotMode::Idle,
            ..ok
        };
        assert_eq!(
            idle.motion_allowed(),
            Err(MotionBlocked::NotRunning(RobotMode::Idle))
        );
        let stopped = Modes {
            safety: SafetyMode::ProtectiveStop,
            ..ok
        };
        let e = stopped.motion_allowed().unwrap_err();
        assert!(e.to_string().contains("PROTECTIVE_STOP"), "{e}");
        for s in [0.5, f64::NAN] {
            let slow = Modes {
                speed_scaling: s,
                ..ok
            };
            assert!(matches!(
                slow.motion_allowed(),
                Err(MotionBlocked::SpeedScaled(_))
            ));
        }
        // Not running is reported first.
        let both = Modes {
            robot: RobotMode::PowerOff,
            safety: SafetyMode::RobotEmergencyStop,
            speed_scaling: 0.0,
        };
        assert!(matches!(
            both.motion_allowed(),
            Err(MotionBlocked::NotRunning(_))
        ));
    }
}
