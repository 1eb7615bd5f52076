//! The paper's claims as checks, study by study: each section of `summary.md` puts our figures
//! beside the paper's and says pass or not reached.

use super::*;

/// A bound of the paper checked on our runs.
pub(super) struct Check {
    what: String,
    paper: String,
    ours: String,
    pass: Option<bool>,
}

pub(super) fn checks_md(md: &mut String, checks: &[Check]) {
    if checks.is_empty() {
        return;
    }
    md.push_str("| paper's claim | paper | ours | |\n|---|---|---|---|\n");
    for c in checks {
        let verdict = match c.pass {
            Some(true) => "pass",
            Some(false) => "**not reached**",
            None => "no runs",
        };
        let _ = writeln!(md, "| {} | {} | {} | {verdict} |", c.what, c.paper, c.ours);
    }
    md.push('\n');
}

/// How many of `runs` failed to run or diverged ([`RunStatus::cut_short`]: no metrics).
fn failed_count(runs: &[&RunResult]) -> usize {
    runs.iter().filter(|r| r.status.cut_short()).count()
}

/// `check` with the runs that failed to run counted against it: a claim over runs of which
/// one failed is not reached (its metrics are NaN or empty, and would otherwise drop out of a
/// worst case or a range), and `ours` says how many failed.
pub(super) fn counting_failures(mut check: Check, runs: &[&RunResult]) -> Check {
    let failed = failed_count(runs);
    if failed > 0 {
        let note = format!("{failed} of {} failed to run or diverged", runs.len());
        check.ours = if check.ours == "-" {
            note
        } else {
            format!("{}; {note}", check.ours)
        };
        check.pass = Some(false);
    }
    check
}

/// The paper's bound `value < limit` on every run: the worst of the runs that ran, the share
/// within (a run that failed to run is not within), and a pass only when every run ran and
/// is within.
pub(super) fn bound(
    what: &str,
    paper: &str,
    runs: &[&RunResult],
    value: impl Fn(&RunResult) -> f64,
    limit: f64,
    unit: &str,
) -> Check {
    let ran: Vec<&RunResult> = runs
        .iter()
        .copied()
        .filter(|r| !r.status.cut_short())
        .collect();
    let worst = max(ran.iter().map(|r| value(r)));
    let within = ran.iter().filter(|r| value(r) < limit).count();
    counting_failures(
        Check {
            what: what.into(),
            paper: paper.into(),
            ours: match worst {
                Some(w) => format!("worst {w:.3} {unit}; {} within", pct(within, runs.len())),
                None => "-".into(),
            },
            pass: worst.map(|w| w < limit),
        },
        runs,
    )
}

pub(super) fn simulation(md: &mut String, runs: &[&RunResult]) {
    let scaled: Vec<&RunResult> = runs
        .iter()
        .copied()
        .filter(|r| r.spec.setting != Setting::Paper)
        .collect();
    let paper: Vec<&RunResult> = runs
        .iter()
        .copied()
        .filter(|r| r.spec.setting == Setting::Paper)
        .collect();
    let mut checks = vec![
        bound(
            "target error after exploration, every initial error (scaled and paper-lambda settings)",
            "< 1 mm (Fig. 9)",
            &scaled,
            |r| r.final_target_error_mm,
            1.0,
            "mm",
        ),
        bound(
            "peak contact force, MSP + impedance",
            "< 10 N (Fig. 13)",
            &msp_imp(&scaled),
            |r| r.peak_force_n,
            10.0,
            "N",
        ),
        bound(
            "tool end reaches the target: |X - B| at the end",
            "< 0.5 mm (Fig. 14)",
            &scaled,
            |r| r.final_position_error_mm,
            0.5,
            "mm",
        ),
        bound(
            "jump of the target X_e at one exploration",
            "< 1 mm (Fig. 14)",
            &scaled,
            |r| r.max_target_jump_mm,
            1.0,
            "mm",
        ),
        bound(
            "jump of the target X_e at one exploration after the first (the first camera frame moves it by the initial error)",
            "< 1 mm (Fig. 14)",
            &scaled,
            |r| r.max_target_jump_after_first_mm,
            1.0,
            "mm",
        ),
        bound(
            "step of the command X_c between 0.1 ms samples (the robot's motion: Fig. 14's abrupt displacement)",
            "< 1 mm (Fig. 14)",
            &scaled,
            |r| r.command_max_jump_mm,
            1.0,
            "mm",
        ),
        counting_failures(
            Check {
                what: "released and retracted after Finish (out of contact 0.3 s later)".into(),
                paper: "-".into(),
                ours: {
                    let done: Vec<_> = scaled.iter().filter_map(|r| r.released).collect();
                    let out = done.iter().filter(|r| **r).count();
                    let worst = scaled
                        .iter()
                        .filter_map(|r| r.release_peak_force_n)
                        .fold(0.0, f64::max);
                    format!(
                        "{out}/{} released; largest force while releasing {worst:.2} N",
                        done.len()
                    )
                },
                pass: {
                    let done: Vec<_> = scaled.iter().filter_map(|r| r.released).collect();
                    (!done.is_empty()).then(|| done.iter().all(|r| *r))
                },
            },
            &scaled,
        ),
        bound(
            "tracking of the command, |X_c - X| (ours; the inner loop)",
            "-",
            &scaled,
            |r| r.tracking_max_mm,
            0.5,
            "mm",
        ),
    ];
    if !paper.is_empty() {
        checks.push(bound(
            "target error, the paper's own 5.1.1 values",
            "< 1 mm",
            &paper,
            |r| r.final_target_error_mm,
            1.0,
            "mm",
        ));
        checks.push(bound(
            "peak contact force, the paper's own 5.1.1 values",
            "< 10 N",
            &paper,
            |r| r.peak_force_n,
            10.0,
            "N",
        ));
    }
    checks_md(md, &checks);
    let missed: Vec<&&RunResult> = scaled.iter().filter(|r| !r.success).collect();
    let seated_late = missed
        .iter()
        .filter(|r| r.seated_at_s.is_some() && r.time_to_finish_s.is_none())
        .count();
    if !missed.is_empty() {
        let _ = writeln!(
            md,
            "Of the {} runs (scaled and paper-lambda settings) without success, {seated_late} \
             timed out after the plant's ground truth had seated them: the decision had not \
             yet said Finish when the run's {} s ended.\n",
            missed.len(),
            fmt(max(scaled.iter().map(|r| r.spec.duration_s)), 1),
        );
    }
    if !paper.is_empty() {
        md.push_str(
            "With the printed `M_d = 1e-7` the model (61) passes every change of the measured \
             force straight into the command's acceleration, which the sliding mode feeds \
             forward; at the 1 us step the tool chatters in contact. The rows at the paper's \
             own values are shown as measured (see docs/equations.md).\n\n",
        );
    }
    confusion_md(
        md,
        &confusion_of(runs),
        "86 decisions, 6 Finish and 80 Unfinish, Fig. 12",
    );
}

/// The platform conditions 5.2 names: (A, f) = (1, 1), (2, 1), (3, 1), (1, 5).
pub(super) const PAPER_CONDITIONS: [(f64, f64); 4] =
    [(1.0, 1.0), (2.0, 1.0), (3.0, 1.0), (1.0, 5.0)];

pub(super) fn dynamic_checks(runs: &[&RunResult], which: &str) -> Vec<Check> {
    let means: Vec<f64> = runs.iter().filter_map(|r| r.mean_contact_force_n).collect();
    let lo = means.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = means.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let per_collision: Vec<f64> = runs
        .iter()
        .flat_map(|r| r.collision_means_n.iter().copied())
        .collect();
    let (c_lo, c_hi) = (
        per_collision.iter().copied().fold(f64::INFINITY, f64::min),
        per_collision
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max),
    );
    vec![
        counting_failures(
            Check {
                what: format!(
                    "mean force per collision ({which}; Fig. 19's measure, beside the strict peak \
                 below; bound: at most 10 N)"
                ),
                paper: "5-10 N (Fig. 19)".into(),
                ours: if per_collision.is_empty() {
                    "-".into()
                } else {
                    format!(
                        "{c_lo:.2} to {c_hi:.2} N over {} collisions",
                        per_collision.len()
                    )
                },
                pass: (!per_collision.is_empty()).then_some(c_hi <= 10.0),
            },
            runs,
        ),
        counting_failures(
            Check {
                what: format!("mean contact force per insertion ({which}; bound: at most 10 N)"),
                paper: "5-10 N (Fig. 19)".into(),
                ours: if means.is_empty() {
                    "-".into()
                } else {
                    format!("{lo:.2} to {hi:.2} N")
                },
                pass: (!means.is_empty()).then_some(hi <= 10.0),
            },
            runs,
        ),
        bound(
            &format!("collisions per insertion ({which})"),
            "<= 15 (Fig. 19)",
            runs,
            |r| f64::from(r.collisions),
            15.5,
            "",
        ),
        bound(
            &format!("peak contact force ({which})"),
            "< 10 N",
            runs,
            |r| r.peak_force_n,
            10.0,
            "N",
        ),
    ]
}

pub(super) fn dynamic(md: &mut String, runs: &[&RunResult]) {
    let named: Vec<&RunResult> = runs
        .iter()
        .copied()
        .filter(|r| {
            PAPER_CONDITIONS
                .iter()
                .any(|&(a, f)| r.spec.amplitude_mm == a && r.spec.frequency_hz == f)
        })
        .collect();
    let mut checks = dynamic_checks(&named, "the four conditions 5.2 names");
    checks.extend(dynamic_checks(runs, "the whole grid, A 1-3 mm x f 1-5 Hz"));
    let cells = grid_cells(runs);
    checks.extend(cell_checks(&cells));
    checks_md(md, &checks);
    cells_md(md, &cells);
    confusion_md(
        md,
        &confusion_of(runs),
        "55 decisions per workpiece, Fig. 18",
    );
}

/// Peak platform speed `2 pi A f` up to which a cell of the grid counts as slow, mm/s: there
/// the strategy must succeed in at least [`SLOW_CELL_SUCCESS`] of the runs, beyond it (up to
/// 94 mm/s, where an impact the approach does not match alone exceeds `F_max`) in at least
/// [`FAST_CELL_SUCCESS`].
pub(super) const SLOW_CELL_SPEED_MM_S: f64 = 40.0;
/// Least success rate on every slow cell.
pub(super) const SLOW_CELL_SUCCESS: f64 = 0.95;
/// Least success rate on every fast cell.
pub(super) const FAST_CELL_SUCCESS: f64 = 0.80;

/// One cell `(A, f)` of the platform's grid, both workpieces pooled.
pub(super) struct Cell<'a> {
    amplitude_mm: f64,
    frequency_hz: f64,
    runs: Vec<&'a RunResult>,
}

impl Cell<'_> {
    /// The platform's peak speed `2 pi A f`, mm/s.
    fn speed_mm_s(&self) -> f64 {
        core::f64::consts::TAU * self.amplitude_mm * self.frequency_hz
    }

    /// The force of an impact at the platform's peak speed that the approach does not match,
    /// `v sqrt(k M_d)` on the cell's contact and impedance (the first run's setting), N.
    fn impact_bound_n(&self) -> Option<f64> {
        let s = crate::setting::ControlSetting::of_run(&self.runs.first()?.spec);
        Some(self.speed_mm_s() * 1e-3 * (s.contact_stiffness_n_m * s.impedance.m_d[0]).sqrt())
    }

    fn successes(&self) -> usize {
        self.runs.iter().filter(|r| r.success).count()
    }
}

/// The runs of MSP + impedance on a moving platform, by cell, ascending in `A` then `f`.
pub(super) fn grid_cells<'a>(runs: &[&'a RunResult]) -> Vec<Cell<'a>> {
    let mut cells: Vec<Cell<'a>> = Vec::new();
    for r in runs
        .iter()
        .copied()
        .filter(|r| r.spec.method == Method::MspImpedance && r.spec.amplitude_mm > 0.0)
    {
        let (a, f) = (r.spec.amplitude_mm, r.spec.frequency_hz);
        match cells
            .iter_mut()
            .find(|c| c.amplitude_mm == a && c.frequency_hz == f)
        {
            Some(c) => c.runs.push(r),
            None => cells.push(Cell {
                amplitude_mm: a,
                frequency_hz: f,
                runs: vec![r],
            }),
        }
    }
    cells.sort_by(|x, y| {
        (x.amplitude_mm, x.frequency_hz)
            .partial_cmp(&(y.amplitude_mm, y.frequency_hz))
            .unwrap_or(core::cmp::Ordering::Equal)
    });
    cells
}

/// Every slow cell at least [`SLOW_CELL_SUCCESS`], every fast one at least
/// [`FAST_CELL_SUCCESS`]; each check names its worst cell.
pub(super) fn cell_checks(cells: &[Cell]) -> Vec<Check> {
    let mut checks = Vec::new();
    for (slow, least, label) in [
        (true, SLOW_CELL_SUCCESS, "at most"),
        (false, FAST_CELL_SUCCESS, "above"),
    ] {
        let of: Vec<&Cell> = cells
            .iter()
            .filter(|c| (c.speed_mm_s() <= SLOW_CELL_SPEED_MM_S) == slow)
            .collect();
        let worst = of.iter().min_by(|x, y| {
            let rate = |c: &Cell| c.successes() as f64 / c.runs.len().max(1) as f64;
            rate(x).total_cmp(&rate(y))
        });
        checks.push(Check {
            what: format!(
                "success on every cell whose peak platform speed 2 pi A f is {label} \
                 {SLOW_CELL_SPEED_MM_S} mm/s ({} cells)",
                of.len()
            ),
            paper: format!("at least {:.0} % (ours: issue 11)", 100.0 * least),
            ours: match worst {
                Some(c) => format!(
                    "worst {} at A {} mm, f {} Hz",
                    pct(c.successes(), c.runs.len()),
                    c.amplitude_mm,
                    c.frequency_hz
                ),
                None => "-".into(),
            },
            pass: worst.map(|c| c.successes() as f64 >= least * c.runs.len() as f64 - 1e-9),
        });
    }
    checks
}

/// Each cell's success beside its platform speed and the unmatched impact bound.
pub(super) fn cells_md(md: &mut String, cells: &[Cell]) {
    if cells.is_empty() {
        return;
    }
    md.push_str(
        "Each cell of the grid (both workpieces), MSP + impedance, beside the platform's peak \
         speed and the force an impact at that speed would add if the approach did not match \
         the object's motion (`v sqrt(k M_d)` on the cell's contact and impedance):\n\n\
         | A (mm) | f (Hz) | peak speed (mm/s) | unmatched impact (N) | runs | success | peak \
         force (max, N) | collisions (max) |\n|---|---|---|---|---|---|---|---|\n",
    );
    for c in cells {
        let _ = writeln!(
            md,
            "| {} | {} | {:.1} | {} | {} | {} | {} | {} |",
            c.amplitude_mm,
            c.frequency_hz,
            c.speed_mm_s(),
            fmt(c.impact_bound_n(), 2),
            c.runs.len(),
            pct(c.successes(), c.runs.len()),
            fmt(max(c.runs.iter().map(|r| r.peak_force_n)), 2),
            c.runs.iter().map(|r| r.collisions).max().unwrap_or(0),
        );
    }
    md.push('\n');
}

pub(super) fn ur3_dynamic(md: &mut String, runs: &[&RunResult]) {
    md.push_str(
        "The paper's arm and the experiment's settings (5.2.1) in simulation: the CB3 UR3 \
         (servoj every 8 ms) and a UR3e (every 2 ms), the strategy and the pliability model at \
         that period sending `X_c` to the arm's servoj model (gain 2000, lookahead 0.03 s), \
         the F/T sensor at 1 kHz with 1 ms of latency, a 3e3 N/m contact chain inside the \
         force loop's stable region through servoj (docs/equations.md).\n\n",
    );
    checks_md(md, &dynamic_checks(runs, "the four conditions 5.2 names"));
    for wp in [1u8, 2] {
        let of_wp: Vec<&RunResult> = runs
            .iter()
            .copied()
            .filter(|r| u8::from(r.spec.workpiece) == wp)
            .collect();
        if !of_wp.is_empty() {
            let _ = writeln!(md, "Workpiece {wp}:\n");
            confusion_md(
                md,
                &confusion_of(&of_wp),
                &format!("55 decisions, Fig. 18{}", if wp == 1 { "a" } else { "b" }),
            );
        }
    }
}

pub(super) fn comparison(md: &mut String, runs: &[&RunResult]) {
    let by = |m: Method| -> Vec<&RunResult> {
        runs.iter()
            .copied()
            .filter(|r| r.spec.method == m)
            .collect()
    };
    let peak = |m: Method| median(by(m).iter().map(|r| r.peak_force_n));
    let cols = |m: Method| mean(by(m).iter().map(|r| f64::from(r.collisions)));
    let peaks = |m: Method| mean(by(m).iter().map(|r| f64::from(r.force_peaks)));
    let (pi, pr, pv, ps) = (
        peak(Method::MspImpedance),
        peak(Method::MspRigid),
        peak(Method::VariableImpedance),
        peak(Method::Spiral),
    );
    let lowest = match (pi, pr, pv, ps) {
        (Some(i), Some(r), Some(v), Some(s)) => Some(i < r && i < v && i < s),
        _ => None,
    };
    let rigid_highest_msp = match (pi, pr, pv, ps) {
        (Some(i), Some(r), Some(v), Some(s)) => Some(r > i && r > v && r > s),
        _ => None,
    };
    let fewer = match (cols(Method::MspImpedance), cols(Method::VariableImpedance)) {
        (Some(i), Some(v)) => Some(i <= v),
        _ => None,
    };
    let fewer_peaks = match (
        peaks(Method::MspImpedance),
        peaks(Method::VariableImpedance),
    ) {
        (Some(i), Some(v)) => Some(i < v),
        _ => None,
    };
    md.push_str("Median peak contact force and mean collisions per method. An MSP run ends at its \
        Finish; variable impedance and spiral search, which do not decide here, run the whole \
        duration, so their windows are longer.\n\n| method | median peak force (N) | mean collisions | mean force peaks | success | ground truth seated |\n|---|---|---|---|---|---|\n");
    for m in Method::ALL {
        let g = by(m);
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} |",
            m.label(),
            fmt(peak(m), 2),
            fmt(cols(m), 1),
            fmt(peaks(m), 1),
            pct(g.iter().filter(|r| r.success).count(), g.len()),
            pct(
                g.iter().filter(|r| r.seated_at_s.is_some()).count(),
                g.len()
            ),
        );
    }
    md.push('\n');
    let checks: Vec<Check> = [
        Check {
            what: "MSP + impedance has the lowest contact force".into(),
            paper: "blue lowest (Fig. 20)".into(),
            ours: format!(
                "{} vs {} / {} / {} N",
                fmt(pi, 2),
                fmt(pr, 2),
                fmt(pv, 2),
                fmt(ps, 2)
            ),
            pass: lowest,
        },
        Check {
            what: "MSP without impedance has the highest contact force".into(),
            paper: "orange highest (Fig. 20)".into(),
            ours: format!(
                "{} vs {} / {} / {} N",
                fmt(pr, 2),
                fmt(pi, 2),
                fmt(pv, 2),
                fmt(ps, 2)
            ),
            pass: rigid_highest_msp,
        },
        Check {
            what: "MSP + impedance collides no more often than variable impedance (contact \
                       onsets above 2 N; a contact held throughout counts once)"
                .into(),
            paper: "green has multiple peaks (Fig. 20)".into(),
            ours: format!(
                "{} vs {}",
                fmt(cols(Method::MspImpedance), 1),
                fmt(cols(Method::VariableImpedance), 1)
            ),
            pass: fewer,
        },
        Check {
            what: "MSP + impedance shows fewer force peaks than variable impedance (peaks \
                       above 2 N, 1 N prominence)"
                .into(),
            paper: "green has multiple peaks, blue none (Fig. 20)".into(),
            ours: format!(
                "{} vs {}",
                fmt(peaks(Method::MspImpedance), 1),
                fmt(peaks(Method::VariableImpedance), 1)
            ),
            pass: fewer_peaks,
        },
    ]
    .into_iter()
    // A method's run that failed to run leaves its median unknown: no comparison is met.
    .map(|c| counting_failures(c, runs))
    .collect();
    checks_md(md, &checks);
}

/// Median peak forces closer than this (relative) count as equal in the tuning rule: the
/// tolerance within which the convergence study calls two forces the same
/// (`crate::convergence::Tolerance`).
pub const TUNING_FORCE_TOLERANCE: f64 = 0.1;

/// The tuning rule, the same for every method: over the values tried for the method's knob
/// (on the tuning seeds), the highest success rate; then the highest rate of ground-truth
/// seated runs (for a method that cannot decide); then the lower median peak force, unless
/// the two lie within [`TUNING_FORCE_TOLERANCE`] of each other, where the shorter median time
/// to Finish decides (a method that never decides: the lower peak force). Values are taken in
/// ascending order, each against the best so far.
pub fn tuning_choice(runs: &[&RunResult], method: Method) -> Option<f64> {
    struct Score {
        success: usize,
        seated: usize,
        peak_n: f64,
        finish_s: f64,
    }
    let better = |a: &Score, b: &Score| -> bool {
        if (a.success, a.seated) != (b.success, b.seated) {
            return (a.success, a.seated) > (b.success, b.seated);
        }
        let close = (a.peak_n - b.peak_n).abs() <= TUNING_FORCE_TOLERANCE * a.peak_n.min(b.peak_n);
        if close && a.finish_s != b.finish_s {
            a.finish_s < b.finish_s
        } else {
            a.peak_n < b.peak_n
        }
    };
    let mut best: Option<(f64, Score)> = None;
    for (value, g) in tuning_groups(runs, method) {
        let n = g.len().max(1);
        let score = Score {
            success: g.iter().filter(|r| r.success).count() * 1000 / n,
            seated: g.iter().filter(|r| r.seated_at_s.is_some()).count() * 1000 / n,
            peak_n: median(g.iter().map(|r| r.peak_force_n)).unwrap_or(f64::INFINITY),
            finish_s: median(g.iter().filter_map(|r| r.time_to_finish_s)).unwrap_or(f64::INFINITY),
        };
        if best.as_ref().is_none_or(|(_, b)| better(&score, b)) {
            best = Some((value, score));
        }
    }
    best.map(|b| b.0)
}

/// A method's tuning runs grouped by the value of its knob, ascending.
pub(super) fn tuning_groups<'a>(
    runs: &[&'a RunResult],
    method: Method,
) -> Vec<(f64, Vec<&'a RunResult>)> {
    let mut out: Vec<(f64, Vec<&RunResult>)> = Vec::new();
    for r in runs.iter().filter(|r| r.spec.method == method) {
        let Some(v) = r.spec.tuned().get(method.knob()) else {
            continue;
        };
        match out.iter_mut().find(|(x, _)| *x == v) {
            Some((_, g)) => g.push(r),
            None => out.push((v, vec![r])),
        }
    }
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    out
}

pub(super) fn tuning(md: &mut String, runs: &[&RunResult]) {
    md.push_str(
        "Each method has one parameter, tuned by one rule on seeds no other study uses (the \
         `tune-*` scenarios; seeds derive from the scenario name): over the values tried, the \
         highest success rate, then the highest rate of ground-truth seated runs (for a method \
         that cannot decide), then the lowest median peak force, where peak forces within 10 % \
         of each other (the convergence study's tolerance) count as equal and the shorter \
         median time to Finish decides. The chosen values are the defaults every other study \
         runs (`Method::tuned`).\n\n",
    );
    md.push_str("| method | parameter | value | runs | success | seated | median peak force (N) | median time to Finish (s) | |\n|---|---|---|---|---|---|---|---|---|\n");
    let mut checks = Vec::new();
    for m in Method::ALL {
        let groups = tuning_groups(runs, m);
        if groups.is_empty() {
            continue;
        }
        let chosen = tuning_choice(runs, m);
        for (v, g) in &groups {
            let _ = writeln!(
                md,
                "| {} | `{}` | {v} | {} | {} | {} | {} | {} | {} |",
                m.label(),
                m.knob(),
                g.len(),
                pct(g.iter().filter(|r| r.success).count(), g.len()),
                pct(
                    g.iter().filter(|r| r.seated_at_s.is_some()).count(),
                    g.len()
                ),
                fmt(median(g.iter().map(|r| r.peak_force_n)), 2),
                fmt(median(g.iter().filter_map(|r| r.time_to_finish_s)), 2),
                if Some(*v) == chosen { "chosen" } else { "" },
            );
        }
        let default = m.tuned().get(m.knob());
        checks.push(Check {
            what: format!(
                "{}: the default `{}` is the tuned value",
                m.label(),
                m.knob()
            ),
            paper: "-".into(),
            ours: format!("default {}, chosen {}", fmt(default, 3), fmt(chosen, 3)),
            pass: chosen.map(|c| Some(c) == default),
        });
    }
    md.push('\n');
    checks_md(md, &checks);
}

pub(super) fn ablation(md: &mut String, runs: &[&RunResult]) {
    let pick = |scenario: &str, keep: &dyn Fn(&RunSpec) -> bool| -> Vec<&RunResult> {
        runs.iter()
            .copied()
            .filter(|r| r.spec.scenario.contains(scenario) && keep(&r.spec))
            .collect()
    };
    let e = |g: &[&RunResult]| median(g.iter().map(|r| r.final_target_error_mm));
    let a = |g: &[&RunResult]| median(g.iter().filter_map(|r| r.angle_error_deg));
    let d = |g: &[&RunResult]| median(g.iter().filter_map(|r| r.depth_error_mm));
    let better = |x: Option<f64>, y: Option<f64>| match (x, y) {
        (Some(x), Some(y)) => Some(x <= y),
        _ => None,
    };
    let mut checks = Vec::new();
    // One switch at a time, the other pooled over on and off.
    for (name, on_of) in [
        ("MAC", (|s: &RunSpec| s.mac) as fn(&RunSpec) -> bool),
        ("ITC", |s: &RunSpec| s.itc),
    ] {
        let with = pick("corrections", &|s| on_of(s));
        let without = pick("corrections", &|s| !on_of(s));
        let both: Vec<&RunResult> = with.iter().chain(&without).copied().collect();
        checks.push(counting_failures(
            Check {
                what: format!("{name} improves the target estimate"),
                paper: "both improve accuracy (5.1.2)".into(),
                ours: format!(
                    "median final target error {} mm on, {} mm off",
                    fmt(e(&with), 3),
                    fmt(e(&without), 3)
                ),
                pass: better(e(&with), e(&without)),
            },
            &both,
        ));
        checks.push(counting_failures(
            Check {
                what: format!("{name} improves the shape"),
                paper: "Fig. 10 (MAC)".into(),
                ours: format!(
                    "median angle error {} deg on, {} off; depth error {} mm on, {} off",
                    fmt(a(&with), 2),
                    fmt(a(&without), 2),
                    fmt(d(&with), 2),
                    fmt(d(&without), 2)
                ),
                pass: match (better(a(&with), a(&without)), better(d(&with), d(&without))) {
                    (Some(x), Some(y)) => Some(x && y),
                    _ => None,
                },
            },
            &both,
        ));
    }
    checks_md(md, &checks);
    md.push_str("Estimator variants (no paper claim; median final target error):\n\n| variant | median final target error (mm) | success |\n|---|---|---|\n");
    for (label, g) in [
        (
            "(11) as printed",
            pick("weighting", &|s| {
                s.weighting == crate::spec::Weighting::AsPrinted
            }),
        ),
        (
            "Bayesian product",
            pick("weighting", &|s| {
                s.weighting == crate::spec::Weighting::Product
            }),
        ),
        (
            "HMC",
            pick("sampler", &|s| s.sampler == crate::spec::Sampler::Hmc),
        ),
        (
            "exact sampling",
            pick("sampler", &|s| s.sampler == crate::spec::Sampler::Exact),
        ),
    ] {
        if g.is_empty() {
            continue;
        }
        let _ = writeln!(
            md,
            "| {label} | {} | {} |",
            fmt(e(&g), 3),
            pct(g.iter().filter(|r| r.success).count(), g.len())
        );
    }
    md.push('\n');
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::tuning_run;

    #[test]
    fn the_tuning_rule_ranks_success_then_seated_then_the_lower_peak() {
        let m = Method::MspImpedance;
        let runs = [
            // 20: one success of two; 30: two of two but high peaks; 45: two of two, low peaks.
            tuning_run(m, 20.0, true, true, 6.0),
            tuning_run(m, 20.0, false, true, 6.0),
            tuning_run(m, 30.0, true, true, 9.0),
            tuning_run(m, 30.0, true, true, 9.5),
            tuning_run(m, 45.0, true, true, 7.0),
            tuning_run(m, 45.0, true, true, 7.5),
        ];
        let refs: Vec<&RunResult> = runs.iter().collect();
        assert_eq!(tuning_choice(&refs, m), Some(45.0));
        // Without successes the seated rate decides.
        let none = [
            tuning_run(m, 20.0, false, false, 5.0),
            tuning_run(m, 30.0, false, true, 50.0),
        ];
        let refs: Vec<&RunResult> = none.iter().collect();
        assert_eq!(tuning_choice(&refs, m), Some(30.0));
        // Another method's runs do not count.
        assert_eq!(tuning_choice(&refs, Method::Spiral), None);
        // Peak forces within 10 %: the faster Finish decides; beyond it, the lower force.
        let mut close = [
            tuning_run(m, 20.0, true, true, 8.5),
            tuning_run(m, 60.0, true, true, 8.6),
        ];
        close[0].time_to_finish_s = Some(2.0);
        close[1].time_to_finish_s = Some(1.5);
        let refs: Vec<&RunResult> = close.iter().collect();
        assert_eq!(tuning_choice(&refs, m), Some(60.0));
        close[1].peak_force_n = 9.5;
        let refs: Vec<&RunResult> = close.iter().collect();
        assert_eq!(tuning_choice(&refs, m), Some(20.0));
        // A method that never decides: within the tolerance, still the lower force.
        let undecided = [
            tuning_run(m, 1.0, false, true, 8.6),
            tuning_run(m, 10.0, false, true, 8.5),
        ];
        let refs: Vec<&RunResult> = undecided.iter().collect();
        assert_eq!(tuning_choice(&refs, m), Some(10.0));
    }

    #[test]
    fn a_failed_run_leaves_the_comparison_and_the_ablation_checks_unmet() {
        // Two runs per method that ran (MSP + impedance lowest), then one that failed.
        let ran = |method: Method, peak: f64| {
            let spec = RunSpec {
                study: Study::Comparison,
                method,
                ..RunSpec::default()
            };
            let mut r = crate::runner::failed_for_tests(&spec);
            r.status = crate::runner::RunStatus::Finished;
            r.peak_force_n = peak;
            r.collisions = 1;
            r
        };
        let mut runs: Vec<RunResult> = Method::ALL
            .into_iter()
            .flat_map(|m| {
                let peak = if m == Method::MspImpedance { 7.0 } else { 12.0 };
                [ran(m, peak), ran(m, peak)]
            })
            .collect();
        let verdicts = |runs: &[RunResult]| {
            let refs: Vec<&RunResult> = runs.iter().collect();
            let mut md = String::new();
            comparison(&mut md, &refs);
            md
        };
        let md = verdicts(&runs);
        assert!(
            md.contains("| MSP + impedance has the lowest contact force |"),
            "{md}"
        );
        assert!(!md.contains("failed to run"), "{md}");
        runs.push(crate::runner::failed_for_tests(&RunSpec {
            study: Study::Comparison,
            method: Method::Spiral,
            ..RunSpec::default()
        }));
        let md = verdicts(&runs);
        let lowest = md
            .lines()
            .find(|l| l.starts_with("| MSP + impedance has the lowest contact force"))
            .unwrap();
        assert!(
            lowest.contains("1 of 9 failed to run") && lowest.contains("**not reached**"),
            "{lowest}"
        );
        // The ablation: one failed run among the corrections' rows.
        let corr = |mac: bool, failed: bool| {
            let spec = RunSpec {
                scenario: "ablation-corrections".into(),
                study: Study::Ablation,
                mac,
                ..RunSpec::default()
            };
            let mut r = crate::runner::failed_for_tests(&spec);
            if !failed {
                r.status = crate::runner::RunStatus::Finished;
                r.final_target_error_mm = if mac { 0.01 } else { 0.02 };
            }
            r
        };
        let ab = [corr(true, false), corr(false, false), corr(false, true)];
        let refs: Vec<&RunResult> = ab.iter().collect();
        let mut md = String::new();
        ablation(&mut md, &refs);
        let mac = md
            .lines()
            .find(|l| l.starts_with("| MAC improves the target estimate"))
            .unwrap();
        assert!(
            mac.contains("1 of 3 failed to run") && mac.contains("**not reached**"),
            "{mac}"
        );
    }

    #[test]
    fn grid_cells_are_judged_by_their_platform_speed() {
        let run = |a: f64, f: f64, success: bool| {
            let spec = RunSpec {
                study: Study::Dynamic,
                amplitude_mm: a,
                frequency_hz: f,
                ..RunSpec::default()
            };
            let mut r = crate::runner::failed_for_tests(&spec);
            r.success = success;
            r.peak_force_n = 8.0;
            r
        };
        // 1 mm at 5 Hz (31 mm/s) is slow; 3 mm at 5 Hz (94 mm/s) fast.
        let mut runs = vec![run(1.0, 5.0, true); 19];
        runs.push(run(1.0, 5.0, false));
        runs.extend(vec![run(3.0, 5.0, true); 4]);
        runs.push(run(3.0, 5.0, false));
        let refs: Vec<&RunResult> = runs.iter().collect();
        let cells = grid_cells(&refs);
        assert_eq!(cells.len(), 2);
        assert!((cells[0].speed_mm_s() - 31.42).abs() < 0.01);
        // The impact bound on the scaled setting's 2e4 N/m and M_d = 0.2: v sqrt(4000).
        let bound = cells[1].impact_bound_n().unwrap();
        assert!((bound - 0.09425 * 4000f64.sqrt()).abs() < 1e-3, "{bound}");
        // 19 of 20 on the slow cell is exactly 95 %: pass; 4 of 5 on the fast one is 80 %.
        let checks = cell_checks(&cells);
        assert_eq!(
            checks.iter().map(|c| c.pass).collect::<Vec<_>>(),
            [Some(true); 2]
        );
        // One more failure on each: both fail, naming the worst cell.
        runs.push(run(1.0, 5.0, false));
        runs.push(run(3.0, 5.0, false));
        let refs: Vec<&RunResult> = runs.iter().collect();
        let checks = cell_checks(&grid_cells(&refs));
        assert_eq!(
            checks.iter().map(|c| c.pass).collect::<Vec<_>>(),
            [Some(false); 2]
        );
        assert!(
            checks[1].ours.contains("A 3 mm, f 5 Hz"),
            "{}",
            checks[1].ours
        );
        let mut md = String::new();
        cells_md(&mut md, &grid_cells(&refs));
        assert_eq!(md.lines().filter(|l| l.starts_with("| 1 | 5 |")).count(), 1);
    }

    #[test]
    fn a_bound_reports_the_worst_and_the_share_within() {
        let m = Method::MspImpedance;
        let runs = [
            tuning_run(m, 20.0, true, true, 6.0),
            tuning_run(m, 20.0, true, true, 11.0),
        ];
        let refs: Vec<&RunResult> = runs.iter().collect();
        let c = bound("peak", "< 10 N", &refs, |r| r.peak_force_n, 10.0, "N");
        assert_eq!(c.pass, Some(false));
        assert!(
            c.ours.contains("worst 11.000 N") && c.ours.contains("1/2"),
            "{}",
            c.ours
        );
        let ok = bound("peak", "< 12 N", &refs, |r| r.peak_force_n, 12.0, "N");
        assert_eq!(ok.pass, Some(true));
        assert_eq!(
            bound("none", "-", &[], |r| r.peak_force_n, 1.0, "").pass,
            None
        );
    }

    /// A finished run of the static study at `peak` N, the other metrics well within.
    fn static_run(peak: f64) -> RunResult {
        let mut r = tuning_run(Method::MspImpedance, 60.0, true, true, peak);
        r.spec.study = Study::Simulation;
        r.final_target_error_mm = 0.05;
        r.final_position_error_mm = 0.05;
        r.max_target_jump_mm = 0.5;
        r.max_target_jump_after_first_mm = 0.2;
        r.command_max_jump_mm = 0.01;
        r.tracking_max_mm = 0.1;
        r.mean_contact_force_n = Some(7.0);
        r.collisions = 1;
        r.collision_means_n = vec![7.0];
        r.released = Some(true);
        r
    }

    #[test]
    fn a_bound_is_met_only_when_every_run_ran_within_it() {
        let passing = [static_run(6.0), static_run(9.0)];
        let refs: Vec<&RunResult> = passing.iter().collect();
        let c = bound("peak", "< 10 N", &refs, |r| r.peak_force_n, 10.0, "N");
        assert_eq!(c.pass, Some(true));
        assert!(
            c.ours.contains("worst 9.000 N") && c.ours.contains("2/2"),
            "{}",
            c.ours
        );
        assert!(!c.ours.contains("failed"), "{}", c.ours);
        // One run over the limit.
        let over = [static_run(6.0), static_run(10.5)];
        let refs: Vec<&RunResult> = over.iter().collect();
        let c = bound("peak", "< 10 N", &refs, |r| r.peak_force_n, 10.0, "N");
        assert_eq!(c.pass, Some(false));
        assert!(
            c.ours.contains("worst 10.500 N") && c.ours.contains("1/2"),
            "{}",
            c.ours
        );
        // One run that failed to run: its NaN drops out of the worst case, but it is not
        // within, and the bound is not met.
        let failed = crate::runner::failed_for_tests(&passing[0].spec);
        assert!(failed.peak_force_n.is_nan());
        let with_failed = [static_run(6.0), static_run(9.0), failed.clone()];
        let refs: Vec<&RunResult> = with_failed.iter().collect();
        let c = bound("peak", "< 10 N", &refs, |r| r.peak_force_n, 10.0, "N");
        assert_eq!(c.pass, Some(false));
        assert!(
            c.ours.contains("worst 9.000 N")
                && c.ours.contains("2/3")
                && c.ours.contains("1 of 3 failed to run"),
            "{}",
            c.ours
        );
        // A metric a failed run leaves at 0 (not NaN) does not count it within either.
        let c = bound("jump", "< 1 mm", &refs, |r| r.max_target_jump_mm, 1.0, "mm");
        assert_eq!(failed.max_target_jump_mm, 0.0);
        assert_eq!(c.pass, Some(false));
        assert!(c.ours.contains("2/3"), "{}", c.ours);
        // Every run failed: not "no runs", but not reached.
        let all_failed = [failed.clone(), failed];
        let refs: Vec<&RunResult> = all_failed.iter().collect();
        let c = bound("peak", "< 10 N", &refs, |r| r.peak_force_n, 10.0, "N");
        assert_eq!(c.pass, Some(false));
        assert_eq!(c.ours, "2 of 2 failed to run or diverged");
    }

    #[test]
    fn the_study_checks_count_a_failed_run_as_not_met() {
        let verdicts = |checks: &[Check]| checks.iter().map(|c| c.pass).collect::<Vec<_>>();
        let dynamic = |r: RunResult| {
            let mut r = r;
            r.spec.study = Study::Dynamic;
            r.spec.amplitude_mm = 1.0;
            r
        };
        let passing: Vec<RunResult> = [6.0, 9.0].map(|p| dynamic(static_run(p))).into();
        let refs: Vec<&RunResult> = passing.iter().collect();
        assert_eq!(verdicts(&dynamic_checks(&refs, "grid")), [Some(true); 4]);
        // One run over the peak force: only the peak's check fails.
        let mut over = passing.clone();
        over[1].peak_force_n = 10.5;
        let refs: Vec<&RunResult> = over.iter().collect();
        assert_eq!(
            verdicts(&dynamic_checks(&refs, "grid")),
            [Some(true), Some(true), Some(true), Some(false)]
        );
        // A run that failed to run: every check fails and says so.
        let mut with_failed = passing.clone();
        with_failed.push(crate::runner::failed_for_tests(&passing[0].spec));
        let refs: Vec<&RunResult> = with_failed.iter().collect();
        let checks = dynamic_checks(&refs, "grid");
        assert_eq!(verdicts(&checks), [Some(false); 4]);
        assert!(
            checks
                .iter()
                .all(|c| c.ours.contains("1 of 3 failed to run"))
        );

        // The static study's section: every row passes, then a failed run turns each bound
        // of the scaled setting to "not reached".
        let section = |runs: &[RunResult]| {
            let refs: Vec<&RunResult> = runs.iter().collect();
            let mut md = String::new();
            simulation(&mut md, &refs);
            md
        };
        let ok = section(&[static_run(6.0), static_run(9.0)]);
        assert!(!ok.contains("not reached"), "{ok}");
        let over = section(&[static_run(6.0), static_run(10.5)]);
        let rows = |md: &str| md.lines().filter(|l| l.contains("**not reached**")).count();
        assert_eq!(rows(&over), 1, "{over}");
        assert!(over.contains("worst 10.500 N"), "{over}");
        let failed = crate::runner::failed_for_tests(&static_run(6.0).spec);
        let md = section(&[static_run(6.0), static_run(9.0), failed]);
        assert_eq!(rows(&md), 8, "{md}");
        assert!(md.contains("1 of 3 failed to run"), "{md}");
    }
}
