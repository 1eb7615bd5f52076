//! The UR3 link beside the scenario runner: the simulated UR3 controller built from a run's
//! spec, so a client driving it over RTDE meets the same world (workpiece, moving platform,
//! sensors, seed) as the scenario run in pure simulation; and the hardware loop
//! ([`hardware`]), which runs a run's strategy against a UR3 controller, real or simulated,
//! recording every cycle so a run can be replayed offline ([`record`]).

pub mod hardware;
pub mod record;

use msp_ur3::sim::{Generation, SimConfig, SimUr3};

use crate::build::build_ur3;
use crate::error::{Result, ScenarioError};
use crate::spec::{RobotKind, RunSpec, Study};

/// The controller generation of a UR3 run's robot (`None` for the planar arm).
pub fn generation(robot: RobotKind) -> Option<Generation> {
    match robot {
        RobotKind::Planar => None,
        RobotKind::Ur3Cb3 => Some(Generation::Cb3),
        RobotKind::Ur3e => Some(Generation::ESeries),
    }
}

/// The spec the simulated controller serves by default: the UR3 study's dynamic row
/// (workpiece 1, a 3 mm lateral error of the belief, the platform at `A` = 1 mm, `f` = 1
/// Hz) on `robot`, seeded `seed`.
pub fn sim_spec(robot: RobotKind, seed: u64) -> RunSpec {
    RunSpec {
        scenario: "ur3-sim".into(),
        study: Study::Ur3Dynamic,
        robot,
        seed,
        amplitude_mm: 1.0,
        frequency_hz: 1.0,
        duration_s: 30.0,
        ..RunSpec::default()
    }
}

/// The simulated controller around the world of `spec` (a UR3 run), answering as the
/// spec's robot, in the start mode and with the slider of `config` (its generation is the
/// robot's).
///
/// # Errors
/// [`ScenarioError::Invalid`] for a planar run or an invalid spec, [`ScenarioError::Build`]
/// when the world or the controller refuses its config.
pub fn simulated_controller(spec: &RunSpec, config: SimConfig) -> Result<SimUr3> {
    let Some(generation) = generation(spec.robot) else {
        return Err(ScenarioError::Invalid {
            scenario: spec.scenario.clone(),
            field: "robot",
            value: format!("{:?}", spec.robot),
            rule: "a UR3 (the simulated controller serves a UR3's world)",
        });
    };
    let (world, _) = build_ur3(spec)?;
    SimUr3::new(
        world,
        SimConfig {
            generation,
            ..config
        },
    )
    .map_err(|e| ScenarioError::Build {
        scenario: spec.scenario.clone(),
        index: spec.index,
        message: format!("simulated controller: {e}"),
    })
}
