//! Combination rules: Dempster's (53)-(56), the unnormalised conjunctive rule (54), the
//! disjunctive rule and Yager's rule.
//!
//! | rule | function | result |
//! | --- | --- | --- |
//! | conjunctive (54), κ (55) | [`conjunctive`], [`conjunctive_all`] | [`ConjunctiveMass`] (carries m(∅) = κ) |
//! | Dempster (53), n sources (56) | [`dempster`], [`dempster_all`] | [`Combination`] (mass and κ) |
//! | disjunctive | [`disjunctive`], [`disjunctive_all`] | [`MassFunction`] |
//! | Yager (n sources at once) | [`yager`] | [`MassFunction`] |
//!
//! Dempster's rule normalises by the sum of the non-empty products, not by `1 - κ`, and total
//! conflict (no product with a non-empty intersection) is [`EvidenceError::TotalConflict`].
//!
//! Each pairwise combination picks an [`Algorithm`]: frames of one or two elements use a fixed
//! inline path with no heap allocation; dense mass functions go through the commonality (or
//! implicability) function and the fast Möbius transform in O(n 2^n); the others sum the
//! products of every pair of focal sets, the definition (54).

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

use crate::error::{EvidenceError, Result};
use crate::focal::FocalSet;
use crate::frame::{Frame, MAX_DENSE_SIZE};
use crate::mass::{ConjunctiveMass, MAX_FOCAL_SETS, MassFunction};
use crate::store::Store;
use crate::transform;

/// How a pairwise combination is computed. Every choice gives the same result to rounding.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Algorithm {
    /// The cheaper of the two below, by an operation count; the inline path for frames of
    /// at most two elements.
    #[default]
    Auto,
    /// Sum the products of every pair of focal sets (the definition (54)): O(k₁ k₂).
    Pairwise,
    /// Through the commonality (conjunctive) or implicability (disjunctive) function and the
    /// fast Möbius transform: O(n 2^n). Frames of at most [`MAX_DENSE_SIZE`] elements.
    ///
    /// The transform's rounding is absolute (about 2^n ε per set), so when a conjunctive
    /// result keeps less than 1e-6 of non-empty mass (conflict within 1e-6 of 1) the pairwise
    /// sum is redone, here and under [`Algorithm::Auto`] alike: a nearly total conflict is
    /// normalised with full precision, never reported total.
    Transform,
}

/// The result of Dempster's rule: the combined mass function and the conflict κ of (55).
#[derive(Clone, Debug, PartialEq)]
pub struct Combination {
    /// The normalised combination m₁ ⊕ m₂ ⊕ … of (53) and (56).
    pub mass: MassFunction,
    /// The conflict κ: the mass the unnormalised conjunctive combination of all the sources
    /// gives the empty set (55).
    pub conflict: f64,
}

/// The most products of focal sets a pairwise combination computes (`k₁ k₂`, about half a
/// second's work): beyond it [`EvidenceError::TooManyProducts`], before any is computed.
/// [`Algorithm::Auto`] never goes pairwise beyond it on a frame of at most
/// [`MAX_DENSE_SIZE`] elements (the transform is cheaper from 3 · 20 · 2^20 products on); on a
/// larger frame every combination is pairwise.
pub const MAX_PRODUCTS: usize = 1 << 26;

/// Below this non-empty mass, [`Algorithm::Auto`] redoes a transform result pairwise.
const PRECISION_FALLBACK: f64 = 1e-6;

/// Which set operation a rule applies to pairs of focal sets.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Rule {
    Conjunctive,
    Disjunctive,
}

impl Rule {
    fn apply(self, a: FocalSet, b: FocalSet) -> FocalSet {
        match self {
            Rule::Conjunctive => a & b,
            Rule::Disjunctive => a | b,
        }
    }
}

fn same_frame(a: Frame, b: Frame) -> Result<Frame> {
    if a == b {
        Ok(a)
    } else {
        Err(EvidenceError::FrameMismatch {
            left: a.size(),
            right: b.size(),
        })
    }
}

/// The unnormalised conjunctive rule (54): m(A) = Σ_{B ∩ C = A} m₁(B) m₂(C), ∅ included.
///
/// Its m(∅) is the conflict κ of (55). Commutative, associative, vacuous mass as identity.
pub fn conjunctive(a: &MassFunction, b: &MassFunction) -> Result<ConjunctiveMass> {
    conjunctive_with(a, b, Algorithm::Auto)
}

/// [`conjunctive`] with a chosen [`Algorithm`].
pub fn conjunctive_with(
    a: &MassFunction,
    b: &MassFunction,
    algorithm: Algorithm,
) -> Result<ConjunctiveMass> {
    let frame = same_frame(a.frame(), b.frame())?;
    let store = combine_stores(Rule::Conjunctive, frame, a.store(), b.store(), algorithm)?;
    Ok(ConjunctiveMass::from_store(frame, store))
}

impl ConjunctiveMass {
    /// The conjunctive rule (54) applied to two unnormalised results (∅ ∩ C = ∅), so that
    /// sources can be folded in any grouping.
    pub fn conjunctive(&self, other: &ConjunctiveMass) -> Result<ConjunctiveMass> {
        let frame = same_frame(self.frame(), other.frame())?;
        let store = combine_stores(
            Rule::Conjunctive,
            frame,
            self.store(),
            other.store(),
            Algorithm::Auto,
        )?;
        Ok(ConjunctiveMass::from_store(frame, store))
    }
}

/// The unnormalised conjunctive combination of one or more sources.
pub fn conjunctive_all<'a, I>(sources: I) -> Result<ConjunctiveMass>
where
    I: IntoIterator<Item = &'a MassFunction>,
{
    let mut sources = sources.into_iter();
    let first = sources.next().ok_or(EvidenceError::NoSources)?;
    sources.try_fold(ConjunctiveMass::from(first), |acc, m| {
        acc.conjunctive(&ConjunctiveMass::from(m))
    })
}

/// Dempster's rule (53)-(55): the conjunctive combination normalised by the sum of its
/// non-empty masses, with the conflict κ.
///
/// Errors with [`EvidenceError::TotalConflict`] when no focal set of `a` meets one of `b`.
///
/// ```
/// use msp_evidence::{combine, FocalSet, Frame, MassFunction};
///
/// let frame = Frame::BINARY;
/// let finish = FocalSet::from_bits(0b01);
/// let m1 = MassFunction::new(frame, [(finish, 0.6), (frame.full(), 0.4)])?;
/// let m2 = MassFunction::new(frame, [(finish, 0.5), (FocalSet::from_bits(0b10), 0.5)])?;
/// let c = combine::dempster(&m1, &m2)?;
/// assert!((c.conflict - 0.3).abs() < 1e-15); // m1{F} m2{U}
/// assert!((c.mass.mass(finish) - 0.5 / 0.7).abs() < 1e-15);
/// # Ok::<(), msp_evidence::EvidenceError>(())
/// ```
pub fn dempster(a: &MassFunction, b: &MassFunction) -> Result<Combination> {
    let joint = conjunctive(a, b)?;
    Ok(Combination {
        mass: joint.normalise()?,
        conflict: joint.conflict(),
    })
}

/// Dempster's rule over one or more sources (56): m₁ ⊕ m₂ ⊕ … ⊕ mⱼ.
///
/// The sources are combined in order and normalised at each step (the rule is associative, so
/// this is the normalisation of their joint conjunctive combination, without letting the
/// non-empty mass underflow across many conflicting sources). `conflict` is the m(∅) of the
/// joint unnormalised conjunctive combination, 1 - Π(1 - κᵢ) over the steps. One source is
/// returned unchanged with conflict 0.
pub fn dempster_all<'a, I>(sources: I) -> Result<Combination>
where
    I: IntoIterator<Item = &'a MassFunction>,
{
    let mut sources = sources.into_iter();
    let first = sources.next().ok_or(EvidenceError::NoSources)?;
    sources.try_fold(
        Combination {
            mass: first.clone(),
            conflict: 0.0,
        },
        |acc, m| {
            let step = dempster(&acc.mass, m)?;
            Ok(Combination {
                mass: step.mass,
                conflict: acc.conflict + step.conflict * (1.0 - acc.conflict),
            })
        },
    )
}

/// The disjunctive rule: m(A) = Σ_{B ∪ C = A} m₁(B) m₂(C), for sources of which at least one
/// is reliable. Commutative, associative; the vacuous mass is absorbing.
pub fn disjunctive(a: &MassFunction, b: &MassFunction) -> Result<MassFunction> {
    disjunctive_with(a, b, Algorithm::Auto)
}

/// [`disjunctive`] with a chosen [`Algorithm`].
pub fn disjunctive_with(
    a: &MassFunction,
    b: &MassFunction,
    algorithm: Algorithm,
) -> Result<MassFunction> {
    let frame = same_frame(a.frame(), b.frame())?;
    let mut store = combine_stores(Rule::Disjunctive, frame, a.store(), b.store(), algorithm)?;
    // Unions of non-empty sets are non-empty; rescale away the rounding of the transform.
    let total = store.non_empty_sum();
    store.normalise_non_empty(total);
    Ok(MassFunction::from_store(frame, store))
}

/// The disjunctive combination of one or more sources.
pub fn disjunctive_all<'a, I>(sources: I) -> Result<MassFunction>
where
    I: IntoIterator<Item = &'a MassFunction>,
{
    let mut sources = sources.into_iter();
    let first = sources.next().ok_or(EvidenceError::NoSources)?;
    sources.try_fold(first.clone(), |acc, m| disjunctive(&acc, m))
}

/// Yager's rule over all the sources at once: their unnormalised conjunctive combination with
/// the conflict m(∅) moved onto Θ.
///
/// Yager's rule is not associative (combining pairwise and then again would count the first
/// conflict as evidence), so it takes every source in one call. It never fails on conflict:
/// total conflict gives the vacuous mass function.
pub fn yager<'a, I>(sources: I) -> Result<MassFunction>
where
    I: IntoIterator<Item = &'a MassFunction>,
{
    Ok(conjunctive_all(sources)?.yager())
}

/// Combines two stores of the same frame under `rule`.
fn combine_stores(
    rule: Rule,
    frame: Frame,
    a: &Store,
    b: &Store,
    algorithm: Algorithm,
) -> Result<Store> {
    let size = frame.size();
    if let (Store::Inline(x), Store::Inline(y)) = (a, b)
        && algorithm != Algorithm::Transform
    {
        return Ok(Store::Inline(inline(rule, x, y)));
    }
    match algorithm {
        Algorithm::Pairwise => pairwise(rule, size, a, b),
        Algorithm::Transform => {
            if size > MAX_DENSE_SIZE {
                return Err(EvidenceError::DenseLimit {
                    size,
                    max: MAX_DENSE_SIZE,
                });
            }
            precise_transform(rule, size, a, b)
        }
        Algorithm::Auto => {
            if rule == Rule::Conjunctive && !a.core().intersects(b.core()) {
                // Total conflict, known exactly: all the mass goes to ∅.
                return Ok(Store::single(size, FocalSet::EMPTY));
            }
            let (ka, kb) = (a.focal_count() as f64, b.focal_count() as f64);
            let transform_cost = 3.0 * size as f64 * (1u64 << size.min(MAX_DENSE_SIZE)) as f64;
            if size <= MAX_DENSE_SIZE && ka * kb > transform_cost {
                precise_transform(rule, size, a, b)
            } else {
                pairwise(rule, size, a, b)
            }
        }
    }
}

/// The fixed path of frames of one or two elements: 16 multiply-adds, no allocation.
fn inline(rule: Rule, a: &[f64; 4], b: &[f64; 4]) -> [f64; 4] {
    let mut out = [0.0; 4];
    for (i, &x) in a.iter().enumerate() {
        for (j, &y) in b.iter().enumerate() {
            let k = match rule {
                Rule::Conjunctive => i & j,
                Rule::Disjunctive => i | j,
            };
            out[k] += x * y;
        }
    }
    out
}

/// The definition: the product of every pair of focal sets, accumulated by result set.
///
/// Errors: more than [`MAX_PRODUCTS`] products (before any is computed), or a result of more
/// than [`MAX_FOCAL_SETS`] focal sets (as soon as it grows past that).
fn pairwise(rule: Rule, size: usize, a: &Store, b: &Store) -> Result<Store> {
    let (ka, kb) = (a.focal_count(), b.focal_count());
    let products = ka.saturating_mul(kb);
    if products > MAX_PRODUCTS {
        return Err(EvidenceError::TooManyProducts {
            products,
            max: MAX_PRODUCTS,
        });
    }
    if size <= MAX_DENSE_SIZE && (1usize << size) <= products.saturating_mul(4) {
        let mut table = vec![0.0; 1 << size];
        for (x, mx) in a.iter() {
            for (y, my) in b.iter() {
                table[rule.apply(x, y).bits() as usize] += mx * my;
            }
        }
        return Ok(Store::from_table(size, table));
    }
    // Accumulate by result set: memory grows with the distinct results (at most 2^n and at
    // most k₁ k₂), never with k₁ k₂ itself, which can reach 10^10 on a large frame; and
    // never beyond MAX_FOCAL_SETS, where the combination stops.
    let mut merged: HashMap<FocalSet, f64, BuildHasherDefault<SetHasher>> = HashMap::default();
    for (x, mx) in a.iter() {
        for (y, my) in b.iter() {
            *merged.entry(rule.apply(x, y)).or_insert(0.0) += mx * my;
        }
        if merged.len() > MAX_FOCAL_SETS {
            return Err(EvidenceError::TooManyFocalSets {
                count: merged.len(),
                max: MAX_FOCAL_SETS,
            });
        }
    }
    // A product of two tiny masses can underflow to 0; a store holds positive masses only.
    let mut entries: Vec<(FocalSet, f64)> =
        merged.into_iter().filter(|&(_, mass)| mass > 0.0).collect();
    entries.sort_unstable_by_key(|&(set, _)| set);
    Ok(Store::from_sorted(size, entries))
}

/// A hasher for bitset keys: one multiply by a 64-bit odd constant (Fibonacci hashing) and a
/// fold of the high half onto the low half, so both the bucket index and the control bits see
/// every input bit. Enough for keys that are the caller's own sets (no adversary to resist).
#[derive(Default)]
struct SetHasher(u64);

impl Hasher for SetHasher {
    fn finish(&self) -> u64 {
        let h = self.0.wrapping_mul(0x9E37_79B9_7F4A_7C15);
        h ^ (h >> 32)
    }

    fn write(&mut self, bytes: &[u8]) {
        for &byte in bytes {
            self.0 = (self.0.rotate_left(8) ^ u64::from(byte)).wrapping_mul(0x100_0000_01B3);
        }
    }

    fn write_u64(&mut self, bits: u64) {
        self.0 ^= bits;
    }
}

/// [`through_transform`], redone [`pairwise`] when a conjunctive result keeps less than
/// [`PRECISION_FALLBACK`] of non-empty mass: the transform's absolute rounding (2^n ε per
/// entry, see [`transform::clean`]) would then be a large part of what Dempster's
/// normalisation divides by, or all of it (a conflict reported total that is not).
fn precise_transform(rule: Rule, size: usize, a: &Store, b: &Store) -> Result<Store> {
    let fast = through_transform(rule, size, a, b);
    if rule == Rule::Disjunctive || fast.non_empty_sum() >= PRECISION_FALLBACK {
        Ok(fast)
    } else {
        pairwise(rule, size, a, b)
    }
}

/// Through the commonality (conjunctive) or implicability (disjunctive) function.
fn through_transform(rule: Rule, size: usize, a: &Store, b: &Store) -> Store {
    let mut x = a.to_table(size);
    let mut y = b.to_table(size);
    match rule {
        Rule::Conjunctive => transform::conjunctive(&mut x, &mut y),
        Rule::Disjunctive => transform::disjunctive(&mut x, &mut y),
    }
    Store::from_table(size, x)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set(bits: u64) -> FocalSet {
        FocalSet::from_bits(bits)
    }

    #[test]
    fn frames_must_match_and_sources_exist() {
        let a = MassFunction::vacuous(Frame::new(2).unwrap());
        let b = MassFunction::vacuous(Frame::new(3).unwrap());
        assert_eq!(
            dempster(&a, &b),
            Err(EvidenceError::FrameMismatch { left: 2, right: 3 })
        );
        assert_eq!(
            dempster_all(std::iter::empty()),
            Err(EvidenceError::NoSources)
        );
        assert_eq!(yager([]), Err(EvidenceError::NoSources));
        assert_eq!(disjunctive_all([]), Err(EvidenceError::NoSources));
        let big = MassFunction::vacuous(Frame::new(MAX_DENSE_SIZE + 1).unwrap());
        assert!(matches!(
            conjunctive_with(&big, &big, Algorithm::Transform),
            Err(EvidenceError::DenseLimit { .. })
        ));
        assert!(conjunctive_with(&big, &big, Algorithm::Auto).is_ok());
    }

    #[test]
    fn total_conflict_is_an_error_on_every_path() {
        for size in [2, 3, 8] {
            let frame = Frame::new(size).unwrap();
            let a = MassFunction::categorical(frame, set(1)).unwrap();
            let b = MassFunction::categorical(frame, set(2)).unwrap();
            assert_eq!(dempster(&a, &b), Err(EvidenceError::TotalConflict));
            for algorithm in [Algorithm::Auto, Algorithm::Pairwise, Algorithm::Transform] {
                let c = conjunctive_with(&a, &b, algorithm).unwrap();
                assert_eq!(c.conflict(), 1.0);
                assert_eq!(c.normalise(), Err(EvidenceError::TotalConflict));
            }
            assert!(yager([&a, &b]).unwrap().is_vacuous());
        }
    }

    /// `Θ \ {j}` for each of the 64 elements `j`, 1/64 each: the intersection of `k` such
    /// sources removes up to `k` elements, so their combination has sum_{1 <= i <= k} C(64, i)
    /// focal sets (679 120 for 4 sources, 8 303 632 for 5).
    fn all_but_one(frame: Frame) -> MassFunction {
        let full = frame.full();
        let sets = (0..64).map(|j| (FocalSet::from_bits(full.bits() & !(1 << j)), 1.0 / 64.0));
        MassFunction::new(frame, sets).unwrap()
    }

    #[test]
    fn a_combination_stops_at_max_focal_sets() {
        let frame = Frame::new(64).unwrap();
        let source = all_but_one(frame);
        let start = std::time::Instant::now();
        let four = dempster_all([&source; 4]).unwrap();
        assert_eq!(four.mass.focal_count(), 679_120);
        assert_eq!(four.conflict, 0.0);
        let e = dempster_all([&source; 5]).unwrap_err();
        assert!(
            matches!(e, EvidenceError::TooManyFocalSets { count, max }
                if count > MAX_FOCAL_SETS && max == MAX_FOCAL_SETS),
            "{e:?}"
        );
        assert!(matches!(
            yager([&source; 5]),
            Err(EvidenceError::TooManyFocalSets { .. })
        ));
        assert!(
            start.elapsed().as_secs_f64() < 30.0,
            "{:?}",
            start.elapsed()
        );
        // Too many products is refused before any is computed.
        let many =
            |n: u64| MassFunction::new(frame, (1..=n).map(|b| (set(b), 1.0 / n as f64))).unwrap();
        let (a, b) = (many(8193), many(8192));
        assert_eq!(
            conjunctive(&a, &b).unwrap_err(),
            EvidenceError::TooManyProducts {
                products: 8193 * 8192,
                max: MAX_PRODUCTS
            }
        );
        assert!(conjunctive_with(&a, &MassFunction::vacuous(frame), Algorithm::Pairwise).is_ok());
    }

    #[test]
    fn two_element_combination_allocates_nothing() {
        // The inline layout is kept through the whole combination.
        let frame = Frame::BINARY;
        let a = MassFunction::new(frame, [(set(1), 0.7), (set(3), 0.3)]).unwrap();
        let b = MassFunction::new(frame, [(set(2), 0.2), (set(3), 0.8)]).unwrap();
        let c = dempster(&a, &b).unwrap();
        assert!(matches!(c.mass.store(), Store::Inline(_)));
    }

    #[test]
    fn high_conflict_keeps_masses_at_most_one() {
        // κ = 1 - 1e-12: dividing by 1 - κ would lose about four digits.
        let frame = Frame::new(3).unwrap();
        let e = 1e-6;
        let a = MassFunction::new(frame, [(set(1), 1.0 - e), (set(2), e)]).unwrap();
        let b = MassFunction::new(frame, [(set(4), 1.0 - e), (set(2), e)]).unwrap();
        let c = dempster(&a, &b).unwrap();
        assert_eq!(c.mass.mass(set(2)), 1.0);
        assert!((c.conflict - (1.0 - e * e)).abs() < 1e-15);
    }

    #[test]
    fn explicit_transform_keeps_precision_near_total_conflict() {
        // κ = 1 - 2e-14: the transform's rounding level 2^10 ε ≈ 2.3e-13 swallows every
        // non-empty product, but the conflict is not total.
        let frame = Frame::new(10).unwrap();
        let e = 1e-14;
        let a = MassFunction::new(frame, [(set(1), 1.0 - e), (set(3), e)]).unwrap();
        let b = MassFunction::new(frame, [(set(2), 1.0 - e), (set(3), e)]).unwrap();
        let results: Vec<MassFunction> =
            [Algorithm::Pairwise, Algorithm::Auto, Algorithm::Transform]
                .into_iter()
                .map(|algorithm| {
                    conjunctive_with(&a, &b, algorithm)
                        .and_then(|joint| joint.normalise())
                        .unwrap()
                })
                .collect();
        let pairwise = &results[0];
        // m({0}) = m({1}) = (1 - e) / (2 - e), m({0, 1}) = e / (2 - e) ≈ 5e-15.
        let close = |x: f64, y: f64| (x - y).abs() <= 4.0 * f64::EPSILON * y;
        assert!(close(pairwise.mass(set(1)), (1.0 - e) / (2.0 - e)));
        assert!(close(pairwise.mass(set(2)), (1.0 - e) / (2.0 - e)));
        assert!(close(pairwise.mass(set(3)), e / (2.0 - e)));
        assert_eq!(pairwise.focal_count(), 3);
        for m in &results[1..] {
            assert_eq!(m, pairwise);
        }
    }

    /// A 10-element pair dense enough for [`Algorithm::Auto`] to pick the transform (256
    /// focal sets each: 65536 products against 3 · 10 · 2^10 = 30720), with κ = 1 - 1e-8: `a`
    /// is {0} (1 - δ) and δ over {0} ∪ T, `b` is {1} (1 - δ) and δ over {1} ∪ T, for the 255
    /// non-empty T ⊆ {2, …, 9}; only the small masses meet, in T ∩ T'.
    fn nearly_conflicting_dense_pair() -> (MassFunction, MassFunction) {
        let frame = Frame::new(10).unwrap();
        let delta = 1e-4;
        let with = |element: u64| {
            let small = (1..256u64).map(move |t| (set(element | t << 2), delta / 255.0));
            MassFunction::new(frame, small.chain([(set(element), 1.0 - delta)])).unwrap()
        };
        (with(1), with(2))
    }

    #[test]
    fn auto_redoes_a_nearly_total_conflict_pairwise() {
        let (a, b) = nearly_conflicting_dense_pair();
        let size = a.frame().size();
        // The transform alone leaves under 1e-6 of non-empty mass, with its absolute
        // rounding of 2^10 ε on each entry: the fallback's condition.
        let fast = through_transform(Rule::Conjunctive, size, a.store(), b.store());
        let exact = pairwise(Rule::Conjunctive, size, a.store(), b.store()).unwrap();
        assert!(fast.non_empty_sum() < PRECISION_FALLBACK);
        // δ² times the share of pairs (T, T') that meet: 255² pairs, 3^8 - 2 · 2^8 + 1 = 6050
        // of them disjoint.
        let meeting = 1e-8 * (65025.0 - 6050.0) / 65025.0;
        assert!((exact.non_empty_sum() / meeting - 1.0).abs() < 1e-12);
        let normalised = |store: Store| ConjunctiveMass::from_store(a.frame(), store).normalise();
        let (fast, exact) = (normalised(fast).unwrap(), normalised(exact).unwrap());
        assert!(fast.max_abs_difference(&exact) > 1e-9);
        // Auto, and now the explicit transform too, give the pairwise result itself.
        for algorithm in [Algorithm::Auto, Algorithm::Transform] {
            let joint = conjunctive_with(&a, &b, algorithm).unwrap();
            assert_eq!(joint.normalise().unwrap(), exact, "{algorithm:?}");
        }
        assert_eq!(dempster(&a, &b).unwrap().mass, exact);
    }
}
