//! The Gaussian belief `N(mu, Sigma)` of (4) and (12).

use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};

use crate::cholesky::factor_in_place;
use crate::error::{Error, Result, check_all_finite};

/// Relative tolerance on `|Sigma - Sigma^T|` accepted as symmetric (the stored covariance is
/// then symmetrised exactly).
pub const SYMMETRY_TOLERANCE: f64 = 1e-9;

/// Checks that `covariance` is a covariance: finite, symmetric (relative tolerance
/// [`SYMMETRY_TOLERANCE`]) and positive definite. Returns it exactly symmetrised.
///
/// # Errors
/// [`Error::NonFinite`] naming `field[i]` for a NaN or infinite entry,
/// [`Error::NotPositiveDefinite`] naming `field` when it is not symmetric or has no Cholesky
/// factor.
pub fn check_covariance<const K: usize>(
    field: &str,
    covariance: &SMatrix<f64, K, K>,
) -> Result<SMatrix<f64, K, K>> {
    let (mut symmetric, mut factor) = (SMatrix::zeros(), SMatrix::zeros());
    symmetrise_and_factor(field, covariance, &mut symmetric, &mut factor)?;
    Ok(symmetric)
}

/// The error of a symmetric covariance without a Cholesky factor.
fn not_positive_definite(field: &str) -> Error {
    Error::NotPositiveDefinite {
        field: field.into(),
        reason: "no Cholesky factor (an eigenvalue is <= 0)",
    }
}

/// [`check_covariance`], also returning the lower Cholesky factor `L` (`L L^T` the
/// symmetrised covariance) that the check computes, so that a caller that needs it does not
/// factor the matrix again: nalgebra's `cholesky().l()` of the returned covariance, bit for
/// bit.
///
/// # Errors
/// As [`check_covariance`].
pub fn check_covariance_factored<const K: usize>(
    field: &str,
    covariance: &SMatrix<f64, K, K>,
) -> Result<(SMatrix<f64, K, K>, SMatrix<f64, K, K>)> {
    let mut out = (SMatrix::zeros(), SMatrix::zeros());
    symmetrise_and_factor(field, covariance, &mut out.0, &mut out.1)?;
    Ok(out)
}

/// [`check_covariance_factored`] in place: the symmetrised covariance into `symmetric`, its
/// lower Cholesky factor into `factor`.
fn symmetrise_and_factor<const K: usize>(
    field: &str,
    covariance: &SMatrix<f64, K, K>,
    symmetric: &mut SMatrix<f64, K, K>,
    factor: &mut SMatrix<f64, K, K>,
) -> Result<()> {
    symmetrise_into(field, covariance, symmetric)?;
    *factor = *symmetric;
    if !factor_in_place(factor) {
        return Err(not_positive_definite(field));
    }
    Ok(())
}

/// `covariance` checked finite and symmetric (relative tolerance [`SYMMETRY_TOLERANCE`]) and
/// exactly symmetrised into `symmetric`, `(C + C^T) / 2`, which is checked finite as well.
/// (Written in place: a returned matrix would be copied out of the `Result`.)
fn symmetrise_into<const K: usize>(
    field: &str,
    covariance: &SMatrix<f64, K, K>,
    symmetric: &mut SMatrix<f64, K, K>,
) -> Result<()> {
    // One pass over the lower triangle: whether every entry is finite, the largest magnitude,
    // the largest asymmetry `|c_ij - c_ji|` and the symmetrised `(c_ij + c_ji) / 2` (the same
    // values as `amax`, `(C - C^T).amax()` and `(C + C^T) * 0.5` over the whole matrix); the
    // errors name the first offending entry in column-major order, as `check_all_finite`
    // does, so they are looked up again only when there is one.
    let (mut finite, mut finite_sum) = (true, true);
    // Per row: the largest magnitude and asymmetry of its entries so far, so that the
    // comparisons form K short chains rather than one long one.
    let mut largest = [0.0f64; K];
    let mut asymmetry = [0.0f64; K];
    for j in 0..K {
        for i in j..K {
            let (a, b) = (covariance[(i, j)], covariance[(j, i)]);
            finite &= a.is_finite() & b.is_finite();
            // Selects, not `f64::max` (whose NaN rule takes three instructions per
            // comparison): a NaN is an error below anyway, and the largest of finite values
            // does not depend on the order of the comparisons.
            let size = if a.abs() > b.abs() { a.abs() } else { b.abs() };
            largest[i] = if size > largest[i] { size } else { largest[i] };
            let gap = (a - b).abs();
            asymmetry[i] = if gap > asymmetry[i] {
                gap
            } else {
                asymmetry[i]
            };
            let m = (a + b) * 0.5;
            finite_sum &= m.is_finite();
            symmetric[(i, j)] = m;
            symmetric[(j, i)] = m;
        }
    }
    let largest = largest
        .into_iter()
        .fold(0.0, |m, x| if x > m { x } else { m });
    let asymmetry = asymmetry
        .into_iter()
        .fold(0.0, |m, x| if x > m { x } else { m });
    if !finite {
        check_all_finite(field, covariance.iter())?;
    }
    let scale = largest.max(f64::MIN_POSITIVE);
    if asymmetry > SYMMETRY_TOLERANCE * scale {
        return Err(Error::NotPositiveDefinite {
            field: field.into(),
            reason: "not symmetric",
        });
    }
    // Entries beyond half the largest float overflow in the sum: the symmetrised matrix must
    // be finite too (a covariance is; its Cholesky factor could otherwise "succeed" on an
    // infinite diagonal).
    if !finite_sum {
        check_all_finite(field, symmetric.iter())?;
    }
    Ok(())
}

/// A `K`-dimensional Gaussian with a symmetric positive definite covariance.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawGaussian<K>", into = "RawGaussian<K>")]
pub struct Gaussian<const K: usize> {
    mean: SVector<f64, K>,
    covariance: SMatrix<f64, K, K>,
}

/// The belief over the six planar hole features.
pub type FeatureBelief = Gaussian<6>;

#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
struct RawGaussian<const K: usize> {
    mean: SVector<f64, K>,
    covariance: SMatrix<f64, K, K>,
}

impl<const K: usize> TryFrom<RawGaussian<K>> for Gaussian<K> {
    type Error = Error;
    fn try_from(r: RawGaussian<K>) -> Result<Self> {
        Self::new(r.mean, r.covariance)
    }
}

impl<const K: usize> From<Gaussian<K>> for RawGaussian<K> {
    fn from(g: Gaussian<K>) -> Self {
        RawGaussian {
            mean: g.mean,
            covariance: g.covariance,
        }
    }
}

impl<const K: usize> Gaussian<K> {
    /// A Gaussian from its mean and covariance.
    ///
    /// # Errors
    /// [`Error::NonFinite`] for a NaN or infinite entry, [`Error::NotPositiveDefinite`] when the
    /// covariance is not symmetric (relative tolerance [`SYMMETRY_TOLERANCE`]) or has no
    /// Cholesky factor.
    pub fn new(mean: SVector<f64, K>, covariance: SMatrix<f64, K, K>) -> Result<Self> {
        check_all_finite("gaussian.mean", mean.iter())?;
        let covariance = check_covariance("gaussian.covariance", &covariance)?;
        Ok(Self { mean, covariance })
    }

    /// `N(mean, covariance)` when every eigenvalue of the (symmetrised) covariance is above
    /// `floor`, that is when `covariance - floor I` has a Cholesky factor, which for
    /// `floor >= 0` also proves the covariance positive definite (in exact arithmetic; rounding
    /// could in principle differ for a matrix at the edge of definiteness): one factorisation where
    /// [`Gaussian::new`] after a floor's check would take two. `None` when some eigenvalue is
    /// at or below `floor` (a caller then raises them and calls [`Gaussian::new`]).
    ///
    /// # Errors
    /// As [`Gaussian::new`] for a non-finite mean or covariance or an asymmetric covariance;
    /// [`Error::OutOfRange`] naming `gaussian.floor` when `floor` is negative or not finite.
    pub fn new_above(
        mean: SVector<f64, K>,
        covariance: SMatrix<f64, K, K>,
        floor: f64,
    ) -> Result<Option<Self>> {
        if !(floor.is_finite() && floor >= 0.0) {
            return Err(Error::OutOfRange {
                field: "gaussian.floor".into(),
                value: floor,
                requirement: "finite and >= 0",
            });
        }
        check_all_finite("gaussian.mean", mean.iter())?;
        let mut out = Self {
            mean,
            covariance: SMatrix::zeros(),
        };
        symmetrise_into("gaussian.covariance", &covariance, &mut out.covariance)?;
        let mut shifted = out.covariance - SMatrix::<f64, K, K>::identity() * floor;
        Ok(factor_in_place(&mut shifted).then_some(out))
    }

    /// A Gaussian with independent components of the given standard deviations.
    ///
    /// # Errors
    /// When a standard deviation is not finite and positive, or the mean is not finite.
    pub fn diagonal(mean: SVector<f64, K>, std_dev: SVector<f64, K>) -> Result<Self> {
        for (i, &s) in std_dev.iter().enumerate() {
            crate::error::check_positive(&format!("gaussian.std_dev[{i}]"), s)?;
        }
        Self::new(
            mean,
            SMatrix::from_diagonal(&std_dev.component_mul(&std_dev)),
        )
    }

    /// The mean `mu`.
    pub fn mean(&self) -> &SVector<f64, K> {
        &self.mean
    }

    /// The covariance `Sigma` (exactly symmetric).
    pub fn covariance(&self) -> &SMatrix<f64, K, K> {
        &self.covariance
    }

    /// The same covariance about a new mean.
    ///
    /// # Errors
    /// When `mean` is not finite.
    pub fn with_mean(&self, mean: SVector<f64, K>) -> Result<Self> {
        check_all_finite("gaussian.mean", mean.iter())?;
        Ok(Self {
            mean,
            covariance: self.covariance,
        })
    }

    /// The random walk of (6): the same mean with `Sigma + extra`.
    ///
    /// # Errors
    /// When the sum is not symmetric positive definite or not finite.
    pub fn widened(&self, extra: &SMatrix<f64, K, K>) -> Result<Self> {
        Self::new(self.mean, self.covariance + extra)
    }

    /// [`Gaussian::widened`] with the lower Cholesky factor `L` of the new covariance
    /// (`L L^T = Sigma + extra`, symmetrised), which its check computes anyway: a sampler
    /// drawing `mu + L u` needs no second factorisation.
    ///
    /// # Errors
    /// As [`Gaussian::widened`].
    pub fn widened_factored(
        &self,
        extra: &SMatrix<f64, K, K>,
    ) -> Result<(Self, SMatrix<f64, K, K>)> {
        let mut out = (
            Self {
                mean: self.mean,
                covariance: SMatrix::zeros(),
            },
            SMatrix::zeros(),
        );
        symmetrise_and_factor(
            "gaussian.covariance",
            &(self.covariance + extra),
            &mut out.0.covariance,
            &mut out.1,
        )?;
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix2, Vector2};

    /// The one-pass check gives what the matrix expressions give: the symmetrised matrix bit
    /// for bit and the same verdict on symmetry, for symmetric, nearly symmetric and
    /// asymmetric matrices.
    #[test]
    fn the_one_pass_check_is_the_matrix_form() {
        let mut next = crate::cholesky::tests::uniforms(0x9e37_79b9_7f4a_7c15);
        for case in 0..2000 {
            let a = nalgebra::Matrix4::<f64>::from_fn(|_, _| next());
            let spd = a * a.transpose() + nalgebra::Matrix4::identity() * 0.1;
            let noise = nalgebra::Matrix4::<f64>::from_fn(|_, _| next())
                * [0.0, 1e-12, 1e-9, 1e-3][case % 4];
            let c = spd + noise;
            let scale = c.amax().max(f64::MIN_POSITIVE);
            let symmetric_enough = (c - c.transpose()).amax() <= SYMMETRY_TOLERANCE * scale;
            let want = (c + c.transpose()) * 0.5;
            match check_covariance("c", &c) {
                Ok(got) => {
                    assert!(symmetric_enough, "{case}");
                    assert_eq!(got.map(f64::to_bits), want.map(f64::to_bits), "{case}");
                }
                Err(Error::NotPositiveDefinite { reason, .. }) => {
                    assert!(
                        !symmetric_enough || want.cholesky().is_none(),
                        "{case}: {reason}"
                    );
                }
                Err(e) => panic!("{case}: {e}"),
            }
        }
    }

    /// `new_above` is `Gaussian::new` where every eigenvalue is above the floor and `None`
    /// where one is not, against the eigenvalues of 2 x 2 matrices in closed form.
    #[test]
    fn new_above_decides_by_the_smallest_eigenvalue() {
        let mean = Vector2::new(0.5, -1.0);
        for (a, b, c) in [
            (2.0f64, 0.5f64, 1.0f64),
            (1e-6, 0.0, 4e-6),
            (3.0, 2.9, 3.0),
            (1.0, 0.0, 1.0),
        ] {
            let m = Matrix2::new(a, b, b, c);
            // The smaller eigenvalue of [[a, b], [b, c]].
            let smallest = 0.5 * (a + c) - (0.25 * (a - c) * (a - c) + b * b).sqrt();
            for floor in [
                0.0,
                0.5 * smallest,
                0.999 * smallest,
                1.001 * smallest,
                2.0 * smallest,
            ] {
                let got = Gaussian::new_above(mean, m, floor).unwrap();
                if floor < 0.999_5 * smallest {
                    assert_eq!(got, Some(Gaussian::new(mean, m).unwrap()), "{m} {floor}");
                } else if floor > 1.000_5 * smallest {
                    assert_eq!(got, None, "{m} {floor}");
                }
            }
        }
        // Errors as `new`, and for the floor.
        assert!(Gaussian::new_above(mean, Matrix2::new(1.0, f64::NAN, 0.0, 1.0), 0.0).is_err());
        assert!(Gaussian::new_above(mean, Matrix2::new(1.0, 0.5, 0.0, 1.0), 0.0).is_err());
        assert!(
            Gaussian::new_above(Vector2::new(f64::INFINITY, 0.0), Matrix2::identity(), 0.0)
                .is_err()
        );
        assert!(Gaussian::new_above(mean, Matrix2::identity(), -1.0).is_err());
        assert!(Gaussian::new_above(mean, Matrix2::identity(), f64::NAN).is_err());
    }

    /// A finite covariance whose symmetrisation overflows (entries beyond half the largest
    /// float) is not a covariance: `new` and `new_above` refuse it, naming the entry.
    #[test]
    fn an_overflowing_symmetrisation_is_refused() {
        let big = Matrix2::new(f64::MAX, 0.0, 0.0, 1.0);
        let mean = Vector2::new(0.0, 0.0);
        for e in [
            Gaussian::new(mean, big).unwrap_err(),
            Gaussian::new_above(mean, big, 0.5).unwrap_err(),
        ] {
            assert!(
                matches!(&e, Error::NonFinite { field, .. } if field == "gaussian.covariance[0]"),
                "{e:?}"
            );
        }
    }

    #[test]
    fn the_widened_factor_is_the_covariances_cholesky_factor() {
        let g = Gaussian::new(
            Vector2::new(1.0, 2.0),
            Matrix2::new(2.0, 0.5, 0.5 + 1e-12, 1.0),
        )
        .unwrap();
        let extra = Matrix2::new(0.25, 0.0, 0.0, 0.5);
        let (w, l) = g.widened_factored(&extra).unwrap();
        assert_eq!(w, g.widened(&extra).unwrap());
        assert_eq!(l, w.covariance().cholesky().unwrap().l());
        assert!((l * l.transpose() - w.covariance()).amax() < 1e-15);
        assert_eq!(l[(0, 1)], 0.0);
        // The same errors as `widened`.
        let bad = Matrix2::new(-10.0, 0.0, 0.0, 0.0);
        assert_eq!(
            g.widened_factored(&bad).unwrap_err(),
            g.widened(&bad).unwrap_err()
        );
    }

    #[test]
    fn accepts_spd_and_symmetrises_round_off() {
        let c = Matrix2::new(2.0, 0.5, 0.5 + 1e-12, 1.0);
        let g = Gaussian::new(Vector2::new(1.0, 2.0), c).unwrap();
        assert_eq!(g.covariance()[(0, 1)], g.covariance()[(1, 0)]);
        assert_eq!(g.mean(), &Vector2::new(1.0, 2.0));
    }

    #[test]
    fn rejects_asymmetric_indefinite_and_non_finite() {
        let m = Vector2::zeros();
        assert!(matches!(
            Gaussian::new(m, Matrix2::new(1.0, 0.5, 0.0, 1.0)),
            Err(Error::NotPositiveDefinite {
                reason: "not symmetric",
                ..
            })
        ));
        assert!(matches!(
            Gaussian::new(m, Matrix2::new(1.0, 2.0, 2.0, 1.0)),
            Err(Error::NotPositiveDefinite { .. })
        ));
        assert!(Gaussian::new(m, Matrix2::zeros()).is_err());
        let e = Gaussian::new(m, Matrix2::new(1.0, 0.0, 0.0, f64::NAN)).unwrap_err();
        assert!(
            matches!(e, Error::NonFinite { ref field, .. } if field == "gaussian.covariance[3]")
        );
        assert!(Gaussian::new(Vector2::new(f64::INFINITY, 0.0), Matrix2::identity()).is_err());
    }

    #[test]
    fn diagonal_and_widening() {
        let g = Gaussian::diagonal(Vector2::zeros(), Vector2::new(0.1, 0.2)).unwrap();
        assert!((g.covariance()[(1, 1)] - 0.04).abs() < 1e-15);
        assert!(Gaussian::diagonal(Vector2::zeros(), Vector2::new(0.1, 0.0)).is_err());
        let w = g.widened(&Matrix2::from_diagonal_element(0.01)).unwrap();
        assert!((w.covariance()[(0, 0)] - 0.02).abs() < 1e-15);
        assert!(g.widened(&Matrix2::from_diagonal_element(-1.0)).is_err());
        assert!(g.with_mean(Vector2::new(f64::NAN, 0.0)).is_err());
        assert_eq!(g.with_mean(Vector2::new(1.0, 0.0)).unwrap().mean()[0], 1.0);
    }

    #[test]
    fn serde_round_trip_and_validation() {
        let g = FeatureBelief::diagonal(SVector::repeat(0.01), SVector::repeat(0.001)).unwrap();
        let s = serde_json::to_string(&g).unwrap();
        assert_eq!(serde_json::from_str::<FeatureBelief>(&s).unwrap(), g);
        let bad = r#"{"mean":[0,0],"covariance":[1,0,0,-1]}"#;
        assert!(serde_json::from_str::<Gaussian<2>>(bad).is_err());
    }
}
