//! A fast standard-normal generator: the ziggurat method (Marsaglia and Tsang, 2000) with 256
//! layers, two draws per 64-bit random word.
//!
//! Each draw uses 32 random bits: 8 pick the layer and 24 give a signed uniform in `[-1, 1)`,
//! so a value is resolved to `2^-23` of its layer width (about `4e-7` standard deviations):
//! ample for Monte Carlo particles, and half the random bits of a 64-bit-per-draw ziggurat.
//! The rare slow paths (the wedges and the tail beyond `r = 3.654`) are exact. The tables are
//! computed once, on first use, into a static (no heap).
//!
//! The sampler draws `N x 6` normals per update, so this is the estimator's largest cost
//! after the random generator itself.

use std::sync::OnceLock;

use rand::{Rng, RngExt};
use rand_distr::Distribution;

/// Number of ziggurat layers.
const LAYERS: usize = 256;
/// Right edge of the base layer for 256 layers.
const R: f64 = 3.654_152_885_361_009;
/// Area of each layer (under `exp(-x^2 / 2)`, one side).
const V: f64 = 0.004_928_673_233_99;

pub(crate) struct Tables {
    /// `x[i] 2^-24` (exact: a power of two), the layer width per step of the signed integer
    /// uniform of [`ZigguratNormal::fast`], with the layers' edges `x` of [`edges`].
    x_step: [f64; LAYERS],
    /// The fast path's edge as an integer: `|k| < k_edge[i]` exactly when the abscissa
    /// `k x_step[i]` (rounded) lies inside `x[i+1]`, the rounded product being monotone in
    /// `|k|`. The branch then waits on one load and an integer compare, not on the product.
    k_edge: [u32; LAYERS],
    /// `f(x[i])`.
    f: [f64; LAYERS + 1],
}

#[inline]
fn pdf(x: f64) -> f64 {
    (-0.5 * x * x).exp()
}

/// The layers' edges: `x[0] = V / f(R)` (the base layer's virtual width), `x[1] = R`, ...,
/// `x[256] = 0`.
fn edges() -> [f64; LAYERS + 1] {
    let mut x = [0.0; LAYERS + 1];
    x[0] = V / pdf(R);
    x[1] = R;
    for i in 1..LAYERS - 1 {
        x[i + 1] = (-2.0 * (V / x[i] + pdf(x[i])).ln()).sqrt();
    }
    x[LAYERS] = 0.0;
    x
}

/// The least `n` in `0..=2^24` with `n step >= edge` (rounded), `2^24` if none: the fast
/// path accepts `|k| < n` (and `|k| < 2^24` always).
fn integer_edge(step: f64, edge: f64) -> u32 {
    const TOP: u32 = 1 << 24;
    let mut k = (edge / step).ceil().clamp(0.0, f64::from(TOP)) as u32;
    while k > 0 && f64::from(k - 1) * step >= edge {
        k -= 1;
    }
    while k < TOP && f64::from(k) * step < edge {
        k += 1;
    }
    k
}

pub(crate) fn tables() -> &'static Tables {
    static TABLES: OnceLock<Tables> = OnceLock::new();
    TABLES.get_or_init(|| {
        let x = edges();
        let mut f = [0.0; LAYERS + 1];
        for i in 0..=LAYERS {
            f[i] = pdf(x[i]);
        }
        let x_step: [f64; LAYERS] = core::array::from_fn(|i| x[i] * (1.0 / 16_777_216.0));
        let k_edge = core::array::from_fn(|i| integer_edge(x_step[i], x[i + 1]));
        Tables { x_step, k_edge, f }
    })
}

/// The standard normal `N(0, 1)` by a 256-layer ziggurat on 32-bit draws.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ZigguratNormal;

impl ZigguratNormal {
    /// One draw from the 32 random bits `bits`, or `None` (probability about 1 %) when the
    /// point fell outside the fast rectangle, in which case [`ZigguratNormal::slow`] finishes.
    #[inline]
    fn fast(t: &Tables, bits: u32) -> Result<f64, (usize, f64)> {
        let i = (bits & 0xff) as usize;
        // Signed uniform u = (m + 1/2) 2^-23 - 1 in (-1, 1) from the top 24 bits `m`, centred
        // on the grid so that it is exactly symmetric: u = k 2^-24 with the odd integer
        // k = 2 m + 1 - 2^24, so x = u x[i] = k (x[i] 2^-24), the exact product rounded once
        // either way (`x_step` is exact), in three integer operations and one product.
        let k = ((bits >> 7) | 1) as i32 - (1 << 24);
        let x = f64::from(k) * t.x_step[i];
        // |x| < x[i+1], decided on the integer (`k_edge`).
        if k.unsigned_abs() < t.k_edge[i] {
            Ok(x)
        } else {
            Err((i, x))
        }
    }

    /// The exact slow path for layer `i` at abscissa `x`: the tail for the base layer, the
    /// wedge test otherwise; draws afresh until it accepts.
    #[cold]
    fn slow<R: Rng + ?Sized>(t: &Tables, rng: &mut R, mut i: usize, mut x: f64) -> f64 {
        loop {
            if i == 0 {
                // Marsaglia's tail beyond R.
                loop {
                    let a: f64 = rng.random::<f64>();
                    let b: f64 = rng.random::<f64>();
                    let tx = -(1.0 - a).ln() / R;
                    let ty = -(1.0 - b).ln();
                    if 2.0 * ty > tx * tx {
                        return if x < 0.0 { -(R + tx) } else { R + tx };
                    }
                }
            }
            let y = t.f[i] + (t.f[i + 1] - t.f[i]) * rng.random::<f64>();
            if y < pdf(x) {
                return x;
            }
            match Self::fast(t, rng.next_u32()) {
                Ok(v) => return v,
                Err((j, v)) => {
                    i = j;
                    x = v;
                }
            }
        }
    }

    /// Two draws from one 64-bit word (the low half first), as [`ZigguratNormal::fill`]
    /// makes each pair.
    #[inline(always)]
    pub(crate) fn pair<R: Rng + ?Sized>(t: &Tables, rng: &mut R) -> (f64, f64) {
        let bits = rng.next_u64();
        let first = match Self::fast(t, bits as u32) {
            Ok(v) => v,
            Err((i, x)) => Self::slow(t, rng, i, x),
        };
        let second = match Self::fast(t, (bits >> 32) as u32) {
            Ok(v) => v,
            Err((i, x)) => Self::slow(t, rng, i, x),
        };
        (first, second)
    }

    /// Fills `out` with independent standard normal draws, two per 64-bit word.
    #[inline]
    pub fn fill<R: Rng + ?Sized>(&self, rng: &mut R, out: &mut [f64]) {
        let t = tables();
        let mut chunks = out.chunks_exact_mut(2);
        for pair in &mut chunks {
            (pair[0], pair[1]) = Self::pair(t, rng);
        }
        for v in chunks.into_remainder() {
            *v = self.sample(rng);
        }
    }
}

impl Distribution<f64> for ZigguratNormal {
    #[inline]
    fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        let t = tables();
        match Self::fast(t, rng.next_u32()) {
            Ok(v) => v,
            Err((i, x)) => Self::slow(t, rng, i, x),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// The standard normal CDF by the complementary error function (Numerical Recipes'
    /// Chebyshev fit, relative error below 1.2e-7).
    fn normal_cdf(x: f64) -> f64 {
        let z = x.abs() / std::f64::consts::SQRT_2;
        let t = 1.0 / (1.0 + 0.5 * z);
        let poly = -z * z - 1.265_512_23
            + t * (1.000_023_68
                + t * (0.374_091_96
                    + t * (0.096_784_18
                        + t * (-0.186_288_06
                            + t * (0.278_868_07
                                + t * (-1.135_203_98
                                    + t * (1.488_515_87
                                        + t * (-0.822_152_23 + t * 0.170_872_77))))))));
        let erfc = t * poly.exp();
        if x >= 0.0 {
            1.0 - 0.5 * erfc
        } else {
            0.5 * erfc
        }
    }

    #[test]
    fn tables_close_the_ziggurat() {
        let t = tables();
        let x = edges();
        // The step table is the edges scaled by 2^-24, exactly.
        for (step, edge) in t.x_step.iter().zip(&x) {
            assert_eq!(step * 16_777_216.0, *edge);
        }
        // Every layer has area V: x[i] (f(x[i+1]) - f(x[i])) = V.
        for (i, edge) in x.iter().enumerate().take(LAYERS - 1).skip(1) {
            let area = edge * (t.f[i + 1] - t.f[i]);
            assert!((area / V - 1.0).abs() < 1e-9, "layer {i}: {area}");
        }
        // The top layer closes at the mode: x[255] (1 - f(x[255])) = V.
        let top = x[LAYERS - 1] * (1.0 - t.f[LAYERS - 1]);
        assert!((top / V - 1.0).abs() < 1e-6, "{top}");
        // The base layer: R f(R) + tail area = V.
        let tail = (std::f64::consts::PI / 2.0).sqrt() * 2.0 * (1.0 - normal_cdf(R));
        assert!(((R * pdf(R) + tail) / V - 1.0).abs() < 1e-6);
    }

    #[test]
    fn draws_are_standard_normal() {
        // On ChaCha8 and on xoshiro256++ (the strategy's generator).
        standard_normal_on(&mut ChaCha8Rng::seed_from_u64(42));
        standard_normal_on(&mut rand::rngs::Xoshiro256PlusPlus::seed_from_u64(42));
    }

    fn standard_normal_on<G: Rng>(rng: &mut G) {
        let n = 400_000;
        let mut xs = vec![0.0; n];
        ZigguratNormal.fill(rng, &mut xs);
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        let m4 = xs.iter().map(|x| x.powi(4)).sum::<f64>() / n as f64;
        let se = (1.0 / n as f64).sqrt();
        assert!(mean.abs() < 4.0 * se, "{mean}");
        assert!((var - 1.0).abs() < 4.0 * (2.0 / n as f64).sqrt(), "{var}");
        assert!((m4 - 3.0).abs() < 4.0 * (96.0 / n as f64).sqrt(), "{m4}");
        // Kolmogorov-Smirnov against the normal CDF (critical value at 0.1 %: 1.95 / sqrt n).
        xs.sort_by(f64::total_cmp);
        let mut d = 0.0f64;
        for (k, &x) in xs.iter().enumerate() {
            let c = normal_cdf(x);
            d = d
                .max((c - k as f64 / n as f64).abs())
                .max(((k + 1) as f64 / n as f64 - c).abs());
        }
        assert!(d < 1.95 / (n as f64).sqrt(), "KS distance {d}");
        // The tail beyond R is reached and has the right mass (2 (1 - Phi(R)) = 2.6e-4).
        let tail = xs.iter().filter(|x| x.abs() > R).count() as f64 / n as f64;
        let expected = 2.0 * (1.0 - normal_cdf(R));
        assert!(
            (tail - expected).abs() < 4.0 * (expected / n as f64).sqrt(),
            "{tail}"
        );
        // Single draws agree in distribution too (odd-length fill uses them).
        let mut odd = vec![0.0; 20_001];
        ZigguratNormal.fill(rng, &mut odd);
        let m = odd.iter().sum::<f64>() / odd.len() as f64;
        assert!(m.abs() < 4.0 / (odd.len() as f64).sqrt());
    }

    /// The fast path's integer form of the signed uniform gives the values of its defining
    /// form `((m + 1/2) 2^-23 - 1) x[i]` bit for bit, and its integer edge the decision
    /// `|x| < x[i+1]`: every layer at the ends and the middle of the grid and on both sides of
    /// its edge, and a million random draws.
    #[test]
    fn the_integer_uniform_is_the_defining_one() {
        let t = tables();
        let edge = edges();
        let defining = |bits: u32| {
            let i = (bits & 0xff) as usize;
            ((f64::from(bits >> 8) + 0.5) * (1.0 / 8_388_608.0) - 1.0) * edge[i]
        };
        let fast = |bits: u32| match ZigguratNormal::fast(t, bits) {
            Ok(v) => (v, true),
            Err((_, v)) => (v, false),
        };
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let edges = [
            0u32, 1, 2, 0x7f_ffff, 0x80_0000, 0x80_0001, 0xff_fffe, 0xff_ffff,
        ];
        // The grid index m whose |k| = |2 m + 1 - 2^24| is k_edge - 1, k_edge or k_edge + 1 (each
        // sign), where the decision turns.
        let around_edge = (0..256u32).flat_map(|i| {
            let e = i64::from(t.k_edge[i as usize]);
            [e - 1, e, e + 1]
                .into_iter()
                .flat_map(|a| [a, -a])
                .map(|k| (k + (1 << 24) - 1).div_euclid(2))
                .filter(|m| (0..1 << 24).contains(m))
                .map(move |m| ((m as u32) << 8) | i)
        });
        let cases = (0..256u32)
            .flat_map(|i| edges.iter().map(move |&m| (m << 8) | i))
            .chain(around_edge)
            .chain((0..1_000_000).map(|_| rng.next_u32()));
        for bits in cases {
            let (x, inside) = fast(bits);
            let want = defining(bits);
            assert_eq!(x.to_bits(), want.to_bits(), "bits {bits:#010x}");
            let i = (bits & 0xff) as usize;
            assert_eq!(inside, want.abs() < edge[i + 1], "bits {bits:#010x}");
        }
    }

    #[test]
    fn seeded_fill_repeats() {
        let mut a = [0.0; 9];
        let mut b = [0.0; 9];
        ZigguratNormal.fill(&mut ChaCha8Rng::seed_from_u64(3), &mut a);
        ZigguratNormal.fill(&mut ChaCha8Rng::seed_from_u64(3), &mut b);
        assert_eq!(a, b);
    }
}
