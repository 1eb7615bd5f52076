//! A memo of the last value a model gave, keyed by the bits of its arguments.
//!
//! A plant step and a control step evaluate several models of a robot at the same state (the
//! inertia, the Coriolis matrix, gravity, the end, the Jacobian); [`LastValue`] lets a model
//! compute its part once per state. The arguments are compared bit for bit, so a value read
//! from the memo is the one the computation would give.
//!
//! ```
//! use msp_types::memo::LastValue;
//!
//! let memo = LastValue::<1, f64>::default();
//! let mut calls = 0;
//! let mut sine = |x: f64| memo.get_or([x], || { calls += 1; x.sin() });
//! assert_eq!(sine(0.5), 0.5f64.sin());
//! assert_eq!(sine(0.5), 0.5f64.sin());
//! assert_eq!(sine(0.25), 0.25f64.sin());
//! assert_eq!(calls, 2);
//! ```

use core::cell::Cell;
use core::fmt;

/// The value of the last `K` arguments asked about.
///
/// It is a cache, not state: it takes no part in equality (any two memos are equal), and its
/// debug output is its name only. Its `Cell` makes a type holding it `Send` but not `Sync`.
pub struct LastValue<const K: usize, T>(Cell<Option<([u64; K], T)>>);

/// An empty memo.
impl<const K: usize, T> Default for LastValue<K, T> {
    fn default() -> Self {
        Self(Cell::new(None))
    }
}

/// A clone keeps the memo's value.
impl<const K: usize, T: Copy> Clone for LastValue<K, T> {
    fn clone(&self) -> Self {
        Self(Cell::new(self.0.get()))
    }
}

impl<const K: usize, T: Copy> LastValue<K, T> {
    /// The value at `args`: the memo's when `args` are bit for bit the last ones asked about,
    /// else `compute()`, kept for them.
    #[inline]
    pub fn get_or(&self, args: [f64; K], compute: impl FnOnce() -> T) -> T {
        let key = args.map(f64::to_bits);
        if let Some((at, value)) = self.0.get()
            && at == key
        {
            return value;
        }
        let value = compute();
        self.0.set(Some((key, value)));
        value
    }
}

impl<const K: usize, T> PartialEq for LastValue<K, T> {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl<const K: usize, T> fmt::Debug for LastValue<K, T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("LastValue")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn it_answers_for_the_last_arguments_only_bit_for_bit() {
        let memo = LastValue::<2, f64>::default();
        let calls = Cell::new(0);
        let f = |a: f64, b: f64| {
            memo.get_or([a, b], || {
                calls.set(calls.get() + 1);
                a * 10.0 + b
            })
        };
        assert_eq!(f(1.0, 2.0), 12.0);
        assert_eq!(f(1.0, 2.0), 12.0);
        assert_eq!(calls.get(), 1);
        // -0 and +0 are equal under `==` but not the same bits.
        assert_eq!(f(1.0, -0.0), 10.0);
        assert_eq!(f(1.0, 0.0), 10.0);
        assert_eq!(calls.get(), 3);
        // NaN arguments: computed every time their bits change, kept while they do not.
        assert!(f(f64::NAN, 0.0).is_nan());
        assert!(f(f64::NAN, 0.0).is_nan());
        assert_eq!(calls.get(), 4);
        // The arguments before the last are forgotten.
        assert_eq!(f(1.0, 2.0), 12.0);
        assert_eq!(calls.get(), 5);
    }

    #[test]
    fn it_takes_no_part_in_equality_or_debug_output() {
        let a = LastValue::<1, f64>::default();
        let b = LastValue::<1, f64>::default();
        a.get_or([1.0], || 1.0);
        assert_eq!(a, b);
        assert_eq!(format!("{a:?}"), "LastValue");
        // A clone keeps the memo.
        let c = a.clone();
        assert_eq!(c.get_or([1.0], || 2.0), 1.0);
    }
}
