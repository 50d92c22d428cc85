//! Vector types for the kernels: one trait, implemented by AVX-512 and AVX2 registers of f64 and
//! f32 and by plain scalars. The kernels are written once against [`Simd`]; each instruction set
//! gets its own instantiation inside a `#[target_feature]` function (see `lattice.rs`).

use std::ops::{Add, Mul, Sub};

use crate::real::Real;

/// `LANES` values of `Scalar` in one register.
pub trait Simd: Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> {
    type Scalar: Real;
    const LANES: usize;
    /// Unaligned load of `LANES` values.
    ///
    /// # Safety
    /// `p` must be valid for `LANES` reads, and the CPU must have the type's instruction set.
    unsafe fn load(p: *const Self::Scalar) -> Self;
    /// Unaligned store of `LANES` values.
    ///
    /// # Safety
    /// `p` must be valid for `LANES` writes, and the CPU must have the type's instruction set.
    unsafe fn store(self, p: *mut Self::Scalar);
    /// Loads the lanes whose bit is set in `mask` and zeroes the rest. Masked-off lanes are not
    /// read (so they may lie outside the allocation; form such pointers with `wrapping_*`).
    ///
    /// # Safety
    /// `p + k` must be valid for reads for every lane k in `mask`, and the CPU must have the
    /// type's instruction set.
    unsafe fn load_masked(p: *const Self::Scalar, mask: u32) -> Self;
    /// Stores the lanes whose bit is set in `mask`; masked-off lanes are not touched.
    ///
    /// # Safety
    /// `p + k` must be valid for writes for every lane k in `mask`, and the CPU must have the
    /// type's instruction set.
    unsafe fn store_masked(self, p: *mut Self::Scalar, mask: u32);
    /// Loads the first `n` lanes (1 <= n <= LANES) and zeroes the rest.
    ///
    /// # Safety
    /// As for [`Simd::load_masked`].
    #[inline(always)]
    unsafe fn load_partial(p: *const Self::Scalar, n: usize) -> Self {
        Self::load_masked(p, lanes_mask(n))
    }
    /// Stores the first `n` lanes.
    ///
    /// # Safety
    /// As for [`Simd::store_masked`].
    #[inline(always)]
    unsafe fn store_partial(self, p: *mut Self::Scalar, n: usize) {
        self.store_masked(p, lanes_mask(n))
    }
    /// `self` with lane `lane` replaced by `v`.
    fn insert(self, lane: usize, v: Self::Scalar) -> Self;
    /// Lane `i` (< `LANES`) as a scalar.
    fn lane(self, i: usize) -> Self::Scalar;
    fn splat(v: Self::Scalar) -> Self;
    fn div(self, o: Self) -> Self;
    /// self * b + c (fused where the instruction set has it).
    fn mul_add(self, b: Self, c: Self) -> Self;
    /// c - self * b (fused where the instruction set has it).
    fn neg_mul_add(self, b: Self, c: Self) -> Self;
}

/// The mask of the first `n` lanes.
#[inline(always)]
pub fn lanes_mask(n: usize) -> u32 {
    ((1u64 << n) - 1) as u32
}

macro_rules! scalar_simd {
    ($t:ty) => {
        impl Simd for $t {
            type Scalar = $t;
            const LANES: usize = 1;
            #[inline(always)]
            unsafe fn load(p: *const $t) -> Self {
                *p
            }
            #[inline(always)]
            unsafe fn store(self, p: *mut $t) {
                *p = self
            }
            #[inline(always)]
            unsafe fn load_masked(p: *const $t, mask: u32) -> Self {
                if mask & 1 != 0 {
                    *p
                } else {
                    0.0
                }
            }
            #[inline(always)]
            unsafe fn store_masked(self, p: *mut $t, mask: u32) {
                if mask & 1 != 0 {
                    *p = self
                }
            }
            #[inline(always)]
            fn insert(self, _lane: usize, v: $t) -> Self {
                v
            }
            #[inline(always)]
            fn lane(self, _i: usize) -> $t {
                self
            }
            #[inline(always)]
            fn splat(v: $t) -> Self {
                v
            }
            #[inline(always)]
            fn div(self, o: Self) -> Self {
                self / o
            }
            #[inline(always)]
            fn mul_add(self, b: Self, c: Self) -> Self {
                self * b + c
            }
            #[inline(always)]
            fn neg_mul_add(self, b: Self, c: Self) -> Self {
                c - self * b
            }
        }
    };
}
scalar_simd!(f64);
scalar_simd!(f32);

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::Simd;
    use std::arch::x86_64::*;
    use std::ops::{Add, Mul, Sub};

    // Lane masks for masked loads and stores, from a bit mask.
    #[inline(always)]
    unsafe fn mask256_64(m: u32) -> __m256i {
        let bits = _mm256_setr_epi64x(1, 2, 4, 8);
        _mm256_cmpeq_epi64(_mm256_and_si256(_mm256_set1_epi64x(m as i64), bits), bits)
    }
    #[inline(always)]
    unsafe fn mask256_32(m: u32) -> __m256i {
        let bits = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
        _mm256_cmpeq_epi32(_mm256_and_si256(_mm256_set1_epi32(m as i32), bits), bits)
    }
    #[inline(always)]
    unsafe fn ml512d(p: *const f64, m: u32) -> __m512d {
        _mm512_maskz_loadu_pd(m as u8, p)
    }
    #[inline(always)]
    unsafe fn ms512d(p: *mut f64, m: u32, v: __m512d) {
        _mm512_mask_storeu_pd(p, m as u8, v)
    }
    #[inline(always)]
    unsafe fn in512d(v: __m512d, lane: usize, x: f64) -> __m512d {
        _mm512_mask_mov_pd(v, 1u8 << lane, _mm512_set1_pd(x))
    }
    #[inline(always)]
    unsafe fn ml512s(p: *const f32, m: u32) -> __m512 {
        _mm512_maskz_loadu_ps(m as u16, p)
    }
    #[inline(always)]
    unsafe fn ms512s(p: *mut f32, m: u32, v: __m512) {
        _mm512_mask_storeu_ps(p, m as u16, v)
    }
    #[inline(always)]
    unsafe fn in512s(v: __m512, lane: usize, x: f32) -> __m512 {
        _mm512_mask_mov_ps(v, 1u16 << lane, _mm512_set1_ps(x))
    }
    #[inline(always)]
    unsafe fn ml256d(p: *const f64, m: u32) -> __m256d {
        _mm256_maskload_pd(p, mask256_64(m))
    }
    #[inline(always)]
    unsafe fn ms256d(p: *mut f64, m: u32, v: __m256d) {
        _mm256_maskstore_pd(p, mask256_64(m), v)
    }
    #[inline(always)]
    unsafe fn in256d(v: __m256d, lane: usize, x: f64) -> __m256d {
        _mm256_blendv_pd(
            v,
            _mm256_set1_pd(x),
            _mm256_castsi256_pd(mask256_64(1 << lane)),
        )
    }
    #[inline(always)]
    unsafe fn ml256s(p: *const f32, m: u32) -> __m256 {
        _mm256_maskload_ps(p, mask256_32(m))
    }
    #[inline(always)]
    unsafe fn ms256s(p: *mut f32, m: u32, v: __m256) {
        _mm256_maskstore_ps(p, mask256_32(m), v)
    }
    #[inline(always)]
    unsafe fn in256s(v: __m256, lane: usize, x: f32) -> __m256 {
        _mm256_blendv_ps(
            v,
            _mm256_set1_ps(x),
            _mm256_castsi256_ps(mask256_32(1 << lane)),
        )
    }

    macro_rules! vector {
        ($name:ident, $reg:ty, $t:ty, $lanes:expr, $load:ident, $store:ident, $set1:ident,
         $add:ident, $sub:ident, $mul:ident, $div:ident, $fmadd:ident, $fnmadd:ident,
         $mload:ident, $mstore:ident, $insert:ident) => {
            #[derive(Clone, Copy)]
            pub struct $name(pub $reg);

            // SAFETY (all methods): these types are only instantiated inside functions compiled
            // for, and dispatched to after detecting, their instruction set.
            impl Add for $name {
                type Output = Self;
                #[inline(always)]
                fn add(self, o: Self) -> Self {
                    unsafe { $name($add(self.0, o.0)) }
                }
            }
            impl Sub for $name {
                type Output = Self;
                #[inline(always)]
                fn sub(self, o: Self) -> Self {
                    unsafe { $name($sub(self.0, o.0)) }
                }
            }
            impl Mul for $name {
                type Output = Self;
                #[inline(always)]
                fn mul(self, o: Self) -> Self {
                    unsafe { $name($mul(self.0, o.0)) }
                }
            }
            impl Simd for $name {
                type Scalar = $t;
                const LANES: usize = $lanes;
                #[inline(always)]
                unsafe fn load(p: *const $t) -> Self {
                    $name($load(p))
                }
                #[inline(always)]
                unsafe fn store(self, p: *mut $t) {
                    $store(p, self.0)
                }
                #[inline(always)]
                unsafe fn load_masked(p: *const $t, mask: u32) -> Self {
                    $name($mload(p, mask))
                }
                #[inline(always)]
                unsafe fn store_masked(self, p: *mut $t, mask: u32) {
                    $mstore(p, mask, self.0)
                }
                #[inline(always)]
                fn insert(self, lane: usize, v: $t) -> Self {
                    unsafe { $name($insert(self.0, lane, v)) }
                }
                #[inline(always)]
                fn lane(self, i: usize) -> $t {
                    let mut all = [0.0; $lanes];
                    // SAFETY: `all` holds exactly one register's lanes.
                    unsafe { $store(all.as_mut_ptr(), self.0) };
                    all[i]
                }
                #[inline(always)]
                fn splat(v: $t) -> Self {
                    unsafe { $name($set1(v)) }
                }
                #[inline(always)]
                fn div(self, o: Self) -> Self {
                    unsafe { $name($div(self.0, o.0)) }
                }
                #[inline(always)]
                fn mul_add(self, b: Self, c: Self) -> Self {
                    unsafe { $name($fmadd(self.0, b.0, c.0)) }
                }
                #[inline(always)]
                fn neg_mul_add(self, b: Self, c: Self) -> Self {
                    unsafe { $name($fnmadd(self.0, b.0, c.0)) }
                }
            }
        };
    }

    vector!(
        F64x8,
        __m512d,
        f64,
        8,
        _mm512_loadu_pd,
        _mm512_storeu_pd,
        _mm512_set1_pd,
        _mm512_add_pd,
        _mm512_sub_pd,
        _mm512_mul_pd,
        _mm512_div_pd,
        _mm512_fmadd_pd,
        _mm512_fnmadd_pd,
        ml512d,
        ms512d,
        in512d
    );
    vector!(
        F32x16,
        __m512,
        f32,
        16,
        _mm512_loadu_ps,
        _mm512_storeu_ps,
        _mm512_set1_ps,
        _mm512_add_ps,
        _mm512_sub_ps,
        _mm512_mul_ps,
        _mm512_div_ps,
        _mm512_fmadd_ps,
        _mm512_fnmadd_ps,
        ml512s,
        ms512s,
        in512s
    );
    vector!(
        F64x4,
        __m256d,
        f64,
        4,
        _mm256_loadu_pd,
        _mm256_storeu_pd,
        _mm256_set1_pd,
        _mm256_add_pd,
        _mm256_sub_pd,
        _mm256_mul_pd,
        _mm256_div_pd,
        _mm256_fmadd_pd,
        _mm256_fnmadd_pd,
        ml256d,
        ms256d,
        in256d
    );
    vector!(
        F32x8,
        __m256,
        f32,
        8,
        _mm256_loadu_ps,
        _mm256_storeu_ps,
        _mm256_set1_ps,
        _mm256_add_ps,
        _mm256_sub_ps,
        _mm256_mul_ps,
        _mm256_div_ps,
        _mm256_fmadd_ps,
        _mm256_fnmadd_ps,
        ml256s,
        ms256s,
        in256s
    );
}
#[cfg(target_arch = "x86_64")]
pub use x86::{F32x16, F32x8, F64x4, F64x8};
