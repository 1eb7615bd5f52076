//! The method comparison of Fig. 20 as a test, on seeds of its own (neither the tuning nor
//! the matrix's evaluation seeds): under the same platform motion, MSP + impedance finishes
//! with the lowest contact force; MSP without the impedance model pushes far harder; variable
//! impedance has no decision at all, and the spiral's hole detection (a drop past the first
//! contact) never fires in the tapered hole, so neither decides Finish.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use msp_scenario::{Method, RunResult, RunSpec, Study, run_many};

fn runs() -> Vec<RunResult> {
    let mut specs = Vec::new();
    for (m, method) in Method::ALL.into_iter().enumerate() {
        for k in 0..3u32 {
            specs.push(RunSpec {
                scenario: format!("fig20-test-{m}"),
                study: Study::Comparison,
                index: k,
                seed: 77_000 + u64::from(k),
                method,
                amplitude_mm: 1.0,
                frequency_hz: 1.0,
                initial_error_mm: 3.0,
                ..RunSpec::default()
            });
        }
    }
    run_many(&specs, 2, &|_| {})
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

#[test]
fn fig20_ordering_on_held_out_seeds() {
    let results = runs();
    let of =
        |m: Method| -> Vec<&RunResult> { results.iter().filter(|r| r.spec.method == m).collect() };
    let peak = |m: Method| median(of(m).iter().map(|r| r.peak_force_n).collect());
    for r in &results {
        eprintln!(
            "{}: success {}, seated {:?}, peak {:.2} N, collisions {}",
            r.spec.method.label(),
            r.success,
            r.seated_at_s,
            r.peak_force_n,
            r.collisions
        );
        assert!(!r.false_finish, "no false Finish: {:?}", r.spec);
    }
    // The paper's method finishes every run, under F_max.
    assert!(of(Method::MspImpedance).iter().all(|r| r.success));
    let (imp, rigid, vi, spiral) = (
        peak(Method::MspImpedance),
        peak(Method::MspRigid),
        peak(Method::VariableImpedance),
        peak(Method::Spiral),
    );
    // Blue lowest, orange highest (Fig. 20): the impedance model is what keeps the force low.
    assert!(imp < vi && imp <= spiral, "{imp} vs {vi} / {spiral}");
    // Without it the push breaks F_max, with it the force stays below (on the 2e4 N/m chain
    // of the scaled setting the excess is about the chain's stiffness times the overshoot:
    // 1.4x here and 1.6x in the matrix at the rigid method's tuned 60 mm/s; 10x on the
    // ideal-sensor rows' 1e5 N/m).
    assert!(
        rigid > 10.0 && imp < 10.0 && rigid > imp,
        "{rigid} vs {imp}"
    );
    // Variable impedance shows no fewer force peaks (Fig. 20's "multiple peaks"; with the
    // guarded approach both methods meet the hole at their contact speed once, so the counts
    // are now about equal: docs/equations.md).
    let peaks =
        |m: Method| -> f64 { of(m).iter().map(|r| f64::from(r.force_peaks)).sum::<f64>() / 3.0 };
    assert!(
        peaks(Method::MspImpedance) <= peaks(Method::VariableImpedance),
        "{} vs {}",
        peaks(Method::MspImpedance),
        peaks(Method::VariableImpedance)
    );
    // Neither baseline decides here (see above).
    for m in [Method::VariableImpedance, Method::Spiral] {
        assert!(of(m).iter().all(|r| r.time_to_finish_s.is_none()), "{m:?}");
    }
}
