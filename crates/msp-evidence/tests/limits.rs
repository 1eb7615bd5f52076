//! The combination's limits, exactly at their boundaries (mutation testing showed them
//! untested): each limit is the largest value allowed, one more is refused.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use msp_evidence::combine::{
    Algorithm, MAX_PRODUCTS, conjunctive, conjunctive_with, disjunctive, disjunctive_with,
};
use msp_evidence::frame::MAX_DENSE_SIZE;
use msp_evidence::mass::MAX_FOCAL_SETS;
use msp_evidence::rules::{MAX_COMBINATIONS, dubois_prade};
use msp_evidence::{EvidenceError, FocalSet, Frame, MassFunction};

/// `n` focal sets of equal mass: `{always} ∪ S` for the `n` subsets `S` of `bits` taken in
/// counting order (`bits` lists the element indices used).
fn spread(frame: Frame, always: usize, bits: &[usize], n: usize) -> MassFunction {
    let sets = (0..n).map(|k| {
        let mut s = FocalSet::singleton(always).unwrap();
        for (b, &e) in bits.iter().enumerate() {
            if k >> b & 1 == 1 {
                s = s.union(FocalSet::singleton(e).unwrap());
            }
        }
        (s, 1.0 / n as f64)
    });
    MassFunction::new(frame, sets).unwrap()
}

#[test]
fn the_transform_runs_on_the_largest_dense_frame_and_not_beyond() {
    let at = Frame::new(MAX_DENSE_SIZE).unwrap();
    let a = spread(at, 0, &[1, 2], 4);
    let b = spread(at, 0, &[3], 2);
    let t = conjunctive_with(&a, &b, Algorithm::Transform).unwrap();
    let p = conjunctive_with(&a, &b, Algorithm::Pairwise).unwrap();
    assert!(t.max_abs_difference(&p) < 1e-12);
    let beyond = Frame::new(MAX_DENSE_SIZE + 1).unwrap();
    let a = spread(beyond, 0, &[1], 2);
    assert!(matches!(
        conjunctive_with(&a, &a, Algorithm::Transform),
        Err(EvidenceError::DenseLimit { .. })
    ));
}

#[test]
fn exactly_max_products_are_combined_and_one_more_is_refused() {
    // 2^13 x 2^13 = 2^26 products on the largest dense frame (a table of 2^20).
    let frame = Frame::new(MAX_DENSE_SIZE).unwrap();
    let half = (MAX_PRODUCTS as f64).sqrt() as usize;
    assert_eq!(half * half, MAX_PRODUCTS);
    let bits: Vec<usize> = (1..MAX_DENSE_SIZE).collect();
    let a = spread(frame, 0, &bits, half);
    let m = conjunctive_with(&a, &a, Algorithm::Pairwise).unwrap();
    let total: f64 = m.focal_sets().map(|(_, w)| w).sum();
    assert!((total - 1.0).abs() < 1e-9, "{total}");
    let b = spread(frame, 0, &bits, half + 1);
    assert!(matches!(
        conjunctive_with(&a, &b, Algorithm::Pairwise),
        Err(EvidenceError::TooManyProducts { .. })
    ));
}

#[test]
fn exactly_max_focal_sets_results_are_kept_and_one_more_is_refused() {
    // Unions of 2^10 sets on elements 1-10 with 2^10 on elements 11-20, each with element 0:
    // 2^20 distinct results on a frame too large for the table.
    let frame = Frame::new(MAX_DENSE_SIZE + 2).unwrap();
    let low: Vec<usize> = (1..=10).collect();
    let high: Vec<usize> = (11..=20).collect();
    let a = spread(frame, 0, &low, 1 << 10);
    let b = spread(frame, 0, &high, 1 << 10);
    assert_eq!((1usize << 10) * (1 << 10), MAX_FOCAL_SETS);
    let m = disjunctive_with(&a, &b, Algorithm::Pairwise).unwrap();
    assert_eq!(m.focal_count(), MAX_FOCAL_SETS);
    // One more source set (element 21 on its own, with 0): one more distinct union.
    let mut more: Vec<(FocalSet, f64)> = b.focal_sets().collect();
    let extra = FocalSet::from_elements([0, 21]).unwrap();
    more.iter_mut().for_each(|(_, w)| *w *= 0.5);
    more.push((extra, 0.5));
    let b = MassFunction::new(frame, more).unwrap();
    assert!(matches!(
        disjunctive_with(&a, &b, Algorithm::Pairwise),
        Err(EvidenceError::TooManyFocalSets { .. })
    ));
}

#[test]
fn a_product_that_underflows_to_zero_is_no_focal_set() {
    // On a frame too large for the table, two tiny masses whose product is 0 in f64.
    let frame = Frame::new(40).unwrap();
    let tiny = 1e-200;
    let source = |e: usize| {
        MassFunction::new(
            frame,
            [
                (FocalSet::singleton(e).unwrap(), tiny),
                (FocalSet::from_elements(0..40).unwrap(), 1.0 - tiny),
            ],
        )
        .unwrap()
    };
    let (a, b) = (source(1), source(2));
    let m = conjunctive(&a, &b).unwrap();
    assert!(m.focal_sets().all(|(_, w)| w > 0.0));
    // {1} ∩ {2} = ∅ had the product 1e-400, which is 0: the conflict is not a focal set.
    assert_eq!(m.conflict(), 0.0);
    assert_eq!(m.focal_count(), 3);
    let d = disjunctive(&a, &b).unwrap();
    assert!(d.focal_sets().all(|(_, w)| w > 0.0));
    assert_eq!(
        d.focal_count(),
        1,
        "only the frame: {{1}} ∪ {{2}} had mass 0"
    );
}

#[test]
fn exactly_max_combinations_are_fused_by_the_n_ary_rules_and_one_more_is_refused() {
    // 2^11 x 2^11 = 2^22 combinations of focal sets.
    let frame = Frame::new(14).unwrap();
    let bits: Vec<usize> = (1..13).collect();
    let half = 1 << 11;
    assert_eq!(half * half, MAX_COMBINATIONS);
    let a = spread(frame, 0, &bits, half);
    let m = dubois_prade([&a, &a]).unwrap();
    let total: f64 = m.focal_sets().map(|(_, w)| w).sum();
    assert!((total - 1.0).abs() < 1e-9, "{total}");
    let b = spread(frame, 0, &bits, half + 1);
    assert!(matches!(
        dubois_prade([&a, &b]),
        Err(EvidenceError::OutOfRange { .. })
    ));
}

#[test]
fn the_disjunctive_transform_agrees_with_the_pairwise_rule() {
    // The transform multiplies implicabilities (b12 = b1 b2); the pairwise rule gives each
    // product to the union. Both paths of the same rule must agree.
    let frame = Frame::new(6).unwrap();
    let a = spread(frame, 0, &[1, 2, 3], 8);
    let b = spread(frame, 4, &[5, 1], 4);
    let t = disjunctive_with(&a, &b, Algorithm::Transform).unwrap();
    let p = disjunctive_with(&a, &b, Algorithm::Pairwise).unwrap();
    // Set by set, both ways (a NaN mass would slip past a largest-difference test).
    for (x, y) in [(&t, &p), (&p, &t)] {
        for (set, m) in x.focal_sets() {
            assert!(
                m.is_finite() && (m - y.mass(set)).abs() < 1e-12,
                "{set:?}: {m}"
            );
        }
    }
    assert!(t.max_abs_difference(&disjunctive(&a, &b).unwrap()) < 1e-12);
}

#[test]
fn a_dense_table_is_made_on_the_largest_dense_frame_and_not_beyond() {
    let at = Frame::new(MAX_DENSE_SIZE).unwrap();
    let table = MassFunction::vacuous(at).to_dense().unwrap();
    assert_eq!(table.len(), 1 << MAX_DENSE_SIZE);
    assert_eq!(table[(1 << MAX_DENSE_SIZE) - 1], 1.0);
    let beyond = Frame::new(MAX_DENSE_SIZE + 1).unwrap();
    assert!(matches!(
        MassFunction::vacuous(beyond).to_dense(),
        Err(EvidenceError::DenseLimit { .. })
    ));
}
