//! Lanes of gain rows and of 3×3 matrices side by side, so that the compiler turns each
//! operation into vector instructions across them with the same bits as one lane alone.

use crate::control::{Gains, Law};

/// `L` gain rows by entry, `g[c][l]` entry `c` of lane `l`.
pub(super) type GainLanes<const L: usize> = [[f64; L]; 6];

/// The gain rows by entry, and whether they are the law's gain at zero everywhere (the linear
/// law's gain does not depend on the feedforward).
#[inline(always)]
pub(super) fn gain_lanes<const L: usize>(law: &Law, k: &[Gains; L]) -> (GainLanes<L>, bool) {
    let mut g = [[0.0; L]; 6];
    for (l, k) in k.iter().enumerate() {
        for c in 0..6 {
            g[c][l] = k[c];
        }
    }
    (g, matches!(law, Law::Linear))
}

/// The law's gain at zero error of each lane at the feedforward `(v, w)`, by entry: the rows
/// themselves when `constant` (see [`gain_lanes`]), a stepwise law's gain `step` in every lane,
/// else [`Law::gain_at_zero`] lane by lane.
#[inline(always)]
pub(super) fn gain_at_zero_lanes<const L: usize>(
    law: &Law,
    k: &[Gains; L],
    (rows, constant): &(GainLanes<L>, bool),
    step: Option<&Gains>,
    v: f64,
    w: f64,
) -> GainLanes<L> {
    if *constant {
        return *rows;
    }
    let mut g = [[0.0; L]; 6];
    for (l, k) in k.iter().enumerate() {
        let gl = law.gain_at_zero(step.unwrap_or(k), v, w);
        for c in 0..6 {
            g[c][l] = gl[c];
        }
    }
    g
}

/// `L` 3×3 matrices side by side, `m[i][l]` entry `i` (row-major) of lane `l`, so that the
/// compiler turns each operation into vector instructions across the lanes. Each lane sees the
/// same IEEE operations in the same order whatever `L` and the instruction set (no fused
/// multiply-add), so a lane of a group gives the same bits as a group of one.
pub(super) type Lanes<const L: usize> = [[f64; L]; 9];

/// Gain rows integrated together by [`linear_map`](super::linear_map) (one AVX-512 register of f64, two of AVX2).
pub(super) const LANES: usize = 8;

#[inline(always)]
pub(super) fn zip<const L: usize>(
    a: &Lanes<L>,
    b: &Lanes<L>,
    f: impl Fn(f64, f64) -> f64,
) -> Lanes<L> {
    let mut c = [[0.0; L]; 9];
    for i in 0..9 {
        for l in 0..L {
            c[i][l] = f(a[i][l], b[i][l]);
        }
    }
    c
}

#[inline(always)]
pub(super) fn mul<const L: usize>(a: &Lanes<L>, b: &Lanes<L>) -> Lanes<L> {
    let mut c = [[0.0; L]; 9];
    for i in 0..3 {
        for j in 0..3 {
            for l in 0..L {
                c[3 * i + j][l] = a[3 * i][l] * b[j][l]
                    + a[3 * i + 1][l] * b[3 + j][l]
                    + a[3 * i + 2][l] * b[6 + j][l];
            }
        }
    }
    c
}

#[inline(always)]
pub(super) fn identity<const L: usize>() -> Lanes<L> {
    let mut m = [[0.0; L]; 9];
    for i in [0, 4, 8] {
        m[i] = [1.0; L];
    }
    m
}

#[inline(always)]
pub(super) fn comm<const L: usize>(a: &Lanes<L>, b: &Lanes<L>) -> Lanes<L> {
    zip(&mul(a, b), &mul(b, a), |x, y| x - y)
}

/// Gain rows of one root-tracker work item of [`linear_map`](super::linear_map): two groups of [`LANES`], whose
/// sequential Newton steps (a chain of divisions from sample to sample) then overlap in two
/// registers instead of waiting on one.
pub(super) const ROWS: usize = 2 * LANES;
