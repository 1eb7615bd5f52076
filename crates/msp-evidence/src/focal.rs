//! Subsets of a frame as 64-bit bitsets.
//!
//! Element `i` of a frame is bit `i` of a [`FocalSet`]; intersection and union are one
//! machine instruction each, which is what makes the combination rules cheap.

use core::fmt;
use core::ops::{BitAnd, BitOr};

use serde::{Deserialize, Serialize};

use crate::error::{EvidenceError, Result};

/// A subset of a frame of at most 64 elements: bit `i` set means element `i` is in the set.
///
/// The power set 2^Θ of the paper's (47) is the set of all values of this type whose bits lie
/// in the frame. Ordering is by the bit pattern, which puts every set after its subsets' lowest
/// bits and puts the whole frame last.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Default, Serialize, Deserialize)]
#[serde(transparent)]
pub struct FocalSet(u64);

impl FocalSet {
    /// The empty set ∅.
    pub const EMPTY: FocalSet = FocalSet(0);

    /// The set whose members are the set bits of `bits`.
    pub const fn from_bits(bits: u64) -> Self {
        FocalSet(bits)
    }

    /// The bit pattern of the set.
    pub const fn bits(self) -> u64 {
        self.0
    }

    /// The set `{index}`; `index` must be below 64.
    pub fn singleton(index: usize) -> Result<Self> {
        if index < 64 {
            Ok(FocalSet(1 << index))
        } else {
            Err(EvidenceError::ElementIndex {
                index,
                frame_size: 64,
            })
        }
    }

    /// The set of the given element indices (each below 64; repeats are harmless).
    pub fn from_elements<I: IntoIterator<Item = usize>>(indices: I) -> Result<Self> {
        indices
            .into_iter()
            .try_fold(FocalSet::EMPTY, |set, i| Ok(set | FocalSet::singleton(i)?))
    }

    /// The number of elements (cardinality |A|).
    pub const fn len(self) -> usize {
        self.0.count_ones() as usize
    }

    /// Whether this is the empty set.
    pub const fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// Whether element `index` is in the set.
    pub const fn contains(self, index: usize) -> bool {
        index < 64 && self.0 & (1 << index) != 0
    }

    /// A ∩ B.
    pub const fn intersection(self, other: FocalSet) -> FocalSet {
        FocalSet(self.0 & other.0)
    }

    /// A ∪ B.
    pub const fn union(self, other: FocalSet) -> FocalSet {
        FocalSet(self.0 | other.0)
    }

    /// Whether A ∩ B is not empty.
    pub const fn intersects(self, other: FocalSet) -> bool {
        self.0 & other.0 != 0
    }

    /// Whether A ⊆ B.
    pub const fn is_subset_of(self, other: FocalSet) -> bool {
        self.0 & !other.0 == 0
    }

    /// The element indices of the set, in increasing order.
    pub fn elements(self) -> Elements {
        Elements(self.0)
    }
}

impl BitAnd for FocalSet {
    type Output = FocalSet;
    fn bitand(self, rhs: FocalSet) -> FocalSet {
        self.intersection(rhs)
    }
}

impl BitOr for FocalSet {
    type Output = FocalSet;
    fn bitor(self, rhs: FocalSet) -> FocalSet {
        self.union(rhs)
    }
}

impl fmt::Debug for FocalSet {
    /// Writes the set as its element indices, e.g. `{0, 2}`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_set().entries(self.elements()).finish()
    }
}

/// Iterator over the element indices of a [`FocalSet`], from [`FocalSet::elements`].
#[derive(Clone, Debug)]
pub struct Elements(u64);

impl Iterator for Elements {
    type Item = usize;

    fn next(&mut self) -> Option<usize> {
        if self.0 == 0 {
            return None;
        }
        let index = self.0.trailing_zeros() as usize;
        self.0 &= self.0 - 1;
        Some(index)
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        let n = self.0.count_ones() as usize;
        (n, Some(n))
    }
}

impl ExactSizeIterator for Elements {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn set_algebra() {
        let a = FocalSet::from_elements([0, 2]).unwrap();
        let b = FocalSet::from_elements([2, 3]).unwrap();
        assert_eq!(a & b, FocalSet::singleton(2).unwrap());
        assert_eq!((a | b).len(), 3);
        assert!(a.intersects(b));
        assert!(!a.is_subset_of(b));
        assert!((a & b).is_subset_of(a));
        assert_eq!(a.elements().collect::<Vec<_>>(), vec![0, 2]);
        // Membership: in, out, and beyond the 64 elements a set can hold.
        assert!(a.contains(0) && a.contains(2));
        assert!(!a.contains(1) && !a.contains(3) && !a.contains(64));
        // The elements' iterator knows its exact length at every step.
        let mut it = FocalSet::from_elements([1, 5, 63]).unwrap().elements();
        assert_eq!((it.len(), it.size_hint()), (3, (3, Some(3))));
        it.next();
        assert_eq!((it.len(), it.size_hint()), (2, (2, Some(2))));
        it.by_ref().for_each(drop);
        assert_eq!((it.len(), it.size_hint()), (0, (0, Some(0))));
        assert_eq!(format!("{a:?}"), "{0, 2}");
        assert!(FocalSet::EMPTY.is_empty());
        assert!(FocalSet::singleton(64).is_err());
        assert!(!a.contains(64));
        assert!(FocalSet::singleton(63).unwrap().contains(63));
    }
}
