//! The project's control script: a URScript program that servos the arm to joint targets
//! a client writes into RTDE input registers, and stops it when the client's watchdog
//! counter stops counting. `docs/ur3-link.md` sets out the register protocol.
//!
//! | register | written by | carries |
//! | --- | --- | --- |
//! | `input_int_register_0` | client | the watchdog: a counter the client changes every cycle |
//! | `input_int_register_1` | client | the command: 0 hold, 1 servo to the joint target, 2 stop |
//! | `input_double_register_0..5` | client | the joint target, rad |
//! | `output_int_register_0` | script | its state: 1 running, 2 stopped by the watchdog, 3 stopped by command |
//! | `output_int_register_1` | script | the last watchdog value it read (the client sees it alive) |

use std::io::Write;
use std::net::ToSocketAddrs;
use std::time::Duration;

use crate::error::{Result, RtdeError};
use crate::types::Value;

/// The controller's secondary interface, which runs a script sent to it.
pub const SCRIPT_PORT: u16 = 30_002;

/// The input fields of the script's recipe, in the order of [`ScriptInputs::values`].
pub const INPUTS: [&str; 8] = [
    "input_int_register_0",
    "input_int_register_1",
    "input_double_register_0",
    "input_double_register_1",
    "input_double_register_2",
    "input_double_register_3",
    "input_double_register_4",
    "input_double_register_5",
];

/// The output fields the script writes, in the order [`ScriptState::of`] reads them.
pub const OUTPUTS: [&str; 2] = ["output_int_register_0", "output_int_register_1"];

/// The command codes of `input_int_register_1`.
pub mod command {
    /// Hold: no new target (the script only syncs).
    pub const HOLD: i32 = 0;
    /// Servo to the joint target in `input_double_register_0..5`.
    pub const SERVO: i32 = 1;
    /// Stop the arm and end the script.
    pub const STOP: i32 = 2;
}

/// The parameters of the control script.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServoScript {
    /// The servo period `t` of `servoj`, s: the controller's own (0.008 on a CB3, 0.002 on
    /// an e-Series).
    pub period_s: f64,
    /// `servoj`'s lookahead time, s (UR allows 0.03 to 0.2).
    pub lookahead_s: f64,
    /// `servoj`'s gain (UR allows 100 to 2000).
    pub gain: f64,
    /// How long the watchdog may stay unchanged before the script stops the arm, s.
    pub watchdog_s: f64,
    /// The deceleration of the stop, rad/s^2.
    pub stop_deceleration_rad_s2: f64,
}

impl ServoScript {
    /// The script for a CB3 (8 ms), lookahead 0.1 s, gain 300, the watchdog at 5 periods.
    pub fn cb3() -> Self {
        Self {
            period_s: 0.008,
            lookahead_s: 0.1,
            gain: 300.0,
            watchdog_s: 0.04,
            stop_deceleration_rad_s2: 3.0,
        }
    }

    /// The script for an e-Series (2 ms), the watchdog at 10 periods.
    pub fn e_series() -> Self {
        Self {
            period_s: 0.002,
            watchdog_s: 0.02,
            ..Self::cb3()
        }
    }

    /// Checks every parameter against the controller's ranges.
    ///
    /// # Errors
    /// [`RtdeError::Value`] naming the parameter.
    pub fn validate(&self) -> Result<()> {
        let check = |name: &str, v: f64, lo: f64, hi: f64| {
            if v.is_finite() && (lo..=hi).contains(&v) {
                Ok(())
            } else {
                Err(RtdeError::Value {
                    index: 0,
                    reason: format!("servo script {name} = {v}, must lie in [{lo}, {hi}]"),
                })
            }
        };
        check("period_s", self.period_s, 0.002, 0.1)?;
        check("lookahead_s", self.lookahead_s, 0.03, 0.2)?;
        check("gain", self.gain, 100.0, 2000.0)?;
        check("watchdog_s", self.watchdog_s, 2.0 * self.period_s, 1.0)?;
        check(
            "stop_deceleration_rad_s2",
            self.stop_deceleration_rad_s2,
            0.1,
            40.0,
        )
    }

    /// The URScript program.
    ///
    /// # Errors
    /// As [`ServoScript::validate`].
    pub fn text(&self) -> Result<String> {
        self.validate()?;
        let (t, la, g, wd, a) = (
            self.period_s,
            self.lookahead_s,
            self.gain,
            self.watchdog_s,
            self.stop_deceleration_rad_s2,
        );
        let target = (0..6)
            .map(|i| format!("read_input_float_register({i})"))
            .collect::<Vec<_>>()
            .join(", ");
        Ok(format!(
            "def msp_servo():
  write_output_integer_register(0, 1)
  last = read_input_integer_register(0)
  stale = 0.0
  running = True
  while running:
    w = read_input_integer_register(0)
    if w != last:
      last = w
      stale = 0.0
    else:
      stale = stale + {t}
    end
    write_output_integer_register(1, w)
    cmd = read_input_integer_register(1)
    if stale > {wd}:
      stopj({a})
      write_output_integer_register(0, 2)
      running = False
    elif cmd == {stop}:
      stopj({a})
      write_output_integer_register(0, 3)
      running = False
    elif cmd == {servo}:
      servoj([{target}], 0, 0, {t}, {la}, {g})
    else:
      sync()
    end
  end
end
msp_servo()
",
            stop = command::STOP,
            servo = command::SERVO,
        ))
    }
}

impl ServoScript {
    /// The parameters of a script that [`ServoScript::text`] made, read back from its text
    /// (what a simulated controller does to emulate the script's register protocol without
    /// interpreting URScript); `None` for any other program, or one whose parameters lie
    /// outside the controller's ranges.
    pub fn from_text(text: &str) -> Option<Self> {
        if !text.trim_start().starts_with("def msp_servo():") {
            return None;
        }
        let between = |prefix: &str, end: char| -> Option<&str> {
            let rest = &text[text.find(prefix)? + prefix.len()..];
            Some(&rest[..rest.find(end)?])
        };
        let number = |s: &str| s.trim().parse::<f64>().ok();
        let mut servoj = between("], 0, 0, ", ')')?.split(',');
        let mut next = || servoj.next().and_then(number);
        let (period_s, lookahead_s, gain) = (next()?, next()?, next()?);
        let script = Self {
            period_s,
            lookahead_s,
            gain,
            watchdog_s: number(between("if stale > ", ':')?)?,
            stop_deceleration_rad_s2: number(between("stopj(", ')')?)?,
        };
        script.validate().ok().map(|()| script)
    }
}

/// What the client writes each cycle: the watchdog, counted here, and a command.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ScriptInputs {
    watchdog: i32,
}

/// One cycle's command to the script.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ServoCommand {
    /// No new target.
    Hold,
    /// Servo to these joint positions, rad.
    Joints([f64; 6]),
    /// Stop the arm and end the script.
    Stop,
}

impl ScriptInputs {
    /// The values of [`INPUTS`] for `command`, the watchdog counted on by one (wrapping).
    ///
    /// # Errors
    /// [`RtdeError::Value`] for a joint target that is not finite (nothing is counted then).
    pub fn values(&mut self, command: ServoCommand) -> Result<[Value; 8]> {
        let (code, q) = match command {
            ServoCommand::Hold => (command::HOLD, [0.0; 6]),
            ServoCommand::Joints(q) => {
                if let Some(i) = q.iter().position(|x| !x.is_finite()) {
                    return Err(RtdeError::Value {
                        index: 2 + i,
                        reason: format!("joint target {i} is {}", q[i]),
                    });
                }
                (command::SERVO, q)
            }
            ServoCommand::Stop => (command::STOP, [0.0; 6]),
        };
        self.watchdog = self.watchdog.wrapping_add(1);
        let mut v = [Value::Double(0.0); 8];
        v[0] = Value::Int32(self.watchdog);
        v[1] = Value::Int32(code);
        for (slot, x) in v[2..].iter_mut().zip(q) {
            *slot = Value::Double(x);
        }
        Ok(v)
    }

    /// The last watchdog value written.
    pub fn watchdog(&self) -> i32 {
        self.watchdog
    }
}

/// The script's state, from its output registers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ScriptState {
    /// Not started (the register still 0).
    NotRunning,
    /// Running; the last watchdog value it read.
    Running {
        /// The watchdog value.
        seen: i32,
    },
    /// Stopped because the watchdog stopped counting.
    WatchdogStopped,
    /// Stopped by a stop command.
    Stopped,
    /// A value the protocol does not define.
    Unknown(i32),
}

impl ScriptState {
    /// The state from the values of [`OUTPUTS`] (`None` unless both are `INT32`).
    pub fn of(values: &[Value]) -> Option<Self> {
        let (Some(Value::Int32(state)), Some(Value::Int32(seen))) = (values.first(), values.get(1))
        else {
            return None;
        };
        Some(match *state {
            0 => ScriptState::NotRunning,
            1 => ScriptState::Running { seen: *seen },
            2 => ScriptState::WatchdogStopped,
            3 => ScriptState::Stopped,
            s => ScriptState::Unknown(s),
        })
    }
}

/// Sends `script` to the controller's secondary interface at `addr` ([`SCRIPT_PORT`]),
/// which runs it at once (stopping any program that runs).
///
/// # Errors
/// [`RtdeError::Io`] when the connection or the write fails.
pub fn send_script(addr: impl ToSocketAddrs, script: &str, timeout: Duration) -> Result<()> {
    let mut s = crate::net::connect(addr, timeout)?;
    s.write_all(script.as_bytes())?;
    s.flush()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fields;
    use crate::recipe::Recipe;

    #[test]
    fn the_script_carries_its_parameters_and_the_registers_of_the_protocol() {
        let s = ServoScript::e_series().text().unwrap();
        assert!(s.contains("servoj([read_input_float_register(0), read_input_float_register(1), read_input_float_register(2), read_input_float_register(3), read_input_float_register(4), read_input_float_register(5)], 0, 0, 0.002, 0.1, 300)"), "{s}");
        assert!(s.contains("if stale > 0.02:"));
        assert!(s.contains("elif cmd == 2:") && s.contains("elif cmd == 1:"));
        assert!(s.contains("stopj(3)"));
        assert!(s.trim_end().ends_with("msp_servo()"));
        // Every block it opens, it closes.
        let opens = s.matches("def ").count()
            + s.matches("while ").count()
            + s.lines()
                .filter(|l| l.trim_start().starts_with("if "))
                .count();
        assert_eq!(opens, s.lines().filter(|l| l.trim() == "end").count());
    }

    #[test]
    fn a_script_s_parameters_are_read_back_from_its_text_and_other_programs_are_not_taken() {
        for s in [
            ServoScript::cb3(),
            ServoScript::e_series(),
            ServoScript {
                lookahead_s: 0.03,
                gain: 2000.0,
                watchdog_s: 0.1 / 3.0,
                stop_deceleration_rad_s2: 0.7,
                ..ServoScript::cb3()
            },
        ] {
            assert_eq!(ServoScript::from_text(&s.text().unwrap()), Some(s));
        }
        assert_eq!(
            ServoScript::from_text("def other():\n  sync()\nend\n"),
            None
        );
        assert_eq!(ServoScript::from_text(""), None);
        // The right name with a mangled servoj line, or parameters out of range.
        let text = ServoScript::cb3().text().unwrap();
        assert_eq!(
            ServoScript::from_text(&text.replace(", 0.1, 300)", ", 0.1)")),
            None
        );
        assert_eq!(
            ServoScript::from_text(&text.replace(", 300)", ", 9000)")),
            None
        );
    }

    proptest::proptest! {
        #[test]
        fn any_valid_script_reads_back_exactly(
            period_s in 0.002f64..0.1,
            lookahead_s in 0.03f64..0.2,
            gain in 100.0f64..2000.0,
            watchdog_periods in 2.0f64..10.0,
            a in 0.1f64..40.0,
        ) {
            let s = ServoScript {
                period_s,
                lookahead_s,
                gain,
                watchdog_s: (period_s * watchdog_periods).min(1.0),
                stop_deceleration_rad_s2: a,
            };
            proptest::prop_assume!(s.validate().is_ok());
            proptest::prop_assert_eq!(ServoScript::from_text(&s.text().unwrap()), Some(s));
        }
    }

    #[test]
    fn parameters_outside_the_controller_s_ranges_are_refused_by_name() {
        for (s, name) in [
            (
                ServoScript {
                    lookahead_s: 0.01,
                    ..ServoScript::cb3()
                },
                "lookahead_s",
            ),
            (
                ServoScript {
                    gain: 5000.0,
                    ..ServoScript::cb3()
                },
                "gain",
            ),
            (
                ServoScript {
                    watchdog_s: 0.01,
                    ..ServoScript::cb3()
                },
                "watchdog_s",
            ),
            (
                ServoScript {
                    period_s: f64::NAN,
                    ..ServoScript::cb3()
                },
                "period_s",
            ),
        ] {
            let e = s.text().unwrap_err();
            assert!(e.to_string().contains(name), "{e}");
        }
        assert!(ServoScript::cb3().validate().is_ok());
    }

    #[test]
    fn the_inputs_fit_the_recipe_the_field_table_gives_and_count_the_watchdog() {
        let names: Vec<String> = INPUTS.iter().map(|s| (*s).to_owned()).collect();
        let types = INPUTS
            .iter()
            .map(|n| fields::input_type(n).unwrap())
            .collect();
        let recipe = Recipe::new(1, names, types);
        let mut inputs = ScriptInputs::default();
        let q = [0.1, -1.5, 1.4, -1.5, -1.57, 0.0];
        let v = inputs.values(ServoCommand::Joints(q)).unwrap();
        let mut bytes = Vec::new();
        recipe.encode(&v, &mut bytes).unwrap();
        assert_eq!(bytes.len(), 2 * 4 + 6 * 8);
        assert_eq!(v[0], Value::Int32(1));
        assert_eq!(v[1], Value::Int32(command::SERVO));
        assert_eq!(v[7], Value::Double(0.0));
        assert_eq!(
            inputs.values(ServoCommand::Hold).unwrap()[0],
            Value::Int32(2)
        );
        assert_eq!(
            inputs.values(ServoCommand::Stop).unwrap()[1],
            Value::Int32(command::STOP)
        );
        // A bad target is refused and not counted.
        let e = inputs
            .values(ServoCommand::Joints([f64::NAN; 6]))
            .unwrap_err();
        assert!(e.to_string().contains("joint target 0"), "{e}");
        assert_eq!(inputs.watchdog(), 3);
        // The counter wraps instead of overflowing.
        let mut edge = ScriptInputs { watchdog: i32::MAX };
        assert_eq!(
            edge.values(ServoCommand::Hold).unwrap()[0],
            Value::Int32(i32::MIN)
        );
    }

    #[test]
    fn the_state_is_read_from_the_output_registers() {
        let of = |a, b| ScriptState::of(&[Value::Int32(a), Value::Int32(b)]);
        assert_eq!(of(0, 0), Some(ScriptState::NotRunning));
        assert_eq!(of(1, 41), Some(ScriptState::Running { seen: 41 }));
        assert_eq!(of(2, 41), Some(ScriptState::WatchdogStopped));
        assert_eq!(of(3, 41), Some(ScriptState::Stopped));
        assert_eq!(of(9, 0), Some(ScriptState::Unknown(9)));
        assert_eq!(
            ScriptState::of(&[Value::Double(1.0), Value::Int32(0)]),
            None
        );
        assert_eq!(ScriptState::of(&[]), None);
        for n in OUTPUTS {
            assert_eq!(fields::output_type(n), Some(crate::FieldType::Int32));
        }
    }
}
