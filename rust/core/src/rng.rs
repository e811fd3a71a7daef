//! Deterministic randomness. A work item's generator is derived from (seed, item index), so
//! results never depend on thread count or scheduling (docs/architecture.md).

use rapier3d::math::{Rotation, Vector};

/// SplitMix64 step: used to derive independent streams from (seed, index).
fn splitmix64(x: &mut u64) -> u64 {
    *x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *x;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// xoshiro256** generator; small, fast and good enough for sampling.
#[derive(Clone, Debug)]
pub struct Rng {
    s: [u64; 4],
}

impl Rng {
    /// The generator of work item `index` under `seed`; `stream` separates uses within one item.
    pub fn for_item(seed: u64, stream: u64, index: u64) -> Self {
        let mut x = seed ^ stream.wrapping_mul(0xD6E8_FEB8_6659_FD93);
        let _ = splitmix64(&mut x);
        x ^= index.wrapping_mul(0xA076_1D64_78BD_642F);
        let s = [splitmix64(&mut x), splitmix64(&mut x), splitmix64(&mut x), splitmix64(&mut x)];
        Rng { s }
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let r = self.s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
        let t = self.s[1] << 17;
        self.s[2] ^= self.s[0];
        self.s[3] ^= self.s[1];
        self.s[1] ^= self.s[2];
        self.s[0] ^= self.s[3];
        self.s[2] ^= t;
        self.s[3] = self.s[3].rotate_left(45);
        r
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
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    /// Uniform direction on the unit sphere.
    pub fn direction(&mut self) -> Vector {
        let z = self.range(-1.0, 1.0);
        let phi = self.range(0.0, std::f64::consts::TAU);
        let r = (1.0 - z * z).max(0.0).sqrt();
        Vector::new((r * phi.cos()) as f32, (r * phi.sin()) as f32, z as f32)
    }

    /// Uniform rotation (Shoemake's method).
    pub fn rotation(&mut self) -> Rotation {
        let (u1, u2, u3) = (self.uniform(), self.uniform(), self.uniform());
        let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
        let (t2, t3) = (std::f64::consts::TAU * u2, std::f64::consts::TAU * u3);
        Rotation::from_xyzw((a * t2.sin()) as f32, (a * t2.cos()) as f32, (b * t3.sin()) as f32, (b * t3.cos()) as f32).normalize()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let a: Vec<u64> = (0..4).map(|_| Rng::for_item(7, 0, 3).next_u64()).collect();
        assert!(a.windows(2).all(|w| w[0] == w[1]));
        assert_ne!(Rng::for_item(7, 0, 3).next_u64(), Rng::for_item(7, 0, 4).next_u64());
        assert_ne!(Rng::for_item(7, 0, 3).next_u64(), Rng::for_item(7, 1, 3).next_u64());
        assert_ne!(Rng::for_item(7, 0, 3).next_u64(), Rng::for_item(8, 0, 3).next_u64());
    }

    #[test]
    fn uniform_moments() {
        let mut r = Rng::for_item(1, 0, 0);
        let n = 100_000;
        let xs: Vec<f64> = (0..n).map(|_| r.uniform()).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        assert!((mean - 0.5).abs() < 0.01);
        assert!(xs.iter().all(|&x| (0.0..1.0).contains(&x)));
        let d: Vec<Vector> = (0..n).map(|_| r.direction()).collect();
        let m = d.iter().fold(Vector::ZERO, |a, v| a + *v) / n as f32;
        assert!(m.length() < 0.02);
        assert!(d.iter().all(|v| (v.length() - 1.0).abs() < 1e-5));
    }
}
