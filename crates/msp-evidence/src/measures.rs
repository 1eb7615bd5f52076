//! Belief, plausibility, commonality and the pignistic transform of a mass function.
//!
//! For every set A: bel(A) <= BetP(A) <= pl(A), with bel(A) = 1 - pl(Θ \ A).

use crate::focal::FocalSet;
use crate::mass::MassFunction;

impl MassFunction {
    /// Belief bel(A) = Σ_{∅ ≠ B ⊆ A} m(B): the mass that implies A.
    pub fn belief(&self, set: FocalSet) -> f64 {
        sum_where(self, |b| b.is_subset_of(set))
    }

    /// Plausibility pl(A) = Σ_{B ∩ A ≠ ∅} m(B): the mass that does not contradict A.
    pub fn plausibility(&self, set: FocalSet) -> f64 {
        sum_where(self, |b| b.intersects(set))
    }

    /// Commonality q(A) = Σ_{B ⊇ A} m(B) (so q(∅) = 1); the conjunctive rule multiplies
    /// commonalities.
    pub fn commonality(&self, set: FocalSet) -> f64 {
        sum_where(self, |b| set.is_subset_of(b))
    }

    /// The pignistic transform (Smets): BetP(x) = Σ_{A ∋ x} m(A) / |A|, each focal set's mass
    /// shared equally among its elements.
    pub fn pignistic(&self) -> Pignistic {
        let mut probabilities = vec![0.0; self.frame().size()];
        for (set, mass) in self.focal_sets() {
            let share = mass / set.len() as f64;
            for element in set.elements() {
                probabilities[element] += share;
            }
        }
        Pignistic { probabilities }
    }
}

/// Σ m(B) over the focal sets B that satisfy `keep`, at most 1.
fn sum_where(m: &MassFunction, keep: impl Fn(FocalSet) -> bool) -> f64 {
    let total: f64 = m
        .focal_sets()
        .filter(|&(set, _)| keep(set))
        .map(|(_, mass)| mass)
        .sum();
    total.min(1.0)
}

/// The pignistic probability distribution BetP over the elements of a frame, from
/// [`MassFunction::pignistic`].
#[derive(Clone, Debug, PartialEq)]
pub struct Pignistic {
    probabilities: Vec<f64>,
}

impl Pignistic {
    /// BetP({x}) of element `element` (0 outside the frame).
    pub fn probability(&self, element: usize) -> f64 {
        self.probabilities.get(element).copied().unwrap_or(0.0)
    }

    /// BetP(A) = Σ_{x ∈ A} BetP({x}), at most 1.
    pub fn of_set(&self, set: FocalSet) -> f64 {
        let total: f64 = set.elements().map(|x| self.probability(x)).sum();
        total.min(1.0)
    }

    /// The probabilities of the elements, in index order.
    pub fn as_slice(&self) -> &[f64] {
        &self.probabilities
    }
}

#[cfg(test)]
mod tests {
    use crate::{FocalSet, Frame, MassFunction};

    #[test]
    fn measures_of_a_small_example() {
        // m({a}) = 0.5, m({a, b}) = 0.3, m(Θ) = 0.2 on Θ = {a, b, c}.
        let frame = Frame::new(3).unwrap();
        let (a, ab, b, c) = (
            FocalSet::from_bits(0b001),
            FocalSet::from_bits(0b011),
            FocalSet::from_bits(0b010),
            FocalSet::from_bits(0b100),
        );
        let m = MassFunction::new(frame, [(a, 0.5), (ab, 0.3), (frame.full(), 0.2)]).unwrap();
        assert_eq!(m.belief(a), 0.5);
        assert_eq!(m.belief(ab), 0.8);
        assert_eq!(m.belief(b), 0.0);
        assert_eq!(m.plausibility(b), 0.5);
        assert_eq!(m.plausibility(c), 0.2);
        assert_eq!(m.commonality(b), 0.5);
        assert_eq!(m.commonality(FocalSet::EMPTY), 1.0);
        let p = m.pignistic();
        let third = 0.2 / 3.0;
        assert!((p.probability(0) - (0.5 + 0.15 + third)).abs() < 1e-15);
        assert!((p.probability(1) - (0.15 + third)).abs() < 1e-15);
        assert!((p.probability(2) - third).abs() < 1e-15);
        assert_eq!(p.probability(7), 0.0);
        assert!((p.of_set(frame.full()) - 1.0).abs() < 1e-15);
        // The slice holds one probability per element of the frame, in index order.
        let all: Vec<f64> = (0..3).map(|x| p.probability(x)).collect();
        assert_eq!(p.as_slice(), all.as_slice());
    }
}
