//! Property tests of the laws of the combination rules and measures.
//!
//! Every test is named `prop_*` so that `cargo xtask props` runs them with many cases;
//! frames stay at most 6 elements to keep each case in the microseconds.
#![cfg(test)]

use std::collections::BTreeMap;

use msp_evidence::combine::{self, Algorithm};
use msp_evidence::fuzzy::fuzzy_bpa;
use msp_evidence::{ConjunctiveMass, EvidenceError, FocalSet, Frame, MassFunction};
use proptest::prelude::*;

/// Agreement of results computed in different orders or by different algorithms.
const TOLERANCE: f64 = 1e-9;

/// A mass function on a frame of `n` elements with 1 to 6 random non-empty focal sets.
fn mass_on(n: usize) -> impl Strategy<Value = MassFunction> {
    let full = (1u64 << n) - 1;
    prop::collection::vec((1..=full, 0.01f64..1.0), 1..=6).prop_map(move |entries| {
        let mut weights = BTreeMap::new();
        for (bits, w) in entries {
            *weights.entry(bits).or_insert(0.0) += w;
        }
        let total: f64 = weights.values().sum();
        let masses = weights
            .into_iter()
            .map(|(bits, w)| (FocalSet::from_bits(bits), w / total));
        MassFunction::new(Frame::new(n).unwrap(), masses).unwrap()
    })
}

/// `count` mass functions on one random frame of 1 to 5 elements.
fn masses(count: usize) -> impl Strategy<Value = Vec<MassFunction>> {
    (1usize..=5).prop_flat_map(move |n| prop::collection::vec(mass_on(n), count))
}

/// A dense mass function: every non-empty subset of a frame of `n` elements may be focal (Θ
/// always is, so that some mass exists).
fn dense_on(n: usize) -> impl Strategy<Value = MassFunction> {
    prop::collection::vec(prop_oneof![Just(0.0), 0.01f64..1.0], (1 << n) - 2).prop_map(
        move |mut weights| {
            weights.push(0.5);
            let total: f64 = weights.iter().sum();
            let masses = weights
                .iter()
                .enumerate()
                .map(|(i, w)| (FocalSet::from_bits(i as u64 + 1), w / total));
            MassFunction::new(Frame::new(n).unwrap(), masses).unwrap()
        },
    )
}

/// A Bayesian mass function (a probability distribution) on `n` elements.
fn bayesian_on(n: usize) -> impl Strategy<Value = MassFunction> {
    prop::collection::vec(0.01f64..1.0, n).prop_map(move |w| {
        let total: f64 = w.iter().sum();
        let p: Vec<f64> = w.iter().map(|x| x / total).collect();
        MassFunction::bayesian(Frame::new(n).unwrap(), &p).unwrap()
    })
}

fn sum_of(m: &MassFunction) -> f64 {
    m.focal_sets().map(|(_, x)| x).sum()
}

fn assert_close(a: &MassFunction, b: &MassFunction) -> Result<(), TestCaseError> {
    let d = a.max_abs_difference(b);
    prop_assert!(d < TOLERANCE, "differ by {d}:\n{a:?}\n{b:?}");
    Ok(())
}

/// Equal results, or total conflict on both sides.
fn assert_same_outcome(
    a: Result<MassFunction, EvidenceError>,
    b: Result<MassFunction, EvidenceError>,
) -> Result<(), TestCaseError> {
    match (a, b) {
        (Ok(a), Ok(b)) => assert_close(&a, &b),
        (Err(EvidenceError::TotalConflict), Err(EvidenceError::TotalConflict)) => Ok(()),
        (a, b) => Err(TestCaseError::fail(format!("{a:?} vs {b:?}"))),
    }
}

fn dempster(a: &MassFunction, b: &MassFunction) -> Result<MassFunction, EvidenceError> {
    combine::dempster(a, b).map(|c| c.mass)
}

proptest! {
    #[test]
    fn prop_dempster_is_commutative(m in masses(2)) {
        assert_same_outcome(dempster(&m[0], &m[1]), dempster(&m[1], &m[0]))?;
        if let (Ok(x), Ok(y)) = (combine::dempster(&m[0], &m[1]), combine::dempster(&m[1], &m[0])) {
            prop_assert!((x.conflict - y.conflict).abs() < TOLERANCE);
        }
    }

    #[test]
    fn prop_dempster_is_associative(m in masses(3)) {
        let left = dempster(&m[0], &m[1]).and_then(|ab| dempster(&ab, &m[2]));
        let right = dempster(&m[1], &m[2]).and_then(|bc| dempster(&m[0], &bc));
        assert_same_outcome(left, right)?;
    }

    #[test]
    fn prop_conjunctive_is_commutative(m in masses(2)) {
        let ab = combine::conjunctive(&m[0], &m[1]).unwrap();
        let ba = combine::conjunctive(&m[1], &m[0]).unwrap();
        prop_assert!(ab.max_abs_difference(&ba) < TOLERANCE);
    }

    #[test]
    fn prop_conjunctive_is_associative(m in masses(3)) {
        let [a, b, c] = [0, 1, 2].map(|i| ConjunctiveMass::from(&m[i]));
        let left = a.conjunctive(&b).unwrap().conjunctive(&c).unwrap();
        let right = a.conjunctive(&b.conjunctive(&c).unwrap()).unwrap();
        prop_assert!(left.max_abs_difference(&right) < TOLERANCE);
    }

    #[test]
    fn prop_disjunctive_is_commutative(m in masses(2)) {
        assert_close(
            &combine::disjunctive(&m[0], &m[1]).unwrap(),
            &combine::disjunctive(&m[1], &m[0]).unwrap(),
        )?;
    }

    #[test]
    fn prop_disjunctive_is_associative(m in masses(3)) {
        let ab = combine::disjunctive(&m[0], &m[1]).unwrap();
        let bc = combine::disjunctive(&m[1], &m[2]).unwrap();
        assert_close(
            &combine::disjunctive(&ab, &m[2]).unwrap(),
            &combine::disjunctive(&m[0], &bc).unwrap(),
        )?;
    }

    #[test]
    fn prop_vacuous_is_identity_of_dempster_and_conjunctive(m in masses(1)) {
        let vacuous = MassFunction::vacuous(m[0].frame());
        let c = combine::dempster(&m[0], &vacuous).unwrap();
        assert_close(&c.mass, &m[0])?;
        prop_assert_eq!(c.conflict, 0.0);
        let joint = combine::conjunctive(&vacuous, &m[0]).unwrap();
        prop_assert!(joint.max_abs_difference(&ConjunctiveMass::from(&m[0])) < TOLERANCE);
    }

    #[test]
    fn prop_vacuous_absorbs_disjunctive(m in masses(1)) {
        let vacuous = MassFunction::vacuous(m[0].frame());
        prop_assert!(combine::disjunctive(&m[0], &vacuous).unwrap().is_vacuous());
        prop_assert!(combine::disjunctive(&vacuous, &m[0]).unwrap().is_vacuous());
    }

    #[test]
    fn prop_results_are_normalised(m in masses(3)) {
        let mut results = vec![
            combine::disjunctive_all(&m).unwrap(),
            combine::yager(&m).unwrap(),
        ];
        if let Ok(c) = combine::dempster_all(&m) {
            prop_assert!((0.0..=1.0).contains(&c.conflict));
            results.push(c.mass);
        }
        for r in &results {
            prop_assert!((sum_of(r) - 1.0).abs() < 1e-12, "{r:?}");
            prop_assert_eq!(r.mass(FocalSet::EMPTY), 0.0);
            prop_assert!(r.focal_sets().all(|(_, x)| x > 0.0 && x <= 1.0));
        }
        let joint = combine::conjunctive_all(&m).unwrap();
        let total: f64 = joint.focal_sets().map(|(_, x)| x).sum();
        prop_assert!((total - 1.0).abs() < 1e-12);
    }

    #[test]
    fn prop_dempster_all_normalises_the_joint_conjunctive(m in masses(3)) {
        let joint = combine::conjunctive_all(&m).unwrap();
        match combine::dempster_all(&m) {
            Ok(c) => {
                assert_close(&c.mass, &joint.normalise().unwrap())?;
                prop_assert!((c.conflict - joint.conflict()).abs() < TOLERANCE);
            }
            Err(e) => {
                prop_assert_eq!(e, EvidenceError::TotalConflict);
                prop_assert_eq!(joint.normalise(), Err(EvidenceError::TotalConflict));
            }
        }
    }

    #[test]
    fn prop_yager_moves_the_conflict_to_the_frame(m in masses(3)) {
        let joint = combine::conjunctive_all(&m).unwrap();
        let y = combine::yager(&m).unwrap();
        let full = y.frame().full();
        prop_assert!((y.mass(full) - joint.mass(full) - joint.conflict()).abs() < TOLERANCE);
        for (set, x) in joint.focal_sets().filter(|&(s, _)| !s.is_empty() && s != full) {
            prop_assert!((y.mass(set) - x).abs() < TOLERANCE);
        }
    }

    #[test]
    fn prop_bayesian_masses_combine_as_the_normalised_product(
        (a, b) in (1usize..=6).prop_flat_map(|n| (bayesian_on(n), bayesian_on(n)))
    ) {
        let c = combine::dempster(&a, &b).unwrap();
        let n = a.frame().size();
        let products: Vec<f64> = (0..n)
            .map(|i| {
                let x = FocalSet::from_bits(1 << i);
                a.mass(x) * b.mass(x)
            })
            .collect();
        let total: f64 = products.iter().sum();
        prop_assert!(c.mass.is_bayesian());
        for (i, p) in products.iter().enumerate() {
            prop_assert!((c.mass.mass(FocalSet::from_bits(1 << i)) - p / total).abs() < TOLERANCE);
        }
        prop_assert!((c.conflict - (1.0 - total)).abs() < TOLERANCE);
    }

    #[test]
    fn prop_belief_below_pignistic_below_plausibility(m in masses(1)) {
        let m = &m[0];
        let betp = m.pignistic();
        let full = m.frame().full();
        for bits in 0..=full.bits() {
            let set = FocalSet::from_bits(bits);
            let (bel, p, pl) = (m.belief(set), betp.of_set(set), m.plausibility(set));
            prop_assert!(bel <= p + 1e-12 && p <= pl + 1e-12, "{set:?}: {bel} {p} {pl}");
            let complement = FocalSet::from_bits(full.bits() & !bits);
            prop_assert!((bel - (1.0 - m.plausibility(complement))).abs() < 1e-12);
            prop_assert!(m.commonality(set) <= pl + 1e-12 || set.is_empty());
        }
    }

    #[test]
    fn prop_discounting_by_one_is_identity_and_by_zero_is_vacuous(
        m in masses(1),
        alpha in 0.0f64..=1.0,
    ) {
        let m = &m[0];
        prop_assert_eq!(&m.discount(1.0).unwrap(), m);
        prop_assert!(m.discount(0.0).unwrap().is_vacuous());
        let d = m.discount(alpha).unwrap();
        prop_assert!((sum_of(&d) - 1.0).abs() < 1e-12);
        prop_assert!(d.mass(m.frame().full()) >= 1.0 - alpha - 1e-15);
    }

    #[test]
    fn prop_discounted_sources_never_conflict_totally(
        m in masses(2),
        alpha in 0.0f64..0.999,
    ) {
        let a = m[0].discount(alpha).unwrap();
        let b = m[1].discount(alpha).unwrap();
        let c = combine::dempster(&a, &b).unwrap();
        prop_assert!(c.conflict <= alpha * alpha + 1e-12);
    }

    #[test]
    fn prop_transform_agrees_with_pairwise(
        (a, b) in (1usize..=6).prop_flat_map(|n| {
            (prop_oneof![dense_on(n), mass_on(n)], prop_oneof![dense_on(n), mass_on(n)])
        })
    ) {
        for algorithm in [Algorithm::Transform, Algorithm::Auto] {
            let fast = combine::conjunctive_with(&a, &b, algorithm).unwrap();
            let slow = combine::conjunctive_with(&a, &b, Algorithm::Pairwise).unwrap();
            prop_assert!(fast.max_abs_difference(&slow) < 1e-12, "{fast:?}\n{slow:?}");
            let fast = combine::disjunctive_with(&a, &b, algorithm).unwrap();
            let slow = combine::disjunctive_with(&a, &b, Algorithm::Pairwise).unwrap();
            prop_assert!(fast.max_abs_difference(&slow) < 1e-12, "{fast:?}\n{slow:?}");
        }
    }

    #[test]
    fn prop_fuzzy_bpa_is_normalised(mu in prop::collection::vec(0.0f64..=1.0, 2..=6)) {
        match fuzzy_bpa(&mu) {
            Ok(m) => {
                prop_assert!((sum_of(&m) - 1.0).abs() < 1e-12);
                let least = mu.iter().copied().fold(1.0, f64::min);
                let l = mu.iter().sum::<f64>() + least;
                prop_assert!((m.mass(m.frame().full()) - least / l).abs() < 1e-12);
            }
            Err(e) => {
                prop_assert_eq!(e, EvidenceError::ZeroNormalisation);
                prop_assert!(mu.iter().all(|&x| x == 0.0));
            }
        }
    }
}

/// The commonality `q(A) = sum over B containing A of m(B)` of a (possibly unnormalised)
/// mass given by its focal sets.
fn commonality_of(focal: impl Iterator<Item = (FocalSet, f64)>, a: FocalSet) -> f64 {
    focal
        .filter(|(b, _)| a.is_subset_of(*b))
        .map(|(_, m)| m)
        .sum()
}

/// The mass with its frame's elements renamed by `perm` (element `i` becomes `perm[i]`).
fn permuted(m: &MassFunction, perm: &[usize]) -> MassFunction {
    let rename = |set: FocalSet| {
        FocalSet::from_bits(
            set.elements()
                .map(|i| 1u64 << perm[i])
                .fold(0, |acc, b| acc | b),
        )
    };
    MassFunction::new(m.frame(), m.focal_sets().map(|(set, x)| (rename(set), x))).unwrap()
}

/// A mass and a permutation of its frame's elements.
fn mass_and_permutation() -> impl Strategy<Value = (MassFunction, Vec<usize>)> {
    (1usize..=5).prop_flat_map(|n| {
        (
            mass_on(n),
            Just((0..n).collect::<Vec<usize>>()).prop_shuffle(),
        )
    })
}

proptest! {
    /// The defining law of the conjunctive rule: it multiplies commonalities,
    /// `q_{1+2}(A) = q_1(A) q_2(A)` for every non-empty `A` (the unnormalised result).
    #[test]
    fn prop_conjunctive_multiplies_commonalities(m in masses(2)) {
        let c = combine::conjunctive(&m[0], &m[1]).unwrap();
        let n = m[0].frame().size();
        for bits in 1..(1u64 << n) {
            let a = FocalSet::from_bits(bits);
            let q = commonality_of(c.focal_sets(), a);
            let expected = m[0].commonality(a) * m[1].commonality(a);
            prop_assert!((q - expected).abs() < TOLERANCE, "A = {bits:b}: {q} vs {expected}");
        }
    }

    /// Its dual: the disjunctive rule multiplies implicabilities (for normalised masses the
    /// belief function), `b_{1u2}(A) = b_1(A) b_2(A)` for every `A`.
    #[test]
    fn prop_disjunctive_multiplies_implicabilities(m in masses(2)) {
        let d = combine::disjunctive(&m[0], &m[1]).unwrap();
        let n = m[0].frame().size();
        for bits in 1..(1u64 << n) {
            let a = FocalSet::from_bits(bits);
            let expected = m[0].belief(a) * m[1].belief(a);
            prop_assert!((d.belief(a) - expected).abs() < TOLERANCE, "A = {bits:b}");
        }
    }

    /// The pignistic transform is equivariant under any renaming of the frame's elements:
    /// renaming the mass renames its pignistic probabilities the same way. (A transform that
    /// gave each focal set's mass to its first element only fails this.)
    #[test]
    fn prop_pignistic_is_equivariant_under_permutations((m, perm) in mass_and_permutation()) {
        let p = m.pignistic();
        let q = permuted(&m, &perm).pignistic();
        for (i, &j) in perm.iter().enumerate() {
            prop_assert!(
                (p.probability(i) - q.probability(j)).abs() < TOLERANCE,
                "element {i} -> {j}: {} vs {}",
                p.probability(i),
                q.probability(j)
            );
        }
    }
}
