//! The histories `H_delta` and `H_l` of (23) and (29), kept as running sums.
//!
//! The paper keeps the whole set `H = {(value, credibility)}` and recomputes the reference
//! value `sum(v p) / sum(p)` from it. Only the two sums are needed, so a [`History`] holds
//! those (plus the count and the range of the values, for reporting): pushing is O(1), the
//! reference is O(1), and nothing allocates.
//!
//! A history starts empty (`t = 0`); an empty history has no reference (see
//! [`crate::mac::correct_quantity`] for what the first correction does then).

use msp_types::Error as TypesError;

use crate::error::{CorrectError, Result};

/// A credibility-weighted history of one quantity: running sums of `p` and `v p`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct History {
    count: u64,
    sum_credibility: f64,
    sum_weighted: f64,
    range: Option<(f64, f64)>,
}

impl History {
    /// An empty history (`H = {}` at `t = 0`).
    pub const fn new() -> Self {
        Self {
            count: 0,
            sum_credibility: 0.0,
            sum_weighted: 0.0,
            range: None,
        }
    }

    /// Appends `H_t = [value, credibility]` (`H <- H u {H_t}` of section 3.1.7).
    ///
    /// # Errors
    /// [`CorrectError::InvalidHistoryEntry`] when `value` is not finite or `credibility` is
    /// not in `(0, 1]`; the history is then unchanged.
    pub fn push(&mut self, value: f64, credibility: f64) -> Result<()> {
        msp_types::error::check_finite("history.value", value)
            .map_err(|source| CorrectError::InvalidHistoryEntry { source })?;
        msp_types::error::check_finite("history.credibility", credibility)
            .map_err(|source| CorrectError::InvalidHistoryEntry { source })?;
        if !(credibility > 0.0 && credibility <= 1.0) {
            return Err(CorrectError::InvalidHistoryEntry {
                source: TypesError::OutOfRange {
                    field: "history.credibility".to_owned(),
                    value: credibility,
                    requirement: "a credibility must lie in (0, 1]",
                },
            });
        }
        self.push_unchecked(value, credibility);
        Ok(())
    }

    /// [`push`](Self::push) for values the corrector has already validated.
    pub(crate) fn push_unchecked(&mut self, value: f64, credibility: f64) {
        self.count += 1;
        self.sum_credibility += credibility;
        self.sum_weighted += value * credibility;
        self.range = Some(match self.range {
            None => (value, value),
            Some((lo, hi)) => (lo.min(value), hi.max(value)),
        });
    }

    /// The reference value of (23) / (29): `sum_t(H_t1 H_t2) / sum_t(H_t2)`, the
    /// credibility-weighted mean of the history; `None` while the history is empty.
    ///
    /// A weighted mean with positive weights lies in the range of the values; the result is
    /// clamped to the tracked range so that rounding cannot push it out (a history of one
    /// repeated value gives exactly that value).
    pub fn reference(&self) -> Option<f64> {
        let (lo, hi) = self.range?;
        Some((self.sum_weighted / self.sum_credibility).clamp(lo, hi))
    }

    /// Number of entries.
    pub fn len(&self) -> u64 {
        self.count
    }

    /// Whether the history is empty.
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// `sum_t H_t2`, the total credibility.
    pub fn total_credibility(&self) -> f64 {
        self.sum_credibility
    }

    /// The smallest and largest value pushed, `None` while empty.
    pub fn range(&self) -> Option<(f64, f64)> {
        self.range
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn empty_history_has_no_reference() {
        let h = History::new();
        assert!(h.is_empty());
        assert_eq!(h.reference(), None);
        assert_eq!(h.range(), None);
        assert_eq!(h, History::default());
    }

    #[test]
    fn reference_is_the_credibility_weighted_mean() {
        let mut h = History::new();
        h.push(0.10, 1.0).unwrap();
        assert!(!h.is_empty() && h.len() == 1);
        h.push(0.13, 0.5).unwrap();
        h.push(0.12, 0.9).unwrap();
        // (0.10 * 1 + 0.13 * 0.5 + 0.12 * 0.9) / (1 + 0.5 + 0.9) = 0.273 / 2.4 = 0.11375
        assert!((h.reference().unwrap() - 0.11375).abs() < 1e-15);
        assert_eq!(h.len(), 3);
        assert!((h.total_credibility() - 2.4).abs() < 1e-15);
        assert_eq!(h.range(), Some((0.10, 0.13)));
    }

    #[test]
    fn bad_entries_are_rejected_and_leave_the_history_unchanged() {
        let mut h = History::new();
        h.push(1.0, 1.0).unwrap();
        let before = h;
        for (v, p) in [
            (f64::NAN, 1.0),
            (f64::INFINITY, 1.0),
            (1.0, 0.0),
            (1.0, -0.5),
            (1.0, 1.5),
            (1.0, f64::NAN),
        ] {
            let e = h.push(v, p).unwrap_err();
            assert!(
                matches!(e, CorrectError::InvalidHistoryEntry { .. }),
                "{v} {p}: {e}"
            );
            assert_eq!(h, before);
        }
        let e = h.push(1.0, 2.0).unwrap_err();
        assert!(e.to_string().contains("history.credibility"), "{e}");
    }

    proptest! {
        #[test]
        fn prop_reference_stays_within_the_range_of_the_history(
            entries in proptest::collection::vec((-10.0..10.0f64, 0.01..=1.0f64), 1..40),
        ) {
            let mut h = History::new();
            for &(v, p) in &entries {
                h.push(v, p).unwrap();
            }
            // Independent: the range and the weighted mean from the list itself.
            let lo = entries.iter().map(|e| e.0).fold(f64::INFINITY, f64::min);
            let hi = entries.iter().map(|e| e.0).fold(f64::NEG_INFINITY, f64::max);
            let mean = entries.iter().map(|e| e.0 * e.1).sum::<f64>()
                / entries.iter().map(|e| e.1).sum::<f64>();
            let r = h.reference().unwrap();
            prop_assert!(lo <= r && r <= hi, "{r} outside [{lo}, {hi}]");
            prop_assert!((r - mean).abs() <= 1e-9 * (1.0 + mean.abs()));
            prop_assert_eq!(h.range(), Some((lo, hi)));
            prop_assert_eq!(h.len(), entries.len() as u64);
        }

        #[test]
        fn prop_history_of_identical_values_references_that_value(
            v in -10.0..10.0f64, ps in proptest::collection::vec(0.01..=1.0f64, 1..40),
        ) {
            let mut h = History::new();
            for &p in &ps {
                h.push(v, p).unwrap();
            }
            prop_assert_eq!(h.reference(), Some(v));
        }
    }
}
