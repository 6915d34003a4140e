//! Linear analysis of the error model (SPEC §5, paper eqs. 10–17): the linearisation and its
//! controllability, frozen-time poles of the closed loop, the paper's own `k11` rule, and the two
//! exact linear verdicts: the sampled loop of SPEC §7 (product of per-step Jacobians) and, for a
//! periodic reference, the Floquet multipliers of the continuous loop.
//!
//! By concern: [`linearize`](self::linearize()) (`A`, `B`, controllability, `A_cl`), the frozen
//! poles and the paper's rule (`frozen`, on the cubic roots of `eigen`), the sampled loop's
//! Jacobians and spectral radius (`sampled`), the Floquet multipliers (`floquet`) and all of them
//! for many gain rows (`map`, [`linear_map`]).

use crate::control::{Gains, Law};
use crate::error::{all_finite, Result};
use crate::rollout::Config;
use nalgebra::Complex;

/// Defines `$name` running `$body` compiled for AVX-512F (where `$avx512` says so) or AVX2 where
/// the CPU has it, else as it is: the same bits on every path, since the lanes' operations and
/// their order do not change and nothing is fused. The Magnus products are twice as fast with
/// two AVX2 registers per entry as with one AVX-512 register on the machine this was tuned on
/// (a Xeon with AVX-512), the other kernels a little faster with AVX-512.
macro_rules! dispatch {
    ($vis:vis $name:ident, avx512: $avx512:literal, ($($arg:ident: $t:ty),*) -> $ret:ty = $body:expr) => {
        $vis fn $name($($arg: $t),*) -> $ret {
            #[inline(always)]
            fn run($($arg: $t),*) -> $ret {
                $body
            }
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx512f")]
                fn avx512($($arg: $t),*) -> $ret {
                    run($($arg),*)
                }
                #[target_feature(enable = "avx2")]
                fn avx2($($arg: $t),*) -> $ret {
                    run($($arg),*)
                }
                if $avx512 && std::arch::is_x86_feature_detected!("avx512f") {
                    // SAFETY: the CPU supports AVX-512F, checked just above.
                    return unsafe { avx512($($arg),*) };
                }
                if std::arch::is_x86_feature_detected!("avx2") {
                    // SAFETY: the CPU supports AVX2, checked just above.
                    return unsafe { avx2($($arg),*) };
                }
            }
            run($($arg),*)
        }
    };
}

mod eigen;
mod floquet;
mod frozen;
mod gains;
mod lanes;
mod linearize;
mod map;
mod sampled;
#[cfg(test)]
mod tests;

pub use eigen::{cubic_roots, eigenvalues3};
pub use floquet::{floquet_multipliers, monodromy, FLOQUET_STEPS};
pub use frozen::{frozen_poles, paper_criterion, paper_rule, paper_t, FrozenPoles, PaperCriterion};
pub use gains::{law_gains, step_gains};
pub use linearize::{
    closed_loop, controllability_matrix, controllability_rank, linearize, paper_matrix, RANK_RTOL,
};
pub use map::{linear_map, MapCell};
pub use sampled::{
    augmented_dim, delayed_step_jacobian, open_loop_step, sampled_spectral_radius, step_jacobian,
};

pub type C64 = Complex<f64>;

/// Checks a law's constants and a gain row.
fn check(law: &Law, k: &Gains) -> Result<()> {
    Config {
        law: *law,
        ..Config::default()
    }
    .validate()?;
    all_finite("gains", k)
}
