//! The metrics of a run, as pure functions of its samples: collisions with the paper's 2 N
//! filter, contact-force statistics, tracking error, the decision confusion matrix and the
//! shape error.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use msp_types::{HoleFeatures, Wall};

/// The paper's noise filter (5.2.3): a contact counts as a collision once its force exceeds
/// 2 N.
pub const COLLISION_ON_N: f64 = 2.0;
/// A collision ends when the force falls below 1 N (hysteresis, so noise about 2 N is one
/// collision, not many).
pub const COLLISION_OFF_N: f64 = 1.0;

/// One collision: a contact whose force rose above [`COLLISION_ON_N`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Collision {
    /// When the force crossed the threshold, s.
    pub start_s: f64,
    /// Its peak force, N.
    pub peak_n: f64,
    /// Its mean force over the samples from the crossing until the force fell below the
    /// off threshold (Fig. 19's force per collision), N.
    pub mean_n: f64,
}

/// The collisions of a force trace `(t, |F|)`: each rise above `on_n` after the force has
/// been below `off_n` (or at the start) begins one; non-finite samples are skipped.
pub fn collisions(
    samples: impl IntoIterator<Item = (f64, f64)>,
    on_n: f64,
    off_n: f64,
) -> Vec<Collision> {
    let mut out: Vec<Collision> = Vec::new();
    let mut active = false;
    // Running sum and count of the active collision's samples.
    let (mut sum, mut count) = (0.0, 0u64);
    for (t, f) in samples {
        if !f.is_finite() || !t.is_finite() {
            continue;
        }
        if active {
            if f < off_n {
                active = false;
            } else if let Some(c) = out.last_mut() {
                c.peak_n = c.peak_n.max(f);
                sum += f;
                count += 1;
                c.mean_n = sum / count as f64;
            }
        } else if f > on_n {
            active = true;
            (sum, count) = (f, 1);
            out.push(Collision {
                start_s: t,
                peak_n: f,
                mean_n: f,
            });
        }
    }
    out
}

/// Prominence of a force peak, N: the force must fall this far below a peak (and rise this
/// far above the trough after it) for the next maximum to count as another peak.
pub const PEAK_PROMINENCE_N: f64 = 1.0;

/// The peaks of a force trace above `threshold_n` with the given prominence: the "multiple
/// peaks" of Fig. 20, which a held contact shows even when it never releases (so it is one
/// collision). Non-finite samples are skipped. Returns the peak values in time order.
pub fn force_peaks(
    forces: impl IntoIterator<Item = f64>,
    threshold_n: f64,
    prominence_n: f64,
) -> Vec<f64> {
    let mut peaks = Vec::new();
    // Rising: the highest value since the last trough; falling: the lowest since the peak.
    let mut rising = false;
    let mut extreme = 0.0f64;
    for f in forces.into_iter().filter(|f| f.is_finite()) {
        if rising {
            if f > extreme {
                extreme = f;
            } else if f < extreme - prominence_n {
                if extreme > threshold_n {
                    peaks.push(extreme);
                }
                rising = false;
                extreme = f;
            }
        } else if f < extreme {
            extreme = f;
        } else if f > extreme + prominence_n {
            rising = true;
            extreme = f;
        }
    }
    if rising && extreme > threshold_n {
        peaks.push(extreme);
    }
    peaks
}

/// Contact-force statistics of a trace of force magnitudes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ForceStats {
    /// Largest force, N.
    pub peak_n: f64,
    /// Mean force over the samples in contact (above the 2 N filter), N; `None` without
    /// contact.
    pub mean_contact_n: Option<f64>,
}

/// [`ForceStats`] of force magnitudes (non-finite samples skipped).
pub fn force_stats(forces: impl IntoIterator<Item = f64>) -> ForceStats {
    let (mut peak, mut sum, mut n) = (0.0f64, 0.0, 0u64);
    for f in forces.into_iter().filter(|f| f.is_finite()) {
        peak = peak.max(f);
        if f > COLLISION_ON_N {
            sum += f;
            n += 1;
        }
    }
    ForceStats {
        peak_n: peak,
        mean_contact_n: (n > 0).then(|| sum / n as f64),
    }
}

/// Tracking of the command position `X_c` by the tool end (Fig. 14).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrackingStats {
    /// Root mean square of `|X_c - X|`, m.
    pub rms_m: f64,
    /// Largest `|X_c - X|`, m.
    pub max_m: f64,
    /// Largest change of `X_c` between two consecutive samples, m (the paper's "jumps").
    pub max_jump_m: f64,
}

/// [`TrackingStats`] of `(X_c, X)` pairs; zeros for an empty trace.
pub fn tracking(pairs: impl IntoIterator<Item = (Vector2<f64>, Vector2<f64>)>) -> TrackingStats {
    let (mut sq, mut max, mut jump, mut n) = (0.0, 0.0f64, 0.0f64, 0u64);
    let mut previous: Option<Vector2<f64>> = None;
    for (xc, x) in pairs {
        let e = (xc - x).norm();
        if !e.is_finite() {
            continue;
        }
        sq += e * e;
        max = max.max(e);
        n += 1;
        if let Some(p) = previous {
            jump = jump.max((xc - p).norm());
        }
        previous = Some(xc);
    }
    TrackingStats {
        rms_m: if n == 0 { 0.0 } else { (sq / n as f64).sqrt() },
        max_m: max,
        max_jump_m: jump,
    }
}

/// Decisions against the plant's ground truth at the moment they were made (Fig. 12).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Confusion {
    /// Finish while the ground truth said finished.
    pub finish_finished: u32,
    /// Finish while the ground truth said unfinished: a false Finish.
    pub finish_unfinished: u32,
    /// Unfinish while the ground truth said finished.
    pub unfinish_finished: u32,
    /// Unfinish while the ground truth said unfinished.
    pub unfinish_unfinished: u32,
}

impl Confusion {
    /// Counts one decision (`finish`) against the ground truth (`truth_finished`).
    pub fn add(&mut self, finish: bool, truth_finished: bool) {
        match (finish, truth_finished) {
            (true, true) => self.finish_finished += 1,
            (true, false) => self.finish_unfinished += 1,
            (false, true) => self.unfinish_finished += 1,
            (false, false) => self.unfinish_unfinished += 1,
        }
    }

    /// The sum of two matrices.
    pub fn merged(self, other: Confusion) -> Confusion {
        Confusion {
            finish_finished: self.finish_finished + other.finish_finished,
            finish_unfinished: self.finish_unfinished + other.finish_unfinished,
            unfinish_finished: self.unfinish_finished + other.unfinish_finished,
            unfinish_unfinished: self.unfinish_unfinished + other.unfinish_unfinished,
        }
    }

    /// Number of decisions.
    pub fn total(&self) -> u32 {
        self.finish_finished
            + self.finish_unfinished
            + self.unfinish_finished
            + self.unfinish_unfinished
    }

    /// Fraction of decisions that agree with the ground truth (1 when there are none).
    pub fn accuracy(&self) -> f64 {
        let n = self.total();
        if n == 0 {
            1.0
        } else {
            f64::from(self.finish_finished + self.unfinish_unfinished) / f64::from(n)
        }
    }

    /// As rows (decision Finish, Unfinish) by columns (truth finished, unfinished).
    pub fn rows(&self) -> [[u32; 2]; 2] {
        [
            [self.finish_finished, self.finish_unfinished],
            [self.unfinish_finished, self.unfinish_unfinished],
        ]
    }
}

/// Error of an estimated shape against the truth: the largest wall-angle error (rad) and the
/// largest wall-depth error (m) over the two walls.
pub fn shape_error(estimate: &HoleFeatures, truth: &HoleFeatures) -> (f64, f64) {
    [Wall::Ab, Wall::Cb]
        .iter()
        .fold((0.0f64, 0.0f64), |(a, d), &w| {
            (
                a.max((estimate.wall_angle(w) - truth.wall_angle(w)).abs()),
                d.max((estimate.wall_depth(w) - truth.wall_depth(w)).abs()),
            )
        })
}

/// Median of finite values (`None` when there are none).
pub fn median(values: impl IntoIterator<Item = f64>) -> Option<f64> {
    let mut v: Vec<f64> = values.into_iter().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn collisions_use_the_2_n_filter_with_hysteresis() {
        // Noise below 2 N, a contact to 5 N that chatters about 2 N before releasing, a
        // second contact, and a NaN sample.
        let f = [
            0.0,
            1.5,
            1.9,
            2.5,
            5.0,
            1.8,
            2.2,
            4.0,
            0.5,
            1.9,
            f64::NAN,
            3.0,
            3.5,
            0.2,
        ];
        let c = collisions(
            f.iter().enumerate().map(|(i, &f)| (i as f64 * 0.1, f)),
            COLLISION_ON_N,
            COLLISION_OFF_N,
        );
        assert_eq!(c.len(), 2, "{c:?}");
        assert!((c[0].start_s - 0.3).abs() < 1e-12);
        assert_eq!(c[0].peak_n, 5.0);
        assert!((c[1].start_s - 1.1).abs() < 1e-12);
        assert_eq!(c[1].peak_n, 3.5);
        // The mean over each collision's samples until it fell below 1 N.
        assert!((c[0].mean_n - (2.5 + 5.0 + 1.8 + 2.2 + 4.0) / 5.0).abs() < 1e-12);
        assert!((c[1].mean_n - 3.25).abs() < 1e-12);
        // Touches that never exceed 2 N are noise.
        assert!(collisions([(0.0, 1.9), (0.1, 0.0), (0.2, 1.99)], 2.0, 1.0).is_empty());
        // Without hysteresis (off = on) the chatter would count twice.
        assert_eq!(
            collisions(f.iter().enumerate().map(|(i, &f)| (i as f64, f)), 2.0, 2.0).len(),
            3
        );
    }

    #[test]
    fn force_peaks_count_oscillations_within_one_held_contact() {
        // One contact that never releases but swings 4 -> 8 -> 5 -> 9 -> 6 N: one collision,
        // two peaks; a ripple smaller than the prominence is not a peak.
        let f = [0.0, 3.0, 8.0, 5.0, 5.5, 5.2, 9.0, 6.0, 6.3, 6.0];
        assert_eq!(force_peaks(f, 2.0, 1.0), vec![8.0, 9.0]);
        assert_eq!(
            collisions(f.iter().enumerate().map(|(i, &f)| (i as f64, f)), 2.0, 1.0).len(),
            1
        );
        // Peaks below the threshold are noise; a trace ending on a rise counts its last peak.
        assert_eq!(
            force_peaks([0.0, 1.8, 0.0, 1.9, 0.0], 2.0, 1.0),
            Vec::<f64>::new()
        );
        assert_eq!(force_peaks([0.0, 3.0, f64::NAN, 4.0], 2.0, 1.0), vec![4.0]);
        assert!(force_peaks([], 2.0, 1.0).is_empty());
    }

    #[test]
    fn force_statistics() {
        let s = force_stats([0.0, 1.0, 3.0, 5.0, f64::INFINITY, 7.0]);
        assert_eq!(s.peak_n, 7.0);
        assert_eq!(s.mean_contact_n, Some(5.0));
        assert_eq!(force_stats([0.5, 1.0]).mean_contact_n, None);
    }

    #[test]
    fn tracking_error_rms_max_and_jumps() {
        let v = Vector2::new;
        let s = tracking([
            (v(0.0, 0.0), v(0.0, 0.0)),
            (v(1.0, 0.0), v(1.0, 3.0)),
            (v(1.0, 4.0), v(1.0, 0.0)),
        ]);
        assert!((s.rms_m - (25.0f64 / 3.0).sqrt()).abs() < 1e-12);
        assert_eq!(s.max_m, 4.0);
        assert_eq!(s.max_jump_m, 4.0);
        assert_eq!(tracking([]).rms_m, 0.0);
    }

    #[test]
    fn the_confusion_matrix_counts_each_cell() {
        let mut c = Confusion::default();
        for (d, t) in [
            (true, true),
            (false, false),
            (false, false),
            (false, true),
            (true, false),
        ] {
            c.add(d, t);
        }
        assert_eq!(c.rows(), [[1, 1], [1, 2]]);
        assert_eq!(c.total(), 5);
        assert!((c.accuracy() - 0.6).abs() < 1e-12);
        let m = c.merged(c);
        assert_eq!(m.rows(), [[2, 2], [2, 4]]);
        assert_eq!(Confusion::default().accuracy(), 1.0);
    }

    #[test]
    fn shape_error_of_a_known_distortion() {
        let truth = HoleFeatures::symmetric(Vector2::new(0.4, 0.0), 0.12, 0.08).unwrap();
        let est = HoleFeatures::symmetric(Vector2::new(0.4, 0.001), 0.15, 0.078).unwrap();
        let (a, d) = shape_error(&est, &truth);
        assert!((a - 0.03).abs() < 1e-9, "{a}");
        assert!((d - 0.002).abs() < 1e-9, "{d}");
    }

    #[test]
    fn medians() {
        assert_eq!(median([3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median([4.0, 1.0, 2.0, 3.0]), Some(2.5));
        assert_eq!(median([f64::NAN]), None);
    }
}
