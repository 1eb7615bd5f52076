//! A fast standard-normal generator: the ziggurat method (Marsaglia and Tsang, 2000) with 1024
//! layers, two draws per 64-bit random word.
//!
//! Each draw uses 32 random bits: 10 pick the layer and 22 give a signed uniform in `(-1, 1)`,
//! so a value is resolved to `2^-21` of its layer's half-width (about `2e-6` standard
//! deviations at the widest): ample for Monte Carlo particles, and half the random bits of a
//! 64-bit-per-draw ziggurat. With 1024 layers 0.43 % of the draws leave the fast rectangles
//! (1.5 % with 256), and those rare slow paths (the wedges and the tail beyond `r = 4.039`) are
//! exact. The tables are computed once, on first use, into a static (no heap).
//!
//! [`ZigguratNormal::fill`] takes the words of up to 64 pairs at once, by one
//! [`rand::Rng::fill_bytes`] (a block generator such as
//! [`crate::generator::Xoshiro256PlusPlusX4`] fills them a vector at a time), then the
//! slow paths take further words from the generator as they arise.
//!
//! The sampler draws `N x 6` normals per update, so this is the estimator's largest cost
//! after the random generator itself.

use std::sync::OnceLock;

use rand::{Rng, RngExt};
use rand_distr::Distribution;

/// Number of ziggurat layers.
const LAYERS: usize = 1024;
/// The random bits that pick the layer (`2^LAYER_BITS = LAYERS`).
const LAYER_BITS: u32 = 10;
/// The random bits of the signed uniform.
const UNIFORM_BITS: u32 = 32 - LAYER_BITS;
/// Right edge of the base layer for 1024 layers.
const R: f64 = 4.038_849_846_109_504;
/// Area of each layer (under `exp(-x^2 / 2)`, one side).
const V: f64 = 0.001_226_324_646_353_089_3;
/// Pairs of draws per block of words of [`ZigguratNormal::fill`].
pub const PAIRS_PER_BLOCK: usize = 64;

/// One layer's fast-path edge as an integer range of the odd `k' = 2 m + 1 = k + 2^22`:
/// `|k| < edge` (exactly when the abscissa `k step`, rounded, lies inside `x[i+1]`, the
/// rounded product being monotone in `|k|`) is `k' - low < span` in wrapping unsigned
/// arithmetic, with `low = 2^22 - edge + 1` and `span = 2 edge - 1` (both 0 for `edge = 0`).
/// The branch then waits on one load, a subtraction and a compare, not on the product or an
/// absolute value. (8 bytes, as a step is, so that both tables are indexed by the layer
/// without a shift.)
#[derive(Debug, Clone, Copy, Default)]
#[repr(align(8))]
struct Range {
    low: u32,
    span: u32,
}

pub(crate) struct Tables {
    /// `x[i] 2^-22` (exact: a power of two), the layer width per step of the signed integer
    /// uniform of [`ZigguratNormal::fast`], with the layers' edges `x` of [`edges`].
    steps: [f64; LAYERS],
    /// The fast path's edges ([`Range`]).
    ranges: [Range; LAYERS],
    /// `f(x[i])`.
    f: [f64; LAYERS + 1],
}

#[inline]
fn pdf(x: f64) -> f64 {
    (-0.5 * x * x).exp()
}

/// The layers' edges: `x[0] = V / f(R)` (the base layer's virtual width), `x[1] = R`, ...,
/// `x[1024] = 0`.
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

/// The least `n` in `0..=2^22` with `n step >= edge` (rounded), `2^22` if none: the fast
/// path accepts `|k| < n` (and `|k| < 2^22` always).
fn integer_edge(step: f64, edge: f64) -> u32 {
    const TOP: u32 = 1 << UNIFORM_BITS;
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
        let steps: [f64; LAYERS] =
            core::array::from_fn(|i| x[i] * (1.0 / f64::from(1u32 << UNIFORM_BITS)));
        let ranges = core::array::from_fn(|i| {
            let edge = integer_edge(steps[i], x[i + 1]);
            let (low, span) = if edge == 0 {
                (0, 0)
            } else {
                ((1 << UNIFORM_BITS) - edge + 1, 2 * edge - 1)
            };
            Range { low, span }
        });
        Tables { steps, ranges, f }
    })
}

/// The standard normal `N(0, 1)` by a 1024-layer ziggurat on 32-bit draws.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ZigguratNormal;

impl ZigguratNormal {
    /// One draw from the 32 random bits `bits`, or the layer and abscissa (probability
    /// 0.43 %) when the point fell outside the fast rectangle, in which case
    /// [`ZigguratNormal::slow`] finishes.
    #[inline]
    fn fast(t: &Tables, bits: u32) -> Result<f64, (usize, f64)> {
        let i = (bits & (LAYERS as u32 - 1)) as usize;
        // Signed uniform u = (m + 1/2) 2^-21 - 1 in (-1, 1) from the top 22 bits `m`, centred
        // on the grid so that it is exactly symmetric: u = k 2^-22 with the odd integer
        // k = 2 m + 1 - 2^22, so x = u x[i] = k (x[i] 2^-22), the exact product rounded once
        // either way (`step` is exact), in three integer operations and one product.
        let odd = (bits >> (LAYER_BITS - 1)) | 1;
        let x = f64::from(odd as i32 - (1 << UNIFORM_BITS)) * t.steps[i];
        // |x| < x[i+1], decided on the integer (`low`, `span`).
        let range = t.ranges[i];
        if odd.wrapping_sub(range.low) < range.span {
            Ok(x)
        } else {
            Err((i, x))
        }
    }

    /// The exact slow path for layer `i` at abscissa `x`: the tail for the base layer, the
    /// wedge test otherwise; draws afresh until it accepts.
    #[cold]
    #[inline(never)]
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

    /// Two draws from the 64-bit word `word` (the low half first), the slow paths drawing
    /// further words from `rng`.
    #[inline(always)]
    pub(crate) fn pair<R: Rng + ?Sized>(t: &Tables, word: u64, rng: &mut R) -> (f64, f64) {
        let first = match Self::fast(t, word as u32) {
            Ok(v) => v,
            Err((i, x)) => Self::slow(t, rng, i, x),
        };
        let second = match Self::fast(t, (word >> 32) as u32) {
            Ok(v) => v,
            Err((i, x)) => Self::slow(t, rng, i, x),
        };
        (first, second)
    }

    /// Fills `out` with independent standard normal draws, two per 64-bit word: each block of
    /// up to [`PAIRS_PER_BLOCK`] pairs takes its words by one [`rand::Rng::fill_bytes`], then
    /// the block's slow paths take further words; an odd last value takes a `u32`.
    #[inline]
    pub fn fill<R: Rng + ?Sized>(&self, rng: &mut R, out: &mut [f64]) {
        let t = tables();
        let mut words = [[0u8; 8]; PAIRS_PER_BLOCK];
        let (pairs, odd) = out.as_chunks_mut::<2>();
        for block in pairs.chunks_mut(PAIRS_PER_BLOCK) {
            let words = draw_words(rng, &mut words, block.len());
            for (pair, word) in block.iter_mut().zip(words) {
                let (a, b) = Self::pair(t, u64::from_le_bytes(*word), rng);
                *pair = [a, b];
            }
        }
        for v in odd {
            *v = self.sample(rng);
        }
    }
}

/// The first `len` entries of `buffer` filled with words from `rng` by one
/// [`rand::Rng::fill_bytes`] (little-endian), and returned.
#[inline(always)]
pub(crate) fn draw_words<'a, R: Rng + ?Sized>(
    rng: &mut R,
    buffer: &'a mut [[u8; 8]],
    len: usize,
) -> &'a [[u8; 8]] {
    let words = &mut buffer[..len];
    rng.fill_bytes(words.as_flattened_mut());
    words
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
        // The step table is the edges scaled by 2^-22, exactly.
        for (step, edge) in t.steps.iter().zip(&x) {
            assert_eq!(step * 4_194_304.0, *edge);
        }
        // Every layer has area V: x[i] (f(x[i+1]) - f(x[i])) = V.
        for (i, edge) in x.iter().enumerate().take(LAYERS - 1).skip(1) {
            let area = edge * (t.f[i + 1] - t.f[i]);
            assert!((area / V - 1.0).abs() < 1e-9, "layer {i}: {area}");
        }
        // The top layer closes at the mode: x[1023] (1 - f(x[1023])) = V.
        let top = x[LAYERS - 1] * (1.0 - t.f[LAYERS - 1]);
        assert!((top / V - 1.0).abs() < 1e-6, "{top}");
        // 0.43 % of the draws leave the fast rectangles: 1 - sum x[i+1] / x[i] / 1024.
        let rate = 1.0 - (0..LAYERS).map(|i| x[i + 1] / x[i]).sum::<f64>() / LAYERS as f64;
        assert!((rate - 0.004_276_6).abs() < 1e-6, "{rate}");
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let n = 2_000_000;
        let slow = (0..n)
            .filter(|_| ZigguratNormal::fast(t, rng.next_u32()).is_err())
            .count() as f64;
        let sd = (n as f64 * rate).sqrt();
        assert!((slow - n as f64 * rate).abs() < 4.0 * sd, "{slow}");
        // The base layer: R f(R) + tail area = V.
        let tail = (std::f64::consts::PI / 2.0).sqrt() * 2.0 * (1.0 - normal_cdf(R));
        assert!(((R * pdf(R) + tail) / V - 1.0).abs() < 1e-6);
    }

    #[test]
    fn draws_are_standard_normal() {
        // On ChaCha8, on xoshiro256++ and on four xoshiro256++ streams (the strategy's).
        standard_normal_on(&mut ChaCha8Rng::seed_from_u64(42));
        standard_normal_on(&mut rand::rngs::Xoshiro256PlusPlus::seed_from_u64(42));
        standard_normal_on(&mut crate::Xoshiro256PlusPlusX4::seed_from_u64(42));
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
            let i = (bits & 0x3ff) as usize;
            ((f64::from(bits >> 10) + 0.5) * (1.0 / 2_097_152.0) - 1.0) * edge[i]
        };
        let fast = |bits: u32| match ZigguratNormal::fast(t, bits) {
            Ok(v) => (v, true),
            Err((_, v)) => (v, false),
        };
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let edges = [
            0u32, 1, 2, 0x1f_ffff, 0x20_0000, 0x20_0001, 0x3f_fffe, 0x3f_ffff,
        ];
        // The grid index m whose |k| = |2 m + 1 - 2^22| is edge - 1, edge or edge + 1 (each
        // sign), where the decision turns.
        let around_edge = (0..1024u32).flat_map(|i| {
            let layer = t.ranges[i as usize];
            // The edge the range stands for: span = 2 edge - 1 (0 for edge 0).
            let e = i64::from(layer.span.div_ceil(2));
            assert_eq!(layer.span, if e == 0 { 0 } else { 2 * e as u32 - 1 });
            [e - 1, e, e + 1]
                .into_iter()
                .flat_map(|a| [a, -a])
                .map(|k| (k + (1 << 22) - 1).div_euclid(2))
                .filter(|m| (0..1 << 22).contains(m))
                .map(move |m| ((m as u32) << 10) | i)
        });
        let cases = (0..1024u32)
            .flat_map(|i| edges.iter().map(move |&m| (m << 10) | i))
            .chain(around_edge)
            .chain((0..1_000_000).map(|_| rng.next_u32()));
        for bits in cases {
            let (x, inside) = fast(bits);
            let want = defining(bits);
            assert_eq!(x.to_bits(), want.to_bits(), "bits {bits:#010x}");
            let i = (bits & 0x3ff) as usize;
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
