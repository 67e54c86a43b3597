//! Runtime dispatch of the hot loops to copies compiled for AVX2 and FMA
//! (x86-64-v3) on the CPUs that have them, the plain copy elsewhere and on
//! other architectures (`pulp`, faer's own dispatch; no `unsafe` here).
//!
//! The copies compute the same thing bit for bit: the loops are only laid
//! out on wider registers. Rust never fuses a multiply and an add unless
//! asked (`mul_add`), so the FMA unit changes no result.
//!
//! A hot loop is a [`pulp::WithSimd`] whose `with_simd` is
//! `#[inline(always)]` and calls only `#[inline(always)]` functions (or
//! library calls such as `sin_cos`): so its whole body is compiled into
//! each instruction set's copy. A closure would not do: it is compiled on
//! its own, without the instruction set.

use std::sync::OnceLock;

/// `op` run in the copy for the best instruction set the CPU has
/// (detected once).
#[inline(always)]
pub(crate) fn vectorized<Op: pulp::WithSimd>(op: Op) -> Op::Output {
    static ARCH: OnceLock<pulp::Arch> = OnceLock::new();
    ARCH.get_or_init(pulp::Arch::new).dispatch(op)
}
