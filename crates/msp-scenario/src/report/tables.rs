//! The report's tables: the headline (one row per study), the per-condition tables of every
//! study, and the decisions against the ground truth (the confusion matrices of Figs. 12 and 18).

use super::*;

pub(super) fn axis(a: ErrorAxis) -> &'static str {
    match a {
        ErrorAxis::Lateral => "lateral",
        ErrorAxis::Depth => "depth",
    }
}

pub(super) fn setting(s: Setting) -> &'static str {
    match s {
        Setting::Scaled => "scaled",
        Setting::Paper => "paper (5.1.1)",
        Setting::PaperLambda => "paper lambda",
    }
}

/// The fields that describe a grid point, as `(name, value)` in a fixed order.
pub(super) fn condition(s: &RunSpec) -> Vec<(&'static str, String)> {
    vec![
        ("method", s.method.label().to_owned()),
        ("setting", setting(s.setting).to_owned()),
        (
            "robot",
            match s.robot {
                crate::spec::RobotKind::Planar => "planar arm",
                crate::spec::RobotKind::Ur3Cb3 => "UR3 CB3 (8 ms)",
                crate::spec::RobotKind::Ur3e => "UR3e (2 ms)",
            }
            .to_owned(),
        ),
        ("workpiece", u8::from(s.workpiece).to_string()),
        (
            "error",
            format!("{:+} mm {}", s.initial_error_mm, axis(s.error_axis)),
        ),
        (
            "A, f",
            format!("{} mm, {} Hz", s.amplitude_mm, s.frequency_hz),
        ),
        (
            "camera model",
            match s.camera {
                crate::spec::CameraKind::Features => "features + noise (2)".to_owned(),
                crate::spec::CameraKind::Depth => format!(
                    "depth camera at {} mm, {} mm noise at 1 m, fitted; Sigma {}",
                    s.camera_distance_mm
                        .unwrap_or(crate::spec::DEFAULT_CAMERA_DISTANCE_MM),
                    s.depth_noise_mm
                        .unwrap_or(crate::spec::DEFAULT_DEPTH_NOISE_MM),
                    match s.vision_sigma {
                        crate::spec::VisionSigma::Image => "from the image",
                        crate::spec::VisionSigma::Constant => "constant (10)",
                    }
                ),
            },
        ),
        ("MAC, ITC", format!("{}, {}", on(s.mac), on(s.itc))),
        ("motion observed first", on(s.observe_motion).to_owned()),
        ("fault", s.fault.label().to_owned()),
        (
            "inner loop's M-bar",
            match s.inertia {
                crate::spec::Inertia::Model => "arm model's M(q)",
                crate::spec::Inertia::Paper => "(69) as printed",
            }
            .to_owned(),
        ),
        (
            "corrections on",
            match s.placement {
                crate::spec::Placement::Target => "target",
                crate::spec::Placement::Prior => "prior (44) as printed",
            }
            .to_owned(),
        ),
        (
            "uncertainty",
            match s.uncertainty {
                crate::spec::Uncertainty::Rigid => "rigid",
                crate::spec::Uncertainty::PerCorner => "per corner (6) as printed",
            }
            .to_owned(),
        ),
        (
            "start",
            match s.start {
                crate::spec::Start::EstimatedAxis => "estimated axis",
                crate::spec::Start::TrueAxis => "true axis",
            }
            .to_owned(),
        ),
        (
            "weighting",
            match s.weighting {
                crate::spec::Weighting::AsPrinted => "(11) as printed",
                crate::spec::Weighting::Product => "product",
            }
            .to_owned(),
        ),
        ("sampler", format!("{:?}", s.sampler).to_lowercase()),
        (
            "period",
            s.control_period_ms
                .map_or_else(|| "the setting's".to_owned(), |ms| format!("{ms} ms")),
        ),
        (
            "contact",
            s.contact_stiffness_n_m
                .map_or_else(|| "the setting's".to_owned(), |k| format!("{k:e} N/m")),
        ),
        (
            "M_d, B_d, lambda",
            format!(
                "{}, {}, {}",
                s.impedance_m_d
                    .map_or_else(|| "the setting's".to_owned(), |m| format!("{m:e} kg")),
                s.impedance_b_d
                    .map_or_else(|| "the setting's".to_owned(), |b| format!("{b} N s/m")),
                s.lambda
                    .map_or_else(|| "the setting's".to_owned(), |l| format!("{l} 1/s"))
            ),
        ),
        ("duration", format!("{} s", s.duration_s)),
        ("tuned", {
            let t = s.tuned();
            format!(
                "approach {} mm/s, VI rate {} 1/s, pitch {} mm",
                t.approach_speed_mm_s, t.vi_rate_per_s, t.spiral_pitch_mm
            )
        }),
        (
            "camera",
            match s.camera {
                // The depth camera's errors are its image's: the feature noise is unused.
                crate::spec::CameraKind::Depth => format!(
                    "its image's errors, {:.0} % lost, standoff {} mm",
                    100.0 * s.vision_dropout,
                    s.standoff_mm
                ),
                crate::spec::CameraKind::Features => format!(
                    "{} mm, {:.0} % lost, standoff {} mm",
                    s.vision_noise_mm,
                    100.0 * s.vision_dropout,
                    s.standoff_mm
                ),
            },
        ),
        (
            "F/T",
            format!(
                "{} N noise, {} N bias{}",
                s.ft_noise_n,
                s.ft_bias_n,
                match (s.ft_rate_hz, s.ft_latency_ms) {
                    (None, None) => String::new(),
                    (r, l) => format!(
                        ", {} Hz, {} ms",
                        r.map_or_else(|| "setting's".to_owned(), |r| r.to_string()),
                        l.map_or_else(|| "setting's".to_owned(), |l| l.to_string())
                    ),
                }
            ),
        ),
    ]
}

pub(super) fn on(b: bool) -> &'static str {
    if b { "on" } else { "off" }
}

/// Runs grouped by grid point (scenario and condition), in canonical order.
pub(super) fn groups<'a>(runs: &[&'a RunResult]) -> Vec<(String, Vec<&'a RunResult>)> {
    // Only the fields that vary within these runs are shown.
    let all: Vec<Vec<(&str, String)>> = runs.iter().map(|r| condition(&r.spec)).collect();
    let varying: Vec<bool> = (0..all.first().map_or(0, Vec::len))
        .map(|i| all.iter().any(|c| c[i].1 != all[0][i].1))
        .collect();
    let mut out: Vec<(String, Vec<&RunResult>)> = Vec::new();
    for (r, c) in runs.iter().zip(&all) {
        let mut label: Vec<String> = c
            .iter()
            .zip(&varying)
            .filter(|(_, v)| **v)
            .map(|((k, v), _)| format!("{k}: {v}"))
            .collect();
        if label.is_empty() {
            label.push(r.spec.scenario.clone());
        }
        let label = format!("`{}` {}", r.spec.scenario, label.join("; "));
        match out.iter_mut().find(|(l, _)| *l == label) {
            Some((_, v)) => v.push(r),
            None => out.push((label, vec![r])),
        }
    }
    out
}

pub(super) fn table(md: &mut String, runs: &[&RunResult]) {
    md.push_str(
        "| condition | runs | success | false Finish | time to Finish (mean, s) | final target error (median / max, mm) | peak force (max, N) | mean contact force (N) | collisions (mean / max) | tracking error (max, mm) | explorations (mean) | failed or diverged |\n",
    );
    md.push_str("|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for (label, g) in groups(runs) {
        let n = g.len();
        let _ = writeln!(
            md,
            "| {label} | {n} | {} | {} | {} | {} / {} | {} | {} | {} / {} | {} | {} | {} |",
            pct(g.iter().filter(|r| r.success).count(), n),
            g.iter().filter(|r| r.false_finish).count(),
            fmt(mean(g.iter().filter_map(|r| r.time_to_finish_s)), 2),
            fmt(median(g.iter().map(|r| r.final_target_error_mm)), 3),
            fmt(max(g.iter().map(|r| r.final_target_error_mm)), 3),
            fmt(max(g.iter().map(|r| r.peak_force_n)), 2),
            fmt(mean(g.iter().filter_map(|r| r.mean_contact_force_n)), 2),
            fmt(mean(g.iter().map(|r| f64::from(r.collisions))), 1),
            g.iter().map(|r| r.collisions).max().unwrap_or(0),
            fmt(max(g.iter().map(|r| r.tracking_max_mm)), 4),
            fmt(mean(g.iter().map(|r| r.explorations.len() as f64)), 1),
            g.iter().filter(|r| r.status.cut_short()).count(),
        );
    }
    md.push('\n');
}

pub(super) fn confusion_of(runs: &[&RunResult]) -> Confusion {
    runs.iter()
        .fold(Confusion::default(), |c, r| c.merged(r.confusion))
}

pub(super) fn confusion_md(md: &mut String, c: &Confusion, paper: &str) {
    let rows = c.rows();
    let _ = writeln!(
        md,
        "Decisions against the plant's ground truth at the moment of deciding ({} decisions, \
         {:.1} % agree; the paper: {paper}):\n",
        c.total(),
        100.0 * c.accuracy()
    );
    md.push_str("| decided \\ truth | finished | unfinished |\n|---|---|---|\n");
    let _ = writeln!(md, "| Finish | {} | {} |", rows[0][0], rows[0][1]);
    let _ = writeln!(md, "| Unfinish | {} | {} |\n", rows[1][0], rows[1][1]);
}

/// The headline table: one row per study.
pub fn headline(md: &mut String, results: &[RunResult]) {
    md.push_str("| study | runs | success | false Finish | time to Finish (median, s) | final target error (median, mm) | peak force, MSP + impedance, scaled setting (max, N) |\n|---|---|---|---|---|---|---|\n");
    for study in Study::ALL {
        let runs = of_study(results, study);
        if runs.is_empty() {
            continue;
        }
        let imp: Vec<&RunResult> = msp_imp(&runs)
            .into_iter()
            .filter(|r| r.spec.setting == Setting::Scaled)
            .collect();
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} |",
            study.title(),
            runs.len(),
            pct(runs.iter().filter(|r| r.success).count(), runs.len()),
            runs.iter().filter(|r| r.false_finish).count(),
            fmt(median(runs.iter().filter_map(|r| r.time_to_finish_s)), 2),
            fmt(median(runs.iter().map(|r| r.final_target_error_mm)), 3),
            fmt(max(imp.iter().map(|r| r.peak_force_n)), 2),
        );
    }
    md.push('\n');
}

/// The fault rows: per injected fault, the runs, how many decided Finish and succeeded, the
/// safety layer's stops and rejected frames, false Finishes (must be 0), the largest torque
/// sent, the largest force a command asked for, the worst peak contact force and the longest
/// time above `F_max`, the runs whose plant diverged, and the runs that failed to run (must be
/// 0).
pub(super) fn faults(md: &mut String, results: &[RunResult]) {
    let with: Vec<&RunResult> = results
        .iter()
        .filter(|r| r.spec.fault != crate::spec::Fault::None)
        .collect();
    if with.is_empty() {
        return;
    }
    md.push_str(
        "## Sensor faults (the controller's frames corrupted before the safety layer)\n\n\
         | fault | runs | Finish | success | safe stops | rejected frames | false Finish | \
         largest torque sent (N m) | largest commanded force (N) | peak contact force (max, N) | \
         time above F_max (max, ms) | fastest joint read (max, rad/s) | \
         fastest end read (max, m/s) | \
         diverged | failed to run |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    // One row per fault and inner-loop inertia: the model's rows are a variant, not more
    // runs of the default.
    let inertias = [crate::spec::Inertia::Model, crate::spec::Inertia::Paper];
    for (fault, inertia) in crate::spec::Fault::ALL
        .into_iter()
        .flat_map(|f| inertias.map(|i| (f, i)))
    {
        let g: Vec<&RunResult> = with
            .iter()
            .copied()
            .filter(|r| r.spec.fault == fault && r.spec.inertia == inertia)
            .collect();
        if g.is_empty() {
            continue;
        }
        let label = match inertia {
            crate::spec::Inertia::Model => format!("`{}`", fault.label()),
            crate::spec::Inertia::Paper => format!("`{}`, (69) as printed", fault.label()),
        };
        let count = |p: &dyn Fn(&RunResult) -> bool| g.iter().filter(|r| p(r)).count();
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            label,
            g.len(),
            count(&|r| r.time_to_finish_s.is_some()),
            pct(count(&|r| r.success), g.len()),
            count(&|r| r.safe_stop.is_some()),
            g.iter().map(|r| r.safety.rejected_frames).sum::<u64>(),
            count(&|r| r.false_finish),
            fmt(max(g.iter().map(|r| r.safety.peak_torque_n_m)), 1),
            fmt(max(g.iter().map(|r| r.peak_commanded_force_n)), 2),
            fmt(max(g.iter().map(|r| r.peak_force_n)), 2),
            fmt(max(g.iter().map(|r| 1e3 * r.time_above_f_max_s)), 1),
            fmt(max(g.iter().map(|r| r.safety.peak_joint_speed_rad_s)), 1),
            fmt(max(g.iter().map(|r| r.safety.peak_end_speed_m_s)), 2),
            count(&|r| matches!(r.status, RunStatus::Diverged(_))),
            count(&|r| matches!(r.status, RunStatus::Failed(_))),
        );
    }
    md.push('\n');
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::tuning_run;

    #[test]
    fn the_headline_counts_every_study_once() {
        let m = Method::MspImpedance;
        let mut runs = vec![tuning_run(m, 20.0, true, true, 6.0)];
        let mut dynamic = tuning_run(m, 20.0, false, true, 12.0);
        dynamic.spec.study = Study::Dynamic;
        dynamic.spec.scenario = "d".into();
        runs.push(dynamic);
        let mut md = String::new();
        headline(&mut md, &runs);
        assert!(md.contains("Tuning of each method"), "{md}");
        assert!(md.contains("1/1 (100 %"), "{md}");
        assert!(md.contains("Dynamic effects"), "{md}");
        assert!(md.contains("0/1 (0 %"), "{md}");
    }
}
