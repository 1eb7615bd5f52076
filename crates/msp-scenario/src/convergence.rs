//! The convergence study: the same runs at two plant steps, compared scenario by scenario.
//!
//! A speed-up of the plant step must change no conclusion. [`compare`] pairs the runs of two
//! batches by scenario and index (the same spec and seed, only the plant step differs) and
//! reports, per scenario, the success count, the false Finishes, the median peak and mean
//! contact force and the median final target error of each; [`Tolerance`] says how far they
//! may differ, and a scenario outside it is named in [`Convergence::diverging`].

use std::collections::BTreeMap;
use std::fmt::Write as _;

use crate::runner::RunResult;

/// How far the two batches may differ for a scenario to count as converged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerance {
    /// Success count, as a fraction of the scenario's runs.
    pub success_fraction: f64,
    /// Median peak force, relative to the finer step's.
    pub peak_force_relative: f64,
    /// Median mean contact force, relative.
    pub mean_force_relative: f64,
    /// Median final target error, mm (absolute: the errors are near zero).
    pub target_error_mm: f64,
}

impl Default for Tolerance {
    /// 10 % of the runs' successes (one run in ten may flip on a chaotic contact), 10 % of the
    /// forces, 0.1 mm of target error; false Finishes must agree exactly.
    fn default() -> Self {
        Self {
            success_fraction: 0.1,
            peak_force_relative: 0.1,
            mean_force_relative: 0.1,
            target_error_mm: 0.1,
        }
    }
}

/// One scenario's figures in one batch.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Figures {
    /// Runs paired.
    pub runs: usize,
    /// Successes.
    pub successes: usize,
    /// False Finishes.
    pub false_finishes: usize,
    /// Median peak contact force, N.
    pub peak_force_n: f64,
    /// Median mean contact force, N (NaN when no run touched).
    pub mean_force_n: f64,
    /// Median final target error, mm.
    pub target_error_mm: f64,
}

/// One scenario in both batches.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// The scenario.
    pub scenario: String,
    /// The coarser batch (the chosen step).
    pub coarse: Figures,
    /// The finer batch (half the step).
    pub fine: Figures,
    /// Whether it lies inside the tolerance.
    pub converged: bool,
}

/// The comparison of two batches.
#[derive(Debug, Clone, PartialEq)]
pub struct Convergence {
    /// One row per scenario, in name order.
    pub rows: Vec<Row>,
    /// Runs of either batch without a partner in the other (they are left out).
    pub unpaired: usize,
}

impl Convergence {
    /// The scenarios outside the tolerance.
    pub fn diverging(&self) -> Vec<&str> {
        self.rows
            .iter()
            .filter(|r| !r.converged)
            .map(|r| r.scenario.as_str())
            .collect()
    }

    /// The comparison as a markdown table.
    pub fn table(&self) -> String {
        let mut s = String::from(
            "| scenario | runs | success | false Finish | peak force (median, N) | mean force (median, N) | final target error (median, mm) | converged |\n|---|---|---|---|---|---|---|---|\n",
        );
        for r in &self.rows {
            let (a, b) = (&r.coarse, &r.fine);
            let _ = writeln!(
                s,
                "| {} | {} | {} / {} | {} / {} | {:.2} / {:.2} | {:.2} / {:.2} | {:.3} / {:.3} | {} |",
                r.scenario,
                a.runs,
                a.successes,
                b.successes,
                a.false_finishes,
                b.false_finishes,
                a.peak_force_n,
                b.peak_force_n,
                a.mean_force_n,
                b.mean_force_n,
                a.target_error_mm,
                b.target_error_mm,
                if r.converged { "yes" } else { "**no**" }
            );
        }
        if self.unpaired > 0 {
            let _ = writeln!(
                s,
                "\n{} runs without a partner were left out.",
                self.unpaired
            );
        }
        s
    }
}

/// The median of the finite values (NaN when there are none).
fn median(v: Vec<f64>) -> f64 {
    crate::metrics::median(v).unwrap_or(f64::NAN)
}

fn figures(runs: &[&RunResult]) -> Figures {
    Figures {
        runs: runs.len(),
        successes: runs.iter().filter(|r| r.success).count(),
        false_finishes: runs.iter().filter(|r| r.false_finish).count(),
        peak_force_n: median(runs.iter().map(|r| r.peak_force_n).collect()),
        mean_force_n: median(
            runs.iter()
                .map(|r| r.mean_contact_force_n.unwrap_or(f64::NAN))
                .collect(),
        ),
        target_error_mm: median(runs.iter().map(|r| r.final_target_error_mm).collect()),
    }
}

/// Whether `a` and `b` agree within `relative` of the larger (both NaN agree).
fn close(a: f64, b: f64, relative: f64) -> bool {
    (a.is_nan() && b.is_nan()) || (a - b).abs() <= relative * a.abs().max(b.abs())
}

/// Pairs `coarse` and `fine` by scenario and index and compares each scenario.
pub fn compare(coarse: &[RunResult], fine: &[RunResult], tolerance: &Tolerance) -> Convergence {
    let key = |r: &RunResult| (r.spec.scenario.clone(), r.spec.index);
    let fine_by: BTreeMap<_, &RunResult> = fine.iter().map(|r| (key(r), r)).collect();
    let mut groups: BTreeMap<String, (Vec<&RunResult>, Vec<&RunResult>)> = BTreeMap::new();
    let mut paired = 0;
    for r in coarse {
        if let Some(f) = fine_by.get(&key(r)) {
            let g = groups.entry(r.spec.scenario.clone()).or_default();
            g.0.push(r);
            g.1.push(f);
            paired += 1;
        }
    }
    let rows = groups
        .into_iter()
        .map(|(scenario, (a, b))| {
            let (coarse, fine) = (figures(&a), figures(&b));
            let t = tolerance;
            let flips = coarse.successes.abs_diff(fine.successes) as f64;
            let converged = flips <= (t.success_fraction * coarse.runs as f64).max(1.0)
                && coarse.false_finishes == fine.false_finishes
                && close(
                    coarse.peak_force_n,
                    fine.peak_force_n,
                    t.peak_force_relative,
                )
                && close(
                    coarse.mean_force_n,
                    fine.mean_force_n,
                    t.mean_force_relative,
                )
                && ((coarse.target_error_mm - fine.target_error_mm).abs() <= t.target_error_mm
                    || (coarse.target_error_mm.is_nan() && fine.target_error_mm.is_nan()));
            Row {
                scenario,
                coarse,
                fine,
                converged,
            }
        })
        .collect();
    Convergence {
        rows,
        unpaired: coarse.len() + fine.len() - 2 * paired,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::runner::RunStatus;
    use crate::spec::RunSpec;

    fn result(scenario: &str, index: u32, success: bool, peak: f64, error: f64) -> RunResult {
        let mut r = crate::runner::failed_for_tests(&RunSpec {
            scenario: scenario.into(),
            index,
            ..RunSpec::default()
        });
        r.status = RunStatus::Finished;
        r.success = success;
        r.peak_force_n = peak;
        r.mean_contact_force_n = Some(peak / 2.0);
        r.final_target_error_mm = error;
        r
    }

    #[test]
    fn identical_batches_converge_and_a_changed_scenario_is_named() {
        let a: Vec<_> = (0..10)
            .map(|i| result("s", i, i % 3 != 0, 6.0 + f64::from(i) * 0.1, 0.01))
            .chain((0..4).map(|i| result("t", i, true, 6.0, 0.01)))
            .collect();
        let same = compare(&a, &a, &Tolerance::default());
        assert!(same.diverging().is_empty());
        assert_eq!(same.rows.len(), 2);
        assert_eq!(same.rows[0].coarse, same.rows[0].fine);
        assert_eq!(same.unpaired, 0);
        // Half the forces in "t" and one extra run: "t" diverges, "s" does not.
        let mut b = a.clone();
        for r in b.iter_mut().filter(|r| r.spec.scenario == "t") {
            r.peak_force_n *= 0.5;
        }
        b.push(result("u", 0, true, 1.0, 0.0));
        let c = compare(&a, &b, &Tolerance::default());
        assert_eq!(c.diverging(), vec!["t"]);
        assert_eq!(c.unpaired, 1);
        assert!(c.table().contains("| t | 4 |"), "{}", c.table());
        assert!(c.table().contains("**no**"));
        // One success flipped in ten is inside; three are not.
        let mut d = a.clone();
        d[1].success = false;
        assert!(
            compare(&a, &d, &Tolerance::default())
                .diverging()
                .is_empty()
        );
        d[2].success = false;
        d[4].success = false;
        assert_eq!(
            compare(&a, &d, &Tolerance::default()).diverging(),
            vec!["s"]
        );
        // A false Finish must agree exactly.
        let mut e = a.clone();
        e[0].false_finish = true;
        assert_eq!(
            compare(&a, &e, &Tolerance::default()).diverging(),
            vec!["s"]
        );
    }

    #[test]
    fn the_median_skips_non_finite_values() {
        assert_eq!(median(vec![3.0, f64::NAN, 1.0, 2.0]), 2.0);
        assert_eq!(median(vec![4.0, 1.0, 2.0, 3.0]), 2.5);
        assert!(median(vec![f64::NAN]).is_nan());
    }
}
