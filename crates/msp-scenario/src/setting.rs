//! The numbers behind [`Setting`]: impedance, sliding-mode gains, the periods of every loop,
//! contact stiffness, the F/T sensor's rate, reference speed and desired force.
//!
//! **Periods.** Every loop declares its period and the plant checks it
//! (`msp_plant::control_period_steps`): the plant integrates at `plant_step_s`; the sliding
//! mode (63)-(66) runs at its own period, inside the controller or as the drive; the MSP
//! strategy, the pliability model and `X_c` run at `control_period_s`. The sliding mode keeps
//! `lambda T <= 0.1` at its period (at `lambda T = 0.2` its free-space tracking error on the
//! arm is 0.2 mm instead of 2 um: `tests/control_loop.rs`). The plant step was chosen by the convergence study of
//! `docs/performance.md` (the matrix at half the step agrees).
//!
//! The inner loop must track faster than the outer force loop moves. With the contact
//! stiffness `k` and the command tracked, the force loop of (61) is the second-order
//! `M_d y'' + B_d y' + (k + K_d) y = ...`; the sliding surface (64) closes at `lambda`.
//! - **Scaled** (the bulk of the matrix): the experiment impedance of 5.2.1 with
//!   `lambda = 2000`; the controller, its sliding mode inside, at 50 us (`lambda T = 0.1`) on
//!   a 50 us plant step; the F/T sensor at 1 kHz with 1 ms of latency, as a real one
//!   (each reading held over 20 control periods); a 2e4 N/m contact chain (tool, sensor and
//!   the workpiece's mount; 0.5 mm at 10 N). The force loop then runs at the sensor's 1 ms
//!   with one period of delay, stable below 7.5e4 N/m (`msp_control::ForceLoop`): the chain
//!   keeps a gain margin of 3.7 there, and the seat's two walls (laterally about `2 k`) stay
//!   inside. `omega_n = sqrt((k + K_d) / M_d) = 319` rad/s, damping ratio 0.79. The
//!   desired force sits in the middle of `(F_preload, F_max)`: the seat force ripples
//!   (friction flips with the loop's delay, about 0.6 N) and must hold above the preload
//!   with room, and the impact overshoots it by up to about 2 N.
//! - **Ideal sensor** (the paper's simulated reading, kept as rows: `ft_rate_hz = 20000`,
//!   `ft_latency_ms = 0`, `contact_stiffness_n_m = 1e5`): the F/T read at every plant step
//!   on a 1e5 N/m contact, `omega_n = 708` rad/s, damping ratio 0.36. Read at 1 kHz with
//!   1 ms latency, that contact lies outside the stable region: the seat force chatters.
//! - **A robot's command period** (`control_period_ms` of a run: 1 ms for a torque-controlled
//!   arm, 2 ms for a UR e-Series, 8 ms for a CB3): the strategy and the pliability model run at
//!   that period and send `X_c` as a position command to the sliding mode as the robot's drive
//!   (`msp_control::SlidingDrive`, at 50 us); the F/T sensor runs at 1 kHz with 1 ms of
//!   latency. The force then returns two periods late at 1 ms, and the contact stiffness must
//!   lie inside the stable region of that loop (`msp_control::ForceLoop`; checked for every
//!   run, see `docs/performance.md`): below about 4.7e4 N/m at 1 ms, 2.6e4 at 2 ms and 7.5e3
//!   at 8 ms with the experiment impedance.
//! - **Paper** (5.1.1 as printed): `M_d = 1e-7`, `B_d = 5.05`, `K_d = 1500`, `lambda = 50000`
//!   at a 1 us step (`lambda dt = 0.05`) on the same contact. The loop is overdamped with poles
//!   at about `-(k + K_d) / B_d = -2e4` and `-B_d / M_d = -5e7` 1/s: the fast pole lies 1000x
//!   beyond `lambda`. The model passes every change of the measured force straight into the
//!   command's acceleration (`X_c'' = (F_e - F_d - B_d y' - K_d y) / M_d`), and the sliding mode
//!   feeds that acceleration forward: at 1 us the tool chatters in contact (the report's
//!   `sim-paper-values` rows), at 0.1 us it is quiet but the stiff `K_d` holds the seat force
//!   near the preload. The report shows these rows as measured; they do not reach the paper's
//!   bounds.
//! - **PaperLambda**: the paper's `lambda = 50000` with the experiment impedance: the
//!   controller at 2 us (`lambda T = 0.1`) on a 1 us plant step, the inner loop of (63)-(68)
//!   as printed.

use nalgebra::Matrix4;

use msp_control::{ForceLoop, ImpedanceParams, SafetyLimits, drive::INTERPOLATION_DELAY_PERIODS};
use msp_ur3::ServojConfig;

use crate::error::{Result, ScenarioError};
use crate::spec::{RobotKind, RunSpec, Setting};

/// The F/T sensor's rate in the rows at a robot's command period, Hz.
pub const ROBOT_FT_RATE_HZ: f64 = 1000.0;
/// The F/T sensor's latency in the rows at a robot's command period, s.
pub const ROBOT_FT_LATENCY_S: f64 = 1e-3;

/// servoj's gain in the UR3 rows (URScript's range is 100-2000): the stiffest, whose force
/// loop has the widest stable region (`msp_control::ForceLoop::with_servo`).
pub const UR3_SERVOJ_GAIN: f64 = 2000.0;
/// servoj's lookahead time in the UR3 rows, s (URScript's shortest).
pub const UR3_SERVOJ_LOOKAHEAD_S: f64 = 0.03;
/// The contact stiffness of the UR3 rows, N/m: a compliant chain (F/T sensor, tool and the
/// workpiece's mount on the platform), inside the stable region of the experiment
/// impedance through servoj at both periods (below 4.9e3 N/m at 2 ms and 3.5e3 at 8 ms with
/// the F/T sensor's one period of latency); the servo's own 4.9e4 N/m in series softens the
/// chain a further 6 %.
pub const UR3_CONTACT_STIFFNESS_N_M: f64 = 3e3;

/// The plant step of the UR3 rows, s: the slowest dynamics it must resolve are the drives'
/// 20 Hz joint loops (`K_v dt = 0.025`) and the 3e3 N/m contact chain on an arm of a few kg;
/// the UR3 rows at half this step agree (the convergence study of `docs/performance.md`).
pub const UR3_PLANT_STEP_S: f64 = 1e-4;

/// The UR3's joint torque limits, N m (UR's published figures: the size-2 base and shoulder,
/// the size-1 elbow, the size-0 wrists).
pub const UR3_TORQUE_LIMITS_N_M: [f64; 6] = [56.0, 56.0, 28.0, 12.0, 12.0, 12.0];

/// The simulated planar arm's drive rating, N m per joint: above any torque its controllers
/// command in the matrix (at most about 415 N m, in the first milliseconds on workpiece 2;
/// a 20 N m rating saturates that transient and costs 5 runs of the dynamic grid).
pub const PLANAR_TORQUE_LIMIT_N_M: f64 = 1e3;

/// The safety layer's limits for a run on `N` joints (msp_control::safety): the F/T sensor's
/// 150 N range; joints within one turn either way; on the UR3 its 360 degrees/s and the end at
/// most 1 m/s, on the simulated planar arm (no physical rating) 1e3 rad/s and 10 m/s; a jump
/// factor of 2; F/T readings at most the sensor's latency and two of its periods old, plus a
/// control period; the robot's torque limits; a 2 m workspace box about the task frame's
/// origin; commanded positions at most 0.5 m/s and, in contact, at most as deep as the run's
/// contact stiffness allows below `F_max`; 10 rejected frames in a row stop the arm.
pub fn safety_limits<const N: usize>(spec: &RunSpec) -> SafetyLimits<N, 2> {
    let s = ControlSetting::of_run(spec);
    let ur3 = spec.robot.is_ur3();
    SafetyLimits {
        ft_range_n: 150.0,
        joint_lower_rad: nalgebra::SVector::repeat(-core::f64::consts::TAU),
        joint_upper_rad: nalgebra::SVector::repeat(core::f64::consts::TAU),
        joint_speed_rad_s: if ur3 { core::f64::consts::TAU } else { 1e3 },
        end_speed_m_s: if ur3 { 1.0 } else { 10.0 },
        jump_factor: 2.0,
        // The sensor's latency and two of its periods, and a control period of slack.
        max_force_age_s: s.ft_latency_s
            + 2.0 * s.ft_rate_hz.map_or(s.plant_step_s, |r| 1.0 / r)
            + s.control_period_s,
        torque_n_m: nalgebra::SVector::from_fn(|i, _| {
            if ur3 {
                UR3_TORQUE_LIMITS_N_M[i.min(5)]
            } else {
                PLANAR_TORQUE_LIMIT_N_M
            }
        }),
        workspace_lower_m: nalgebra::Vector2::repeat(-1.0),
        workspace_upper_m: nalgebra::Vector2::repeat(1.0),
        command_speed_m_s: 0.5,
        contact_stiffness_n_m: Some(s.contact_stiffness_n_m),
        f_max_n: 10.0,
        max_rejected_frames: 10,
        // The planar arm's hold (the UR3 holds by position): its lightest effective joint
        // inertia, 1 / max (M^-1)_ii, is about 4e-5 kg m^2 at the insertion postures, so the
        // damping B keeps B T (M^-1)_ii at 0.24 at T = 50 us (5 N m s/rad made it 6: a
        // discrete-time instability that drove kilonewtons after a stop in contact); K is
        // about critical for the proximal joints. A soft hold: about 60 N/m at the tool.
        hold_stiffness_n_m_rad: PLANAR_HOLD_STIFFNESS_N_M_RAD,
        hold_damping_n_m_s_rad: PLANAR_HOLD_DAMPING_N_M_S_RAD,
    }
}

/// The planar arm's lateral damping `B_d` of (61) as a multiple of the axial one (every
/// setting but the printed 5.1.1 impedance; the UR3 keeps the experiment's on both axes).
///
/// Seated at the apex, the tool is held laterally by both walls: about `2 k` against the
/// axial `k`. With the experiment's `B_d = 101` on both axes, that lateral loop, read at the
/// F/T sensor's 1 kHz with 1 ms of latency, sits near the edge of its stable region (spectral
/// radius 0.98 at `2 k` with the reading two periods late, `msp_control::ForceLoop`) and, with
/// friction flipping in the wedge, rings at 140-190 Hz with a seat-force ripple of 0.6-0.9 N
/// that keeps a noisy reading from ever holding in the band. Twice the damping laterally
/// (critical stiffness 1.0e5 N/m at two periods of delay, against 4.7e4) damps it; the axial
/// damping, which sets the impact force of the approach, is the experiment's.
pub const PLANAR_LATERAL_DAMPING_FACTOR: f64 = 2.0;

/// The planar arm's joint-space hold stiffness after a safe stop, N m/rad.
pub const PLANAR_HOLD_STIFFNESS_N_M_RAD: f64 = 10.0;
/// The planar arm's joint-space hold damping after a safe stop, N m s/rad.
pub const PLANAR_HOLD_DAMPING_N_M_S_RAD: f64 = 0.2;

/// The resolved numbers of a [`Setting`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlSetting {
    /// `M_d`, `B_d`, `K_d` of (61).
    pub impedance: ImpedanceParams<2>,
    /// `lambda` of (64) on both axes, 1/s (the boundary layer is `K-hat / lambda`).
    pub lambda: f64,
    /// The plant's integration step, s.
    pub plant_step_s: f64,
    /// The period of the sliding-mode drive that follows `X_c` (`None`: the sliding mode runs
    /// inside the controller at its period, as in the paper's simulation).
    pub drive_period_s: Option<f64>,
    /// The robot's command period: the MSP strategy, the pliability model and `X_c`, s.
    pub control_period_s: f64,
    /// Contact stiffness of the plant, N/m.
    pub contact_stiffness_n_m: f64,
    /// The F/T sensor's rate (`None`: every plant step), Hz.
    pub ft_rate_hz: Option<f64>,
    /// The F/T sensor's latency, s.
    pub ft_latency_s: f64,
    /// Natural frequency of the reference filter that smooths `X_e`, rad/s.
    pub reference_omega: f64,
    /// Desired contact force `F_d`, N (between the preload 5 N and `F_max` 10 N).
    pub f_desired_n: f64,
    /// `M-bar` of (69), kg m^2.
    pub m_bar: Matrix4<f64>,
    /// The UR3's servoj (`None`: the planar arm, torque-controlled).
    pub servo: Option<ServojConfig>,
}

impl ControlSetting {
    /// The numbers of `setting`.
    pub fn of(setting: Setting) -> Self {
        let m_bar = msp_control::m_bar_69();
        match setting {
            Setting::Scaled => Self {
                impedance: ImpedanceParams::experiment(),
                lambda: 2000.0,
                plant_step_s: 50e-6,
                drive_period_s: None,
                control_period_s: 50e-6,
                contact_stiffness_n_m: 2e4,
                ft_rate_hz: Some(ROBOT_FT_RATE_HZ),
                ft_latency_s: ROBOT_FT_LATENCY_S,
                reference_omega: 40.0,
                f_desired_n: 7.5,
                m_bar,
                servo: None,
            },
            Setting::Paper => Self {
                impedance: ImpedanceParams::simulation(),
                lambda: 50_000.0,
                plant_step_s: 1e-6,
                control_period_s: 1e-6,
                contact_stiffness_n_m: 1e5,
                ft_rate_hz: None,
                ft_latency_s: 0.0,
                ..Self::of(Setting::Scaled)
            },
            Setting::PaperLambda => Self {
                lambda: 50_000.0,
                plant_step_s: 1e-6,
                control_period_s: 2e-6,
                contact_stiffness_n_m: 1e5,
                ft_rate_hz: None,
                ft_latency_s: 0.0,
                ..Self::of(Setting::Scaled)
            },
        }
    }

    /// The numbers of a run: its setting's, with the run's own control period, contact
    /// stiffness and plant-step divisor.
    pub fn of_run(spec: &RunSpec) -> Self {
        let mut s = Self::of(spec.setting);
        let servo = match spec.robot {
            RobotKind::Planar => None,
            RobotKind::Ur3Cb3 => Some(ServojConfig::cb3()),
            RobotKind::Ur3e => Some(ServojConfig::e_series()),
        };
        if let Some(servo) = servo {
            // The UR3: the strategy and the pliability model at its controller's period,
            // `X_c` to its servoj; the F/T sensor at 1 kHz with 1 ms of latency; a compliant
            // contact chain.
            let servo = servo.with_tuning(UR3_SERVOJ_GAIN, UR3_SERVOJ_LOOKAHEAD_S);
            s.servo = Some(servo);
            s.plant_step_s = UR3_PLANT_STEP_S;
            s.control_period_s = servo.period_s;
            s.contact_stiffness_n_m = UR3_CONTACT_STIFFNESS_N_M;
            s.ft_rate_hz = Some(ROBOT_FT_RATE_HZ);
            s.ft_latency_s = ROBOT_FT_LATENCY_S;
        }
        if let Some(ms) = spec.control_period_ms {
            // A robot's command period: the sliding mode becomes the drive at the setting's
            // own period, and the F/T sensor runs at 1 kHz with 1 ms of latency.
            s.drive_period_s = Some(s.control_period_s);
            s.control_period_s = ms * 1e-3;
            s.ft_rate_hz = Some(ROBOT_FT_RATE_HZ);
            s.ft_latency_s = ROBOT_FT_LATENCY_S;
        }
        if let Some(k) = spec.contact_stiffness_n_m {
            s.contact_stiffness_n_m = k;
        }
        if let Some(r) = spec.ft_rate_hz {
            s.ft_rate_hz = Some(r);
        }
        if let Some(l) = spec.ft_latency_ms {
            s.ft_latency_s = l * 1e-3;
        }
        if let Some(m) = spec.impedance_m_d {
            s.impedance.m_d = nalgebra::Vector2::repeat(m);
        }
        if let Some(b) = spec.impedance_b_d {
            s.impedance.b_d = nalgebra::Vector2::repeat(b);
        }
        if let Some(l) = spec.lambda {
            s.lambda = l;
        }
        if s.servo.is_none() && spec.setting != Setting::Paper {
            // The planar arm's lateral axis, damped for the seat's two walls.
            s.impedance.b_d[1] = PLANAR_LATERAL_DAMPING_FACTOR * s.impedance.b_d[0];
        }
        s.plant_step_s /= f64::from(spec.plant_step_divisor.max(1));
        s
    }

    /// The period of the force loop: the control period, or the F/T sensor's when that is
    /// longer (a controller faster than its sensor holds each reading over several periods,
    /// which the loop sees as one reading per sensor period), s.
    pub fn force_loop_period_s(&self) -> f64 {
        self.ft_rate_hz.map_or(self.control_period_s, |r| {
            self.control_period_s.max(1.0 / r)
        })
    }

    /// Periods of the force loop ([`ControlSetting::force_loop_period_s`]) between the
    /// command `X_c` and the force the controller reads back: the F/T latency rounded up to
    /// whole periods, plus the drive's interpolation.
    pub fn force_delay_periods(&self) -> usize {
        let latency = (self.ft_latency_s / self.force_loop_period_s() - 1e-9)
            .ceil()
            .max(0.0);
        let drive = if self.drive_period_s.is_some() {
            INTERPOLATION_DELAY_PERIODS
        } else {
            0
        };
        latency as usize + drive
    }

    /// The force loop of (61) on the insertion axis at the control period with the
    /// setting's delay ([`ControlSetting::force_delay_periods`]).
    ///
    /// # Errors
    /// When the impedance or the period is out of range.
    pub fn force_loop(&self) -> core::result::Result<ForceLoop, msp_control::ControlError> {
        let l = ForceLoop::new(
            self.impedance.m_d[0],
            self.impedance.b_d[0],
            self.impedance.k_d[0],
            self.force_loop_period_s(),
            self.force_delay_periods(),
        )?;
        match &self.servo {
            // The servo's filter between the command and the contact; the check on the
            // contact's stiffness alone is conservative (the servo's spring in series softens
            // the chain).
            Some(servo) => l.with_servo(servo.gain, servo.lookahead_s),
            None => Ok(l),
        }
    }

    /// Checks that the periods nest (the plant step divides the drive's period, which
    /// divides the control period) and that the contact stiffness lies inside the stable
    /// region of the force loop at the control period.
    ///
    /// # Errors
    /// [`ScenarioError::Invalid`] naming the field of `spec` that breaks the rule.
    pub fn validate(&self, spec: &RunSpec) -> Result<()> {
        let invalid =
            |field: &'static str, value: f64, rule: &'static str| ScenarioError::Invalid {
                scenario: spec.scenario.clone(),
                field,
                value: value.to_string(),
                rule,
            };
        let divides = |small: f64, large: f64| msp_types::whole_periods(large, small).is_some();
        let inner = self.drive_period_s.unwrap_or(self.control_period_s);
        if !divides(self.plant_step_s, inner) {
            return Err(invalid(
                "plant_step_divisor",
                f64::from(spec.plant_step_divisor),
                "a divisor that keeps the plant step a whole fraction of the drive's period",
            ));
        }
        if !divides(inner, self.control_period_s) {
            return Err(invalid(
                "control_period_ms",
                self.control_period_s * 1e3,
                "a whole multiple of the drive's period (50 us in the scaled setting)",
            ));
        }
        if self.servo.is_none() && self.lambda * inner > 0.1 + 1e-9 {
            return Err(invalid(
                "lambda",
                self.lambda,
                "at most 0.1 / T at the sliding mode's period T (the mode is not resolved beyond)",
            ));
        }
        let stable = self
            .force_loop()
            .and_then(|l| l.is_stable(self.contact_stiffness_n_m))
            .unwrap_or(false);
        if !stable {
            return Err(invalid(
                "contact_stiffness_n_m",
                self.contact_stiffness_n_m,
                "inside the stable region of the force loop at the control period with its \
                 delays (docs/performance.md: with the experiment impedance below about \
                 7.5e4 N/m with the F/T at 1 kHz and 1 ms latency, 4.7e4 at a 1 ms period, \
                 2.6e4 at 2 ms, 7.5e3 at 8 ms; through a UR3's servoj 4.9e3 at 2 ms and \
                 3.5e3 at 8 ms)",
            ));
        }
        Ok(())
    }

    /// The magnitudes of the two poles of the force loop
    /// `M_d s^2 + B_d s + (k + K_d)` on the insertion axis, slower first, 1/s (equal for an
    /// underdamped loop: `omega_n`).
    pub fn force_loop_poles(&self) -> (f64, f64) {
        let (m, b) = (self.impedance.m_d[0], self.impedance.b_d[0]);
        let k = self.contact_stiffness_n_m + self.impedance.k_d[0];
        let disc = b * b - 4.0 * m * k;
        if disc <= 0.0 {
            let wn = (k / m).sqrt();
            (wn, wn)
        } else {
            let r = disc.sqrt();
            let slow = (b - r) / (2.0 * m);
            let fast = (b + r) / (2.0 * m);
            (slow, fast)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(setting: Setting, period_ms: Option<f64>, k: Option<f64>) -> RunSpec {
        RunSpec {
            setting,
            control_period_ms: period_ms,
            contact_stiffness_n_m: k,
            ..RunSpec::default()
        }
    }

    #[test]
    fn the_planar_arm_s_lateral_axis_is_damped_for_the_seat_s_two_walls() {
        use msp_control::ForceLoop;
        let planar = row(Setting::Scaled, None, None);
        let s = ControlSetting::of_run(&planar);
        let b = s.impedance.b_d;
        assert_eq!(b[1], PLANAR_LATERAL_DAMPING_FACTOR * b[0]);
        // The walls' lateral 2 k with the reading two periods late: the experiment's damping
        // leaves the loop at the edge of its stable region, twice it well inside.
        let lateral = |b_d: f64| {
            let i = &s.impedance;
            ForceLoop::new(i.m_d[1], b_d, i.k_d[1], s.force_loop_period_s(), 2)
                .unwrap()
                .spectral_radius(2.0 * s.contact_stiffness_n_m)
                .unwrap()
        };
        assert!(lateral(b[0]) > 0.97, "{}", lateral(b[0]));
        assert!(lateral(b[1]) < 0.9, "{}", lateral(b[1]));
        // The UR3 and the printed 5.1.1 impedance keep theirs on both axes.
        let ur3 = RunSpec {
            robot: RobotKind::Ur3e,
            ..planar.clone()
        };
        let u = ControlSetting::of_run(&ur3).impedance.b_d;
        assert_eq!(u[0], u[1]);
        let paper = row(Setting::Paper, None, None);
        let p = ControlSetting::of_run(&paper).impedance.b_d;
        assert_eq!(p[0], p[1]);
    }

    #[test]
    fn every_setting_is_inside_the_stable_region_of_the_contact_loop() {
        // The force loop of (61) closed around the contact spring with the force as late as
        // the sensor reads it: its spectral radius must stay below 1 at the loop's period,
        // also at 2x the stiffness (the two walls of the seat, laterally).
        for s in [Setting::Scaled, Setting::Paper, Setting::PaperLambda] {
            let c = ControlSetting::of(s);
            assert!(c.validate(&row(s, None, None)).is_ok(), "{s:?}");
            let l = c.force_loop().unwrap();
            assert!(l.is_stable(2.0 * c.contact_stiffness_n_m).unwrap(), "{s:?}");
        }
        // The scaled setting's loop runs at its sensor's 1 ms with one period of delay: the
        // ideal-sensor rows' 1e5 N/m contact lies outside it, and the check refuses it.
        let c = ControlSetting::of(Setting::Scaled);
        assert_eq!(c.force_loop_period_s(), 1e-3);
        assert_eq!(c.force_delay_periods(), 1);
        let stiff = row(Setting::Scaled, None, Some(1e5));
        assert!(ControlSetting::of_run(&stiff).validate(&stiff).is_err());
        let ideal = RunSpec {
            ft_rate_hz: Some(20_000.0),
            ft_latency_ms: Some(0.0),
            ..stiff
        };
        assert!(ControlSetting::of_run(&ideal).validate(&ideal).is_ok());
        // And the same check fails where it should: the printed impedance at 0.3 ms on 1e5 N/m.
        let c = ControlSetting::of(Setting::Paper);
        let rho = msp_control::pliability::contact_loop_spectral_radius(
            c.impedance.m_d[0],
            c.impedance.b_d[0],
            c.impedance.k_d[0],
            c.contact_stiffness_n_m,
            300.0 * c.control_period_s,
        )
        .unwrap();
        assert!(rho > 1.0, "unstable at 0.3 ms on 1e5 N/m: {rho}");
    }

    #[test]
    fn a_robot_period_runs_the_drive_and_needs_a_contact_inside_its_region() {
        // 1 ms with a 1 ms F/T latency and the drive's period of interpolation: two periods.
        let spec = row(Setting::Scaled, Some(1.0), Some(2e4));
        let c = ControlSetting::of_run(&spec);
        assert_eq!(c.drive_period_s, Some(50e-6));
        assert_eq!(c.control_period_s, 1e-3);
        assert_eq!(c.ft_rate_hz, Some(1000.0));
        assert_eq!(c.force_delay_periods(), 2);
        assert!(c.validate(&spec).is_ok());
        // The ideal-sensor rows' 1e5 N/m lies outside it (critical about 4.7e4 N/m), as does
        // the scaled setting's own 2e4 N/m at 8 ms.
        let stiff = row(Setting::Scaled, Some(1.0), Some(1e5));
        let e = ControlSetting::of_run(&stiff).validate(&stiff).unwrap_err();
        assert!(e.to_string().contains("contact_stiffness_n_m"), "{e}");
        let stiff = row(Setting::Scaled, Some(8.0), None);
        let e = ControlSetting::of_run(&stiff).validate(&stiff).unwrap_err();
        assert!(e.to_string().contains("contact_stiffness_n_m"), "{e}");
        // 8 ms (a CB3): latency rounds up to one period; 5e3 N/m inside, 1e4 outside.
        for (k, ok) in [(5e3, true), (1e4, false)] {
            let s = row(Setting::Scaled, Some(8.0), Some(k));
            assert_eq!(ControlSetting::of_run(&s).validate(&s).is_ok(), ok, "{k}");
        }
        // A period that is not a whole number of drive periods.
        let odd = row(Setting::Scaled, Some(1.03), Some(1e4));
        let e = ControlSetting::of_run(&odd).validate(&odd).unwrap_err();
        assert!(e.to_string().contains("control_period_ms"), "{e}");
        // The plant-step divisor keeps the step a whole fraction of the drive's period.
        let halved = RunSpec {
            plant_step_divisor: 2,
            ..RunSpec::default()
        };
        let h = ControlSetting::of_run(&halved);
        assert_eq!(h.plant_step_s, 25e-6);
        assert!(h.validate(&halved).is_ok());
        // Any divisor keeps it so (the setting's step divides its periods): a third too.
        let third = RunSpec {
            plant_step_divisor: 3,
            ..RunSpec::default()
        };
        let t = ControlSetting::of_run(&third);
        assert!((t.plant_step_s - 50e-6 / 3.0).abs() < 1e-18);
        assert!(t.validate(&third).is_ok());
    }

    #[test]
    fn a_ur3_runs_at_its_controllers_period_through_its_servo() {
        use crate::spec::RobotKind;
        for (robot, period) in [(RobotKind::Ur3Cb3, 8e-3), (RobotKind::Ur3e, 2e-3)] {
            let spec = RunSpec {
                robot,
                ..RunSpec::default()
            };
            spec.validate().unwrap();
            let s = ControlSetting::of_run(&spec);
            assert_eq!(s.control_period_s, period);
            assert_eq!(s.drive_period_s, None);
            assert_eq!(s.plant_step_s, UR3_PLANT_STEP_S);
            let servo = s.servo.unwrap();
            assert_eq!((servo.gain, servo.lookahead_s), (2000.0, 0.03));
            // The F/T latency is one period late; the servo's filter is in the loop: the
            // chain's bound is msp-control's 4.92e3 N/m (2 ms) or 3.47e3 (8 ms).
            assert_eq!(s.force_delay_periods(), 1);
            let critical = s.force_loop().unwrap().critical_stiffness().unwrap();
            let expected = if period == 2e-3 { 4.919e3 } else { 3.467e3 };
            assert!((critical / expected - 1.0).abs() < 1e-3, "{critical}");
            assert!(s.contact_stiffness_n_m < critical);
            // A stiffer contact is refused, naming the field.
            let stiff = RunSpec {
                contact_stiffness_n_m: Some(1e4),
                ..spec.clone()
            };
            let e = stiff.validate().unwrap_err().to_string();
            assert!(e.contains("contact_stiffness_n_m"), "{e}");
        }
        // A UR3's period is its controller's; the paper's 1 us settings are the planar arm's.
        let e = RunSpec {
            robot: RobotKind::Ur3Cb3,
            control_period_ms: Some(2.0),
            ..RunSpec::default()
        }
        .validate()
        .unwrap_err()
        .to_string();
        assert!(e.contains("control_period_ms"), "{e}");
        let e = RunSpec {
            robot: RobotKind::Ur3e,
            setting: Setting::Paper,
            ..RunSpec::default()
        }
        .validate()
        .unwrap_err()
        .to_string();
        assert!(e.contains("setting") && e.contains("Paper"), "{e}");
    }

    #[test]
    fn the_inner_loop_is_faster_than_the_force_loop_and_resolved_by_its_period() {
        for s in [Setting::Scaled, Setting::Paper, Setting::PaperLambda] {
            let c = ControlSetting::of(s);
            let (slow, fast) = c.force_loop_poles();
            assert!(slow <= fast);
            assert!(
                c.lambda >= 2.0 * slow,
                "{s:?}: lambda {} against the force loop's {slow} 1/s",
                c.lambda
            );
            // The sliding mode's period keeps lambda T at most 0.1 (at 0.2 its free-space
            // tracking error is already 100x larger: tests/control_loop.rs).
            let inner = c.drive_period_s.unwrap_or(c.control_period_s);
            assert!(c.lambda * inner <= 0.1 + 1e-12, "{s:?}: lambda T");
            assert!(c.f_desired_n > 5.0 && c.f_desired_n < 10.0);
            // Only the printed 5.1.1 impedance puts a pole far beyond lambda: the reason its
            // rows chatter.
            assert_eq!(
                fast > 100.0 * c.lambda,
                s == Setting::Paper,
                "{s:?}: {fast}"
            );
        }
        let scaled = ControlSetting::of(Setting::Scaled).force_loop_poles();
        assert!((scaled.0 - 318.6).abs() < 0.1, "omega_n {}", scaled.0);
        let p = ControlSetting::of(Setting::Paper);
        assert_eq!(ControlSetting::of(Setting::PaperLambda).lambda, 50_000.0);
        assert_eq!(p.lambda, 50_000.0, "the paper's own lambda (67)");
        assert_eq!(p.impedance, ImpedanceParams::simulation());
    }
}
