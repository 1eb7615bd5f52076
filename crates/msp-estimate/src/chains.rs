//! The HMC sampler's chains side by side: [`CHAINS`] independent HMC chains on the whitened
//! target `N(0, I_6)`, one per vector lane, so that a transition of every chain costs one pass
//! of vector instructions and the chains' dependencies overlap.
//!
//! Each chain makes [`crate::sampling::WhitenedChain`]'s transition (the leapfrog trajectory
//! applied as one linear map, [`crate::sampling::standard_leapfrog_map`]; `WhitenedChain`
//! jitters the step every transition, these chains once a block, below), started at the
//! prior mean `u = 0`; each runs `burn_in` transitions, then keeps every `thin`-th state.
//! Particle `CHAINS r + c` is chain `c`'s `r`-th kept state (so the particles alternate
//! between chains, and a cut at any `N` takes the chains evenly).
//!
//! The random numbers come a block of [`STEPS_PER_BLOCK`] transitions at a time: the block's
//! words by one `fill_bytes`, per transition and chain (chain by chain within a transition)
//! three words of ziggurat momenta and one word whose high half is the Metropolis uniform `u`
//! and whose low half, in the block's first transition, jitters the chain's step for the
//! whole block (the low halves of the block's other transitions are not used); the momenta's
//! rare slow paths take further words as they arise. One jittered step per chain and block
//! (since 2026-12-24; per transition before) is as valid a randomisation as one per
//! transition (the step does not depend on the state) and keeps a chain from resonating with
//! the target all the same, and the trajectory's coefficients are then computed once a
//! block. Everything that does not depend on the chains' states (the
//! trajectories, the momenta's `|p|^2` and `ln u`) is computed for the whole block first; the
//! chains then advance through it, accepting where `ln u < H_0 - H_1`. `ln u` is the crate's
//! own logarithm (`ln_lanes`, fdlibm's method, within 1 ulp), so every instruction set gives
//! the same chains bit for bit (tested in `estimator.rs`).

use nalgebra::{Matrix6, Vector6};
use pulp::{Simd, WithSimd};
use rand::Rng;

use crate::hmc::HmcConfig;
use crate::normal::{ZigguratNormal, draw_words};
use crate::sampling::SamplerConfig;
use crate::soa::Dispatch;

/// Chains side by side (the vector lanes of AVX2).
pub const CHAINS: usize = 4;
/// Transitions of every chain per block of random numbers.
pub const STEPS_PER_BLOCK: usize = 16;
/// Random words per transition of one chain: three of momenta, one for `u` (and, in a block's
/// first transition, the block's step).
const WORDS_PER_STEP: usize = 4;

/// One value per chain.
type Lanes = [f64; CHAINS];

/// What one transition of every chain needs that the states do not change.
#[derive(Debug, Clone, Copy, Default)]
struct Ahead {
    /// The momenta, coordinate by coordinate.
    p: [Lanes; 6],
    /// `|p|^2`.
    p_squared: Lanes,
    /// `ln u` of the Metropolis test.
    ln_u: Lanes,
    /// `u` split as `m 2^k` with `m` in `[1, 2)` (scratch of the scalar pass).
    mantissa: Lanes,
    exponent: Lanes,
}

/// Each chain's leapfrog trajectory through a block (one jittered step per chain and block).
#[derive(Debug, Clone, Copy, Default)]
struct Trajectory {
    /// `x_1 = a x + b p`.
    a: Lanes,
    b: Lanes,
    /// `H_1 = (form_x |x|^2 + form_p |p|^2) / 2 + form_xp x.p` with `form_x = a^2 + c^2`,
    /// `form_p = b^2 + d^2`, `form_xp = a b + c d`.
    form_x: Lanes,
    form_p: Lanes,
    form_xp: Lanes,
}

/// The chains' state after a run: the acceptance counts over the kept transitions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Acceptance {
    pub proposed: u64,
    pub accepted: u64,
}

impl Acceptance {
    /// The acceptance rate, `None` when nothing was proposed.
    pub(crate) fn rate(&self) -> Option<f64> {
        (self.proposed > 0).then(|| self.accepted as f64 / self.proposed as f64)
    }
}

/// Where the chains' kept states go (see [`run`]).
pub(crate) trait Keep {
    /// The states of a kept transition: `states[j][c]` is coordinate `j` of chain `c`,
    /// particle `first + c` for `c < count`.
    fn keep<S: Simd>(&mut self, s: S, first: usize, states: &[Lanes; 6], count: usize);
}

impl<F: FnMut(usize, &[Lanes; 6], usize)> Keep for F {
    #[inline(always)]
    fn keep<S: Simd>(&mut self, _s: S, first: usize, states: &[Lanes; 6], count: usize) {
        self(first, states, count);
    }
}

/// The particles' six coordinate columns as a [`Keep`] that maps each kept whitened state
/// `u` at once, `z = mu + L u` by the operations of [`crate::soa::map_lanes`] in its order
/// (`z_i = mu_i + L_i0 u_0 + ... + L_ii u_i`, the lower triangle of `lower` read), so the
/// particles of storing `u` and mapping it after, bit for bit, without the pass over a
/// buffer of every particle's `u`: the map overlaps the chains' next transition. A method,
/// not a closure, so that it is compiled into the dispatched loop with its instruction set
/// (a closure from outside is called out of line, 250 times an update).
pub(crate) struct Mapped<'a> {
    /// The mean `mu`.
    pub mean: &'a Vector6<f64>,
    /// The lower Cholesky factor `L`.
    pub lower: &'a Matrix6<f64>,
    /// The particles' coordinate columns.
    pub z: [&'a mut [f64]; 6],
}

impl Keep for Mapped<'_> {
    #[inline(always)]
    fn keep<S: Simd>(&mut self, s: S, first: usize, states: &[Lanes; 6], count: usize) {
        let mut z = [[0.0; CHAINS]; 6];
        for v in 0..CHAINS / S::F64_LANES {
            let u: [S::f64s; 6] = core::array::from_fn(|j| load::<S>(&states[j])[v]);
            let mapped = crate::soa::map_lanes(s, self.mean, self.lower, u);
            for (zj, m) in z.iter_mut().zip(mapped) {
                load_mut::<S>(zj)[v] = m;
            }
        }
        for (col, zj) in self.z.iter_mut().zip(&z) {
            if let Some(whole) = col[first..].first_chunk_mut::<CHAINS>()
                && count == CHAINS
            {
                // A copy of constant length, which the compiler inlines (a copy of `count`
                // values calls memcpy).
                *whole = *zj;
            } else {
                col[first..first + count].copy_from_slice(&zj[..count]);
            }
        }
    }
}

/// Runs the [`CHAINS`] chains (see the [module](self) docs) with the HMC settings, burn-in
/// and thinning of `sampler` until `kept` particles are kept, handing the chains' states at
/// each kept transition to [`Keep::keep`]: `states[j][c]` is coordinate `j` of chain `c`,
/// particle `first + c` for `c < count` (`count` is [`CHAINS`] but at the end, where the
/// chains' states past `kept` are dropped).
pub(crate) fn run<R: Rng + ?Sized, F: Keep>(
    simd: Dispatch,
    sampler: &SamplerConfig,
    rng: &mut R,
    kept: usize,
    keep: F,
) -> Acceptance {
    simd.run(Run {
        config: &sampler.hmc,
        rng,
        burn_in: sampler.burn_in,
        thin: sampler.thin.max(1),
        kept,
        keep,
    })
}

struct Run<'a, R: ?Sized, F> {
    config: &'a HmcConfig,
    rng: &'a mut R,
    burn_in: usize,
    thin: usize,
    kept: usize,
    keep: F,
}

impl<R: Rng + ?Sized, F: Keep> WithSimd for Run<'_, R, F> {
    type Output = Acceptance;

    #[inline(always)]
    fn with_simd<S: Simd>(self, s: S) -> Acceptance {
        if S::F64_LANES > CHAINS || !CHAINS.is_multiple_of(S::F64_LANES) {
            // Wider vectors than the chains (not dispatched to today).
            return run_in(pulp::Scalar::new(), self);
        }
        run_in(s, self)
    }
}

/// `CHAINS` values as `CHAINS / S::F64_LANES` vectors.
#[inline(always)]
fn load<S: Simd>(v: &Lanes) -> &[S::f64s] {
    S::as_simd_f64s(v).0
}

#[inline(always)]
fn load_mut<S: Simd>(v: &mut Lanes) -> &mut [S::f64s] {
    S::as_mut_simd_f64s(v).0
}

#[inline(always)]
fn run_in<S: Simd, R: Rng + ?Sized, F: Keep>(s: S, op: Run<'_, R, F>) -> Acceptance {
    let Run {
        config,
        rng,
        burn_in,
        thin,
        kept,
        mut keep,
    } = op;
    let t = crate::normal::tables();
    let transitions = burn_in + kept.div_ceil(CHAINS) * thin;
    let mut words = [[0u8; 8]; WORDS_PER_STEP * CHAINS * STEPS_PER_BLOCK];
    let mut block = [Ahead::default(); STEPS_PER_BLOCK];
    // The chains' states, at the origin, in registers: coordinate j of every chain in the
    // first `CHAINS / S::F64_LANES` vectors of x[j].
    let zero = s.splat_f64s(0.0);
    let mut state = State::<S> {
        x: [[zero; CHAINS]; 6],
        norm_squared: [zero; CHAINS],
        accepted: [zero; CHAINS],
    };
    let mut done = 0;
    let mut proposed = 0u64;
    // Transitions to go until the next kept state, and the next particle's index.
    let mut until_kept = thin;
    let mut first = 0;
    while done < transitions {
        let len = STEPS_PER_BLOCK.min(transitions - done);
        let drawn = draw_words(rng, &mut words, WORDS_PER_STEP * CHAINS * len);
        let (drawn, _) = drawn.as_chunks::<WORDS_PER_STEP>();
        // The scalar part: the momenta (their slow paths draw on), u, and from the block's
        // first transition each chain's step's uniform in (0, 1).
        let mut units = [0.0; CHAINS];
        for (step, ahead) in block[..len].iter_mut().enumerate() {
            for c in 0..CHAINS {
                let w = &drawn[step * CHAINS + c];
                for (pair, word) in w[..3].iter().enumerate() {
                    (ahead.p[2 * pair][c], ahead.p[2 * pair + 1][c]) =
                        ZigguratNormal::pair(t, u64::from_le_bytes(*word), rng);
                }
                let bits = u64::from_le_bytes(w[3]);
                if step == 0 {
                    units[c] = (f64::from(bits as u32) + 0.5) * (1.0 / 4_294_967_296.0);
                }
                (ahead.mantissa[c], ahead.exponent[c]) = split_uniform((bits >> 32) as u32);
            }
        }
        // The vector part of what does not depend on the states.
        let trajectory = trajectory(s, config, &units);
        for ahead in &mut block[..len] {
            transition_terms(s, ahead);
        }
        // The chains through the block.
        for ahead in &block[..len] {
            advance(s, ahead, &trajectory, &mut state);
            done += 1;
            if done <= burn_in {
                if done == burn_in {
                    state.accepted = [zero; CHAINS];
                }
                continue;
            }
            proposed += CHAINS as u64;
            until_kept -= 1;
            if until_kept == 0 {
                until_kept = thin;
                let mut x = [[0.0; CHAINS]; 6];
                for (xj, state_j) in x.iter_mut().zip(&state.x) {
                    *xj = lanes(s, state_j);
                }
                keep.keep(s, first, &x, CHAINS.min(kept - first));
                first += CHAINS;
            }
        }
    }
    Acceptance {
        proposed,
        accepted: lanes(s, &state.accepted).iter().sum::<f64>() as u64,
    }
}

/// The chains' state: coordinate `j` of every chain, `|x|^2` and the acceptance counts, each
/// in the first `CHAINS / S::F64_LANES` vectors (kept in registers through a block).
struct State<S: Simd> {
    x: [[S::f64s; CHAINS]; 6],
    norm_squared: [S::f64s; CHAINS],
    accepted: [S::f64s; CHAINS],
}

/// The `CHAINS` values of the first `CHAINS / S::F64_LANES` vectors of `v`.
#[inline(always)]
fn lanes<S: Simd>(_s: S, v: &[S::f64s; CHAINS]) -> Lanes {
    let mut out = [0.0; CHAINS];
    // Vector by vector (a slice copy of `g` vectors would call memcpy: its length is not a
    // constant to the compiler).
    for (o, &vector) in load_mut::<S>(&mut out).iter_mut().zip(v) {
        *o = vector;
    }
    out
}

/// The Metropolis uniform `u = (b + 1/2) 2^-32` of the 32 bits `b` as `m 2^k`, `m` in
/// `[1, 2)`, exactly: `u = n 2^-33` with the odd `n = 2 b + 1` (the vector pass halves the
/// `m` above `sqrt(2)`, without a branch).
#[inline(always)]
fn split_uniform(b: u32) -> (f64, f64) {
    let n = 2 * u64::from(b) + 1;
    // n = m 2^e with m in [1, 2): e the position of n's top bit.
    let e = 63 - n.leading_zeros();
    let m = n as f64 * f64::from_bits(u64::from(1023 - e) << 52);
    (m, f64::from(e) - 33.0)
}

/// Each chain's trajectory through a block from its step's uniform `unit`: the jittered step
/// `e = size (1 + jitter (2 unit - 1))`, then [`crate::sampling::standard_leapfrog_map`]'s
/// coefficients at `e` and the quadratic forms of `H_1`, lane by lane.
#[inline(always)]
fn trajectory<S: Simd>(s: S, config: &HmcConfig, units: &Lanes) -> Trajectory {
    let g = CHAINS / S::F64_LANES;
    let half = s.splat_f64s(0.5);
    let one = s.splat_f64s(1.0);
    let jitter = s.splat_f64s(config.step_jitter());
    let size = s.splat_f64s(config.step_size());
    let mut out = Trajectory::default();
    for v in 0..g {
        let unit = load::<S>(units)[v];
        let j = s.mul_f64s(jitter, s.sub_f64s(s.add_f64s(unit, unit), one));
        let e = s.mul_f64s(size, s.add_f64s(one, j));
        let e2 = s.mul_f64s(e, e);
        let alpha = s.sub_f64s(one, s.mul_f64s(half, e2));
        let gamma = s.neg_f64s(s.sub_f64s(e, s.mul_f64s(s.mul_f64s(s.splat_f64s(0.25), e2), e)));
        // (U_{L-2}, U_{L-1}); an HmcConfig has at least one step.
        let (mut before, mut last) = (s.splat_f64s(0.0), one);
        for _ in 1..config.steps() {
            let next = s.sub_f64s(s.mul_f64s(s.add_f64s(alpha, alpha), last), before);
            (before, last) = (last, next);
        }
        let diagonal = s.sub_f64s(s.mul_f64s(last, alpha), before);
        let (a, b, c, d) = (
            diagonal,
            s.mul_f64s(last, e),
            s.mul_f64s(last, gamma),
            diagonal,
        );
        load_mut::<S>(&mut out.a)[v] = a;
        load_mut::<S>(&mut out.b)[v] = b;
        load_mut::<S>(&mut out.form_x)[v] = s.add_f64s(s.mul_f64s(a, a), s.mul_f64s(c, c));
        load_mut::<S>(&mut out.form_p)[v] = s.add_f64s(s.mul_f64s(b, b), s.mul_f64s(d, d));
        load_mut::<S>(&mut out.form_xp)[v] = s.add_f64s(s.mul_f64s(a, b), s.mul_f64s(c, d));
    }
    out
}

/// A transition's `|p|^2` and `ln u`, lane by lane.
#[inline(always)]
fn transition_terms<S: Simd>(s: S, ahead: &mut Ahead) {
    let g = CHAINS / S::F64_LANES;
    let half = s.splat_f64s(0.5);
    let one = s.splat_f64s(1.0);
    for v in 0..g {
        let mut p2 = s.splat_f64s(0.0);
        for pj in &ahead.p {
            let p = load::<S>(pj)[v];
            p2 = s.add_f64s(p2, s.mul_f64s(p, p));
        }
        load_mut::<S>(&mut ahead.p_squared)[v] = p2;
        // u = m 2^k with m in [sqrt(1/2), sqrt(2)).
        let m = load::<S>(&ahead.mantissa)[v];
        let k = load::<S>(&ahead.exponent)[v];
        let high = s.greater_than_f64s(m, s.splat_f64s(core::f64::consts::SQRT_2));
        let m = s.select_f64s(high, s.mul_f64s(half, m), m);
        let k = s.select_f64s(high, s.add_f64s(k, one), k);
        load_mut::<S>(&mut ahead.ln_u)[v] = ln_lanes(s, m, k);
    }
}

/// `ln(m 2^k)` for `m` in `[sqrt(1/2), sqrt(2))` and an integer `k` (`|k| < 2^20`), lane by
/// lane, the same operations on every instruction set: fdlibm's `__ieee754_log` after its
/// argument reduction (`f = m - 1`, `s = f / (2 + f)`, the rational fit of
/// `ln(1 + f) = 2 atanh(s)` in `s^2`, `ln 2` in two parts). Within 1 ulp of the correctly
/// rounded value (tested against std).
#[inline(always)]
pub(crate) fn ln_lanes<S: Simd>(s: S, m: S::f64s, k: S::f64s) -> S::f64s {
    const LN2_HI: f64 = 0.693_147_180_369_123_8;
    const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
    const LG: [f64; 7] = [
        0.666_666_666_666_673_5,
        0.399_999_999_994_094_2,
        0.285_714_287_436_623_9,
        0.222_221_984_321_497_84,
        0.181_835_721_616_180_5,
        0.153_138_376_992_093_73,
        0.147_981_986_051_165_86,
    ];
    let c = |x: f64| s.splat_f64s(x);
    let f = s.sub_f64s(m, c(1.0));
    let t = s.div_f64s(f, s.add_f64s(c(2.0), f));
    let z = s.mul_f64s(t, t);
    let w = s.mul_f64s(z, z);
    let t1 = s.mul_f64s(
        w,
        s.add_f64s(
            c(LG[1]),
            s.mul_f64s(w, s.add_f64s(c(LG[3]), s.mul_f64s(w, c(LG[5])))),
        ),
    );
    let t2 = s.mul_f64s(
        z,
        s.add_f64s(
            c(LG[0]),
            s.mul_f64s(
                w,
                s.add_f64s(
                    c(LG[2]),
                    s.mul_f64s(w, s.add_f64s(c(LG[4]), s.mul_f64s(w, c(LG[6])))),
                ),
            ),
        ),
    );
    let r = s.add_f64s(t2, t1);
    let hfsq = s.mul_f64s(s.mul_f64s(c(0.5), f), f);
    // k ln2_hi - ((hfsq - (s (hfsq + R) + k ln2_lo)) - f)
    let inner = s.add_f64s(s.mul_f64s(t, s.add_f64s(hfsq, r)), s.mul_f64s(k, c(LN2_LO)));
    s.sub_f64s(
        s.mul_f64s(k, c(LN2_HI)),
        s.sub_f64s(s.sub_f64s(hfsq, inner), f),
    )
}

/// One transition of every chain: `H_0 = (|x|^2 + |p|^2) / 2`, `H_1` by the quadratic form,
/// accept where `ln u < H_0 - H_1` and `H_1` is finite (so never on NaN).
#[inline(always)]
fn advance<S: Simd>(s: S, r: &Ahead, t: &Trajectory, state: &mut State<S>) {
    let g = CHAINS / S::F64_LANES;
    let half = s.splat_f64s(0.5);
    for v in 0..g {
        let n2 = state.norm_squared[v];
        let p2 = load::<S>(&r.p_squared)[v];
        let a = load::<S>(&t.a)[v];
        let b = load::<S>(&t.b)[v];
        let mut xp = s.splat_f64s(0.0);
        let mut x1 = [s.splat_f64s(0.0); 6];
        let mut n2_new = s.splat_f64s(0.0);
        for ((x1j, xj), pj) in x1.iter_mut().zip(&state.x).zip(&r.p) {
            let (xj, pj) = (xj[v], load::<S>(pj)[v]);
            xp = s.add_f64s(xp, s.mul_f64s(xj, pj));
            *x1j = s.add_f64s(s.mul_f64s(xj, a), s.mul_f64s(pj, b));
            n2_new = s.add_f64s(n2_new, s.mul_f64s(*x1j, *x1j));
        }
        let h0 = s.add_f64s(s.mul_f64s(half, n2), s.mul_f64s(half, p2));
        let h1 = s.add_f64s(
            s.mul_f64s(
                half,
                s.add_f64s(
                    s.mul_f64s(load::<S>(&t.form_x)[v], n2),
                    s.mul_f64s(load::<S>(&t.form_p)[v], p2),
                ),
            ),
            s.mul_f64s(load::<S>(&t.form_xp)[v], xp),
        );
        let accept = s.and_m64s(
            s.less_than_f64s(load::<S>(&r.ln_u)[v], s.sub_f64s(h0, h1)),
            s.less_than_or_equal_f64s(h1, s.splat_f64s(f64::MAX)),
        );
        for (xj, x1j) in state.x.iter_mut().zip(x1) {
            xj[v] = s.select_f64s(accept, x1j, xj[v]);
        }
        state.norm_squared[v] = s.select_f64s(accept, n2_new, n2);
        state.accepted[v] = s.add_f64s(
            state.accepted[v],
            s.select_f64s(accept, s.splat_f64s(1.0), s.splat_f64s(0.0)),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hmc::leapfrog;
    use crate::target::StandardGaussian;
    use nalgebra::SVector;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn ln(m: f64, k: f64, simd: Dispatch) -> f64 {
        struct Op(f64, f64);
        impl WithSimd for Op {
            type Output = f64;
            #[inline(always)]
            fn with_simd<S: Simd>(self, s: S) -> f64 {
                let mut out = [0.0; CHAINS];
                let (m, k) = ([self.0; CHAINS], [self.1; CHAINS]);
                for ((o, &m), &k) in S::as_mut_simd_f64s(&mut out)
                    .0
                    .iter_mut()
                    .zip(S::as_simd_f64s(&m).0)
                    .zip(S::as_simd_f64s(&k).0)
                {
                    *o = ln_lanes(s, m, k);
                }
                out[0]
            }
        }
        simd.run(Op(m, k))
    }

    #[test]
    fn the_logarithm_is_within_an_ulp_on_every_path() {
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        let edges = [
            0u32,
            1,
            2,
            0x6a09_e667,
            0x6a09_e668,
            0x8000_0000,
            u32::MAX - 1,
            u32::MAX,
        ];
        let cases = edges
            .into_iter()
            .chain((0..200_000).map(|_| rng.next_u32()));
        for b in cases {
            let (m, k) = split_uniform(b);
            let u = (f64::from(b) + 0.5) * (1.0 / 4_294_967_296.0);
            // The split is exact; the logarithm takes m in [sqrt(1/2), sqrt(2)).
            assert_eq!(m * 2f64.powi(k as i32), u, "{b}");
            assert!((1.0..2.0).contains(&m));
            let (m, k) = if m > core::f64::consts::SQRT_2 {
                (0.5 * m, k + 1.0)
            } else {
                (m, k)
            };
            let got = ln(m, k, Dispatch::detect());
            assert_eq!(got.to_bits(), ln(m, k, Dispatch::scalar()).to_bits());
            let want = u.ln();
            let ulp = (want.abs() * f64::EPSILON).max(f64::MIN_POSITIVE);
            assert!((got - want).abs() <= ulp, "{b}: {got} against {want}");
        }
    }

    /// The blocks' coefficients are [`crate::sampling::standard_leapfrog_map`]'s at the
    /// jittered step, and its quadratic forms, bit for bit on every path.
    #[test]
    fn the_coefficients_are_the_leapfrog_map_bit_for_bit() {
        use crate::sampling::standard_leapfrog_map;
        struct Op<'a>(&'a HmcConfig, &'a Lanes);
        impl WithSimd for Op<'_> {
            type Output = Trajectory;
            #[inline(always)]
            fn with_simd<S: Simd>(self, s: S) -> Trajectory {
                trajectory(s, self.0, self.1)
            }
        }
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        for steps in [1usize, 3, 7] {
            let config = HmcConfig::new(0.5, steps, 0.2).unwrap();
            for _ in 0..500 {
                let units: Lanes =
                    core::array::from_fn(|_| (f64::from(rng.next_u32()) + 0.5) / 4_294_967_296.0);
                for simd in [Dispatch::detect(), Dispatch::scalar()] {
                    let got = simd.run(Op(&config, &units));
                    for (c, unit) in units.iter().enumerate() {
                        let e =
                            config.step_size() * (1.0 + config.step_jitter() * (2.0 * unit - 1.0));
                        let [a, b, cc, d] = standard_leapfrog_map(e, steps);
                        let want = [a, b, a * a + cc * cc, b * b + d * d, a * b + cc * d];
                        let have = [
                            got.a[c],
                            got.b[c],
                            got.form_x[c],
                            got.form_p[c],
                            got.form_xp[c],
                        ];
                        assert_eq!(have.map(f64::to_bits), want.map(f64::to_bits), "{steps}");
                    }
                }
            }
        }
    }

    /// The chains against a second implementation: each chain's transitions step by step by
    /// the leapfrog of [`crate::hmc`], its Metropolis test with std's logarithm, fed the same
    /// words in the stated order. Every decision agrees and the states agree to rounding.
    #[test]
    fn the_chains_are_hmc_chains_step_by_step() {
        let config = HmcConfig::default();
        for (burn_in, thin, kept) in [(4usize, 1usize, 333usize), (0, 2, 5), (21, 3, 64)] {
            for simd in [Dispatch::detect(), Dispatch::scalar()] {
                let mut rng = ChaCha8Rng::seed_from_u64(31);
                let mut got = vec![[0.0; 6]; kept];
                let sampler = SamplerConfig {
                    hmc: config,
                    burn_in,
                    thin,
                    ..SamplerConfig::default()
                };
                let acceptance = run(
                    simd,
                    &sampler,
                    &mut rng,
                    kept,
                    |first: usize, x: &[Lanes; 6], count: usize| {
                        for c in 0..count {
                            got[first + c] = x.map(|xj| xj[c]);
                        }
                    },
                );
                // The reference.
                let mut rng_ref = ChaCha8Rng::seed_from_u64(31);
                let t = crate::normal::tables();
                let transitions = burn_in + kept.div_ceil(CHAINS) * thin;
                let mut x = [SVector::<f64, 6>::zeros(); CHAINS];
                let (mut proposed, mut accepted) = (0u64, 0u64);
                let mut want = Vec::new();
                let mut done = 0;
                while done < transitions {
                    let len = STEPS_PER_BLOCK.min(transitions - done);
                    let mut bytes = vec![0u8; 8 * WORDS_PER_STEP * CHAINS * len];
                    rng_ref.fill_bytes(&mut bytes);
                    let words: Vec<u64> = bytes
                        .chunks_exact(8)
                        .map(|w| u64::from_le_bytes(w.try_into().unwrap()))
                        .collect();
                    let mut steps = Vec::new();
                    for w in words.chunks_exact(WORDS_PER_STEP) {
                        let mut p = SVector::<f64, 6>::zeros();
                        for pair in 0..3 {
                            (p[2 * pair], p[2 * pair + 1]) =
                                ZigguratNormal::pair(t, w[pair], &mut rng_ref);
                        }
                        steps.push((p, w[3]));
                    }
                    // Each chain's step through the block: its first transition's low half.
                    let units: Vec<f64> = steps[..CHAINS]
                        .iter()
                        .map(|&(_, bits)| (f64::from(bits as u32) + 0.5) / 4_294_967_296.0)
                        .collect();
                    for step in steps.chunks_exact(CHAINS) {
                        done += 1;
                        for ((xc, &(p0, bits)), &unit) in x.iter_mut().zip(step).zip(&units) {
                            let u = (f64::from((bits >> 32) as u32) + 0.5) / 4_294_967_296.0;
                            let e = config.step_size()
                                * (1.0 + config.step_jitter() * (2.0 * unit - 1.0));
                            let (mut x1, mut p) = (*xc, p0);
                            let mut grad = -x1;
                            let h0 = 0.5 * xc.norm_squared() + 0.5 * p0.norm_squared();
                            let log_pi = leapfrog(
                                &StandardGaussian::<6>,
                                &mut x1,
                                &mut p,
                                &mut grad,
                                e,
                                config.steps(),
                            );
                            let h1 = -log_pi + 0.5 * p.norm_squared();
                            let ratio = h0 - h1;
                            let yes = u.ln() < ratio;
                            if done > burn_in {
                                proposed += 1;
                                accepted += u64::from(yes);
                            }
                            if yes {
                                *xc = x1;
                            }
                        }
                        if done > burn_in && (done - burn_in) % thin == 0 {
                            want.extend(x.iter().copied());
                        }
                    }
                }
                want.truncate(kept);
                for (i, (g, w)) in got.iter().zip(&want).enumerate() {
                    let diff = g.iter().zip(w.iter()).map(|(a, b)| (a - b).abs());
                    assert!(diff.fold(0.0, f64::max) < 1e-12, "particle {i}");
                }
                assert_eq!(acceptance.proposed, proposed);
                assert_eq!(acceptance.accepted, accepted);
                assert_eq!(rng.next_u64(), rng_ref.next_u64());
            }
        }
    }
}
