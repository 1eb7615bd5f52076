//! The safety layer around every method (msp_control::safety): a one-frame glitch of 1e300 in
//! any field of a frame, or an F/T spike of 1e4 N, leaves every later command finite and
//! within the bounds; the glitches are ridden out (MSP + impedance still finishes) and the
//! spike, beyond the sensor's range, ends in a typed safe stop.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use msp_control::{Guarded, SafetyLimits, StopReason};
use msp_plant::{SimulateOptions, simulate};
use msp_scenario::build::build;
use msp_scenario::setting::safety_limits;
use msp_scenario::{Method, RunSpec};
use msp_types::{Command, Controller, Decision, SensorFrame};

type Frame = SensorFrame<4, 2>;
/// A named corruption of one frame.
type Corruption = (&'static str, fn(&mut Frame));

/// Corrupts one frame (the first at or after `at_s`) on its way to the guarded controller,
/// and checks every command after it against the limits.
struct Glitch<C> {
    inner: C,
    at_s: f64,
    corrupt: fn(&mut Frame),
    done: bool,
    limits: SafetyLimits<4, 2>,
    commands_after: usize,
}

impl<C: Controller<4, 2>> Controller<4, 2> for Glitch<C> {
    type Error = C::Error;
    fn step(&mut self, frame: &Frame) -> Result<Command<4, 2>, C::Error> {
        let mut f = *frame;
        if !self.done && f.t >= self.at_s {
            (self.corrupt)(&mut f);
            self.done = true;
        }
        let c = self.inner.step(&f)?;
        if self.done {
            self.commands_after += 1;
            match c {
                Command::Torque(t) => {
                    for (i, v) in t.iter().enumerate() {
                        assert!(v.is_finite() && v.abs() <= self.limits.torque_n_m[i], "{t}");
                    }
                }
                Command::Position(x) => assert!(x.iter().all(|v| v.is_finite() && v.abs() <= 1.0)),
            }
        }
        Ok(c)
    }
    fn period_s(&self) -> f64 {
        self.inner.period_s()
    }
    fn decision(&self) -> Option<Decision> {
        self.inner.decision()
    }
}

fn glitched(
    method: Method,
    corrupt: fn(&mut Frame),
) -> (Option<Decision>, Option<StopReason>, usize) {
    let spec = RunSpec {
        scenario: "safety-glitch".into(),
        seed: 4242,
        method,
        ..RunSpec::default()
    };
    let (mut world, controller) = build(&spec).unwrap();
    let limits = safety_limits::<4>(&spec);
    let guarded = Guarded::new(controller, limits).unwrap();
    let mut g = Glitch {
        inner: guarded,
        at_s: 1.0,
        corrupt,
        done: false,
        limits,
        commands_after: 0,
    };
    let options = SimulateOptions {
        trace_every_steps: 0,
        trace_capacity: 0,
    };
    simulate(&mut world, &mut g, spec.duration_s, &options).unwrap();
    (
        g.inner.decision(),
        g.inner.safe_stop().map(|s| s.reason.clone()),
        g.commands_after,
    )
}

#[test]
fn a_one_frame_glitch_is_ridden_out_and_an_overload_stops_every_method() {
    let glitches: [Corruption; 6] = [
        ("q", |f| f.q[1] = 1e300),
        ("qd", |f| f.qd[0] = -1e300),
        ("x_end", |f| f.x_end[0] = 1e300),
        ("xd_end", |f| f.xd_end[1] = 1e300),
        ("t", |f| f.t = -1e300),
        ("vision", |f| {
            if let Some(v) = &mut f.vision {
                v.features[2] = 1e300;
            }
        }),
    ];
    for method in Method::ALL {
        for (name, corrupt) in glitches {
            let (decision, stop, after) = glitched(method, corrupt);
            assert!(after > 1000, "{method:?} {name}: ran on");
            assert_eq!(stop, None, "{method:?} {name}: ridden out");
            if method == Method::MspImpedance {
                assert_eq!(decision, Some(Decision::Finish), "{name}");
            }
        }
        // 1e4 N, beyond the sensor's 150 N range, and 1e300 N: overloads, a typed stop.
        for spike in [1e4, 1e300] {
            let corrupt: fn(&mut Frame) = if spike == 1e4 {
                |f| f.f_e[0] = -1e4
            } else {
                |f| f.f_e[1] = 1e300
            };
            let (decision, stop, after) = glitched(method, corrupt);
            assert!(after > 1000);
            assert!(
                matches!(stop, Some(StopReason::Overload { .. })),
                "{method:?}: {stop:?}"
            );
            assert_ne!(
                decision,
                Some(Decision::Finish),
                "{method:?}: no Finish after a stop"
            );
        }
    }
}

#[test]
fn without_the_layer_the_same_glitch_reaches_the_arm() {
    // The negative control: the bare controller given one frame with 1e300 in a joint
    // commands a torque beyond any limit (or fails), where the layer repeats its last one.
    let spec = RunSpec {
        scenario: "safety-glitch".into(),
        seed: 4242,
        ..RunSpec::default()
    };
    let (world, mut bare) = build(&spec).unwrap();
    let mut f = *world.frame();
    bare.step(&f).unwrap();
    f.t += bare.period_s();
    f.x_end[0] = 1e300;
    let limit = safety_limits::<4>(&spec).torque_n_m[0];
    match bare.step(&f) {
        Ok(Command::Torque(t)) => assert!(t.amax().is_nan() || t.amax() > limit, "{t}"),
        Ok(other) => panic!("{other:?}"),
        Err(_) => {}
    }
}
