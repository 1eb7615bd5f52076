//! Mass functions (basic probability assignments, BPAs).
//!
//! * [`MassFunction`] can only hold a valid normalised BPA: masses finite and non-negative,
//!   summing to 1, none on the empty set. Every constructor checks this; every operation of the
//!   crate preserves it.
//! * [`ConjunctiveMass`] is the unnormalised result of the conjunctive rule (54): it also
//!   carries m(∅), the conflict κ of (55). [`ConjunctiveMass::normalise`] turns it into a
//!   [`MassFunction`] (Dempster's rule, (53)), [`ConjunctiveMass::yager`] by Yager's rule.

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::error::{EvidenceError, Result};
use crate::focal::FocalSet;
use crate::frame::{Frame, MAX_DENSE_SIZE};
use crate::store::{INLINE_MAX, Store, StoreIter};

/// How far the given masses may sum from 1 before a [`MassFunction`] refuses them.
///
/// Masses within the tolerance are rescaled to sum to 1.
pub const SUM_TOLERANCE: f64 = 1e-9;

/// The most focal sets a mass function (a [`MassFunction`], a [`ConjunctiveMass`], the result
/// of any combination) holds: 2^20, every subset of a frame of
/// [`MAX_DENSE_SIZE`] elements, about 16 MB of masses. Beyond it
/// [`EvidenceError::TooManyFocalSets`]: on a large frame the conjunctive combination of a few
/// sources of 64 focal sets each can otherwise have billions of focal sets (minutes and
/// gigabytes before this limit).
pub const MAX_FOCAL_SETS: usize = 1 << MAX_DENSE_SIZE;

/// [`EvidenceError::TooManyFocalSets`] when `count` exceeds [`MAX_FOCAL_SETS`].
pub(crate) fn check_focal_count(count: usize) -> Result<()> {
    if count > MAX_FOCAL_SETS {
        return Err(EvidenceError::TooManyFocalSets {
            count,
            max: MAX_FOCAL_SETS,
        });
    }
    Ok(())
}

/// A normalised basic probability assignment m: 2^Θ → [0, 1] with m(∅) = 0 and Σ m(A) = 1.
///
/// ```
/// use msp_evidence::{FocalSet, Frame, MassFunction};
///
/// let frame = Frame::new(3)?;
/// let a = FocalSet::from_bits(0b001);
/// let m = MassFunction::new(frame, [(a, 0.6), (frame.full(), 0.4)])?;
/// assert_eq!(m.mass(a), 0.6);
/// assert_eq!(m.focal_count(), 2);
/// assert!(MassFunction::new(frame, [(a, 0.6)]).is_err()); // sums to 0.6
/// # Ok::<(), msp_evidence::EvidenceError>(())
/// ```
///
/// Equality (`==`) compares the frames and the focal sets with their masses, exactly: two mass
/// functions are equal when they give every set the same mass, whatever memory layout each
/// happens to hold its masses in.
#[derive(Clone, Debug)]
pub struct MassFunction {
    frame: Frame,
    store: Store,
}

impl PartialEq for MassFunction {
    fn eq(&self, other: &Self) -> bool {
        self.frame == other.frame && self.focal_sets().eq(other.focal_sets())
    }
}

impl MassFunction {
    /// The mass function of the given `(set, mass)` pairs.
    ///
    /// Errors: a set outside the frame, a set listed twice, a negative or non-finite mass,
    /// positive mass on the empty set, masses not summing to 1 within [`SUM_TOLERANCE`], or
    /// more than [`MAX_FOCAL_SETS`] focal sets.
    /// Zero masses are dropped; the rest are rescaled to sum to 1 exactly (to rounding).
    pub fn new<I>(frame: Frame, masses: I) -> Result<Self>
    where
        I: IntoIterator<Item = (FocalSet, f64)>,
    {
        let check = |set: FocalSet, mass: f64| -> Result<bool> {
            frame.check(set)?;
            if !(mass.is_finite() && mass >= 0.0) {
                return Err(EvidenceError::InvalidMass { set, mass });
            }
            if set.is_empty() && mass > 0.0 {
                return Err(EvidenceError::MassOnEmptySet { mass });
            }
            Ok(mass > 0.0)
        };
        let size = frame.size();
        let store = if size <= INLINE_MAX {
            // Allocation-free path of the decision frame.
            let mut table = [0.0; 4];
            let mut seen = 0u8;
            for (set, mass) in masses {
                if check(set, mass)? {
                    let bit = 1 << set.bits();
                    if seen & bit != 0 {
                        return Err(EvidenceError::DuplicateSet { set });
                    }
                    seen |= bit;
                    table[set.bits() as usize] = mass;
                }
            }
            Store::Inline(table)
        } else {
            let mut entries = Vec::new();
            for (set, mass) in masses {
                if check(set, mass)? {
                    entries.push((set, mass));
                }
            }
            check_focal_count(entries.len())?;
            entries.sort_unstable_by_key(|&(set, _)| set);
            if let Some(pair) = entries.windows(2).find(|w| w[0].0 == w[1].0) {
                return Err(EvidenceError::DuplicateSet { set: pair[0].0 });
            }
            Store::from_sorted(size, entries)
        };
        let sum = store.non_empty_sum();
        if (sum - 1.0).abs() > SUM_TOLERANCE {
            return Err(EvidenceError::NotNormalised {
                sum,
                tolerance: SUM_TOLERANCE,
            });
        }
        let mut store = store;
        store.normalise_non_empty(sum);
        Ok(MassFunction { frame, store })
    }

    /// The vacuous mass function, m(Θ) = 1: total ignorance.
    pub fn vacuous(frame: Frame) -> Self {
        MassFunction {
            frame,
            store: Store::single(frame.size(), frame.full()),
        }
    }

    /// The categorical mass function m(A) = 1 of a non-empty set `A` of the frame.
    pub fn categorical(frame: Frame, set: FocalSet) -> Result<Self> {
        MassFunction::new(frame, [(set, 1.0)])
    }

    /// The Bayesian mass function of a probability distribution over the elements
    /// (`probabilities[i]` on `{i}`; one per element, summing to 1).
    pub fn bayesian(frame: Frame, probabilities: &[f64]) -> Result<Self> {
        if probabilities.len() != frame.size() {
            return Err(EvidenceError::LengthMismatch {
                field: "probabilities".into(),
                expected: frame.size(),
                actual: probabilities.len(),
            });
        }
        MassFunction::new(
            frame,
            probabilities
                .iter()
                .enumerate()
                .map(|(i, &p)| (FocalSet::from_bits(1 << i), p)),
        )
    }

    /// The frame of discernment.
    pub fn frame(&self) -> Frame {
        self.frame
    }

    /// The mass m(A) of a set (0 for a set that is not focal).
    pub fn mass(&self, set: FocalSet) -> f64 {
        self.store.get(set)
    }

    /// The focal sets (sets of positive mass) with their masses, in increasing order of bits.
    pub fn focal_sets(&self) -> FocalSets<'_> {
        FocalSets(self.store.iter())
    }

    /// The number of focal sets.
    pub fn focal_count(&self) -> usize {
        self.store.focal_count()
    }

    /// The core: the union of the focal sets.
    pub fn core(&self) -> FocalSet {
        self.store.core()
    }

    /// Whether every focal set is a singleton (the mass function is a probability distribution).
    pub fn is_bayesian(&self) -> bool {
        self.focal_sets().all(|(set, _)| set.len() == 1)
    }

    /// Whether the mass function is vacuous (m(Θ) = 1).
    pub fn is_vacuous(&self) -> bool {
        self.mass(self.frame.full()) == 1.0
    }

    /// The largest |m(A) - m'(A)| over all sets; infinite if the frames differ.
    pub fn max_abs_difference(&self, other: &MassFunction) -> f64 {
        max_abs_difference(self.frame, &self.store, other.frame, &other.store)
    }

    /// All 2^n masses, indexed by the bits of the set (frames of at most
    /// [`MAX_DENSE_SIZE`] elements).
    pub fn to_dense(&self) -> Result<Vec<f64>> {
        dense_table(self.frame, &self.store)
    }

    /// Wraps a store produced by an operation that preserves normalisation.
    pub(crate) fn from_store(frame: Frame, store: Store) -> Self {
        MassFunction { frame, store }
    }

    pub(crate) fn store(&self) -> &Store {
        &self.store
    }
}

/// The unnormalised result of the conjunctive rule (54): masses on the subsets of the frame,
/// the empty set included, summing to 1. m(∅) is the conflict κ of (55).
///
/// Equality compares the frames and the sets of positive mass (∅ included) with their masses,
/// exactly, whatever the memory layout.
#[derive(Clone, Debug)]
pub struct ConjunctiveMass {
    frame: Frame,
    store: Store,
}

impl PartialEq for ConjunctiveMass {
    fn eq(&self, other: &Self) -> bool {
        self.frame == other.frame && self.focal_sets().eq(other.focal_sets())
    }
}

impl ConjunctiveMass {
    /// The frame of discernment.
    pub fn frame(&self) -> Frame {
        self.frame
    }

    /// The mass of a set (of the empty set too).
    pub fn mass(&self, set: FocalSet) -> f64 {
        self.store.get(set)
    }

    /// The conflict κ = m(∅) of (55).
    pub fn conflict(&self) -> f64 {
        self.store.get(FocalSet::EMPTY)
    }

    /// The sets of positive mass (the empty set first if it has any) with their masses.
    pub fn focal_sets(&self) -> FocalSets<'_> {
        FocalSets(self.store.iter())
    }

    /// The number of sets of positive mass, the empty set included.
    pub fn focal_count(&self) -> usize {
        self.store.focal_count()
    }

    /// The largest |m(A) - m'(A)| over all sets, ∅ included; infinite if the frames differ.
    pub fn max_abs_difference(&self, other: &ConjunctiveMass) -> f64 {
        max_abs_difference(self.frame, &self.store, other.frame, &other.store)
    }

    /// All 2^n masses, ∅ at index 0 (frames of at most [`MAX_DENSE_SIZE`] elements).
    pub fn to_dense(&self) -> Result<Vec<f64>> {
        dense_table(self.frame, &self.store)
    }

    /// Dempster's normalisation (53): drops m(∅) and divides the other masses by their sum.
    ///
    /// The divisor is the sum of the non-empty masses itself, not `1 - κ`: when κ is near 1,
    /// `1 - κ` keeps few significant digits and the result can sum to more than 1.
    /// Errors with [`EvidenceError::TotalConflict`] when no non-empty set has mass.
    pub fn normalise(&self) -> Result<MassFunction> {
        let total = self.store.non_empty_sum();
        // Masses are never negative nor NaN: `total` is 0 exactly when nothing is left.
        if total == 0.0 {
            return Err(EvidenceError::TotalConflict);
        }
        let mut store = self.store.clone();
        store.normalise_non_empty(total);
        Ok(MassFunction::from_store(self.frame, store))
    }

    /// Yager's rule: the conflict m(∅) is moved onto the whole frame Θ (ignorance).
    ///
    /// The result is rescaled by its sum (1 to rounding), so that no mass exceeds 1.
    pub fn yager(&self) -> MassFunction {
        let mut store = self.store.clone();
        store.move_empty_to(self.frame.full());
        let total = store.non_empty_sum();
        if total > 0.0 {
            store.normalise_non_empty(total);
        }
        MassFunction::from_store(self.frame, store)
    }

    pub(crate) fn from_store(frame: Frame, store: Store) -> Self {
        ConjunctiveMass { frame, store }
    }

    pub(crate) fn store(&self) -> &Store {
        &self.store
    }
}

impl From<MassFunction> for ConjunctiveMass {
    /// A normalised mass function is an unnormalised one with m(∅) = 0.
    fn from(m: MassFunction) -> Self {
        ConjunctiveMass {
            frame: m.frame,
            store: m.store,
        }
    }
}

impl From<&MassFunction> for ConjunctiveMass {
    fn from(m: &MassFunction) -> Self {
        ConjunctiveMass::from(m.clone())
    }
}

/// Iterator over the `(set, mass)` pairs of positive mass, in increasing order of bits.
#[derive(Clone, Debug)]
pub struct FocalSets<'a>(StoreIter<'a>);

impl Iterator for FocalSets<'_> {
    type Item = (FocalSet, f64);
    fn next(&mut self) -> Option<(FocalSet, f64)> {
        self.0.next()
    }
}

fn max_abs_difference(fa: Frame, a: &Store, fb: Frame, b: &Store) -> f64 {
    if fa != fb {
        return f64::INFINITY;
    }
    let one_way = |x: &Store, y: &Store| {
        x.iter()
            .map(|(set, m)| (m - y.get(set)).abs())
            .fold(0.0, f64::max)
    };
    one_way(a, b).max(one_way(b, a))
}

fn dense_table(frame: Frame, store: &Store) -> Result<Vec<f64>> {
    if frame.size() > MAX_DENSE_SIZE {
        return Err(EvidenceError::DenseLimit {
            size: frame.size(),
            max: MAX_DENSE_SIZE,
        });
    }
    Ok(store.to_table(frame.size()))
}

/// The wire form of a mass function: `{"frame_size": n, "focal": [[bits, mass], ...]}`.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Wire {
    frame_size: usize,
    focal: Vec<(FocalSet, f64)>,
}

impl Serialize for MassFunction {
    fn serialize<S: Serializer>(&self, serializer: S) -> core::result::Result<S::Ok, S::Error> {
        Wire {
            frame_size: self.frame.size(),
            focal: self.focal_sets().collect(),
        }
        .serialize(serializer)
    }
}

impl<'de> Deserialize<'de> for MassFunction {
    /// Validates as [`MassFunction::new`] does.
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> core::result::Result<Self, D::Error> {
        use serde::de::Error;
        let wire = Wire::deserialize(deserializer)?;
        let frame = Frame::new(wire.frame_size).map_err(D::Error::custom)?;
        MassFunction::new(frame, wire.focal).map_err(D::Error::custom)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set(bits: u64) -> FocalSet {
        FocalSet::from_bits(bits)
    }

    #[test]
    fn rejects_invalid_bpas() {
        let f = Frame::new(3).unwrap();
        let f2 = Frame::BINARY;
        for frame in [f, f2] {
            assert_eq!(
                MassFunction::new(frame, [(set(0), 0.5), (set(1), 0.5)]),
                Err(EvidenceError::MassOnEmptySet { mass: 0.5 })
            );
            assert_eq!(
                MassFunction::new(frame, [(set(1), -0.5), (set(2), 1.5)]),
                Err(EvidenceError::InvalidMass {
                    set: set(1),
                    mass: -0.5
                })
            );
            assert!(matches!(
                MassFunction::new(frame, [(set(1), f64::NAN)]),
                Err(EvidenceError::InvalidMass { .. })
            ));
            assert!(matches!(
                MassFunction::new(frame, [(set(1), 0.5), (set(1), 0.5)]),
                Err(EvidenceError::DuplicateSet { .. })
            ));
            assert!(matches!(
                MassFunction::new(frame, [(set(1), 0.5), (set(2), 0.4)]),
                Err(EvidenceError::NotNormalised { .. })
            ));
            assert!(matches!(
                MassFunction::new(frame, [(set(8), 1.0)]),
                Err(EvidenceError::SetOutsideFrame { .. })
            ));
            assert!(matches!(
                MassFunction::new(frame, []),
                Err(EvidenceError::NotNormalised { .. })
            ));
        }
    }

    #[test]
    fn at_most_max_focal_sets() {
        let frame = Frame::new(64).unwrap();
        let masses = |n: usize| (1..=n as u64).map(move |b| (set(b), 1.0 / n as f64));
        assert_eq!(
            MassFunction::new(frame, masses(MAX_FOCAL_SETS + 1)),
            Err(EvidenceError::TooManyFocalSets {
                count: MAX_FOCAL_SETS + 1,
                max: MAX_FOCAL_SETS
            })
        );
        let at = MassFunction::new(frame, masses(MAX_FOCAL_SETS)).unwrap();
        assert_eq!(at.focal_count(), MAX_FOCAL_SETS);
        // Every subset of the largest dense frame fits.
        assert_eq!(MAX_FOCAL_SETS, 1 << MAX_DENSE_SIZE);
    }

    #[test]
    fn accepts_and_rescales_within_tolerance() {
        let f = Frame::new(4).unwrap();
        let m =
            MassFunction::new(f, [(set(1), 0.5 + 4e-10), (set(6), 0.5), (set(2), 0.0)]).unwrap();
        assert_eq!(m.focal_count(), 2);
        let total: f64 = m.focal_sets().map(|(_, x)| x).sum();
        assert!((total - 1.0).abs() < 1e-15);
        assert_eq!(m.core(), set(7));
        assert!(!m.is_bayesian());
        assert!(MassFunction::vacuous(f).is_vacuous());
        // Mass on anything but the frame is not vacuous, even with most of it on the frame.
        assert!(!m.is_vacuous());
        assert!(!MassFunction::bayesian(f, &[0.25; 4]).unwrap().is_vacuous());
        assert!(MassFunction::vacuous(f).discount(0.5).unwrap().is_vacuous());
        assert!(MassFunction::bayesian(f, &[0.25; 4]).unwrap().is_bayesian());
        assert!(MassFunction::bayesian(f, &[0.5; 2]).is_err());
    }

    #[test]
    fn serde_round_trip_validates() {
        let f = Frame::new(3).unwrap();
        let m = MassFunction::new(f, [(set(1), 0.25), (set(7), 0.75)]).unwrap();
        let json = serde_json::to_string(&m).unwrap();
        assert_eq!(json, r#"{"frame_size":3,"focal":[[1,0.25],[7,0.75]]}"#);
        assert_eq!(serde_json::from_str::<MassFunction>(&json).unwrap(), m);
        let bad = r#"{"frame_size":3,"focal":[[1,0.25],[7,0.7]]}"#;
        assert!(serde_json::from_str::<MassFunction>(bad).is_err());
    }

    #[test]
    fn normalisation_and_yager_of_a_conflicting_result() {
        let f = Frame::new(3).unwrap();
        let c = ConjunctiveMass::from_store(f, Store::Sparse(vec![(set(0), 0.75), (set(2), 0.25)]));
        assert_eq!(c.conflict(), 0.75);
        assert_eq!(c.normalise().unwrap().mass(set(2)), 1.0);
        let y = c.yager();
        assert_eq!(y.mass(f.full()), 0.75);
        assert_eq!(y.mass(set(2)), 0.25);
        let total = ConjunctiveMass::from_store(f, Store::single(3, FocalSet::EMPTY));
        assert_eq!(total.normalise(), Err(EvidenceError::TotalConflict));
        assert!(total.yager().is_vacuous());
        // Yager's rule onto a frame that already has mass: the conflict adds to it, and the
        // frame stays one focal set.
        let with_frame = ConjunctiveMass::from_store(
            f,
            Store::Sparse(vec![(set(0), 0.3), (set(1), 0.5), (set(7), 0.2)]),
        );
        let y = with_frame.yager();
        assert!((y.mass(f.full()) - 0.5).abs() < 1e-15, "{y:?}");
        assert!((y.mass(set(1)) - 0.5).abs() < 1e-15);
        assert_eq!(y.focal_count(), 2);
        // The distance between two conjunctive results counts the empty set too, and is
        // infinite across frames.
        assert_eq!(c.max_abs_difference(&c), 0.0);
        assert_eq!(c.max_abs_difference(&total), 0.25);
        assert_eq!(total.max_abs_difference(&c), 0.25);
        let other = ConjunctiveMass::from_store(Frame::new(4).unwrap(), Store::single(4, set(1)));
        assert_eq!(c.max_abs_difference(&other), f64::INFINITY);
    }

    #[test]
    fn equality_ignores_the_layout() {
        // {0}: .5, {1}: .5 ⊕ {0}: 1 on a 3-element frame: the conjunctive table is dense
        // (∅ and {0}), and stays dense once ∅ is dropped; categorical({0}) is sparse.
        let f = Frame::new(3).unwrap();
        let half = MassFunction::new(f, [(set(1), 0.5), (set(2), 0.5)]).unwrap();
        let zero = MassFunction::categorical(f, set(1)).unwrap();
        let c = crate::combine::dempster(&half, &zero).unwrap();
        assert!(matches!(c.mass.store(), Store::Dense(_)));
        assert!(matches!(zero.store(), Store::Sparse(_)));
        assert_eq!(c.mass, zero);
        assert_eq!(c.conflict, 0.5);
        // Equal masses exactly, not to a tolerance; frames must match too.
        let near = MassFunction::new(f, [(set(1), 0.5 + 1e-12), (set(2), 0.5 - 1e-12)]).unwrap();
        assert_ne!(near, half);
        assert_ne!(
            MassFunction::vacuous(f),
            MassFunction::vacuous(Frame::new(4).unwrap())
        );
        let dense = ConjunctiveMass::from_store(
            f,
            Store::from_table(3, vec![0.5, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
        );
        let sparse =
            ConjunctiveMass::from_store(f, Store::Sparse(vec![(set(0), 0.5), (set(1), 0.5)]));
        assert_eq!(dense, sparse);
        assert_ne!(dense, ConjunctiveMass::from(&zero));
    }
}
