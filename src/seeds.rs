//! The independent random streams of one run, derived from its master seed.

/// Seeds of the independent random streams of one run, derived from the master seed.
#[derive(Debug, Clone, Copy)]
pub struct Seeds {
    /// The truth draw.
    pub truth: u64,
    /// The pose draw.
    pub poses: u64,
    /// The bench's per-visit noise.
    pub bench: u64,
    /// The per-visit noise of the ISO 9283 test's bench.
    pub iso: u64,
    /// The target poses of the correction test (`[targets]`).
    pub targets: u64,
    /// The per-visit noise of the correction test's bench.
    pub targets_bench: u64,
    /// The touch-up points of the registration and the user's pointing
    /// error at them ([`crate::bench::touch`]).
    pub registration: u64,
}

impl Seeds {
    /// Splits a master seed into streams (SplitMix64 steps, so nearby seeds do not correlate).
    pub fn from_master(seed: u64) -> Seeds {
        let mut s = seed;
        let mut next = || {
            s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = s;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        };
        Seeds {
            truth: next(),
            poses: next(),
            bench: next(),
            iso: next(),
            targets: next(),
            targets_bench: next(),
            registration: next(),
        }
    }
}
