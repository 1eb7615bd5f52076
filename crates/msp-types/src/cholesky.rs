//! The Cholesky factor of a small symmetric positive definite matrix, as nalgebra computes
//! it, without the copies its generic code makes.
//!
//! nalgebra's `Cholesky::new` walks dynamically sized column views and copies the matrix in
//! and out; for the 4 x 4 to 6 x 6 matrices of this workspace (a belief's covariance, an
//! arm's inertia) those copies are much of its time. [`factor_in_place`] does its
//! floating-point operations in its order on a fixed-size matrix, so that the factor and the
//! failures are nalgebra's bit for bit (tested) and a caller can switch without changing a
//! result.

use nalgebra::SMatrix;

/// Factors `m` in place into its lower Cholesky factor `L` (`L L^T = m`; only the lower
/// triangle is read, and the upper one is set to zero), or returns `false` (`m` then partly
/// factored) where a pivot is zero, negative or NaN: nalgebra's `Cholesky::new` operations in
/// its order, so its `l()` bit for bit.
///
/// ```
/// use msp_types::cholesky::factor_in_place;
/// use nalgebra::Matrix2;
///
/// let mut m = Matrix2::new(4.0, 2.0, 2.0, 5.0);
/// assert!(factor_in_place(&mut m));
/// assert_eq!(m, Matrix2::new(2.0, 0.0, 1.0, 2.0));
/// assert!(!factor_in_place(&mut Matrix2::new(1.0, 2.0, 2.0, 1.0)));
/// ```
pub fn factor_in_place<const K: usize>(m: &mut SMatrix<f64, K, K>) -> bool {
    for j in 0..K {
        // Column j less the columns before it, from its diagonal down (nalgebra's `axpy` with
        // `a = -m[(j, k)]`: `a x + y`, the same sum as `y + a x`).
        for k in 0..j {
            let a = -m[(j, k)];
            for i in j..K {
                m[(i, j)] += a * m[(i, k)];
            }
        }
        let pivot = m[(j, j)];
        // nalgebra refuses a zero pivot and one without a real square root (`try_sqrt`:
        // negative or NaN).
        if pivot <= 0.0 || pivot.is_nan() {
            return false;
        }
        let root = pivot.sqrt();
        m[(j, j)] = root;
        for i in j + 1..K {
            m[(i, j)] /= root;
        }
    }
    for j in 1..K {
        for i in 0..j {
            m[(i, j)] = 0.0;
        }
    }
    true
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Uniform draws in `[-0.5, 0.5)` by xorshift64 from `state` (the crate's tests' own
    /// stream).
    pub(crate) fn uniforms(mut state: u64) -> impl FnMut() -> f64 {
        move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        }
    }

    /// The factor is nalgebra's `cholesky().l()` bit for bit, and refused exactly where
    /// nalgebra refuses one: positive definite matrices over twelve orders of magnitude,
    /// rank-one (nearly singular) and indefinite ones, zero, negative and non-finite pivots, an
    /// asymmetric upper triangle (never read), at K = 1, 2, 4 and 6.
    fn factor_is_nalgebras<const K: usize>(matrix: SMatrix<f64, K, K>) {
        let mut factor = matrix;
        let ours = factor_in_place(&mut factor).then_some(factor);
        let theirs = matrix.cholesky().map(|c| c.l());
        match (ours, theirs) {
            (Some(a), Some(b)) => {
                let bits = |m: SMatrix<f64, K, K>| m.map(f64::to_bits);
                assert_eq!(bits(a), bits(b), "{matrix}");
            }
            (None, None) => {}
            (a, b) => panic!("{matrix}: ours {a:?}, nalgebra's {b:?}"),
        }
    }

    fn factors_for<const K: usize>(next: &mut impl FnMut() -> f64) {
        for case in 0..600 {
            let a = SMatrix::<f64, K, K>::from_fn(|_, _| next());
            let scale = 10f64.powi(case % 13 - 9);
            let spd = (a * a.transpose() + SMatrix::identity() * 1e-3) * scale;
            factor_is_nalgebras(spd);
            // Rank one, up to rounding: pivots near zero, of either sign.
            let v = SMatrix::<f64, K, 1>::from_fn(|_, _| next());
            factor_is_nalgebras(v * v.transpose() * scale);
            // Indefinite: a shifted spectrum.
            factor_is_nalgebras(spd - SMatrix::identity() * (next() + 0.5) * scale);
            // The upper triangle is never read.
            let mut upper = spd;
            if K > 1 {
                upper[(0, K - 1)] = next();
            }
            factor_is_nalgebras(upper);
        }
        for special in [0.0, -0.0, -1.0, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            for j in 0..K {
                let mut m = SMatrix::<f64, K, K>::identity();
                m[(j, j)] = special;
                factor_is_nalgebras(m);
                if j + 1 < K {
                    let mut m = SMatrix::<f64, K, K>::identity();
                    m[(j + 1, j)] = special;
                    factor_is_nalgebras(m);
                }
            }
        }
    }

    #[test]
    fn the_factor_is_nalgebras_bit_for_bit() {
        let mut next = uniforms(0x2545_f491_4f6c_dd1d);
        factors_for::<1>(&mut next);
        factors_for::<2>(&mut next);
        factors_for::<4>(&mut next);
        factors_for::<6>(&mut next);
    }
}
