//! The simulated controller's dashboard server: one reply line per command line, with the
//! replies of a UR controller ([`msp_rtde::dashboard::Command`]) and the mode changes they
//! make (power off -> idle -> running, a protective stop unlocked, the script stopped).
//!
//! `load` and `play` are answered and mark a program as playing, but the simulator runs only
//! the project's control script (sent to the script port), not a program file.

use msp_rtde::dashboard::Command;
use msp_rtde::{RobotMode, SafetyMode};

use super::SimUr3;

/// The line the server sends first on every connection.
pub const GREETING: &str = "Connected: Universal Robots Dashboard Server";

/// The reply to one command line (without the line break).
pub fn reply(sim: &mut SimUr3, line: &str) -> String {
    let Some(command) = Command::parse(line) else {
        return format!("could not understand: '{}'", line.trim());
    };
    let decel = sim.config.stop_deceleration_rad_s2;
    match command {
        Command::PowerOn => {
            if sim.robot_mode == RobotMode::PowerOff {
                sim.robot_mode = RobotMode::Idle;
            }
            "Powering on".into()
        }
        Command::PowerOff => {
            sim.robot_mode = RobotMode::PowerOff;
            sim.program_playing = false;
            sim.stop(decel, None);
            "Powering off".into()
        }
        Command::BrakeRelease => match sim.robot_mode {
            RobotMode::Idle | RobotMode::Running => {
                sim.robot_mode = RobotMode::Running;
                "Brake releasing".into()
            }
            _ => "Failed to execute: brake release (the robot is not powered on)".into(),
        },
        Command::Load(program) => {
            let reply = format!("Loading program: {program}");
            sim.program = Some(program);
            reply
        }
        Command::Play => match (&sim.program, sim.modes().motion_allowed()) {
            (None, _) => "Failed to execute: play (no program loaded)".into(),
            (Some(_), Err(e)) => format!("Failed to execute: play ({e})"),
            (Some(_), Ok(())) => {
                sim.program_playing = true;
                "Starting program".into()
            }
        },
        Command::Pause => {
            sim.program_playing = false;
            "Pausing program".into()
        }
        Command::Stop => {
            sim.program_playing = false;
            if sim.script.is_some() {
                sim.stop(decel, None);
            }
            "Stopped".into()
        }
        Command::UnlockProtectiveStop => {
            if sim.safety_mode == SafetyMode::ProtectiveStop {
                sim.safety_mode = SafetyMode::Normal;
                "Protective stop releasing".into()
            } else {
                "Cannot unlock protective stop: the robot is not protective stopped".into()
            }
        }
        Command::CloseSafetyPopup => "closing safety popup".into(),
        Command::RobotMode => format!("Robotmode: {}", sim.robot_mode.dashboard_name()),
        Command::SafetyStatus => format!("Safetystatus: {}", sim.safety_mode.dashboard_name()),
        Command::ProgramState => {
            let state = if sim.runtime_state() == msp_rtde::RuntimeState::Playing {
                "PLAYING"
            } else {
                "STOPPED"
            };
            let name = if sim.script.is_some() {
                "msp_servo"
            } else {
                sim.program.as_deref().unwrap_or("null")
            };
            format!("{state} {name}")
        }
    }
}
