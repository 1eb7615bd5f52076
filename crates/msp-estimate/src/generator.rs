//! The strategy's particle generator: four xoshiro256++ streams side by side, so that a block of
//! random words costs one vector step per four words on CPUs with AVX2.
//!
//! [`Xoshiro256PlusPlusX4`] runs four xoshiro256++ generators (Blackman and Vigna) in lock-step
//! and hands out their words interleaved: lane 0's first word, lane 1's, lane 2's, lane 3's,
//! then every lane's second word, and so on. Lane 0 is seeded as
//! `rand::rngs::Xoshiro256PlusPlus` seeds itself (SplitMix64 from a `u64`, or the 32 bytes of
//! the seed), so lane 0's words are exactly that generator's; lanes 1, 2 and 3 start
//! `2^128`, `2^129` and `3 2^128` steps further along the same sequence (the generator's
//! jump polynomial), so the four never overlap in any feasible run.
//!
//! [`rand::Rng::fill_bytes`] steps all four lanes at once in AVX2 registers where the CPU has
//! them (chosen at run time by pulp, without `unsafe` here), else lane by lane; the words are
//! integers, so every path gives the same bytes (tested), and `fill_bytes` gives exactly the
//! words `next_u64` would, little-endian.
//!
//! ```
//! use msp_estimate::generator::Xoshiro256PlusPlusX4;
//! use rand::{Rng, SeedableRng};
//!
//! let mut four = Xoshiro256PlusPlusX4::seed_from_u64(7);
//! let mut one = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(7);
//! let first = four.next_u64();
//! // Lane 0 is the single generator; the next three words come from the other lanes.
//! assert_eq!(first, one.next_u64());
//! let mut block = [0u8; 64];
//! four.fill_bytes(&mut block);
//! assert_eq!(four.next_u64(), {
//!     // Words 1..=8 went to the block; word 9 is lane 1's third word.
//!     let mut again = Xoshiro256PlusPlusX4::seed_from_u64(7);
//!     for _ in 0..9 {
//!         again.next_u64();
//!     }
//!     again.next_u64()
//! });
//! ```

use core::convert::Infallible;

use rand::{SeedableRng, TryRng};

/// The number of streams.
pub const LANES: usize = 4;

/// Four xoshiro256++ streams, their words interleaved (see the [module](self) docs).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Xoshiro256PlusPlusX4 {
    /// `state[j][lane]`: state word `j` of each lane.
    state: [[u64; LANES]; 4],
    /// The words of the last step not handed out yet: `buffer[next..]`.
    buffer: [u64; LANES],
    next: usize,
}

/// One xoshiro256++ step of each lane, lane by lane: returns the four outputs.
#[inline(always)]
fn step_lanes(s: &mut [[u64; LANES]; 4]) -> [u64; LANES] {
    let mut out = [0; LANES];
    for lane in 0..LANES {
        out[lane] = s[0][lane]
            .wrapping_add(s[3][lane])
            .rotate_left(23)
            .wrapping_add(s[0][lane]);
        let t = s[1][lane] << 17;
        s[2][lane] ^= s[0][lane];
        s[3][lane] ^= s[1][lane];
        s[1][lane] ^= s[2][lane];
        s[0][lane] ^= s[3][lane];
        s[2][lane] ^= t;
        s[3][lane] = s[3][lane].rotate_left(45);
    }
    out
}

/// One xoshiro256++ step of a single state.
fn step_one(s: &mut [u64; 4]) {
    let t = s[1] << 17;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = s[3].rotate_left(45);
}

/// The state `2^128` steps after `s` (the reference implementation's `jump`).
fn jump(s: &[u64; 4]) -> [u64; 4] {
    const JUMP: [u64; 4] = [
        0x180e_c6d3_3cfd_0aba,
        0xd5a6_1266_f0c9_392c,
        0xa958_2618_e03f_c9aa,
        0x39ab_dc45_29b1_661c,
    ];
    let mut state = *s;
    let mut out = [0u64; 4];
    for word in JUMP {
        for b in 0..64 {
            if word & (1 << b) != 0 {
                for (o, v) in out.iter_mut().zip(&state) {
                    *o ^= v;
                }
            }
            step_one(&mut state);
        }
    }
    out
}

/// Every 32-byte chunk of `chunks` filled with one step of the four lanes, little-endian.
fn fill_chunks(state: &mut [[u64; LANES]; 4], chunks: &mut [[u8; 32]]) {
    #[cfg(target_arch = "x86_64")]
    if let Some(v3) = pulp::x86::V3::try_new() {
        v3.vectorize(FillV3 { v3, state, chunks });
        return;
    }
    fill_chunks_scalar(state, chunks);
}

/// [`fill_chunks`] lane by lane (the baseline path).
fn fill_chunks_scalar(state: &mut [[u64; LANES]; 4], chunks: &mut [[u8; 32]]) {
    for chunk in chunks {
        let words = step_lanes(state);
        for (bytes, word) in chunk.chunks_exact_mut(8).zip(words) {
            bytes.copy_from_slice(&word.to_le_bytes());
        }
    }
}

/// [`fill_chunks`] in AVX2 registers: the state's four words are four vectors, one lane each.
#[cfg(target_arch = "x86_64")]
struct FillV3<'a> {
    v3: pulp::x86::V3,
    state: &'a mut [[u64; LANES]; 4],
    chunks: &'a mut [[u8; 32]],
}

#[cfg(target_arch = "x86_64")]
impl pulp::NullaryFnOnce for FillV3<'_> {
    type Output = ();

    #[inline(always)]
    fn call(self) {
        use pulp::{Simd, u64x4};
        let v = self.v3;
        #[inline(always)]
        fn rotl<const L: i32, const R: i32>(v: pulp::x86::V3, x: u64x4) -> u64x4 {
            v.or_u64s(v.shl_const_u64x4::<L>(x), v.shr_const_u64x4::<R>(x))
        }
        let [mut s0, mut s1, mut s2, mut s3]: [u64x4; 4] = self.state.map(pulp::cast);
        for chunk in self.chunks.iter_mut() {
            let out = v.add_u64s(rotl::<23, 41>(v, v.add_u64s(s0, s3)), s0);
            let t = v.shl_const_u64x4::<17>(s1);
            s2 = v.xor_u64s(s2, s0);
            s3 = v.xor_u64s(s3, s1);
            s1 = v.xor_u64s(s1, s2);
            s0 = v.xor_u64s(s0, s3);
            s2 = v.xor_u64s(s2, t);
            s3 = rotl::<45, 19>(v, s3);
            // x86 is little-endian: the vector's bytes are the words' `to_le_bytes`.
            *chunk = pulp::cast(out);
        }
        *self.state = [s0, s1, s2, s3].map(pulp::cast);
    }
}

impl Xoshiro256PlusPlusX4 {
    /// The four lanes from lane 0's state `s` (not all zero).
    fn from_lane_zero(s: [u64; 4]) -> Self {
        let mut lanes = [s; LANES];
        for k in 1..LANES {
            lanes[k] = jump(&lanes[k - 1]);
        }
        Self {
            state: core::array::from_fn(|j| core::array::from_fn(|lane| lanes[lane][j])),
            buffer: [0; LANES],
            next: LANES,
        }
    }

    /// Fills `dst` with the next words, little-endian, as [`rand::Rng::fill_bytes`]: a tail
    /// shorter than 8 bytes takes the low bytes of one more word.
    fn fill(&mut self, mut dst: &mut [u8]) {
        // The buffered words first, then whole steps of four, then word by word.
        while self.next < LANES && dst.len() >= 8 {
            let (head, rest) = dst.split_at_mut(8);
            head.copy_from_slice(&self.buffer[self.next].to_le_bytes());
            self.next += 1;
            dst = rest;
        }
        let (chunks, rest) = dst.as_chunks_mut::<32>();
        fill_chunks(&mut self.state, chunks);
        let (words, tail) = rest.as_chunks_mut::<8>();
        for word in words {
            *word = self.word().to_le_bytes();
        }
        if !tail.is_empty() {
            let bytes = self.word().to_le_bytes();
            let n = tail.len();
            tail.copy_from_slice(&bytes[..n]);
        }
    }

    /// The next word.
    #[inline]
    fn word(&mut self) -> u64 {
        if self.next == LANES {
            self.buffer = step_lanes(&mut self.state);
            self.next = 0;
        }
        let w = self.buffer[self.next];
        self.next += 1;
        w
    }
}

impl TryRng for Xoshiro256PlusPlusX4 {
    type Error = Infallible;

    /// The upper half of the next word (as xoshiro256++ gives a `u32`).
    #[inline]
    fn try_next_u32(&mut self) -> Result<u32, Infallible> {
        Ok((self.word() >> 32) as u32)
    }

    #[inline]
    fn try_next_u64(&mut self) -> Result<u64, Infallible> {
        Ok(self.word())
    }

    #[inline]
    fn try_fill_bytes(&mut self, dst: &mut [u8]) -> Result<(), Infallible> {
        self.fill(dst);
        Ok(())
    }
}

impl SeedableRng for Xoshiro256PlusPlusX4 {
    /// Lane 0's state, as `rand::rngs::Xoshiro256PlusPlus` takes it (little-endian words).
    type Seed = [u8; 32];

    /// Lane 0 is `rand::rngs::Xoshiro256PlusPlus::from_seed(seed)` (an all-zero seed is
    /// mapped as it maps it, to `seed_from_u64(0)`).
    fn from_seed(seed: [u8; 32]) -> Self {
        let (words, _) = seed.as_chunks::<8>();
        let s: [u64; 4] = core::array::from_fn(|j| u64::from_le_bytes(words[j]));
        if s == [0; 4] {
            return Self::seed_from_u64(0);
        }
        Self::from_lane_zero(s)
    }

    /// Lane 0 is `rand::rngs::Xoshiro256PlusPlus::seed_from_u64(seed)` (SplitMix64).
    fn seed_from_u64(mut seed: u64) -> Self {
        const PHI: u64 = 0x9e37_79b9_7f4a_7c15;
        let s = core::array::from_fn(|_| {
            seed = seed.wrapping_add(PHI);
            let mut z = seed;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            z ^ (z >> 31)
        });
        Self::from_lane_zero(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;
    use rand::rngs::Xoshiro256PlusPlus;

    /// The lanes' states, each as a single generator.
    fn lanes(g: &Xoshiro256PlusPlusX4) -> [Xoshiro256PlusPlus; LANES] {
        core::array::from_fn(|lane| {
            let mut seed = [0u8; 32];
            for (j, bytes) in seed.chunks_exact_mut(8).enumerate() {
                bytes.copy_from_slice(&g.state[j][lane].to_le_bytes());
            }
            Xoshiro256PlusPlus::from_seed(seed)
        })
    }

    #[test]
    fn the_words_are_four_xoshiro_streams_interleaved() {
        for seed in [0u64, 1, 7, u64::MAX] {
            let mut four = Xoshiro256PlusPlusX4::seed_from_u64(seed);
            let mut single = lanes(&four);
            // Lane 0 is the single generator seeded the same way.
            let mut reference = Xoshiro256PlusPlus::seed_from_u64(seed);
            for step in 0..1000 {
                for (lane, g) in single.iter_mut().enumerate() {
                    let w = g.next_u64();
                    assert_eq!(four.next_u64(), w, "seed {seed} step {step} lane {lane}");
                    if lane == 0 {
                        assert_eq!(reference.next_u64(), w);
                    }
                }
            }
            // The lanes differ from one another.
            let [a, b, c, d] = lanes(&four).map(|mut g| g.next_u64());
            assert!(a != b && b != c && c != d && a != c);
        }
        // from_seed maps lane 0 as xoshiro256++ does, the zero seed included.
        let seed: [u8; 32] = core::array::from_fn(|i| i as u8 * 7 + 1);
        assert_eq!(
            Xoshiro256PlusPlusX4::from_seed(seed).next_u64(),
            Xoshiro256PlusPlus::from_seed(seed).next_u64()
        );
        assert_eq!(
            Xoshiro256PlusPlusX4::from_seed([0; 32]),
            Xoshiro256PlusPlusX4::seed_from_u64(0)
        );
    }

    #[test]
    fn fill_bytes_gives_the_words_next_u64_gives() {
        // Every offset into a step and lengths across the vector path's whole chunks and the
        // word and byte tails.
        for offset in 0..6 {
            for len in [0usize, 1, 7, 8, 9, 31, 32, 33, 63, 64, 65, 200, 1000, 1027] {
                let mut filled = Xoshiro256PlusPlusX4::seed_from_u64(3);
                let mut stepped = filled.clone();
                for _ in 0..offset {
                    assert_eq!(filled.next_u64(), stepped.next_u64());
                }
                let mut bytes = vec![0u8; len];
                filled.fill_bytes(&mut bytes);
                let mut want = Vec::new();
                while want.len() < len {
                    want.extend_from_slice(&stepped.next_u64().to_le_bytes());
                }
                assert_eq!(bytes, want[..len], "offset {offset} len {len}");
                assert_eq!(filled.next_u64(), stepped.next_u64());
                assert_eq!(filled.next_u32(), (stepped.next_u64() >> 32) as u32);
            }
        }
    }

    #[test]
    fn the_vector_path_gives_the_baseline_bytes() {
        let g = Xoshiro256PlusPlusX4::seed_from_u64(11);
        let (mut a, mut b) = (g.state, g.state);
        let mut va = vec![[0u8; 32]; 257];
        let mut vb = va.clone();
        fill_chunks(&mut a, &mut va);
        fill_chunks_scalar(&mut b, &mut vb);
        assert_eq!(va, vb);
        assert_eq!(a, b);
    }

    /// `jump` is `2^128` steps: the step is linear over GF(2) on the 256 state bits, so its
    /// matrix squared 128 times, applied to a state, must give `jump` of it.
    #[test]
    fn jump_is_two_to_the_128_steps() {
        type Bits = [u64; 4];
        // Column k of the step's matrix: the step of the unit state e_k.
        let mut matrix: Vec<Bits> = (0..256)
            .map(|k| {
                let mut s = [0u64; 4];
                s[k / 64] = 1 << (k % 64);
                step_one(&mut s);
                s
            })
            .collect();
        let apply = |m: &[Bits], v: &Bits| {
            let mut out = [0u64; 4];
            for (k, col) in m.iter().enumerate() {
                if v[k / 64] >> (k % 64) & 1 == 1 {
                    for (o, c) in out.iter_mut().zip(col) {
                        *o ^= c;
                    }
                }
            }
            out
        };
        for _ in 0..128 {
            matrix = matrix.iter().map(|col| apply(&matrix, col)).collect();
        }
        let mut s = [0x0123_4567_89ab_cdef, 7, 0, u64::MAX];
        for _ in 0..3 {
            assert_eq!(apply(&matrix, &s), jump(&s));
            s = jump(&s);
        }
        // One step of the matrix is the generator's step (checked on the same state).
        let mut stepped = s;
        step_one(&mut stepped);
        let mut lane = [[0; LANES]; 4];
        for j in 0..4 {
            lane[j][0] = s[j];
        }
        step_lanes(&mut lane);
        assert_eq!(core::array::from_fn::<u64, 4, _>(|j| lane[j][0]), stepped);
    }
}
