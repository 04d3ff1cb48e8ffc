//! A small, stable pseudo-random generator (SplitMix64 seeding a xoshiro256**), so that the same
//! seed gives the same bytes on every platform and every version of our dependencies.

#[derive(Clone, Debug)]
pub struct Rng {
    s: [u64; 4],
}

fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl Rng {
    /// A generator for `seed`, further split by `stream` so that independent checks draw
    /// independent numbers from one run seed.
    pub fn new(seed: u64, stream: u64) -> Self {
        let mut st = seed ^ stream.wrapping_mul(0xD1B5_4A32_D192_ED03);
        Rng {
            s: [
                splitmix64(&mut st),
                splitmix64(&mut st),
                splitmix64(&mut st),
                splitmix64(&mut st),
            ],
        }
    }

    pub fn next_u64(&mut self) -> u64 {
        let result = self.s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
        let t = self.s[1] << 17;
        self.s[2] ^= self.s[0];
        self.s[3] ^= self.s[1];
        self.s[1] ^= self.s[2];
        self.s[0] ^= self.s[3];
        self.s[2] ^= t;
        self.s[3] = self.s[3].rotate_left(45);
        result
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    /// Standard normal (Box-Muller).
    pub fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform();
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }

    /// A uniformly distributed unit vector in R^n.
    pub fn unit_vector(&mut self, n: usize) -> Vec<f64> {
        loop {
            let v: Vec<f64> = (0..n).map(|_| self.normal()).collect();
            let norm = v.iter().map(|a| a * a).sum::<f64>().sqrt();
            if norm > 1e-12 {
                return v.into_iter().map(|a| a / norm).collect();
            }
        }
    }
}

/// Halton low-discrepancy point `index` (from 1) in [0,1)^dim, with a seeded Cranley-Patterson
/// rotation `shift` (one number per dimension).
pub fn halton(index: u64, dim: usize, shift: &[f64]) -> Vec<f64> {
    const PRIMES: [u64; 24] = [
        2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37, 41, 43, 47, 53, 59, 61, 67, 71, 73, 79, 83, 89,
    ];
    (0..dim)
        .map(|d| {
            let b = PRIMES[d % PRIMES.len()];
            let (mut f, mut r, mut i) = (1.0, 0.0, index);
            while i > 0 {
                f /= b as f64;
                r += f * (i % b) as f64;
                i /= b;
            }
            let s = shift.get(d).copied().unwrap_or(0.0);
            (r + s).fract()
        })
        .collect()
}

/// Point `index` of the Kronecker (R_d) low-discrepancy sequence in [0,1)^dim of Roberts (2018):
/// `frac(shift_j + index * a_j)` with `a_j = phi_d^-(j+1)`, `phi_d` the unique positive root of
/// `x^(d+1) = x + 1`. O(1) per coordinate, so it costs nothing beside the work per point.
pub fn kronecker_into(index: u64, shift: &[f64], out: &mut [f64]) {
    let d = out.len();
    let mut phi = 2.0_f64;
    for _ in 0..64 {
        phi = (1.0 + phi).powf(1.0 / (d as f64 + 1.0));
    }
    let mut a = 1.0;
    for (j, o) in out.iter_mut().enumerate() {
        a /= phi;
        let s = shift.get(j).copied().unwrap_or(0.0);
        *o = (s + (index as f64) * a).fract();
    }
}

/// The generator constants of [`kronecker_into`] for dimension `dim`, for callers that draw
/// many points: point `i` is `frac(shift_j + i * alpha[j])`.
pub fn kronecker_alphas(dim: usize) -> Vec<f64> {
    let mut phi = 2.0_f64;
    for _ in 0..64 {
        phi = (1.0 + phi).powf(1.0 / (dim as f64 + 1.0));
    }
    let mut a = 1.0;
    (0..dim)
        .map(|_| {
            a /= phi;
            a
        })
        .collect()
}
