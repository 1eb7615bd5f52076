//! A hardware run's record: one JSON line per controller cycle (what the sensors read, what
//! the strategy commanded, the modes, the timing), and its replay through the strategy
//! offline, so a real insertion can be debugged at a desk.

use std::io::BufRead;

use msp_types::{Command, Controller, Decision, SensorFrame};
use serde::{Deserialize, Serialize};

use super::hardware::{LinkError, guarded_controller};
use crate::spec::RunSpec;

/// What the loop sent in a cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Sent {
    /// Nothing (a dry run).
    None,
    /// Hold: no new target (the handshake).
    Hold,
    /// A joint target.
    Servo,
    /// Stop the arm and end the script.
    Stop,
}

/// One cycle of a hardware run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CycleRecord {
    /// The cycle's number from the first package (0-based).
    pub cycle: u64,
    /// The frame the strategy saw (built from RTDE, the force source and the camera).
    pub frame: SensorFrame<6, 2>,
    /// Whether the strategy was stepped (`false` during the handshake).
    pub stepped: bool,
    /// The command position `X_c`, m (when stepped).
    pub x_c: Option<[f64; 2]>,
    /// The joint target sent (when servoing).
    pub q_target: Option<[f64; 6]>,
    /// What was sent.
    pub command: Sent,
    /// The strategy's decision after the step.
    pub decision: Option<Decision>,
    /// `robot_mode`.
    pub robot_mode: i32,
    /// `safety_mode`.
    pub safety_mode: i32,
    /// The control script's state register.
    pub script_state: i32,
    /// The force reading's time less the arm state's, s.
    pub force_skew_s: f64,
    /// Wall time since the previous package arrived, us.
    pub interval_us: f64,
    /// Wall time from the package's arrival to the command's send, us.
    pub compute_us: f64,
}

/// What a replay found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReplayReport {
    /// Cycles in the record.
    pub cycles: u64,
    /// Cycles the strategy was stepped on.
    pub stepped: u64,
    /// The largest distance between a recorded command and the replayed one, m (0 for a
    /// strategy that depends only on its spec and its frames).
    pub max_command_deviation_m: f64,
    /// Cycles whose replayed decision differs from the recorded one.
    pub decision_mismatches: u64,
    /// The replayed strategy's last decision.
    pub decision: Option<Decision>,
}

/// Replays a record through the strategy of `spec` (built and guarded as the hardware loop
/// builds it), comparing each command with the recorded one.
///
/// # Errors
/// [`LinkError::Record`] for a line that is not a cycle record, and the build errors of the
/// strategy.
pub fn replay(spec: &RunSpec, records: impl BufRead) -> Result<ReplayReport, LinkError> {
    let mut controller = guarded_controller(spec)?;
    let mut report = ReplayReport {
        cycles: 0,
        stepped: 0,
        max_command_deviation_m: 0.0,
        decision_mismatches: 0,
        decision: None,
    };
    for (i, line) in records.lines().enumerate() {
        let line = line.map_err(LinkError::Record)?;
        if line.trim().is_empty() {
            continue;
        }
        let r: CycleRecord = serde_json::from_str(&line).map_err(|e| {
            LinkError::Record(std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                format!("line {}: {e}", i + 1),
            ))
        })?;
        report.cycles += 1;
        if !r.stepped {
            continue;
        }
        report.stepped += 1;
        let command = controller
            .step(&r.frame)
            .map_err(|e| LinkError::Controller(e.to_string()))?;
        // A torque command is the safety layer's hold: the loop kept its last target.
        if let (Command::Position(x), Some([a, b])) = (command, r.x_c) {
            let d = ((x[0] - a).powi(2) + (x[1] - b).powi(2)).sqrt();
            report.max_command_deviation_m = report.max_command_deviation_m.max(d);
        }
        let decision = controller.decision();
        if decision != r.decision {
            report.decision_mismatches += 1;
        }
        report.decision = decision;
    }
    Ok(report)
}
