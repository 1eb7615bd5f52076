//! The fits: a plane by RANSAC and least squares, and the mouth's rim with the cone's wall
//! by Levenberg-Marquardt.

use nalgebra::{Matrix3, Matrix4, SymmetricEigen, Vector2, Vector3, Vector4};

/// A small deterministic generator (SplitMix64) for RANSAC's samples: the extraction
/// depends only on its image and its seed.
#[derive(Debug, Clone)]
pub struct SplitMix(u64);

impl SplitMix {
    /// A generator seeded `seed`.
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// An index below `n` (`n > 0`).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
}

/// A plane `normal . p = offset`, `normal` unit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    /// Unit normal.
    pub normal: Vector3<f64>,
    /// Offset along it.
    pub offset: f64,
}

impl Plane {
    /// The signed distance of `p` along the normal.
    pub fn distance(&self, p: &Vector3<f64>) -> f64 {
        self.normal.dot(p) - self.offset
    }
}

/// The least-squares plane through `points` (the centroid and the covariance's smallest
/// eigenvector); `None` for fewer than three points.
pub fn plane_least_squares<'a>(
    points: impl Iterator<Item = &'a Vector3<f64>> + Clone,
) -> Option<Plane> {
    let (sum, n) = points
        .clone()
        .fold((Vector3::zeros(), 0usize), |(s, n), p| (s + p, n + 1));
    if n < 3 {
        return None;
    }
    let c = sum / n as f64;
    let cov = points.fold(Matrix3::zeros(), |m, p| {
        let d = p - c;
        m + d * d.transpose()
    });
    let e = SymmetricEigen::new(cov);
    let i = e.eigenvalues.imin();
    let normal = e.eigenvectors.column(i).into_owned().normalize();
    normal.iter().all(|x| x.is_finite()).then(|| Plane {
        normal,
        offset: normal.dot(&c),
    })
}

/// The plane with the most points within `tolerance` over `iterations` random triples,
/// refitted by least squares on its inliers; with the inliers' count.
pub fn plane_ransac(
    points: &[Vector3<f64>],
    tolerance: f64,
    iterations: u32,
    rng: &mut SplitMix,
) -> Option<(Plane, usize)> {
    let n = points.len();
    if n < 3 {
        return None;
    }
    let mut best: Option<(Plane, usize)> = None;
    for _ in 0..iterations {
        let (a, b, c) = (
            points[rng.below(n)],
            points[rng.below(n)],
            points[rng.below(n)],
        );
        let normal = (b - a).cross(&(c - a));
        if normal.norm() < 1e-12 {
            continue;
        }
        let normal = normal.normalize();
        let plane = Plane {
            normal,
            offset: normal.dot(&a),
        };
        let count = points
            .iter()
            .filter(|p| plane.distance(p).abs() < tolerance)
            .count();
        if best.is_none_or(|(_, c)| count > c) {
            best = Some((plane, count));
        }
    }
    let (plane, _) = best?;
    let inliers = || {
        points
            .iter()
            .filter(move |p| plane.distance(p).abs() < tolerance)
    };
    let refit = plane_least_squares(inliers())?;
    let count = points
        .iter()
        .filter(|p| refit.distance(p).abs() < tolerance)
        .count();
    Some((refit, count))
}

/// One observation of the cone fit: a point's in-plane coordinates `q` and its depth `s`
/// below the face (0 for a rim point).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConePoint {
    /// In-plane coordinates, m.
    pub q: Vector2<f64>,
    /// Depth below the face, m.
    pub s: f64,
}

/// The cone's parameters: the mouth's centre in the face's plane, the mouth's radius and
/// the wall's slope (`r(s) = r_top - k s`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cone {
    /// The mouth's centre, in-plane, m.
    pub centre: Vector2<f64>,
    /// The mouth's radius, m.
    pub r_top: f64,
    /// The wall's slope, `tan` of its angle to the axis.
    pub k: f64,
}

/// A converged cone fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConeFit {
    /// The parameters.
    pub cone: Cone,
    /// Their covariance (centre x, y, `r_top`, `k`), from the residuals' spread.
    pub covariance: Matrix4<f64>,
    /// The residuals' RMS, m.
    pub rms_m: f64,
    /// The observations used (after the robust pass).
    pub used: usize,
}

fn residual(c: &Cone, p: &ConePoint) -> (f64, Vector4<f64>) {
    let d = p.q - c.centre;
    let rho = d.norm().max(1e-12);
    let r = rho - (c.r_top - c.k * p.s);
    let dir = d / rho;
    (r, Vector4::new(-dir.x, -dir.y, -1.0, p.s))
}

/// Levenberg-Marquardt on `points` from `start`, twice: all points, then those within three
/// RMS of the first fit. `None` when it does not converge or the problem is degenerate.
pub fn fit_cone(points: &[ConePoint], start: Cone) -> Option<ConeFit> {
    let first = lm(points, start, f64::INFINITY)?;
    let cut = 3.0 * first.rms_m.max(1e-6);
    lm(points, first.cone, cut)
}

fn lm(points: &[ConePoint], start: Cone, cut: f64) -> Option<ConeFit> {
    let mut c = start;
    let mut lambda = 1e-3;
    let cost = |c: &Cone| -> (f64, usize) {
        points
            .iter()
            .map(|p| residual(c, p).0)
            .filter(|r| r.abs() <= cut)
            .fold((0.0, 0), |(s, n), r| (s + r * r, n + 1))
    };
    let (mut f, _) = cost(&c);
    for _ in 0..100 {
        let (mut jtj, mut jtr) = (Matrix4::zeros(), Vector4::zeros());
        for p in points {
            let (r, j) = residual(&c, p);
            if r.abs() <= cut {
                jtj += j * j.transpose();
                jtr += j * r;
            }
        }
        let mut damped = jtj;
        for i in 0..4 {
            damped[(i, i)] += lambda * jtj[(i, i)].max(1e-12);
        }
        let step = damped.cholesky()?.solve(&(-jtr));
        let next = Cone {
            centre: c.centre + Vector2::new(step[0], step[1]),
            r_top: c.r_top + step[2],
            k: c.k + step[3],
        };
        let (g, _) = cost(&next);
        if g < f {
            let done = step.norm() < 1e-10 || (f - g) < 1e-16 * f.max(1e-30);
            c = next;
            f = g;
            lambda = (lambda * 0.3).max(1e-9);
            if done {
                break;
            }
        } else {
            lambda *= 10.0;
            if lambda > 1e9 {
                break;
            }
        }
    }
    let (jtj, n) = points.iter().fold((Matrix4::zeros(), 0usize), |(m, n), p| {
        let (r, j) = residual(&c, p);
        if r.abs() <= cut {
            (m + j * j.transpose(), n + 1)
        } else {
            (m, n)
        }
    });
    if n <= 4 {
        return None;
    }
    let (ssr, _) = cost(&c);
    let sigma2 = ssr / (n - 4) as f64;
    let covariance = jtj.try_inverse()? * sigma2;
    [c.centre.x, c.centre.y, c.r_top, c.k]
        .iter()
        .all(|x| x.is_finite())
        .then_some(ConeFit {
            cone: c,
            covariance,
            rms_m: sigma2.sqrt(),
            used: n,
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_noisy_plane_is_found_among_outliers() {
        let mut rng = SplitMix::new(1);
        let mut pts: Vec<Vector3<f64>> = (0..400)
            .map(|i| {
                let (x, y) = (f64::from(i % 20) * 0.01, f64::from(i / 20) * 0.01);
                let e = (rng.next_u64() % 1000) as f64 * 1e-7;
                Vector3::new(x, y, 0.3 + 0.1 * x + e)
            })
            .collect();
        for i in 0..100 {
            pts.push(Vector3::new(f64::from(i) * 1e-3, 0.05, 0.9));
        }
        let (p, count) = plane_ransac(&pts, 1e-3, 100, &mut rng).unwrap();
        assert_eq!(count, 400);
        let n = Vector3::new(-0.1, 0.0, 1.0).normalize();
        assert!((p.normal.dot(&n).abs() - 1.0).abs() < 1e-6, "{}", p.normal);
    }

    #[test]
    fn a_cone_is_recovered_from_its_rim_and_a_patch_of_its_wall() {
        let truth = Cone {
            centre: Vector2::new(0.003, -0.002),
            r_top: 0.02,
            k: 0.125,
        };
        let mut pts = Vec::new();
        for i in 0..90 {
            let phi = f64::from(i) * core::f64::consts::TAU / 90.0;
            let dir = Vector2::new(phi.cos(), phi.sin());
            pts.push(ConePoint {
                q: truth.centre + dir * truth.r_top,
                s: 0.0,
            });
        }
        // A third of the wall, down to 60 mm.
        for i in 0..30 {
            for j in 1..20 {
                let phi = 2.0 + f64::from(i) * 0.07;
                let s = f64::from(j) * 0.003;
                let dir = Vector2::new(phi.cos(), phi.sin());
                pts.push(ConePoint {
                    q: truth.centre + dir * (truth.r_top - truth.k * s),
                    s,
                });
            }
        }
        let start = Cone {
            centre: Vector2::zeros(),
            r_top: 0.025,
            k: 0.05,
        };
        let fit = fit_cone(&pts, start).unwrap();
        assert!((fit.cone.centre - truth.centre).norm() < 1e-9);
        assert!((fit.cone.r_top - truth.r_top).abs() < 1e-9);
        assert!((fit.cone.k - truth.k).abs() < 1e-9);
        assert!(fit.rms_m < 1e-9);
    }
}
