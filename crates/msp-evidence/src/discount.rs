//! Shafer's discounting of a source by its reliability.

use crate::error::{Result, in_range};
use crate::mass::MassFunction;
use crate::store::Store;

impl MassFunction {
    /// Discounts the source by a reliability factor α ∈ [0, 1]:
    /// m'(A) = α m(A) for A ≠ Θ and m'(Θ) = α m(Θ) + (1 - α).
    ///
    /// α = 1 returns the mass function unchanged, α = 0 the vacuous one. For α < 1 every
    /// discounted source keeps m'(Θ) >= 1 - α > 0, so two discounted sources can never
    /// conflict totally.
    pub fn discount(&self, reliability: f64) -> Result<MassFunction> {
        let alpha = in_range("reliability", reliability, 0.0, 1.0)?;
        let frame = self.frame();
        let full = frame.full();
        let store = match self.store() {
            Store::Inline(table) => {
                let mut table = table.map(|m| alpha * m);
                table[full.bits() as usize] += 1.0 - alpha;
                Store::Inline(table)
            }
            _ => {
                let mut entries: Vec<_> = self
                    .focal_sets()
                    .map(|(set, m)| (set, alpha * m))
                    .filter(|&(_, m)| m > 0.0)
                    .collect();
                match entries.last_mut() {
                    Some((set, m)) if *set == full => *m += 1.0 - alpha,
                    _ if alpha < 1.0 => entries.push((full, 1.0 - alpha)),
                    _ => {}
                }
                Store::from_sorted(frame.size(), entries)
            }
        };
        Ok(MassFunction::from_store(frame, store))
    }
}

#[cfg(test)]
mod tests {
    use crate::{EvidenceError, FocalSet, Frame, MassFunction};

    #[test]
    fn discounting_moves_mass_to_the_frame() {
        for size in [2, 4] {
            let frame = Frame::new(size).unwrap();
            let a = FocalSet::from_bits(1);
            let m = MassFunction::categorical(frame, a).unwrap();
            let d = m.discount(0.9).unwrap();
            assert_eq!(d.mass(a), 0.9);
            assert!((d.mass(frame.full()) - 0.1).abs() < 1e-16);
            assert_eq!(m.discount(1.0).unwrap(), m);
            assert!(m.discount(0.0).unwrap().is_vacuous());
            // A full discount keeps no focal set of zero mass: the frame alone.
            let gone = m.discount(0.0).unwrap();
            assert_eq!(gone.focal_sets().collect::<Vec<_>>(), [(frame.full(), 1.0)]);
            assert_eq!(
                m.discount(1.5),
                Err(EvidenceError::OutOfRange {
                    field: "reliability".into(),
                    value: 1.5,
                    min: 0.0,
                    max: 1.0
                })
            );
            assert!(matches!(
                m.discount(f64::NAN),
                Err(EvidenceError::NotFinite { .. })
            ));
        }
    }
}
