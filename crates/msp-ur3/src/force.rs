//! Where the hardware loop's contact force comes from: a [`ForceSource`], read once per
//! controller cycle with that cycle's arm state, giving the contact force on the tool in the
//! base frame and the section plane, the payload compensated, the tare removed, and the time
//! it was measured beside the time of the arm state it goes with.
//!
//! | source | the sensor | frame and compensation |
//! | --- | --- | --- |
//! | [`RtdeForce`] | RTDE's `actual_TCP_force`: an e-Series' built-in sensor at the flange; on a CB3 only an estimate from the joints' motor currents, noisy (several newtons) and slow, not a sensor | the base frame at the TCP, the payload compensated by the controller (its payload setting) |
//! | [`NetFtForce`] | an external ATI Net F/T on the flange, over its RDT stream ([`msp_netft`]) | the sensor's own frame, turned into the base frame by the mount `T_R^F` ([`SensorMount`]) at the cycle's joints, the payload's weight and offsets removed ([`Payload`]) |
//! | [`SimulatedForce`] | msp-plant's simulated sensor (the world's `f_e`), fed by its caller: an in-process loop, or a recorded run replayed | the section plane |
//!
//! Every source takes a tare ([`ForceSource::tare`]): the compensated reading at rest without
//! contact, subtracted from then on (what is left of the offsets the compensation did not
//! model).

use std::time::Instant;

use nalgebra::{Vector2, Vector3};

use crate::kinematics::{Joints, KinematicsError};
use crate::payload::{Payload, SensorMount, Wrench};
use crate::planar::{PlanarUr3, SectionPlane};

/// The arm's state of one cycle, as RTDE reported it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmReading {
    /// The controller's `timestamp`, s.
    pub t_s: f64,
    /// `actual_q`, rad.
    pub q: Joints,
    /// `actual_TCP_force`: force, N, and torque, N m, in the base frame.
    pub tcp_force: [f64; 6],
    /// When the client received it.
    pub received: Instant,
}

/// One reading of a force source.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceReading {
    /// The contact force on the tool in the base frame, N.
    pub base_n: Vector3<f64>,
    /// The same in the section plane, `[depth, lateral]`, N (what the planar strategy reads).
    pub task_n: Vector2<f64>,
    /// When the reading was measured (received, for a sensor on the network).
    pub measured: Instant,
    /// The reading's time less the arm state's, s: 0 for RTDE's own field, the skew
    /// between the two streams for an external sensor (negative: the force is older).
    pub skew_s: f64,
}

/// Why a force source has no reading.
#[derive(Debug, thiserror::Error)]
pub enum ForceError {
    /// The sensor sent nothing in time, or its stream broke.
    #[error("the F/T sensor: {0}")]
    Sensor(#[from] msp_netft::NetFtError),
    /// The sensor reports a fault in its status word.
    #[error("the F/T sensor reports a fault (status {status:#010x})")]
    Fault {
        /// The status word.
        status: u32,
    },
    /// A reading that is not finite.
    #[error("{what} is not finite")]
    NotFinite {
        /// Which reading.
        what: &'static str,
    },
    /// The sensor's pose at the cycle's joints.
    #[error("the sensor's pose: {0}")]
    Kinematics(#[from] KinematicsError),
    /// No reading yet.
    #[error("no reading yet from {0}")]
    NoReading(&'static str),
}

/// A force sensor read once per cycle (module docs).
pub trait ForceSource {
    /// The source's name, for logs and records.
    fn name(&self) -> &'static str;

    /// The contact force on the tool for the cycle's arm state `arm`, tare removed.
    ///
    /// # Errors
    /// [`ForceError`]: no reading in time, a fault, a reading that is not finite.
    fn read(&mut self, arm: &ArmReading) -> Result<ForceReading, ForceError>;

    /// Takes the current reading as the zero (the tool at rest, touching nothing).
    ///
    /// # Errors
    /// As [`ForceSource::read`].
    fn tare(&mut self, arm: &ArmReading) -> Result<(), ForceError>;
}

fn finite3(v: &Vector3<f64>, what: &'static str) -> Result<(), ForceError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(ForceError::NotFinite { what })
    }
}

/// RTDE's `actual_TCP_force` (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RtdeForce {
    plane: SectionPlane,
    tare: Vector3<f64>,
}

impl RtdeForce {
    /// The field, projected onto `plane`, no tare yet.
    pub fn new(plane: SectionPlane) -> Self {
        Self {
            plane,
            tare: Vector3::zeros(),
        }
    }

    fn raw(arm: &ArmReading) -> Result<Vector3<f64>, ForceError> {
        let f = Vector3::new(arm.tcp_force[0], arm.tcp_force[1], arm.tcp_force[2]);
        finite3(&f, "actual_TCP_force")?;
        Ok(f)
    }
}

impl ForceSource for RtdeForce {
    fn name(&self) -> &'static str {
        "rtde actual_TCP_force"
    }

    fn read(&mut self, arm: &ArmReading) -> Result<ForceReading, ForceError> {
        let base = Self::raw(arm)? - self.tare;
        Ok(ForceReading {
            base_n: base,
            task_n: self.plane.vector_to_task(&base),
            measured: arm.received,
            skew_s: 0.0,
        })
    }

    fn tare(&mut self, arm: &ArmReading) -> Result<(), ForceError> {
        self.tare = Self::raw(arm)?;
        Ok(())
    }
}

/// An external ATI Net F/T on the flange (module docs).
#[derive(Debug)]
pub struct NetFtForce {
    client: msp_netft::NetFt,
    arm: PlanarUr3,
    mount: SensorMount,
    payload: Payload,
    tare: Vector3<f64>,
    last: Option<msp_netft::Sample>,
}

impl NetFtForce {
    /// The sensor behind `client`, mounted at `mount` on `arm`'s flange, carrying `payload`
    /// (identified with [`Payload::identify`]).
    pub fn new(
        client: msp_netft::NetFt,
        arm: PlanarUr3,
        mount: SensorMount,
        payload: Payload,
    ) -> Self {
        Self {
            client,
            arm,
            mount,
            payload,
            tare: Vector3::zeros(),
            last: None,
        }
    }

    /// The client (its calibration, the records it lost).
    pub fn client(&self) -> &msp_netft::NetFt {
        &self.client
    }

    /// The newest sample, compensated, in the base frame, with its arrival. The newest is
    /// the last one read when none is queued (a sample is the sensor's state until the next),
    /// unless it is older than the client's timeout: then the sensor is silent. Before the
    /// first sample, it waits for one up to that timeout.
    fn compensated(&mut self, arm: &ArmReading) -> Result<(Vector3<f64>, Instant), ForceError> {
        if let Some(s) = self.client.poll_latest()? {
            self.last = Some(s);
        }
        let s = match self.last {
            Some(s) if s.received.elapsed() > self.client.timeout() => {
                return Err(ForceError::Sensor(msp_netft::NetFtError::Silent {
                    timeout_ms: self.client.timeout().as_millis() as u64,
                }));
            }
            Some(s) => s,
            None => *self.last.insert(self.client.read()?),
        };
        if !s.healthy() {
            return Err(ForceError::Fault {
                status: s.record.status,
            });
        }
        let w = Wrench {
            force_n: Vector3::new(s.wrench[0], s.wrench[1], s.wrench[2]),
            torque_n_m: Vector3::new(s.wrench[3], s.wrench[4], s.wrench[5]),
        };
        let (base, _) = self
            .mount
            .contact_force(&self.arm, &self.payload, &arm.q, &w)?;
        finite3(&base, "the Net F/T's reading")?;
        Ok((base, s.received))
    }
}

/// Seconds from `b` to `a` (negative when `a` is earlier).
fn seconds_between(a: Instant, b: Instant) -> f64 {
    match a.checked_duration_since(b) {
        Some(d) => d.as_secs_f64(),
        None => -b.duration_since(a).as_secs_f64(),
    }
}

impl ForceSource for NetFtForce {
    fn name(&self) -> &'static str {
        "ati net f/t"
    }

    fn read(&mut self, arm: &ArmReading) -> Result<ForceReading, ForceError> {
        let (raw, measured) = self.compensated(arm)?;
        let base = raw - self.tare;
        Ok(ForceReading {
            base_n: base,
            task_n: self.arm.plane().vector_to_task(&base),
            measured,
            skew_s: seconds_between(measured, arm.received),
        })
    }

    fn tare(&mut self, arm: &ArmReading) -> Result<(), ForceError> {
        self.tare = self.compensated(arm)?.0;
        Ok(())
    }
}

/// msp-plant's simulated sensor, fed by its caller (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimulatedForce {
    plane: SectionPlane,
    latest: Option<(Vector2<f64>, Instant)>,
    tare: Vector2<f64>,
}

impl SimulatedForce {
    /// No reading yet.
    pub fn new(plane: SectionPlane) -> Self {
        Self {
            plane,
            latest: None,
            tare: Vector2::zeros(),
        }
    }

    /// The world's reading `f_e` (the section plane's `[depth, lateral]`, N), taken at
    /// `measured`.
    pub fn push(&mut self, f_e: Vector2<f64>, measured: Instant) {
        self.latest = Some((f_e, measured));
    }

    fn raw(&self) -> Result<(Vector2<f64>, Instant), ForceError> {
        let (f, t) = self
            .latest
            .ok_or(ForceError::NoReading("the simulated sensor"))?;
        if f.iter().all(|x| x.is_finite()) {
            Ok((f, t))
        } else {
            Err(ForceError::NotFinite {
                what: "the simulated sensor's reading",
            })
        }
    }
}

impl ForceSource for SimulatedForce {
    fn name(&self) -> &'static str {
        "simulated"
    }

    fn read(&mut self, arm: &ArmReading) -> Result<ForceReading, ForceError> {
        let (f, measured) = self.raw()?;
        let task = f - self.tare;
        Ok(ForceReading {
            base_n: self.plane.vector_to_base(&task),
            task_n: task,
            measured,
            skew_s: seconds_between(measured, arm.received),
        })
    }

    fn tare(&mut self, _arm: &ArmReading) -> Result<(), ForceError> {
        self.tare = self.raw()?.0;
        Ok(())
    }
}
