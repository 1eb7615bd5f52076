//! Cross-validation interface for the default arm's dynamics.
//!
//! Reads JSON Lines `{"q": [4], "qd": [4]}` on standard input and writes one line
//! `{"M": [[4] x 4], "c": [4], "g": [4]}` per input: the inertia matrix `M(q)`, the Coriolis
//! and centrifugal torques `C(q, qd) qd` and the gravity torques `G(q)` of (57). A line that
//! does not parse, or whose terms overflow, is answered `{"error": "..."}` and the next line
//! is read: every line gets one answer, and no number is ever printed as `null`.
//!
//! ```text
//! cargo run -p msp-plant --example dynamics -- [--gravity] [--describe]
//! ```
//!
//! `--gravity` uses the vertical-plane arm (gravity `(9.81, 0)` m/s^2 in the base frame,
//! along the insertion axis) instead of the default horizontal one, so `g` is not zero.
//! `--describe` prints the arm's parameters as one JSON object and exits: per link its
//! length, mass, centre of mass along the link and inertia about the centre of mass, and the
//! gravity vector in the base frame (`q = 0` stretches the arm along the base x axis; each
//! joint sits at the end of the previous link; the end is the tip of the last link).

use std::error::Error;
use std::io::{BufRead, Write};

use msp_plant::{Arm4, ArmConfig};
use msp_types::Dynamics;
use nalgebra::Vector4;
use serde::{Deserialize, Serialize};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct State {
    q: [f64; 4],
    qd: [f64; 4],
}

#[derive(Serialize)]
struct Terms {
    #[serde(rename = "M")]
    m: [[f64; 4]; 4],
    c: [f64; 4],
    g: [f64; 4],
}

#[derive(Serialize)]
struct Failure {
    error: String,
}

/// The terms at one input line's state, or why not.
fn answer(arm: &Arm4, n: usize, line: &str) -> Result<Terms, String> {
    let s: State = serde_json::from_str(line).map_err(|e| format!("input line {n}: {e}"))?;
    let q = Vector4::from(s.q);
    let qd = Vector4::from(s.qd);
    let m = arm.mass_matrix(&q);
    let c = arm.coriolis_torque(&q, &qd);
    let g = arm.gravity(&q);
    if m.iter()
        .chain(c.iter())
        .chain(g.iter())
        .any(|v| !v.is_finite())
    {
        return Err(format!(
            "input line {n}: the terms overflow at this state (a velocity too large)"
        ));
    }
    Ok(Terms {
        m: core::array::from_fn(|i| core::array::from_fn(|j| m[(i, j)])),
        c: c.into(),
        g: g.into(),
    })
}

#[derive(Serialize)]
struct LinkDescription {
    length_m: f64,
    mass_kg: f64,
    com_m: f64,
    inertia_kg_m2: f64,
}

#[derive(Serialize)]
struct Description {
    joints: &'static str,
    links: Vec<LinkDescription>,
    gravity_m_s2: [f64; 3],
}

fn main() -> Result<(), Box<dyn Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    for a in &args {
        if a != "--gravity" && a != "--describe" {
            return Err(format!("unknown argument {a:?} (expected --gravity, --describe)").into());
        }
    }
    let config = if args.iter().any(|a| a == "--gravity") {
        ArmConfig::vertical()
    } else {
        ArmConfig::default()
    };
    let arm = Arm4::new(&config)?;
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    if args.iter().any(|a| a == "--describe") {
        let d = Description {
            joints: "planar revolute chain about the base z axis; joint i at the end of link i-1",
            links: arm
                .links()
                .iter()
                .map(|l| LinkDescription {
                    length_m: l.length_m,
                    mass_kg: l.mass_kg,
                    com_m: l.com_m,
                    inertia_kg_m2: l.inertia_kg_m2,
                })
                .collect(),
            gravity_m_s2: [config.gravity_m_s2[0], config.gravity_m_s2[1], 0.0],
        };
        serde_json::to_writer(&mut out, &d)?;
        writeln!(out)?;
        return Ok(());
    }
    for (n, line) in std::io::stdin().lock().lines().enumerate() {
        let line = line?;
        if line.trim().is_empty() {
            continue;
        }
        match answer(&arm, n + 1, &line) {
            Ok(terms) => serde_json::to_writer(&mut out, &terms)?,
            Err(error) => serde_json::to_writer(&mut out, &Failure { error })?,
        }
        writeln!(out)?;
    }
    out.flush()?;
    Ok(())
}
