//! The Cholesky factor of the inertia `M(q)` for the plant's step: nalgebra's algorithm on a
//! fixed-size array, rounding by rounding.
//!
//! Every plant step factors `M(q)` once and solves with it three to four times. nalgebra's
//! `Cholesky` walks dynamically sized column views for that (its generic code serves every
//! dimension and storage), which made the factor and its solves a quarter of a paper-setting
//! run's time. The factor is msp-types' [`msp_types::cholesky::factor_in_place`] (nalgebra's
//! operations in its order on a fixed-size matrix, shared with the Gaussian checks), and the
//! solves here do nalgebra's operations in its order on `[[f64; N]; N]`, so that the compiler
//! unrolls them for the arm's `N`: the factor, `M^-1 b` and the failure cases are nalgebra's
//! bit for bit for every `N` (tested against it at 4, 6 and 10, the last past the eight
//! running sums of nalgebra's dot product), and every run of the matrix is the same as with
//! nalgebra's.

use nalgebra::{SMatrix, SVector};

/// The lower-triangular factor `L` of a symmetric positive definite `M = L L^T`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Cholesky<const N: usize> {
    /// `l[j][i]` is `L_ij`, column `j` contiguous (nalgebra's column-major layout); only
    /// `i >= j` is read.
    l: [[f64; N]; N],
}

impl<const N: usize> Cholesky<N> {
    /// Factors `m` reading its lower triangle, or `None` when a pivot is zero, negative or
    /// not a number (nalgebra's `Cholesky::new`, by [`msp_types::cholesky::factor_in_place`]).
    pub(crate) fn new(m: &SMatrix<f64, N, N>) -> Option<Self> {
        let mut l = *m;
        msp_types::cholesky::factor_in_place(&mut l).then_some(Self { l: l.data.0 })
    }

    /// `M^-1 b`: forward substitution with `L`, then back substitution with `L^T`.
    pub(crate) fn solve(&self, b: &SVector<f64, N>) -> SVector<f64, N> {
        let mut x: [f64; N] = core::array::from_fn(|i| b[i]);
        self.solve_in_place(&mut x);
        SVector::from(x)
    }

    /// `M^-1 B`, column by column.
    pub(crate) fn solve_columns<const C: usize>(
        &self,
        b: &SMatrix<f64, N, C>,
    ) -> SMatrix<f64, N, C> {
        let mut out = *b;
        for c in 0..C {
            let mut x: [f64; N] = core::array::from_fn(|i| b[(i, c)]);
            self.solve_in_place(&mut x);
            for (i, v) in x.into_iter().enumerate() {
                out[(i, c)] = v;
            }
        }
        out
    }

    fn solve_in_place(&self, x: &mut [f64; N]) {
        let l = &self.l;
        // L y = b (nalgebra's `solve_lower_triangular_vector_unchecked_mut`).
        for i in 0..N {
            let coeff = x[i] / l[i][i];
            x[i] = coeff;
            for k in i + 1..N {
                x[k] += -coeff * l[i][k];
            }
        }
        // L^T x = y (its `ad_solve`).
        for i in (0..N).rev() {
            let dot = if N <= 8 {
                // At most seven terms: nalgebra's sum from +0 in order (what `dot` gives
                // there), written plainly so that the compiler unrolls it.
                let mut acc = 0.0;
                for k in i + 1..N {
                    acc += l[i][k] * x[k];
                }
                acc
            } else {
                dot(&l[i][i + 1..], &x[i + 1..])
            };
            x[i] = (x[i] - dot) / l[i][i];
        }
    }
}

/// nalgebra's dot product of two dynamically sized views (`dotx`): eight running sums over
/// whole blocks of eight, folded into the result as `(s0 + s4) + (s1 + s5) + ...`, then the
/// remainder added in order. Below eight terms that is the sum from `+0` in order.
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0; 8];
    let blocks = a.len() / 8;
    for (ca, cb) in a.chunks_exact(8).zip(b.chunks_exact(8)) {
        for k in 0..8 {
            acc[k] += ca[k] * cb[k];
        }
    }
    let mut res = 0.0;
    for k in 0..4 {
        res += acc[k] + acc[k + 4];
    }
    for (x, y) in a[blocks * 8..].iter().zip(&b[blocks * 8..]) {
        res += x * y;
    }
    res
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix4, Vector4};
    use proptest::prelude::*;

    fn bits<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> Vec<u64> {
        m.iter().map(|v| v.to_bits()).collect()
    }

    /// A random symmetric positive definite `N x N` matrix `A A^T + shift I`.
    fn spd<const N: usize>() -> impl Strategy<Value = SMatrix<f64, N, N>> {
        (prop::collection::vec(-2.0..2.0f64, N * N), 1e-6..10.0f64).prop_map(|(a, shift)| {
            let a = SMatrix::<f64, N, N>::from_column_slice(&a);
            a * a.transpose() + SMatrix::<f64, N, N>::identity() * shift
        })
    }

    /// Ours against nalgebra's: the factor, a solve and a two-column solve, bit for bit.
    fn agree<const N: usize>(m: SMatrix<f64, N, N>, b: &[f64]) -> Result<(), TestCaseError> {
        let ours = Cholesky::new(&m).unwrap();
        let theirs = nalgebra::Cholesky::new(m).unwrap();
        let l = SMatrix::<f64, N, N>::from_fn(|i, j| if i >= j { ours.l[j][i] } else { 0.0 });
        prop_assert_eq!(bits(&l), bits(&theirs.l()));
        let v = SVector::<f64, N>::from_column_slice(&b[..N]);
        prop_assert_eq!(bits(&ours.solve(&v)), bits(&theirs.solve(&v)));
        let bb = SMatrix::<f64, N, 2>::from_column_slice(&b[..2 * N]);
        prop_assert_eq!(bits(&ours.solve_columns(&bb)), bits(&theirs.solve(&bb)));
        Ok(())
    }

    fn rhs() -> impl Strategy<Value = Vec<f64>> {
        prop::collection::vec(-1e3..1e3f64, 20)
    }

    proptest! {
        #[test]
        fn prop_the_factor_and_its_solves_are_nalgebras_bit_for_bit(
            m4 in spd::<4>(),
            m6 in spd::<6>(),
            m10 in spd::<10>(),
            b in rhs(),
        ) {
            // 4: the planar arm; 6: the UR3; 10: past nalgebra's eight running sums.
            agree(m4, &b)?;
            agree(m6, &b)?;
            agree(m10, &b)?;
        }

        #[test]
        fn prop_it_fails_where_nalgebra_fails(a in prop::array::uniform16(-2.0..2.0f64)) {
            // Symmetric but indefinite about half of the time.
            let a = Matrix4::from_column_slice(&a);
            let m = a + a.transpose();
            prop_assert_eq!(Cholesky::new(&m).is_some(), nalgebra::Cholesky::new(m).is_some());
        }
    }

    #[test]
    fn zero_negative_and_nan_pivots_have_no_factor() {
        let mut m = Matrix4::<f64>::identity();
        for bad in [0.0, -0.0, -1.0, f64::NEG_INFINITY, f64::NAN] {
            m[(2, 2)] = bad;
            assert!(Cholesky::new(&m).is_none(), "{bad}");
            assert!(nalgebra::Cholesky::new(m).is_none(), "{bad}");
        }
        // +inf passes the pivot test in both (and leaves an unusable factor in both).
        m[(2, 2)] = f64::INFINITY;
        let (ours, theirs) = (Cholesky::new(&m), nalgebra::Cholesky::new(m));
        assert!(ours.is_some() && theirs.is_some());
        let b = Vector4::repeat(1.0);
        assert_eq!(
            bits(&ours.unwrap().solve(&b)),
            bits(&theirs.unwrap().solve(&b))
        );
        // Only the lower triangle is read, as nalgebra's.
        let mut m = Matrix4::<f64>::identity() * 4.0;
        m[(0, 3)] = f64::NAN;
        let c = Cholesky::new(&m).unwrap();
        assert_eq!(c.solve(&Vector4::repeat(4.0)), Vector4::repeat(1.0));
    }
}
