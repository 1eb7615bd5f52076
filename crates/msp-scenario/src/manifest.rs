//! The manifest of a report folder (`manifest.json`, beside `runs.jsonl`): which matrix and
//! selection its runs come from and which shard of it they are, so that `cargo xtask merge`
//! joins only the shards of one selection, each once, all of them, each complete.
//!
//! A folder written without `--shard` is shard 1 of 1. The fingerprint is FNV-1a (64 bits) of
//! the scenario file's text and the selection (filter, seeds, plant-step divisor; not the
//! shard): stable across machines and builds, and no cryptographic claim.

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::config::Selection;
use crate::error::{Result, ScenarioError};
use crate::report::{self, PARTIAL_FILE};
use crate::runner::RunResult;
use crate::spec::RunSpec;

/// The manifest's file name in a report folder.
pub const MANIFEST_FILE: &str = "manifest.json";

/// FNV-1a, 64 bits, of `bytes`.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// The fingerprint of a matrix and a selection of it: 16 hex digits of [`fnv1a64`] over the
/// scenario file's text, the filter (none and an empty one alike), the seeds per grid point
/// (the file's or `--seeds`) and the plant-step divisor (none and 1 alike). The shard is not
/// part of it: every shard of one selection has the same fingerprint.
pub fn fingerprint(text: &str, selection: &Selection) -> String {
    let seeds = selection
        .seeds
        .map_or_else(|| "file".to_owned(), |n| n.to_string());
    let key = format!(
        "msp-scenario matrix\0{text}\0filter={}\0seeds={seeds}\0plant_step_divisor={}",
        selection.filter.as_deref().unwrap_or(""),
        selection.plant_step_divisor.unwrap_or(1)
    );
    format!("{:016x}", fnv1a64(key.as_bytes()))
}

/// The number of runs of shard `shard` (1-based) of `shards` over `total` runs: every
/// `shards`-th run from the `shard`-th, as [`crate::config::select`] deals them.
pub fn shard_runs(total: usize, shard: usize, shards: usize) -> usize {
    if shard == 0 || shards == 0 || shard > total {
        return 0;
    }
    (total - shard) / shards + 1
}

/// Which selection a folder's runs are, and which shard of it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "RawManifest")]
pub struct Manifest {
    /// [`fingerprint`] of the scenario file and the selection.
    pub fingerprint: String,
    /// This shard, 1-based (1 for a whole run).
    pub shard: usize,
    /// The number of shards (1 for a whole run).
    pub shards: usize,
    /// The runs of the whole selection, every shard's.
    pub total_runs: usize,
    /// The version of msp-scenario that wrote it.
    pub version: String,
    /// The build that ran it, as the caller describes it (`cargo xtask` gives the commit, with
    /// a hash of uncommitted changes, the rustc version and the target triple); empty when
    /// not known. Shards of different builds do not merge, and a batch does not resume
    /// another build's runs.
    pub build: String,
}

/// The wire form of a [`Manifest`], before validation.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawManifest {
    fingerprint: String,
    shard: usize,
    shards: usize,
    total_runs: usize,
    version: String,
    #[serde(default)]
    build: String,
}

impl TryFrom<RawManifest> for Manifest {
    type Error = ScenarioError;
    fn try_from(r: RawManifest) -> Result<Self> {
        let m = Manifest {
            fingerprint: r.fingerprint,
            shard: r.shard,
            shards: r.shards,
            total_runs: r.total_runs,
            version: r.version,
            build: r.build,
        };
        m.validate()?;
        Ok(m)
    }
}

impl Manifest {
    /// The manifest of shard `selection.shard` (1 of 1 without one) of a selection of
    /// `total_runs` runs of the scenario file `text`, written by this version, of an unnamed
    /// build ([`Manifest::with_build`] names it).
    pub fn new(text: &str, selection: &Selection, total_runs: usize) -> Manifest {
        let (shard, shards) = selection.shard.map_or((1, 1), |(i, n)| (i + 1, n));
        Manifest {
            fingerprint: fingerprint(text, selection),
            shard,
            shards,
            total_runs,
            version: env!("CARGO_PKG_VERSION").to_owned(),
            build: String::new(),
        }
    }

    /// The same manifest naming the build that runs the batch.
    #[must_use]
    pub fn with_build(mut self, build: impl Into<String>) -> Manifest {
        self.build = build.into();
        self
    }

    /// Why a folder with manifest `self` is not a part of the batch `other` (another config
    /// or selection, another shard, another version or build), or `None` when it is
    /// (`--resume` refuses by it).
    pub fn mismatch(&self, other: &Manifest) -> Option<String> {
        self.foreign(other).or_else(|| {
            (self.shard != other.shard).then(|| {
                format!(
                    "shard {} of {}, but the reference is shard {}",
                    self.shard, self.shards, other.shard
                )
            })
        })
    }

    /// Why `self` is not a shard of the same selection as `other`, whatever its index:
    /// another config or selection, shard count or total, version or build (`merge` refuses
    /// by it).
    pub fn foreign(&self, other: &Manifest) -> Option<String> {
        if self.fingerprint != other.fingerprint {
            return Some(format!(
                "another config or selection: fingerprint {}, but the reference's is {}",
                self.fingerprint, other.fingerprint
            ));
        }
        if (self.shards, self.total_runs) != (other.shards, other.total_runs) {
            return Some(format!(
                "shard {} of {} over {} runs, but the reference is one of {} over {}",
                self.shard, self.shards, self.total_runs, other.shards, other.total_runs
            ));
        }
        if self.version != other.version {
            return Some(format!(
                "written by msp-scenario {}, the reference by {}",
                self.version, other.version
            ));
        }
        if self.build != other.build {
            return Some(format!(
                "run by the build `{}`, the reference by `{}`",
                self.build, other.build
            ));
        }
        None
    }

    /// Checks the fields: the shard in `1..=shards`, a fingerprint of 16 hex digits.
    ///
    /// # Errors
    /// [`ScenarioError::Invalid`] naming the field.
    pub fn validate(&self) -> Result<()> {
        let invalid = |field: &'static str, value: String, rule: &'static str| {
            Err(ScenarioError::Invalid {
                scenario: MANIFEST_FILE.into(),
                field,
                value,
                rule,
            })
        };
        if self.fingerprint.len() != 16 || !self.fingerprint.bytes().all(|b| b.is_ascii_hexdigit())
        {
            return invalid(
                "fingerprint",
                self.fingerprint.clone(),
                "16 hexadecimal digits",
            );
        }
        if self.shards == 0 {
            return invalid("shards", self.shards.to_string(), "at least 1");
        }
        if self.shard == 0 || self.shard > self.shards {
            return invalid("shard", self.shard.to_string(), "in 1..=shards");
        }
        Ok(())
    }

    /// The runs this shard holds when complete.
    pub fn expected_runs(&self) -> usize {
        shard_runs(self.total_runs, self.shard, self.shards)
    }

    /// Writes `dir/manifest.json`.
    ///
    /// # Errors
    /// [`ScenarioError::Io`] naming the file.
    pub fn write(&self, dir: &Path) -> Result<()> {
        let path = dir.join(MANIFEST_FILE);
        let mut text = serde_json::to_string_pretty(self).map_err(|e| ScenarioError::Record {
            path: path.display().to_string(),
            line: 1,
            message: e.to_string(),
        })?;
        text.push('\n');
        std::fs::write(&path, text).map_err(|e| ScenarioError::io(&path, e))
    }

    /// Reads `dir/manifest.json`.
    ///
    /// # Errors
    /// [`ScenarioError::Io`] when it is missing or unreadable, [`ScenarioError::Record`] when
    /// it does not parse or is invalid, each naming the file.
    pub fn read(dir: &Path) -> Result<Manifest> {
        let path = dir.join(MANIFEST_FILE);
        let text = std::fs::read_to_string(&path).map_err(|e| ScenarioError::io(&path, e))?;
        serde_json::from_str(&text).map_err(|e| ScenarioError::Record {
            path: path.display().to_string(),
            line: e.line(),
            message: e.to_string(),
        })
    }
}

/// The runs of `specs` that the folder `dir` already holds, for `--resume`: the lines of its
/// `runs.jsonl` (a partial report) and of its [`PARTIAL_FILE`] (an interrupted batch) whose
/// spec equals the spec of the same scenario and index in `specs`, in the order of `specs`.
/// A folder without a manifest holds none. A last line cut short (the process was killed
/// while writing it) is not a run; any other line that does not parse is an error.
///
/// # Errors
/// [`ScenarioError::Shard`] naming the folder when its manifest is of another batch
/// ([`Manifest::mismatch`]); [`ScenarioError::Io`] or [`ScenarioError::Record`] for a file
/// that cannot be read or a line that does not parse.
pub fn recorded(dir: &Path, manifest: &Manifest, specs: &[RunSpec]) -> Result<Vec<RunResult>> {
    if !dir.join(MANIFEST_FILE).exists() {
        return Ok(Vec::new());
    }
    let found = Manifest::read(dir)?;
    if let Some(why) = found.mismatch(manifest) {
        return Err(ScenarioError::Shard {
            folder: dir.display().to_string(),
            message: format!(
                "cannot resume: the folder holds {why}; run the same command as before, or \
                 drop --resume to start afresh"
            ),
        });
    }
    let mut by_key: BTreeMap<(String, u32), RunResult> = BTreeMap::new();
    for name in ["runs.jsonl", PARTIAL_FILE] {
        let file = dir.join(name);
        if !file.exists() {
            continue;
        }
        let text = std::fs::read_to_string(&file).map_err(|e| ScenarioError::io(&file, e))?;
        // Only whole lines: a line without its newline was cut short by a kill.
        let whole = match text.rfind('\n') {
            Some(i) => &text[..=i],
            None => "",
        };
        for r in report::from_jsonl(whole, &file.display().to_string())? {
            by_key.insert((r.spec.scenario.clone(), r.spec.index), r);
        }
    }
    Ok(specs
        .iter()
        .filter_map(|s| {
            by_key
                .remove(&(s.scenario.clone(), s.index))
                .filter(|r| r.spec == *s)
        })
        .collect())
}

/// One input of a merge: where it came from, its manifest and its runs.
#[derive(Debug, Clone, PartialEq)]
pub struct Shard {
    /// The folder or file it was read from (errors name it).
    pub source: String,
    /// The folder's manifest.
    pub manifest: Manifest,
    /// Its runs.
    pub runs: Vec<RunResult>,
    /// A partial log ([`PARTIAL_FILE`]) of an interrupted batch: it may hold fewer runs than
    /// its shard.
    pub partial: bool,
}

/// Reads a shard: a report folder (its `runs.jsonl`) or a runs file in one (its
/// `runs.jsonl`, or the [`PARTIAL_FILE`] of an interrupted batch), with the folder's
/// manifest.
///
/// # Errors
/// [`ScenarioError::Io`] or [`ScenarioError::Record`] naming the file that is missing or does
/// not parse (the manifest included).
pub fn read_shard(path: &Path) -> Result<Shard> {
    let (dir, file) = if path.is_dir() {
        (path.to_path_buf(), path.join("runs.jsonl"))
    } else {
        let dir = path
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        (dir.to_path_buf(), path.to_path_buf())
    };
    let text = std::fs::read_to_string(&file).map_err(|e| ScenarioError::io(&file, e))?;
    let runs = report::from_jsonl(&text, &file.display().to_string())?;
    Ok(Shard {
        source: path.display().to_string(),
        manifest: Manifest::read(&dir)?,
        runs,
        partial: file.file_name().is_some_and(|n| n == PARTIAL_FILE),
    })
}

/// Joins shards into the runs of their whole selection, with its manifest (shard 1 of 1),
/// after checking that they are the shards of one selection: the same fingerprint, shard
/// count, total and version; each index once; every index of `1..=N` present; each shard
/// holding the runs its manifest says (a partial log at most that many); no run in two
/// shards; and the runs adding up to the total (unless a partial log is among them).
///
/// # Errors
/// [`ScenarioError::Usage`] for no shard at all; [`ScenarioError::Shard`] naming the folder
/// otherwise; [`ScenarioError::Record`] for a run present twice with different results.
pub fn merge_shards(shards: Vec<Shard>) -> Result<(Manifest, Vec<RunResult>)> {
    let Some(first) = shards.first() else {
        return Err(ScenarioError::Usage(
            "merge needs at least one shard".into(),
        ));
    };
    let reference = first.manifest.clone();
    let first_source = first.source.clone();
    let refuse = |source: &str, message: String| ScenarioError::Shard {
        folder: source.to_owned(),
        message,
    };
    let mut seen: BTreeMap<usize, &str> = BTreeMap::new();
    let mut owner: BTreeMap<(&str, u32), &str> = BTreeMap::new();
    let mut partial = false;
    for s in &shards {
        let m = &s.manifest;
        if let Some(why) = m.foreign(&reference) {
            return Err(refuse(
                &s.source,
                format!("{why} (the reference: {first_source})"),
            ));
        }
        if let Some(other) = seen.insert(m.shard, &s.source) {
            return Err(refuse(
                &s.source,
                format!(
                    "shard {} of {} is given twice (also {other})",
                    m.shard, m.shards
                ),
            ));
        }
        let expected = m.expected_runs();
        let complete = s.runs.len() == expected || (s.partial && s.runs.len() < expected);
        if !complete {
            return Err(refuse(
                &s.source,
                format!(
                    "holds {} runs, but shard {} of {} over {} runs has {expected}",
                    s.runs.len(),
                    m.shard,
                    m.shards,
                    m.total_runs
                ),
            ));
        }
        partial |= s.partial;
        for r in &s.runs {
            if let Some(other) = owner.insert((r.spec.scenario.as_str(), r.spec.index), &s.source)
                && other != s.source
            {
                return Err(refuse(
                    &s.source,
                    format!(
                        "run `{}` #{} is also in {other}: the shards overlap",
                        r.spec.scenario, r.spec.index
                    ),
                ));
            }
        }
    }
    let missing: Vec<String> = (1..=reference.shards)
        .filter(|i| !seen.contains_key(i))
        .map(|i| i.to_string())
        .collect();
    if !missing.is_empty() {
        return Err(refuse(
            &first_source,
            format!(
                "shard{} {} of {} missing (given: {})",
                if missing.len() > 1 { "s" } else { "" },
                missing.join(", "),
                reference.shards,
                seen.values().copied().collect::<Vec<_>>().join(", ")
            ),
        ));
    }
    let merged = report::merge(shards.into_iter().map(|s| s.runs).collect())?;
    if !partial && merged.len() != reference.total_runs {
        return Err(refuse(
            &first_source,
            format!(
                "the shards hold {} runs, but their selection has {}",
                merged.len(),
                reference.total_runs
            ),
        ));
    }
    Ok((
        Manifest {
            shard: 1,
            shards: 1,
            ..reference
        },
        merged,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spec::RunSpec;

    #[test]
    fn fnv1a_matches_its_published_values_and_the_fingerprint_tracks_the_selection() {
        // The FNV test suite: "" and "a" and "foobar".
        assert_eq!(fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x8594_4171_f739_67e8);
        let all = Selection::default();
        let f = fingerprint("x", &all);
        assert_eq!(f.len(), 16);
        assert_eq!(f, fingerprint("x", &all), "stable");
        // The shard is not part of it; none and an empty filter, none and divisor 1 alike.
        let shard = Selection {
            shard: Some((1, 3)),
            ..Selection::default()
        };
        assert_eq!(fingerprint("x", &shard), f);
        for same in [
            Selection {
                filter: Some(String::new()),
                ..Selection::default()
            },
            Selection {
                plant_step_divisor: Some(1),
                ..Selection::default()
            },
        ] {
            assert_eq!(fingerprint("x", &same), f);
        }
        for other in [
            Selection {
                filter: Some("dyn".into()),
                ..Selection::default()
            },
            Selection {
                seeds: Some(2),
                ..Selection::default()
            },
            Selection {
                plant_step_divisor: Some(2),
                ..Selection::default()
            },
        ] {
            assert_ne!(fingerprint("x", &other), f, "{other:?}");
        }
        assert_ne!(fingerprint("x ", &all), f);
        // Shards deal the runs as select does.
        for total in 0..12 {
            for n in 1..5 {
                let sum: usize = (1..=n).map(|i| shard_runs(total, i, n)).sum();
                assert_eq!(sum, total);
                for i in 1..=n {
                    assert_eq!(
                        shard_runs(total, i, n),
                        (0..total).skip(i - 1).step_by(n).count()
                    );
                }
            }
        }
    }

    #[test]
    fn a_manifest_is_validated_as_it_is_read() {
        let m = Manifest::new("x", &Selection::default(), 7);
        assert_eq!((m.shard, m.shards, m.expected_runs()), (1, 1, 7));
        let json = serde_json::to_value(&m).unwrap();
        assert_eq!(serde_json::from_value::<Manifest>(json.clone()).unwrap(), m);
        for (field, value) in [
            ("shard", serde_json::json!(0)),
            ("shard", serde_json::json!(2)),
            ("shards", serde_json::json!(0)),
            ("fingerprint", serde_json::json!("xyz")),
        ] {
            let mut v = json.clone();
            v[field] = value;
            let e = serde_json::from_value::<Manifest>(v)
                .unwrap_err()
                .to_string();
            assert!(e.contains(field), "{e}");
        }
        let mut v = json;
        v["extra"] = serde_json::json!(1);
        assert!(serde_json::from_value::<Manifest>(v).is_err());
    }

    /// `n` finished runs of one scenario, indices `0..n`.
    fn runs(n: u32) -> Vec<RunResult> {
        (0..n)
            .map(|index| {
                let mut r = crate::runner::failed_for_tests(&RunSpec {
                    scenario: "s".into(),
                    index,
                    seed: u64::from(index),
                    ..RunSpec::default()
                });
                r.status = crate::runner::RunStatus::Finished;
                r.peak_force_n = f64::from(index);
                // Numbers, not a failed run's NaN (which is unequal to itself).
                r.final_target_error_mm = 0.1;
                r.final_position_error_mm = 0.1;
                r.tracking_rms_mm = 0.01;
                r.tracking_max_mm = 0.02;
                r.command_max_jump_mm = 0.001;
                r.time_above_f_max_s = 0.0;
                r.peak_commanded_force_n = 6.0;
                r
            })
            .collect()
    }

    /// Shard `i` of `n` (1-based) of `all`, as a folder would hold it.
    fn shard(all: &[RunResult], text: &str, i: usize, n: usize) -> Shard {
        let selection = Selection {
            shard: Some((i - 1, n)),
            ..Selection::default()
        };
        Shard {
            source: format!("shard-{i}-of-{n}"),
            manifest: Manifest::new(text, &selection, all.len()),
            runs: all.iter().skip(i - 1).step_by(n).cloned().collect(),
            partial: false,
        }
    }

    fn refused(shards: Vec<Shard>) -> (String, String) {
        match merge_shards(shards).unwrap_err() {
            ScenarioError::Shard { folder, message } => (folder, message),
            e => panic!("expected a shard error, got {e}"),
        }
    }

    #[test]
    fn merge_joins_exactly_the_shards_of_one_selection() {
        let all = runs(7);
        let three = || (1..=3).map(|i| shard(&all, "x", i, 3)).collect::<Vec<_>>();
        let (m, merged) = merge_shards(three()).unwrap();
        assert_eq!(merged, all);
        assert_eq!((m.shard, m.shards, m.total_runs), (1, 1, 7));
        assert_eq!(m.fingerprint, fingerprint("x", &Selection::default()));
        // In any order.
        let mut reversed = three();
        reversed.reverse();
        assert_eq!(merge_shards(reversed).unwrap().1, all);
        // A whole run is shard 1 of 1.
        assert_eq!(merge_shards(vec![shard(&all, "x", 1, 1)]).unwrap().1, all);

        // A missing shard.
        let mut two = three();
        two.remove(1);
        let (folder, message) = refused(two);
        assert_eq!(folder, "shard-1-of-3");
        assert!(message.contains("shard 2 of 3 missing"), "{message}");
        // A duplicated shard.
        let mut four = three();
        four.push(shard(&all, "x", 2, 3));
        let (folder, message) = refused(four);
        assert_eq!(folder, "shard-2-of-3");
        assert!(message.contains("given twice"), "{message}");
        // A shard of another config.
        let mut other = three();
        other[2] = shard(&all, "y", 3, 3);
        let (folder, message) = refused(other);
        assert_eq!(folder, "shard-3-of-3");
        assert!(message.contains("another config"), "{message}");
        // Shards of another split.
        let mut split = three();
        split[0] = shard(&all, "x", 1, 2);
        let (folder, message) = refused(split);
        assert_eq!(
            folder, "shard-2-of-3",
            "the first is the reference: {message}"
        );
        assert!(message.contains("shard 2 of 3 over 7 runs"), "{message}");
        // A shard short of a run, or with one too many.
        let mut short = three();
        short[1].runs.pop();
        let (folder, message) = refused(short);
        assert_eq!(folder, "shard-2-of-3");
        assert!(
            message.contains("holds 1 runs") && message.contains("has 2"),
            "{message}"
        );
        let mut long = three();
        long[0].runs.push(all[1].clone());
        assert!(refused(long).1.contains("holds 4 runs"));
        // Runs that overlap between shards although each count is right.
        let mut overlap = three();
        overlap[1].runs[0] = all[0].clone();
        let (folder, message) = refused(overlap);
        assert!(message.contains("overlap"), "{folder}: {message}");
        // No shard at all.
        assert!(matches!(
            merge_shards(Vec::new()).unwrap_err(),
            ScenarioError::Usage(_)
        ));
        // Another version, another build.
        let mut old = three();
        old[1].manifest.version = "0.0.1".into();
        assert!(refused(old).1.contains("0.0.1"));
        let mut rebuilt = three();
        rebuilt[2].manifest.build = "abc, rustc 1.0".into();
        assert!(
            refused(rebuilt)
                .1
                .contains("run by the build `abc, rustc 1.0`")
        );
        // An interrupted shard's partial log may hold fewer runs: the merge says what it has.
        let mut partial = three();
        partial[2].runs.pop();
        partial[2].partial = true;
        let (_, merged) = merge_shards(partial).unwrap();
        assert_eq!(merged.len(), 6);
    }

    #[test]
    fn a_resume_finds_the_whole_lines_of_the_same_batch_only() {
        let dir = std::env::temp_dir().join(format!("msp-resume-test-{}", std::process::id()));
        std::fs::remove_dir_all(&dir).ok();
        let all = runs(4);
        let specs: Vec<RunSpec> = all.iter().map(|r| r.spec.clone()).collect();
        let manifest = Manifest::new("x", &Selection::default(), 4).with_build("b1");
        // Nothing there yet: nothing to keep.
        assert!(recorded(&dir, &manifest, &specs).unwrap().is_empty());
        let log = report::prepare(&dir, &manifest).unwrap();
        log.append(&all[2]).unwrap();
        log.append(&all[0]).unwrap();
        drop(log);
        // A kill in the middle of the third line: the cut line is not a run.
        let partial = dir.join(PARTIAL_FILE);
        let mut text = std::fs::read_to_string(&partial).unwrap();
        let line = report::to_jsonl(std::slice::from_ref(&all[1])).unwrap();
        text.push_str(&line[..line.len() / 2]);
        std::fs::write(&partial, &text).unwrap();
        let kept = recorded(&dir, &manifest, &specs).unwrap();
        assert_eq!(kept, vec![all[0].clone(), all[2].clone()], "in spec order");
        // A run recorded with another spec under the same name and index is run again.
        let mut changed = specs.clone();
        changed[0].seed += 1;
        assert_eq!(
            recorded(&dir, &manifest, &changed).unwrap(),
            vec![all[2].clone()]
        );
        // A prepared resume carries them into the new partial file before anything else.
        let log = report::prepare_resumed(&dir, &manifest, &kept).unwrap();
        drop(log);
        assert_eq!(recorded(&dir, &manifest, &specs).unwrap(), kept);
        // A partial report keeps them too, marked.
        report::write_partial(&dir, &kept, 4).unwrap();
        assert!(!partial.exists());
        let summary = std::fs::read_to_string(dir.join("summary.md")).unwrap();
        assert!(summary.contains(&report::partial_marker(2, 4)), "{summary}");
        assert_eq!(recorded(&dir, &manifest, &specs).unwrap(), kept);
        // Another build, another config: refused, naming the folder and why.
        for other in [
            Manifest::new("x", &Selection::default(), 4).with_build("b2"),
            Manifest::new("y", &Selection::default(), 4).with_build("b1"),
        ] {
            let e = recorded(&dir, &other, &specs).unwrap_err().to_string();
            assert!(
                e.contains(&dir.display().to_string()) && e.contains("cannot resume"),
                "{e}"
            );
        }
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn merging_one_complete_folder_rewrites_it_byte_for_byte() {
        let base = std::env::temp_dir().join(format!("msp-manifest-test-{}", std::process::id()));
        let (a, b) = (base.join("a"), base.join("b"));
        std::fs::remove_dir_all(&base).ok();
        let all = runs(5);
        let manifest = Manifest::new("x", &Selection::default(), all.len());
        let log = report::prepare(&a, &manifest).unwrap();
        for r in &all {
            log.append(r).unwrap();
        }
        // An interrupted batch: its partial log merges, short of runs as it is.
        let interrupted = read_shard(&a.join(PARTIAL_FILE)).unwrap();
        assert!(interrupted.partial && interrupted.manifest == manifest);
        report::write(&a, &all).unwrap();
        let shard = read_shard(&a).unwrap();
        assert!(!shard.partial);
        let (m, merged) = merge_shards(vec![shard]).unwrap();
        report::write(&b, &merged).unwrap();
        m.write(&b).unwrap();
        let files = |dir: &Path| {
            let mut out = Vec::new();
            for name in ["runs.jsonl", "summary.md", MANIFEST_FILE] {
                out.push((name.to_owned(), std::fs::read(dir.join(name)).unwrap()));
            }
            let mut plots: Vec<_> = std::fs::read_dir(dir.join("plots"))
                .unwrap()
                .map(|e| e.unwrap().path())
                .collect();
            plots.sort();
            for p in plots {
                out.push((
                    p.file_name().unwrap().to_string_lossy().into_owned(),
                    std::fs::read(&p).unwrap(),
                ));
            }
            out
        };
        assert_eq!(files(&a), files(&b));
        // A folder without a manifest is refused, naming the file.
        std::fs::remove_file(a.join(MANIFEST_FILE)).unwrap();
        let e = read_shard(&a).unwrap_err().to_string();
        assert!(e.contains(MANIFEST_FILE), "{e}");
        std::fs::remove_dir_all(&base).ok();
    }
}
