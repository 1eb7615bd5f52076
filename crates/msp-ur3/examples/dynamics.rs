//! Cross-validation interface for the UR3's dynamics, in the form of msp-plant's example.
//!
//! Reads JSON Lines `{"q": [6], "qd": [6]}` on standard input and writes one line
//! `{"M": [[6] x 6], "c": [6], "g": [6]}` per input: the inertia matrix `M(q)`, the Coriolis
//! and centrifugal torques `C(q, qd) qd` and the gravity torques `G(q)` of (57) (no
//! friction). A line that cannot be read gives `{"error": "..."}` and the next is read.
//!
//! ```text
//! cargo run -p msp-ur3 --example dynamics -- [--preset cb3|ur3e] [--describe]
//! ```
//!
//! `--describe` prints the model as one JSON object and exits: the standard DH table (`d_m`,
//! `a_m`, `alpha_rad` per joint), per link its mass, centre of mass and 3x3 inertia tensor
//! about the centre of mass, both in that link's DH frame (the frame after joint i's
//! `Rz(q) Tz(d) Tx(a) Rx(alpha)`), the joints' armature (on the diagonal of `M`) and the
//! gravity vector in the base frame.

use std::error::Error;
use std::io::{BufRead, Write};

use msp_ur3::{Joints, UrDynamics};
use serde::{Deserialize, Serialize};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct State {
    q: [f64; 6],
    qd: [f64; 6],
}

#[derive(Serialize)]
struct Terms {
    #[serde(rename = "M")]
    m: [[f64; 6]; 6],
    c: [f64; 6],
    g: [f64; 6],
}

#[derive(Serialize)]
struct Failure {
    error: String,
}

#[derive(Serialize)]
struct JointDescription {
    d_m: f64,
    a_m: f64,
    alpha_rad: f64,
}

#[derive(Serialize)]
struct LinkDescription {
    mass_kg: f64,
    com_m: [f64; 3],
    inertia_kg_m2: [[f64; 3]; 3],
}

#[derive(Serialize)]
struct Description {
    frames: &'static str,
    joints: Vec<JointDescription>,
    links: Vec<LinkDescription>,
    armature_kg_m2: [f64; 6],
    gravity_m_s2: [f64; 3],
}

fn answer(arm: &UrDynamics, line: &str) -> Result<Terms, String> {
    let s: State = serde_json::from_str(line).map_err(|e| e.to_string())?;
    if let Some(v) = s.q.iter().chain(&s.qd).find(|v| !v.is_finite()) {
        return Err(format!("q and qd must be finite, got {v}"));
    }
    let (q, qd) = (Joints::from(s.q), Joints::from(s.qd));
    let m = arm.mass_matrix(&q);
    let c = arm.coriolis_matrix(&q, &qd) * qd;
    let g = arm.gravity(&q);
    // JSON has no NaN or infinity (serde_json would print `null`): an overflowing state is an
    // error line, never a number that is not one.
    if m.iter()
        .chain(c.iter())
        .chain(g.iter())
        .any(|v| !v.is_finite())
    {
        return Err("the terms overflow at this state (a velocity too large)".into());
    }
    Ok(Terms {
        m: core::array::from_fn(|i| core::array::from_fn(|j| m[(i, j)])),
        c: c.into(),
        g: g.into(),
    })
}

fn main() -> Result<(), Box<dyn Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut arm = UrDynamics::ur3_cb3();
    let mut describe = false;
    let mut rest = args.iter();
    while let Some(a) = rest.next() {
        match a.as_str() {
            "--describe" => describe = true,
            "--preset" => match rest.next().map(String::as_str) {
                Some("cb3") => arm = UrDynamics::ur3_cb3(),
                Some("ur3e") => arm = UrDynamics::ur3e(),
                other => return Err(format!("--preset takes cb3 or ur3e, got {other:?}").into()),
            },
            other => {
                return Err(format!(
                    "unknown argument {other:?} (usage: [--preset cb3|ur3e] [--describe])"
                )
                .into());
            }
        }
    }
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    if describe {
        let d = Description {
            frames: "controller base frame; link i fixed in DH frame i, A_i = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i)",
            joints: arm
                .kinematics()
                .joints
                .iter()
                .map(|j| JointDescription {
                    d_m: j.d,
                    a_m: j.a,
                    alpha_rad: j.alpha,
                })
                .collect(),
            links: arm
                .links()
                .iter()
                .map(|l| LinkDescription {
                    mass_kg: l.mass_kg,
                    com_m: l.com_m,
                    inertia_kg_m2: l.inertia_kg_m2,
                })
                .collect(),
            armature_kg_m2: arm.armature_kg_m2(),
            gravity_m_s2: arm.gravity_m_s2(),
        };
        serde_json::to_writer(&mut out, &d)?;
        writeln!(out)?;
        return Ok(());
    }
    for line in std::io::stdin().lock().lines() {
        let line = line?;
        if line.trim().is_empty() {
            continue;
        }
        match answer(&arm, &line) {
            Ok(t) => serde_json::to_writer(&mut out, &t)?,
            Err(error) => serde_json::to_writer(&mut out, &Failure { error })?,
        }
        writeln!(out)?;
    }
    out.flush()?;
    Ok(())
}
