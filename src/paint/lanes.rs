//! Eight f32 lanes, as a plain array or as an AVX2 register: the compositor's inner loop is written
//! once over [`Lanes`](crate::paint::lanes::Lanes) and built with either.
//!
//! Why not leave it to the auto-vectoriser: written lane by lane over arrays, the sweep came out
//! scalar (27 of some 1,800 instructions used ymm registers) and ran no faster. Why both builds give
//! the same bytes: every operation here is one IEEE operation rounded once (no fused multiply-add),
//! `min`/`max` are defined as `minps`/`maxps` are (`a < b ? a : b`), comparisons are ordered (false on
//! NaN), and conversions to integers are only asked of values inside i32.

use std::ops::{Add, BitAnd, Div, Mul, Sub};

/// How many pixels a lane step paints.
pub const LANES: usize = 8;

/// A comparison of two lanes.
#[derive(Clone, Copy)]
pub enum Order {
    Lt,
    Le,
    Gt,
    Ge,
}

/// Eight f32 lanes and the operations the compositor needs of them.
pub trait Lanes: Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self> {
    /// One bool per lane.
    type Mask: Copy + BitAnd<Output = Self::Mask>;

    fn splat(x: f32) -> Self;
    fn load(a: &[f32; LANES]) -> Self;
    fn store(self, a: &mut [f32; LANES]);
    /// `self < o ? self : o` per lane.
    fn min(self, o: Self) -> Self;
    /// `self > o ? self : o` per lane.
    fn max(self, o: Self) -> Self;
    fn floor(self) -> Self;
    fn sqrt(self) -> Self;
    /// `self c o` per lane, false where either is NaN.
    fn compare(self, c: Order, o: Self) -> Self::Mask;
    /// `m ? a : b` per lane.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    /// `m ? a : b` per lane, for integers.
    fn select_u32(m: Self::Mask, a: u32, b: &[u32; LANES]) -> [u32; LANES];
    /// Truncated toward zero; every lane must lie inside i32.
    fn to_i32(self) -> [i32; LANES];
    /// Bytes 0 to 3 of each lane's `u32`, as four lane sets of values 0..=255.
    fn bytes(q: &[u32; LANES]) -> [Self; 4];

    #[cfg(test)]
    fn to_array(self) -> [f32; LANES] {
        let mut a = [0.0; LANES];
        self.store(&mut a);
        a
    }
}

/// Operator impls for a lane type: `Trait method |a, b| body`, one per operator.
macro_rules! binary_ops {
    ($lanes:ident: $($op:ident $method:ident |$a:ident, $b:ident| $body:expr),+) => {$(
        impl $op for $lanes {
            type Output = $lanes;
            #[inline(always)]
            fn $method(self, $b: $lanes) -> $lanes {
                let $a = self;
                $body
            }
        }
    )+};
}

/// Lanes as an array, one operation per element.
#[derive(Clone, Copy)]
pub struct Portable([f32; LANES]);

#[derive(Clone, Copy)]
pub struct PortableMask([bool; LANES]);

impl Portable {
    #[inline(always)]
    fn map(self, o: Portable, f: impl Fn(f32, f32) -> f32) -> Portable {
        Portable(std::array::from_fn(|l| f(self.0[l], o.0[l])))
    }
}

binary_ops!(Portable:
    Add add |a, b| a.map(b, |x, y| x + y),
    Sub sub |a, b| a.map(b, |x, y| x - y),
    Mul mul |a, b| a.map(b, |x, y| x * y),
    Div div |a, b| a.map(b, |x, y| x / y)
);

impl BitAnd for PortableMask {
    type Output = PortableMask;
    #[inline(always)]
    fn bitand(self, o: PortableMask) -> PortableMask {
        PortableMask(std::array::from_fn(|l| self.0[l] & o.0[l]))
    }
}

impl Lanes for Portable {
    type Mask = PortableMask;

    #[inline(always)]
    fn splat(x: f32) -> Portable {
        Portable([x; LANES])
    }
    #[inline(always)]
    fn load(a: &[f32; LANES]) -> Portable {
        Portable(*a)
    }
    #[inline(always)]
    fn store(self, a: &mut [f32; LANES]) {
        *a = self.0;
    }
    #[inline(always)]
    fn min(self, o: Portable) -> Portable {
        self.map(o, |a, b| if a < b { a } else { b })
    }
    #[inline(always)]
    fn max(self, o: Portable) -> Portable {
        self.map(o, |a, b| if a > b { a } else { b })
    }
    #[inline(always)]
    fn floor(self) -> Portable {
        Portable(self.0.map(f32::floor))
    }
    #[inline(always)]
    fn sqrt(self) -> Portable {
        Portable(self.0.map(f32::sqrt))
    }
    #[inline(always)]
    fn compare(self, c: Order, o: Portable) -> PortableMask {
        PortableMask(std::array::from_fn(|l| {
            let (a, b) = (self.0[l], o.0[l]);
            match c {
                Order::Lt => a < b,
                Order::Le => a <= b,
                Order::Gt => a > b,
                Order::Ge => a >= b,
            }
        }))
    }
    #[inline(always)]
    fn select(m: PortableMask, a: Portable, b: Portable) -> Portable {
        Portable(std::array::from_fn(|l| if m.0[l] { a.0[l] } else { b.0[l] }))
    }
    #[inline(always)]
    fn select_u32(m: PortableMask, a: u32, b: &[u32; LANES]) -> [u32; LANES] {
        std::array::from_fn(|l| if m.0[l] { a } else { b[l] })
    }
    #[inline(always)]
    fn to_i32(self) -> [i32; LANES] {
        self.0.map(|x| x as i32)
    }
    #[inline(always)]
    fn bytes(q: &[u32; LANES]) -> [Portable; 4] {
        std::array::from_fn(|k| Portable(q.map(|q| (q >> (8 * k) & 0xFF) as f32)))
    }
}

#[cfg(target_arch = "x86_64")]
pub use avx2::Avx2;

/// Lanes as one AVX2 register. Only built inside functions compiled with `avx2`, which are only
/// called once the CPU is known to have it: that is what makes the `unsafe` blocks sound.
#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{LANES, Lanes, Order};
    use std::arch::x86_64::*;

    use std::ops::{Add, BitAnd, Div, Mul, Sub};

    #[derive(Clone, Copy)]
    pub struct Avx2(__m256);

    #[derive(Clone, Copy)]
    pub struct Avx2Mask(__m256);

    // SAFETY (the four operations): see the module.
    binary_ops!(Avx2:
        Add add |a, b| Avx2(unsafe { _mm256_add_ps(a.0, b.0) }),
        Sub sub |a, b| Avx2(unsafe { _mm256_sub_ps(a.0, b.0) }),
        Mul mul |a, b| Avx2(unsafe { _mm256_mul_ps(a.0, b.0) }),
        Div div |a, b| Avx2(unsafe { _mm256_div_ps(a.0, b.0) })
    );

    impl BitAnd for Avx2Mask {
        type Output = Avx2Mask;
        #[inline(always)]
        fn bitand(self, o: Avx2Mask) -> Avx2Mask {
            // SAFETY: see the module.
            Avx2Mask(unsafe { _mm256_and_ps(self.0, o.0) })
        }
    }

    // SAFETY (every block below): see the module.
    impl Lanes for Avx2 {
        type Mask = Avx2Mask;

        #[inline(always)]
        fn splat(x: f32) -> Avx2 {
            Avx2(unsafe { _mm256_set1_ps(x) })
        }
        #[inline(always)]
        fn load(a: &[f32; LANES]) -> Avx2 {
            Avx2(unsafe { _mm256_loadu_ps(a.as_ptr()) })
        }
        #[inline(always)]
        fn store(self, a: &mut [f32; LANES]) {
            unsafe { _mm256_storeu_ps(a.as_mut_ptr(), self.0) }
        }
        #[inline(always)]
        fn min(self, o: Avx2) -> Avx2 {
            Avx2(unsafe { _mm256_min_ps(self.0, o.0) })
        }
        #[inline(always)]
        fn max(self, o: Avx2) -> Avx2 {
            Avx2(unsafe { _mm256_max_ps(self.0, o.0) })
        }
        #[inline(always)]
        fn floor(self) -> Avx2 {
            Avx2(unsafe { _mm256_floor_ps(self.0) })
        }
        #[inline(always)]
        fn sqrt(self) -> Avx2 {
            Avx2(unsafe { _mm256_sqrt_ps(self.0) })
        }
        #[inline(always)]
        fn compare(self, c: Order, o: Avx2) -> Avx2Mask {
            let (a, b) = (self.0, o.0);
            Avx2Mask(unsafe {
                match c {
                    Order::Lt => _mm256_cmp_ps::<_CMP_LT_OQ>(a, b),
                    Order::Le => _mm256_cmp_ps::<_CMP_LE_OQ>(a, b),
                    Order::Gt => _mm256_cmp_ps::<_CMP_GT_OQ>(a, b),
                    Order::Ge => _mm256_cmp_ps::<_CMP_GE_OQ>(a, b),
                }
            })
        }
        #[inline(always)]
        fn select(m: Avx2Mask, a: Avx2, b: Avx2) -> Avx2 {
            Avx2(unsafe { _mm256_blendv_ps(b.0, a.0, m.0) })
        }
        #[inline(always)]
        fn select_u32(m: Avx2Mask, a: u32, b: &[u32; LANES]) -> [u32; LANES] {
            let mut out = [0u32; LANES];
            unsafe {
                let b = _mm256_loadu_ps(b.as_ptr().cast());
                let a = _mm256_castsi256_ps(_mm256_set1_epi32(a as i32));
                _mm256_storeu_ps(out.as_mut_ptr().cast(), _mm256_blendv_ps(b, a, m.0));
            }
            out
        }
        #[inline(always)]
        fn to_i32(self) -> [i32; LANES] {
            let mut out = [0i32; LANES];
            unsafe { _mm256_storeu_si256(out.as_mut_ptr().cast(), _mm256_cvttps_epi32(self.0)) }
            out
        }
        #[inline(always)]
        fn bytes(q: &[u32; LANES]) -> [Avx2; 4] {
            unsafe {
                let q = _mm256_loadu_si256(q.as_ptr().cast());
                let low = _mm256_set1_epi32(0xFF);
                let byte = |s: __m256i| Avx2(_mm256_cvtepi32_ps(_mm256_and_si256(s, low)));
                [
                    byte(q),
                    byte(_mm256_srli_epi32::<8>(q)),
                    byte(_mm256_srli_epi32::<16>(q)),
                    byte(_mm256_srli_epi32::<24>(q)),
                ]
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Both builds agree bit for bit on awkward values: ties, signed zeros, NaN, huge and tiny.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn portable_and_avx2_lanes_agree() {
        if !is_x86_feature_detected!("avx2") {
            return;
        }
        let a = [0.0, -0.0, 1.5, f32::NAN, 3.0, -2.5, 1e-30, 7e6];
        let b = [-0.0, 0.0, 1.5, 1.0, f32::NAN, 2.5, -1e-30, 0.1];
        let q = [0, 1, 0xFF, 0x0102_0304, 0xFFFF_FFFF, 0x8000_0001, 77, 0x00FF_00FF];
        let ids = [1, 2, 3, 4, 5, 6, 7, 8];
        let bits = |x: [f32; LANES]| x.map(f32::to_bits);
        fn all<V: Lanes>(a: &[f32; LANES], b: &[f32; LANES], q: &[u32; LANES], ids: &[u32; LANES]) -> Vec<u32> {
            let (x, y) = (V::load(a), V::load(b));
            let ops = [
                x + y,
                x - y,
                x * y,
                // Not by a zero: the NaN of 0 / 0 has no set sign bit (an `f32` constant folded at
                // compile time has none, `divps` sets it); the compositor never divides by zero.
                x / y.max(V::splat(1e-30)),
                x.min(y),
                x.max(y),
                x.floor(),
                x.sqrt(),
                V::select(x.compare(Order::Lt, y), x, y),
                V::select(x.compare(Order::Le, y) & y.compare(Order::Ge, x), x, y),
                V::select(x.compare(Order::Gt, y), x, y),
            ];
            let mut out: Vec<u32> = ops.iter().flat_map(|v| v.to_array().map(f32::to_bits)).collect();
            out.extend(V::bytes(q).iter().flat_map(|v| v.to_array().map(f32::to_bits)));
            out.extend(V::select_u32(x.compare(Order::Ge, y), 99, ids));
            out.extend(
                V::load(&[0.5, 1.9, -1.9, 255.99, 2e9, -2e9, 0.0, 3.0])
                    .to_i32()
                    .map(|i| i as u32),
            );
            out
        }
        #[target_feature(enable = "avx2")]
        fn with_avx2(a: &[f32; LANES], b: &[f32; LANES], q: &[u32; LANES], ids: &[u32; LANES]) -> Vec<u32> {
            all::<Avx2>(a, b, q, ids)
        }
        // SAFETY: the CPU has AVX2 (checked above).
        let wide = unsafe { with_avx2(&a, &b, &q, &ids) };
        assert_eq!(all::<Portable>(&a, &b, &q, &ids), wide);
        assert_eq!(bits(Portable::load(&a).to_array()), bits(a));
    }
}
