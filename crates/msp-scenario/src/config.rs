//! Scenario files: TOML that expands to runs.
//!
//! A file has an optional `[defaults]` table and a list of `[[scenario]]` tables. Every field
//! of [`RunSpec`] may be given in either, as one value or as a list; a scenario's lists expand
//! as a grid (every combination, in the order the fields are listed below), and each grid
//! point runs `seeds` times:
//!
//! ```toml
//! [defaults]
//! seeds = 4
//! duration_s = 5.0
//!
//! [[scenario]]
//! name = "simulation-lateral"
//! study = "simulation"
//! error_axis = "lateral"
//! initial_error_mm = [-0.8, -3, 0, 3, 10]
//! ```
//!
//! Fields: `name` (required, unique; not in `[defaults]`), `study` (`tuning`, `simulation`,
//! `dynamic`, `comparison`, `ablation`, `stress`; `simulation` when not given), `seeds` (runs
//! per grid point, at most 2^20 - 1), `seed` (base seed, not in `[defaults]`; by default a
//! hash of the name, so a scenario's seeds do not change when others are added or filtered
//! out; two runs of a matrix never share a seed),
//! and the grid fields `method`, `setting`, `robot` (`planar`, `ur3_cb3`, `ur3e`), `workpiece`, `initial_error_mm`, `error_axis`,
//! `amplitude_mm`, `frequency_hz`, `duration_s`, `standoff_mm`, `clear_of_occlusion`, `start`,
//! `placement`,
//! `uncertainty`, `observe_motion`, `fault`, `inertia`, `camera`, `camera_distance_mm`,
//! `depth_noise_mm`, `vision_sigma`, `mac`, `itc`, `weighting`,
//! `sampler`, `vision_noise_mm`, `vision_dropout`, `ft_noise_n`, `ft_bias_n`, and the
//! overrides of the methods' tuned parameters `approach_speed_mm_s`, `vi_rate_per_s`,
//! `spiral_pitch_mm`, and the overrides of the setting's `control_period_ms`,
//! `contact_stiffness_n_m`, `impedance_m_d`, `impedance_b_d` and `lambda`, and of the F/T sensor's
//! `ft_rate_hz` and `ft_latency_ms` (see
//! [`RunSpec`] for their meaning and units). An unknown field, a bad value or an
//! out-of-range value is an error naming the line and the field.
//!
//! A file's size is bounded before anything is expanded: a scenario of more than
//! [`MAX_SCENARIO_RUNS`] runs (grid points times seeds), or a file of more than
//! [`MAX_FILE_RUNS`], is [`ScenarioError::TooManyRuns`], naming the scenario's line, the count
//! and the cap.

use std::marker::PhantomData;

use serde::Deserialize;
use serde::de::{self, IntoDeserializer, SeqAccess, Visitor};
use toml::Spanned;

use crate::error::{Result, ScenarioError};
use crate::spec::{
    CameraKind, ErrorAxis, Fault, Inertia, Method, Placement, RobotKind, RunSpec, Sampler, Setting,
    Start, Study, Uncertainty, VisionSigma, Weighting, Workpiece,
};

/// The default matrix, as shipped (`scenarios/default.toml`).
pub const DEFAULT_MATRIX: &str = include_str!("../scenarios/default.toml");
/// The quick matrix for CI (`scenarios/quick.toml`).
pub const QUICK_MATRIX: &str = include_str!("../scenarios/quick.toml");
/// The full matrix's rows beyond the default (`scenarios/full.toml`): the full matrix is
/// [`DEFAULT_MATRIX`] and these ([`parse_files`]).
pub const FULL_MATRIX_EXTRA: &str = include_str!("../scenarios/full.toml");

/// The full matrix: the default matrix's scenarios, then the extra rows of
/// [`FULL_MATRIX_EXTRA`].
///
/// # Errors
/// As [`parse_files`].
pub fn parse_full() -> Result<Vec<Scenario>> {
    parse_files(&[
        (DEFAULT_MATRIX, "scenarios/default.toml"),
        (FULL_MATRIX_EXTRA, "scenarios/full.toml"),
    ])
}

/// Parses several scenario files (each `(text, name)`, as [`parse`]) into one matrix.
///
/// # Errors
/// As [`parse`]; [`ScenarioError::Parse`] naming the later file when a scenario's name is
/// defined in two of them.
pub fn parse_files(files: &[(&str, &str)]) -> Result<Vec<Scenario>> {
    let mut out: Vec<Scenario> = Vec::new();
    for (text, file) in files {
        for s in parse(text, file)? {
            if out.iter().any(|o| o.name == s.name) {
                return Err(ScenarioError::Parse {
                    file: (*file).to_owned(),
                    message: format!(
                        "field `name`: scenario `{}` is defined in an earlier file too",
                        s.name
                    ),
                });
            }
            out.push(s);
        }
    }
    Ok(out)
}

/// One value or a list of values.
#[derive(Debug, Clone, PartialEq)]
struct Values<T>(Vec<T>);

impl<'de, T: Deserialize<'de>> Deserialize<'de> for Values<T> {
    fn deserialize<D: de::Deserializer<'de>>(d: D) -> core::result::Result<Self, D::Error> {
        struct V<T>(PhantomData<T>);
        fn one<'de, T: Deserialize<'de>, E: de::Error>(
            d: impl de::Deserializer<'de, Error = E>,
        ) -> core::result::Result<Values<T>, E> {
            T::deserialize(d).map(|v| Values(vec![v]))
        }
        impl<'de, T: Deserialize<'de>> Visitor<'de> for V<T> {
            type Value = Values<T>;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a value or a non-empty list of values")
            }
            fn visit_bool<E: de::Error>(self, v: bool) -> core::result::Result<Values<T>, E> {
                one(v.into_deserializer())
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> core::result::Result<Values<T>, E> {
                one(v.into_deserializer())
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> core::result::Result<Values<T>, E> {
                one(v.into_deserializer())
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> core::result::Result<Values<T>, E> {
                one(v.into_deserializer())
            }
            fn visit_str<E: de::Error>(self, v: &str) -> core::result::Result<Values<T>, E> {
                one(v.into_deserializer())
            }
            fn visit_seq<A: SeqAccess<'de>>(
                self,
                mut seq: A,
            ) -> core::result::Result<Values<T>, A::Error> {
                let mut out = Vec::new();
                while let Some(v) = seq.next_element()? {
                    out.push(v);
                }
                if out.is_empty() {
                    return Err(de::Error::invalid_length(0, &self));
                }
                Ok(Values(out))
            }
        }
        d.deserialize_any(V(PhantomData))
    }
}

/// Declares the grid fields once: the TOML table, its merge with the defaults, and the
/// expansion into runs, in this order.
macro_rules! grid {
    ($($field:ident: $ty:ty $(as $wrap:ident)?),* $(,)?) => {
        /// A `[defaults]` or `[[scenario]]` table.
        #[derive(Debug, Clone, Default, Deserialize)]
        #[serde(deny_unknown_fields)]
        struct Table {
            name: Option<Spanned<String>>,
            study: Option<Spanned<Study>>,
            seeds: Option<Spanned<u32>>,
            seed: Option<Spanned<u64>>,
            $($field: Option<Spanned<Values<$ty>>>,)*
        }

        impl Table {
            /// This table's fields, the defaults' where this one has none.
            fn over(self, defaults: &Table) -> Table {
                Table {
                    name: self.name,
                    study: self.study.or_else(|| defaults.study.clone()),
                    seeds: self.seeds.or_else(|| defaults.seeds.clone()),
                    seed: self.seed,
                    $($field: self.$field.or_else(|| defaults.$field.clone()),)*
                }
            }

            /// How many grid points [`Table::points`] would make: the product of the lists'
            /// lengths, saturating (computed without expanding anything).
            fn point_count(&self) -> u128 {
                let mut n: u128 = 1;
                $(
                    if let Some(values) = &self.$field {
                        n = n.saturating_mul(values.get_ref().0.len() as u128);
                    }
                )*
                n
            }

            /// The grid points: every combination of the listed values, the first field
            /// varying slowest.
            fn points(&self, base: &RunSpec) -> Vec<(RunSpec, Vec<(&'static str, usize)>)> {
                let mut points = vec![(base.clone(), Vec::new())];
                $(
                    if let Some(values) = &self.$field {
                        let span = values.span().start;
                        points = points
                            .into_iter()
                            .flat_map(|(spec, spans)| {
                                values.get_ref().0.iter().map(move |v| {
                                    let mut s = spec.clone();
                                    s.$field = $($wrap)?(v.clone());
                                    let mut spans = spans.clone();
                                    spans.push((stringify!($field), span));
                                    (s, spans)
                                }).collect::<Vec<_>>()
                            })
                            .collect();
                    }
                )*
                points
            }
        }
    };
}

grid! {
    method: Method,
    setting: Setting,
    robot: RobotKind,
    workpiece: Workpiece,
    error_axis: ErrorAxis,
    initial_error_mm: f64,
    amplitude_mm: f64,
    frequency_hz: f64,
    duration_s: f64,
    standoff_mm: f64,
    clear_of_occlusion: bool,
    start: Start,
    placement: Placement,
    uncertainty: Uncertainty,
    observe_motion: bool,
    fault: Fault,
    inertia: Inertia,
    camera: CameraKind,
    camera_distance_mm: f64 as Some,
    depth_noise_mm: f64 as Some,
    vision_sigma: VisionSigma,
    mac: bool,
    itc: bool,
    weighting: Weighting,
    sampler: Sampler,
    vision_noise_mm: f64,
    vision_dropout: f64,
    ft_noise_n: f64,
    ft_bias_n: f64,
    approach_speed_mm_s: f64 as Some,
    vi_rate_per_s: f64 as Some,
    spiral_pitch_mm: f64 as Some,
    control_period_ms: f64 as Some,
    contact_stiffness_n_m: f64 as Some,
    impedance_m_d: f64 as Some,
    impedance_b_d: f64 as Some,
    lambda: f64 as Some,
    ft_rate_hz: f64 as Some,
    ft_latency_ms: f64 as Some,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    #[serde(default)]
    defaults: Option<Table>,
    #[serde(default)]
    scenario: Vec<Spanned<Table>>,
}

/// One scenario of a file: its name, study and runs.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Its name.
    pub name: String,
    /// Its study.
    pub study: Study,
    /// Its runs (grid points times seeds), `index` 0, 1, ...
    pub runs: Vec<RunSpec>,
}

/// The 1-based line of byte offset `at` in `text`.
fn line_of(text: &str, at: usize) -> usize {
    text.as_bytes()[..at.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// Most seeds per grid point (the replica index must stay below the grid point's stride).
pub const MAX_SEEDS: u32 = (1 << 20) - 1;

/// Most runs one scenario may expand to (its grid points times its seeds). The default
/// matrix's largest scenario has a few hundred runs; a scenario beyond this is refused with
/// [`ScenarioError::TooManyRuns`] before its grid is expanded (a small file of long lists
/// would otherwise ask for gigabytes).
pub const MAX_SCENARIO_RUNS: u64 = 100_000;

/// Most runs a whole file (or a selection of it, `--seeds` included) may expand to: about
/// 800 times the default matrix's 1267, refused like [`MAX_SCENARIO_RUNS`] before expansion.
pub const MAX_FILE_RUNS: u64 = 1_000_000;

/// The seed of replica `replica` of grid point `point`: the same whatever the number of
/// seeds per point, so `--seeds` only adds or drops replicas.
fn seed_of(base: u64, point: usize, replica: u32) -> u64 {
    base.wrapping_add((point as u64) << 20)
        .wrapping_add(u64::from(replica))
}

/// FNV-1a of the name: a scenario's base seed when the file gives none.
fn name_seed(name: &str) -> u64 {
    name.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    }) >> 16
}

/// Parses a scenario file (`file` names it in errors) and expands every scenario.
///
/// # Errors
/// [`ScenarioError::Parse`] naming the line and the field: TOML syntax, an unknown field, a
/// value of the wrong type or out of range, a missing or repeated name.
/// [`ScenarioError::TooManyRuns`] naming the scenario's line: a scenario of more than
/// [`MAX_SCENARIO_RUNS`] runs, or a file of more than [`MAX_FILE_RUNS`], counted before
/// anything is expanded.
pub fn parse(text: &str, file: &str) -> Result<Vec<Scenario>> {
    let parse_error = |message: String| ScenarioError::Parse {
        file: file.to_owned(),
        message,
    };
    let parsed: File = toml::from_str(text).map_err(|e| {
        // The line, and its text, which names the field.
        let line = e.span().map(|s| {
            let n = line_of(text, s.start);
            let source = text.lines().nth(n - 1).unwrap_or("").trim();
            format!("line {n} (`{source}`): ")
        });
        parse_error(format!("{}{}", line.unwrap_or_default(), e.message()))
    })?;
    let defaults = parsed.defaults.unwrap_or_default();
    for (field, span) in [
        ("name", defaults.name.as_ref().map(|n| n.span().start)),
        ("seed", defaults.seed.as_ref().map(|n| n.span().start)),
    ] {
        if let Some(at) = span {
            return Err(parse_error(format!(
                "line {}: field `{field}` belongs to a [[scenario]], not to [defaults]",
                line_of(text, at)
            )));
        }
    }
    let mut out: Vec<Scenario> = Vec::new();
    let mut file_runs: u128 = 0;
    for table in parsed.scenario {
        let at = line_of(text, table.span().start);
        let table = table.into_inner().over(&defaults);
        let Some(name) = table.name.clone() else {
            return Err(parse_error(format!(
                "line {at}: [[scenario]] without a `name`"
            )));
        };
        let name_line = line_of(text, name.span().start);
        let name = name.into_inner();
        if out.iter().any(|s| s.name == name) {
            return Err(parse_error(format!(
                "line {name_line}: field `name`: scenario `{name}` is defined twice"
            )));
        }
        let study = table
            .study
            .as_ref()
            .map_or(Study::Simulation, |s| *s.get_ref());
        let seeds = table.seeds.as_ref().map_or(1, |s| *s.get_ref());
        if seeds == 0 || seeds > MAX_SEEDS {
            let line = table
                .seeds
                .as_ref()
                .map_or(at, |s| line_of(text, s.span().start));
            return Err(parse_error(format!(
                "line {line}: field `seeds`: must be in 1..={MAX_SEEDS}"
            )));
        }
        // The run count first, from the lists' lengths: a huge grid is refused before any
        // of it is built.
        let runs = table.point_count().saturating_mul(u128::from(seeds));
        file_runs = file_runs.saturating_add(runs);
        for (what, count, cap) in [
            (
                "its grid points times its seeds make",
                runs,
                MAX_SCENARIO_RUNS,
            ),
            ("the file's runs up to it number", file_runs, MAX_FILE_RUNS),
        ] {
            if count > u128::from(cap) {
                return Err(ScenarioError::TooManyRuns {
                    file: file.to_owned(),
                    line: at,
                    scenario: name.clone(),
                    what,
                    runs: count,
                    cap,
                });
            }
        }
        let base_seed = table
            .seed
            .as_ref()
            .map_or_else(|| name_seed(&name), |s| *s.get_ref());
        let base = RunSpec {
            scenario: name.clone(),
            study,
            ..RunSpec::default()
        };
        let mut runs = Vec::new();
        for (p, (point, spans)) in table.points(&base).into_iter().enumerate() {
            if let Err(ScenarioError::Invalid {
                field, value, rule, ..
            }) = point.validate()
            {
                let line = spans
                    .iter()
                    .find(|(f, _)| *f == field)
                    .map_or(at, |(_, s)| line_of(text, *s));
                return Err(parse_error(format!(
                    "line {line}: field `{field}` of scenario `{name}`: {value} is invalid, must be {rule}"
                )));
            }
            for replica in 0..seeds {
                let index = runs.len() as u32;
                runs.push(RunSpec {
                    index,
                    replica,
                    seed: seed_of(base_seed, p, replica),
                    ..point.clone()
                });
            }
        }
        out.push(Scenario { name, study, runs });
    }
    Ok(out)
}

/// What to run of a parsed matrix.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Selection {
    /// Keep scenarios whose name or study contains this text.
    pub filter: Option<String>,
    /// Replace every scenario's seeds per grid point.
    pub seeds: Option<u32>,
    /// Run only shard `i` of `n` (0-based `i`): every `n`-th run from the `i`-th, over the
    /// whole selected matrix.
    pub shard: Option<(usize, usize)>,
    /// Divide every run's plant step by this (the convergence study; `None` or 1: as
    /// specified).
    pub plant_step_divisor: Option<u32>,
}

/// Parses `i/n` (1-based `i`, as a job array numbers its tasks) into `(i - 1, n)`.
///
/// # Errors
/// [`ScenarioError::Usage`] unless `1 <= i <= n`.
pub fn parse_shard(text: &str) -> Result<(usize, usize)> {
    let bad = || {
        ScenarioError::Usage(format!(
            "--shard expects i/n with 1 <= i <= n, got `{text}`"
        ))
    };
    let (i, n) = text.split_once('/').ok_or_else(bad)?;
    let i: usize = i.trim().parse().map_err(|_| bad())?;
    let n: usize = n.trim().parse().map_err(|_| bad())?;
    if i == 0 || n == 0 || i > n {
        return Err(bad());
    }
    Ok((i - 1, n))
}

/// The runs of `scenarios` that `selection` keeps, in matrix order.
///
/// # Errors
/// [`ScenarioError::Usage`] when the filter keeps nothing, or when `--seeds` would make more
/// than [`MAX_FILE_RUNS`] runs (counted before they are made).
pub fn select(scenarios: &[Scenario], selection: &Selection) -> Result<Vec<RunSpec>> {
    let kept: Vec<&Scenario> = scenarios
        .iter()
        .filter(|s| {
            selection.filter.as_ref().is_none_or(|f| {
                s.name.contains(f.as_str())
                    || format!("{:?}", s.study)
                        .to_lowercase()
                        .contains(&f.to_lowercase())
            })
        })
        .collect();
    if kept.is_empty() {
        return Err(ScenarioError::Usage(format!(
            "--filter `{}` matches no scenario",
            selection.filter.clone().unwrap_or_default()
        )));
    }
    if let Some(n) = selection.seeds
        && (n == 0 || n > MAX_SEEDS)
    {
        return Err(ScenarioError::Usage(format!(
            "--seeds must be in 1..={MAX_SEEDS}, got {n}"
        )));
    }
    if let Some(n) = selection.seeds {
        let points: u64 = kept
            .iter()
            .map(|s| {
                let per = s.runs.iter().map(|r| r.replica).max().map_or(1, |m| m + 1);
                s.runs.len().div_ceil(per as usize) as u64
            })
            .sum();
        let total = points.saturating_mul(u64::from(n));
        if total > MAX_FILE_RUNS {
            return Err(ScenarioError::Usage(format!(
                "--seeds {n} makes {total} runs of {points} grid points, more than the cap of \
                 {MAX_FILE_RUNS}"
            )));
        }
    }
    let mut runs = Vec::new();
    for s in kept {
        match selection.seeds {
            None => runs.extend(s.runs.iter().cloned()),
            Some(n) => {
                // Re-expand: the first `n` replicas of every grid point, new ones seeded on.
                let per = s.runs.iter().map(|r| r.replica).max().map_or(1, |m| m + 1);
                let base = s.runs.first().map_or(0, |r| r.seed);
                for (p, point) in s.runs.iter().step_by(per as usize).enumerate() {
                    for replica in 0..n {
                        runs.push(RunSpec {
                            index: p as u32 * n + replica,
                            replica,
                            seed: seed_of(base, p, replica),
                            ..point.clone()
                        });
                    }
                }
            }
        }
    }
    // Two runs never share a seed (an explicit `seed` could make two scenarios overlap).
    let mut seeds: Vec<(u64, &str, u32)> = runs
        .iter()
        .map(|r| (r.seed, r.scenario.as_str(), r.index))
        .collect();
    seeds.sort_unstable();
    if let Some(w) = seeds.windows(2).find(|w| w[0].0 == w[1].0) {
        return Err(ScenarioError::Usage(format!(
            "runs `{}` #{} and `{}` #{} share the seed {}: give one of the scenarios another `seed`",
            w[0].1, w[0].2, w[1].1, w[1].2, w[0].0
        )));
    }
    if let Some((i, n)) = selection.shard {
        runs = runs.into_iter().skip(i).step_by(n).collect();
    }
    if let Some(d) = selection.plant_step_divisor {
        for r in &mut runs {
            r.plant_step_divisor = d;
            r.validate()
                .map_err(|e| ScenarioError::Usage(format!("--plant-step-divisor {d}: {e}")))?;
        }
    }
    Ok(runs)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_robot_is_a_grid_field() {
        let text = r#"
[[scenario]]
name = "ur3"
study = "ur3_dynamic"
robot = ["ur3_cb3", "ur3e"]
"#;
        let s = parse(text, "t.toml").unwrap();
        assert_eq!(s[0].study, Study::Ur3Dynamic);
        let robots: Vec<RobotKind> = s[0].runs.iter().map(|r| r.robot).collect();
        assert_eq!(robots, [RobotKind::Ur3Cb3, RobotKind::Ur3e]);
        let e = parse("[[scenario]]\nname = \"x\"\nrobot = \"ur5\"\n", "t.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 3") && e.contains("robot"), "{e}");
        // A UR3 with the paper's setting is refused at parse time, naming the field.
        let e = parse(
            "[[scenario]]\nname = \"x\"\nrobot = \"ur3e\"\nsetting = \"paper\"\n",
            "t.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("setting"), "{e}");
    }

    #[test]
    fn lists_expand_as_a_grid_with_seeds_and_defaults() {
        let text = r#"
[defaults]
seeds = 2
duration_s = 3.0

[[scenario]]
name = "grid"
study = "dynamic"
workpiece = [1, 2]
amplitude_mm = [1, 2, 3]
frequency_hz = 5

[[scenario]]
name = "one"
seeds = 1
method = "spiral"
duration_s = 4
"#;
        let s = parse(text, "t.toml").unwrap();
        assert_eq!(s.len(), 2);
        let g = &s[0];
        assert_eq!(g.study, Study::Dynamic);
        assert_eq!(g.runs.len(), 2 * 3 * 2);
        assert_eq!(g.runs[0].workpiece, Workpiece::One);
        assert_eq!(g.runs[0].amplitude_mm, 1.0);
        assert_eq!(g.runs[1].replica, 1);
        assert_eq!(g.runs[2].amplitude_mm, 2.0);
        assert_eq!(g.runs[6].workpiece, Workpiece::Two);
        assert!(
            g.runs
                .iter()
                .all(|r| r.frequency_hz == 5.0 && r.duration_s == 3.0)
        );
        for (i, r) in g.runs.iter().enumerate() {
            assert_eq!(r.index as usize, i);
            assert_eq!(r.seed, seed_of(g.runs[0].seed, i / 2, (i % 2) as u32));
        }
        assert_eq!(s[1].runs.len(), 1);
        assert_eq!(s[1].runs[0].method, Method::Spiral);
        assert_eq!(
            s[1].runs[0].duration_s, 4.0,
            "an integer where a float is due"
        );
        assert_ne!(s[0].runs[0].seed, s[1].runs[0].seed);
    }

    fn error(text: &str) -> String {
        parse(text, "bad.toml").unwrap_err().to_string()
    }

    #[test]
    fn bad_files_name_the_line_and_the_field() {
        let e = error("[[scenario]]\nname = \"a\"\n\namplitude_mm = -2\n");
        assert!(
            e.contains("bad.toml") && e.contains("line 4") && e.contains("amplitude_mm"),
            "{e}"
        );
        let e = error("[[scenario]]\nname = \"a\"\nmethod = \"teleport\"\n");
        assert!(e.contains("line 3") && e.contains("teleport"), "{e}");
        let e = error("[[scenario]]\nname = \"a\"\nspeed = 3\n");
        assert!(e.contains("line 3") && e.contains("speed"), "{e}");
        let e = error("[[scenario]]\nname = \"a\"\nworkpiece = [1, 3]\n");
        assert!(e.contains("line 3") && e.contains("workpiece"), "{e}");
        let e = error("[[scenario]]\nname = \"a\"\n[[scenario]]\nname = \"a\"\n");
        assert!(e.contains("line 4") && e.contains("twice"), "{e}");
        let e = error("[[scenario]]\nstudy = \"dynamic\"\n");
        assert!(e.contains("line 1") && e.contains("name"), "{e}");
        let e = error("[[scenario]]\nname = \"a\"\nfrequency_hz = []\n");
        assert!(e.contains("line 3") && e.contains("frequency_hz"), "{e}");
        let e = error("[[scenario]]\nname = \"a\"\nseeds = 0\n");
        assert!(e.contains("line 3") && e.contains("seeds"), "{e}");
        let e = error("[[scenario]\nname = 1");
        assert!(e.contains("line 1"), "{e}");
        let e = error("[defaults]\nseeds = 2\nseed = 7\n[[scenario]]\nname = \"a\"\n");
        assert!(e.contains("line 3") && e.contains("seed"), "{e}");
        let e = error("[[scenario]]\nname = \"a\"\nseeds = 2000000\n");
        assert!(e.contains("line 3") && e.contains("seeds"), "{e}");
        // The methods' overrides and the sensor noises are checked at parse time too.
        for (field, value) in [
            ("approach_speed_mm_s", "-5"),
            ("vi_rate_per_s", "0"),
            ("spiral_pitch_mm", "[1, 50]"),
            ("ft_noise_n", "1e9"),
            ("vision_noise_mm", "1e9"),
        ] {
            let e = error(&format!(
                "[[scenario]]\nname = \"a\"\nmethod = \"spiral\"\n\n{field} = {value}\n"
            ));
            assert!(e.contains("line 5") && e.contains(field), "{e}");
        }
    }

    #[test]
    fn a_huge_grid_is_refused_before_it_is_expanded() {
        // 8 grid fields of 10 values: 10^8 points, 400 bytes of TOML (this aborted the
        // process with a 2 GB allocation when it was expanded).
        let list = "[0, 1, 2, 3, 4, 5, 6, 7, 8, 9]";
        let mut text = String::from("[defaults]\nseeds = 2\n\n[[scenario]]\nname = \"huge\"\n");
        for field in [
            "initial_error_mm",
            "amplitude_mm",
            "frequency_hz",
            "duration_s",
            "standoff_mm",
            "vision_noise_mm",
            "vision_dropout",
            "ft_noise_n",
        ] {
            text.push_str(&format!("{field} = {list}\n"));
        }
        assert!(text.len() < 500, "{}", text.len());
        let start = std::time::Instant::now();
        match parse(&text, "huge.toml").unwrap_err() {
            ScenarioError::TooManyRuns {
                file,
                line,
                scenario,
                runs,
                cap,
                ..
            } => {
                assert_eq!(
                    (file.as_str(), line, scenario.as_str()),
                    ("huge.toml", 4, "huge")
                );
                assert_eq!(runs, 2 * 10u128.pow(8));
                assert_eq!(cap, MAX_SCENARIO_RUNS);
            }
            e => panic!("expected TooManyRuns, got {e}"),
        }
        assert!(start.elapsed().as_secs_f64() < 1.0, "{:?}", start.elapsed());
        let e = parse(&text, "huge.toml").unwrap_err().to_string();
        assert!(
            e.contains("line 4") && e.contains("200000000") && e.contains("100000"),
            "{e}"
        );
        // Thirty lists of 1000 values overflow a u64: the count saturates, still refused.
        let long = format!(
            "[{}]",
            (0..1000)
                .map(|i| i.to_string())
                .collect::<Vec<_>>()
                .join(",")
        );
        let many: String = [
            "initial_error_mm",
            "amplitude_mm",
            "frequency_hz",
            "duration_s",
        ]
        .iter()
        .map(|f| format!("{f} = {long}\n"))
        .collect();
        let text = format!("[[scenario]]\nname = \"x\"\nseeds = 1000000\n{many}");
        assert!(matches!(
            parse(&text, "t").unwrap_err(),
            ScenarioError::TooManyRuns { runs, .. } if runs == 10u128.pow(18)
        ));
        // Scenarios each under the cap, together over the file's.
        let half = "[[scenario]]\nname = \"NAME\"\nseeds = 100000\n";
        let text: String = (0..11)
            .map(|i| half.replace("NAME", &format!("s{i}")))
            .collect();
        match parse(&text, "t").unwrap_err() {
            ScenarioError::TooManyRuns {
                line,
                scenario,
                runs,
                cap,
                ..
            } => {
                assert_eq!((line, scenario.as_str()), (31, "s10"));
                assert_eq!((runs, cap), (1_100_000, MAX_FILE_RUNS));
            }
            e => panic!("expected TooManyRuns, got {e}"),
        }
        // At the cap is fine (one scenario of exactly MAX_SCENARIO_RUNS... counted, not run).
        let at_cap = "[[scenario]]\nname = \"a\"\nseeds = 100000\n";
        assert_eq!(parse(at_cap, "t").unwrap()[0].runs.len(), 100_000);
        // --seeds re-expands: capped the same way, before anything is made.
        let s = parse(DEFAULT_MATRIX, "default").unwrap();
        let e = select(
            &s,
            &Selection {
                seeds: Some(MAX_SEEDS),
                ..Selection::default()
            },
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("--seeds") && e.contains("cap"), "{e}");
    }

    #[test]
    fn the_shipped_matrices_parse() {
        let sweep = include_str!("../scenarios/paper-impedance.toml");
        for (text, name) in [
            (DEFAULT_MATRIX, "default"),
            (QUICK_MATRIX, "quick"),
            (sweep, "paper-impedance"),
        ] {
            let s = parse(text, name).unwrap();
            assert!(!s.is_empty());
            let runs = select(&s, &Selection::default()).unwrap();
            assert!(runs.iter().all(|r| r.validate().is_ok()));
        }
        // The sweep's grid: six inertias at two lambdas, the printed values among them.
        let runs = select(&parse(sweep, "s").unwrap(), &Selection::default()).unwrap();
        assert_eq!(runs.len(), 24);
        assert!(
            runs.iter()
                .any(|r| r.impedance_m_d == Some(1e-7) && r.lambda == Some(50_000.0))
        );
        // And an override is checked: a lambda the setting's period cannot resolve.
        let fast = RunSpec {
            lambda: Some(2e5),
            setting: Setting::Paper,
            ..RunSpec::default()
        };
        assert!(fast.validate().unwrap_err().to_string().contains("lambda"));
    }

    #[test]
    fn the_full_matrix_is_the_default_and_its_own_rows() {
        let default = parse(DEFAULT_MATRIX, "default").unwrap();
        let full = parse_full().unwrap();
        let extra = parse(FULL_MATRIX_EXTRA, "full").unwrap();
        assert_eq!(full.len(), default.len() + extra.len());
        assert_eq!(full[..default.len()], default[..]);
        let runs = select(&extra, &Selection::default()).unwrap();
        assert!(runs.iter().all(|r| r.validate().is_ok()));
        // The depth camera's settings reach the runs.
        assert!(runs.iter().any(|r| r.camera_distance_mm == Some(1200.0)));
        assert!(runs.iter().any(|r| r.depth_noise_mm == Some(4.5)));
        assert!(runs.iter().any(|r| r.vision_sigma == VisionSigma::Constant));
        // A name in two files is named.
        let twice = "[[scenario]]\nname = \"sim-errors\"\n";
        let e = parse_files(&[(DEFAULT_MATRIX, "default"), (twice, "mine.toml")])
            .unwrap_err()
            .to_string();
        assert!(e.contains("mine.toml") && e.contains("sim-errors"), "{e}");
    }

    #[test]
    fn selection_filters_reseeds_and_shards() {
        let s = parse(
            "[[scenario]]\nname = \"a\"\nseeds = 3\namplitude_mm = [1, 2]\n[[scenario]]\nname = \"b\"\nstudy = \"stress\"\n",
            "t",
        )
        .unwrap();
        let all = select(&s, &Selection::default()).unwrap();
        assert_eq!(all.len(), 7);
        let only_b = select(
            &s,
            &Selection {
                filter: Some("stress".into()),
                ..Selection::default()
            },
        )
        .unwrap();
        assert_eq!(only_b.len(), 1);
        let two = select(
            &s,
            &Selection {
                seeds: Some(2),
                ..Selection::default()
            },
        )
        .unwrap();
        assert_eq!(two.len(), 2 * 2 + 2);
        // Replicas keep their seeds when the count changes.
        assert_eq!((two[0].seed, two[1].seed), (all[0].seed, all[1].seed));
        assert_eq!((two[2].seed, two[2].amplitude_mm), (all[3].seed, 2.0));
        let mut joined: Vec<RunSpec> = (0..3)
            .flat_map(|i| {
                select(
                    &s,
                    &Selection {
                        shard: Some((i, 3)),
                        ..Selection::default()
                    },
                )
                .unwrap()
            })
            .collect();
        joined.sort_by_key(|r| (r.scenario.clone(), r.index));
        assert_eq!(joined, all, "the shards partition the matrix");
        assert!(
            select(
                &s,
                &Selection {
                    filter: Some("zzz".into()),
                    ..Selection::default()
                }
            )
            .is_err()
        );
        assert_eq!(parse_shard("2/4").unwrap(), (1, 4));
        // Two scenarios given the same base seed collide, and that is an error.
        let clash = parse(
            "[[scenario]]\nname = \"a\"\nseed = 5\n[[scenario]]\nname = \"b\"\nseed = 5\n",
            "t",
        )
        .unwrap();
        let e = select(&clash, &Selection::default())
            .unwrap_err()
            .to_string();
        assert!(e.contains("share the seed 5"), "{e}");
        for bad in ["0/4", "5/4", "x", "1/0", "1-2"] {
            assert!(parse_shard(bad).is_err(), "{bad}");
        }
    }
}
