//! Storage precision: the kernels are generic over `f32` and `f64`.

use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub};

use crate::simd::Simd;

/// A floating-point type the lattice can store and compute in.
pub trait Real:
    Simd<Scalar = Self>
    + Copy
    + Send
    + Sync
    + Default
    + PartialOrd
    + std::fmt::Debug
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + 'static
{
    /// Bytes per value.
    const BYTES: usize;
    /// Name used in configs and reports.
    const NAME: &'static str;
    /// The AVX-512 and AVX2 registers of this type (scalars off x86_64).
    type Avx512: Simd<Scalar = Self>;
    type Avx2: Simd<Scalar = Self>;
    fn from_f64(v: f64) -> Self;
    fn to_f64(self) -> f64;
    /// The value of its [`Real::BYTES`] little-endian bytes; panics on another length.
    fn read_le(bytes: &[u8]) -> Self;
    /// Appends its [`Real::BYTES`] little-endian bytes to `out`.
    fn write_le(self, out: &mut Vec<u8>);
}

impl Real for f64 {
    #[cfg(target_arch = "x86_64")]
    type Avx512 = crate::simd::F64x8;
    #[cfg(target_arch = "x86_64")]
    type Avx2 = crate::simd::F64x4;
    #[cfg(not(target_arch = "x86_64"))]
    type Avx512 = f64;
    #[cfg(not(target_arch = "x86_64"))]
    type Avx2 = f64;
    const BYTES: usize = 8;
    const NAME: &'static str = "f64";
    #[inline(always)]
    fn from_f64(v: f64) -> Self {
        v
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self
    }
    fn read_le(bytes: &[u8]) -> Self {
        f64::from_le_bytes(bytes.try_into().expect("8 bytes"))
    }
    fn write_le(self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_le_bytes());
    }
}

impl Real for f32 {
    #[cfg(target_arch = "x86_64")]
    type Avx512 = crate::simd::F32x16;
    #[cfg(target_arch = "x86_64")]
    type Avx2 = crate::simd::F32x8;
    #[cfg(not(target_arch = "x86_64"))]
    type Avx512 = f32;
    #[cfg(not(target_arch = "x86_64"))]
    type Avx2 = f32;
    const BYTES: usize = 4;
    const NAME: &'static str = "f32";
    #[inline(always)]
    fn from_f64(v: f64) -> Self {
        v as f32
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self as f64
    }
    fn read_le(bytes: &[u8]) -> Self {
        f32::from_le_bytes(bytes.try_into().expect("4 bytes"))
    }
    fn write_le(self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_le_bytes());
    }
}

#[cfg(test)]
mod tests {
    use super::Real;

    fn round_trip<T: Real + PartialEq>(values: &[T]) {
        let mut b = Vec::new();
        for &v in values {
            v.write_le(&mut b);
        }
        assert_eq!(b.len(), values.len() * T::BYTES);
        let back: Vec<T> = b.chunks_exact(T::BYTES).map(T::read_le).collect();
        assert_eq!(back, values);
    }

    #[test]
    fn little_endian_bytes_round_trip() {
        round_trip(&[0.0f64, -1.5, 1e-300, f64::MAX, f64::MIN_POSITIVE]);
        round_trip(&[0.0f32, -1.5, 1e-30, f32::MAX]);
        let mut b = Vec::new();
        1.0f64.write_le(&mut b);
        assert_eq!(b, [0, 0, 0, 0, 0, 0, 0xf0, 0x3f]);
        b.clear();
        1.0f32.write_le(&mut b);
        assert_eq!(b, [0, 0, 0x80, 0x3f]);
        assert_eq!(f32::read_le(&[0, 0, 0x80, 0x3f]), 1.0);
    }
}
