//! Floquet multipliers of the continuous closed loop on a periodic reference: the monodromy
//! matrix by a sixth-order Magnus integrator with the exact matrix exponential, lane by lane.

use super::eigen::schur_eigenvalues;
use super::lanes::{
    comm, gain_at_zero_lanes, gain_lanes, identity, mul, zip, GainLanes, Lanes, LANES,
};
use super::{check, C64};
use crate::control::{Gains, Law};
use crate::error::{invalid, Result};
use crate::reference::Reference;
use nalgebra::Matrix3;

/// Magnus steps per period of [`linear_map`](super::linear_map) and the default of [`floquet_multipliers`]. The
/// exact matrix exponential keeps each step stable for any gain; the error grows with `h·|A_cl|`.
/// On the book's figure-eight (P = 30 s, h = 0.05 s) the largest multiplier is within a relative
/// 3e-11 of a tight `solve_ivp` for gains of order 1 (the book's; 300 steps: 2e-9), 6e-9 for
/// k11 = 10, k23 = 20, and 1e-6 for k11 = 60, k23 = 90: ample for a stability map.
pub const FLOQUET_STEPS: usize = 600;

/// The reference's period, or an error naming it.
pub(super) fn period_of(reference: &Reference) -> Result<f64> {
    reference.period().ok_or_else(|| {
        invalid(
            "reference",
            format!(
                "Floquet multipliers need a periodic reference (figure_eight or circle), got {:?}",
                reference.kind()
            ),
        )
    })
}

/// Feedforward `(v_r, w_r)` at the Gauss nodes of each Magnus step.
pub(super) type Nodes = [[(f64, f64); 3]];

/// Feedforward at the three Gauss–Legendre nodes `1/2 ∓ √15/10, 1/2` of each of `steps` steps
/// over `[0, period]`.
pub(super) fn gauss_nodes(
    reference: &Reference,
    period: f64,
    steps: usize,
) -> Vec<[(f64, f64); 3]> {
    let h = period / steps as f64;
    let off = 15f64.sqrt() / 10.0;
    (0..steps)
        .map(|j| {
            let t = j as f64 * h;
            [0.5 - off, 0.5, 0.5 + off].map(|c| reference.feedforward_at(t + c * h))
        })
        .collect()
}

/// 1/j! for j = 0..=16.
pub(super) const INV_FACT: [f64; 17] = {
    let mut f = [1.0; 17];
    let mut j = 1;
    while j < 17 {
        f[j] = f[j - 1] / j as f64;
        j += 1;
    }
    f
};

/// The fewest halvings `s` with `norm / 2^s ≤ 1/2`, read off the binary exponent (no `log2`),
/// capped where `2^-s` stays a normal number; without branches, in integers as wide as the
/// lanes, so that it runs across them.
#[inline(always)]
pub(super) fn halvings(norm: f64) -> i64 {
    // norm = f · 2^e with f in [1/2, 1): e + 1 halvings, or e when f = 1/2 exactly.
    let bits = norm.to_bits();
    let e = ((bits >> 52) & 0x7ff) as i64 - 1022;
    let s = if bits & ((1u64 << 52) - 1) == 0 {
        e
    } else {
        e + 1
    };
    if norm <= 0.5 {
        0
    } else {
        s.min(1000)
    }
}

/// `exp` of each lane: scaled by `2^-s` to 1-norm ≤ 1/2, the degree-16 Taylor polynomial
/// (truncation below 2e-20 relative) by Paterson–Stockmeyer in `X⁴` (six products), squared back
/// `s` times (a lane needing fewer squarings keeps its value).
#[inline(always)]
pub(super) fn expm<const L: usize>(m: &Lanes<L>) -> Lanes<L> {
    // The 1-norm of each lane (`f64::max` without its NaN rule, which is moot from 0).
    let mut norm = [0.0f64; L];
    for j in 0..3 {
        for l in 0..L {
            let col = m[j][l].abs() + m[3 + j][l].abs() + m[6 + j][l].abs();
            norm[l] = if col > norm[l] { col } else { norm[l] };
        }
    }
    let mut s = [0i64; L];
    // 2^-s, exactly.
    let mut down = [0.0; L];
    for l in 0..L {
        s[l] = halvings(norm[l]);
        down[l] = f64::from_bits(((1023 - s[l]) as u64) << 52);
    }
    let mut x = [[0.0; L]; 9];
    for i in 0..9 {
        for l in 0..L {
            x[i][l] = m[i][l] * down[l];
        }
    }
    let x2 = mul(&x, &x);
    let x3 = mul(&x2, &x);
    let x4 = mul(&x2, &x2);
    let f = &INV_FACT;
    #[inline(always)]
    fn block<const L: usize>(
        f: &[f64; 17],
        b: usize,
        x: &Lanes<L>,
        x2: &Lanes<L>,
        x3: &Lanes<L>,
    ) -> Lanes<L> {
        let mut c = [[0.0; L]; 9];
        for i in 0..9 {
            let one = if i % 4 == 0 { f[4 * b] } else { 0.0 };
            for l in 0..L {
                c[i][l] = one
                    + x[i][l] * f[4 * b + 1]
                    + x2[i][l] * f[4 * b + 2]
                    + x3[i][l] * f[4 * b + 3];
            }
        }
        c
    }
    let mut e = zip(&block(f, 3, &x, &x2, &x3), &x4, |p, q| p + q * f[16]);
    e = zip(&block(f, 2, &x, &x2, &x3), &mul(&x4, &e), |p, q| p + q);
    e = zip(&block(f, 1, &x, &x2, &x3), &mul(&x4, &e), |p, q| p + q);
    e = zip(&block(f, 0, &x, &x2, &x3), &mul(&x4, &e), |p, q| p + q);
    let rounds = s.iter().copied().max().unwrap_or(0);
    for round in 0..rounds {
        let sq = mul(&e, &e);
        for i in 0..9 {
            for l in 0..L {
                e[i][l] = if round < s[l] { sq[i][l] } else { e[i][l] };
            }
        }
    }
    e
}

/// `A_cl` of each lane's gain row at the feedforward `(v, w)`.
#[inline(always)]
pub(super) fn closed_loop_lanes<const L: usize>(
    law: &Law,
    k: &[Gains; L],
    rows: &(GainLanes<L>, bool),
    (v, w): (f64, f64),
) -> Lanes<L> {
    let g = gain_at_zero_lanes(law, k, rows, None, v, w);
    let mut a = [[0.0; L]; 9];
    // closed_loop's entries.
    for l in 0..L {
        a[0][l] = -g[0][l];
        a[1][l] = w - g[1][l];
        a[2][l] = -g[2][l];
        a[3][l] = -w;
        a[4][l] = 0.0;
        a[5][l] = v;
        a[6][l] = -g[3][l];
        a[7][l] = -g[4][l];
        a[8][l] = -g[5][l];
    }
    a
}

/// [`closed_loop_lanes`] from `template`, its value at `(0, 0)`, when the gains are constant:
/// only the entries holding `v` and `w` change.
#[inline(always)]
pub(super) fn closed_loop_from<const L: usize>(
    law: &Law,
    k: &[Gains; L],
    rows: &(GainLanes<L>, bool),
    template: &Lanes<L>,
    (v, w): (f64, f64),
) -> Lanes<L> {
    if !rows.1 {
        return closed_loop_lanes(law, k, rows, (v, w));
    }
    let mut a = *template;
    for (a1, g1) in a[1].iter_mut().zip(&rows.0[1]) {
        *a1 = w - g1;
    }
    a[3] = [-w; L];
    a[5] = [v; L];
    a
}

/// Monodromy matrices of `ė = A_cl(t) e` over one period for `L` gain rows by the sixth-order
/// Magnus integrator on three Gauss nodes (Blanes, Casas & Ros 2000): with `A_i` at the nodes,
/// `α1 = hA2`, `α2 = √15h/3 (A3 − A1)`, `α3 = 10h/3 (A3 − 2A2 + A1)`, `C1 = [α1, α2]`,
/// `C2 = −[α1, 2α3 + C1]/60`, `Ω = α1 + α3/12 + [−20α1 − α3 + C1, α2 + C2]/240`, `Φ ← exp(Ω) Φ`.
/// The exact exponential keeps every step stable however stiff the gains make `A_cl`.
#[inline(always)]
pub(super) fn monodromy_lanes<const L: usize>(
    nodes: &Nodes,
    period: f64,
    law: &Law,
    k: &[Gains; L],
) -> [Matrix3<f64>; L] {
    let h = period / nodes.len() as f64;
    let (c2, c3) = (15f64.sqrt() * h / 3.0, 10.0 * h / 3.0);
    let mut phi = identity::<L>();
    let rows = gain_lanes(law, k);
    let template = closed_loop_lanes(law, k, &rows, (0.0, 0.0));
    for &[n1, n2, n3] in nodes {
        let (a1, a2, a3) = (
            closed_loop_from(law, k, &rows, &template, n1),
            closed_loop_from(law, k, &rows, &template, n2),
            closed_loop_from(law, k, &rows, &template, n3),
        );
        let al1 = zip(&a2, &a2, |p, _| p * h);
        let al2 = zip(&a3, &a1, |p, q| (p - q) * c2);
        let al3 = zip(&zip(&a3, &a2, |p, q| p - 2.0 * q), &a1, |p, q| (p + q) * c3);
        let k1 = comm(&al1, &al2);
        let k2 = zip(
            &comm(&al1, &zip(&al3, &k1, |p, q| 2.0 * p + q)),
            &k1,
            |p, _| p * (-1.0 / 60.0),
        );
        let left = zip(&zip(&al1, &al3, |p, q| -20.0 * p - q), &k1, |p, q| p + q);
        let right = zip(&al2, &k2, |p, q| p + q);
        let tail = comm(&left, &right);
        // Products by the rounded reciprocals, not divisions (a division costs several
        // products, and these are the two left in the step).
        let omega = zip(
            &zip(&al1, &al3, |p, q| p + q * (1.0 / 12.0)),
            &tail,
            |p, q| p + q * (1.0 / 240.0),
        );
        phi = mul(&expm(&omega), &phi);
    }
    std::array::from_fn(|l| Matrix3::from_fn(|i, j| phi[3 * i + j][l]))
}

dispatch!(pub(super) monodromy_kernel, avx512: false, (
    nodes: &Nodes,
    period: f64,
    law: &Law,
    k: &[Gains; LANES]
) -> [Matrix3<f64>; LANES] = monodromy_lanes(nodes, period, law, k));

/// A stepwise law has gains at the samples only, and the continuous loop needs them between.
pub(super) fn stepwise_floquet(law: &Law) -> crate::error::WmrError {
    invalid(
        "law",
        format!(
            "{}: its gains are given per sample, so the continuous-time Floquet multipliers are \
             not defined (the sampled loop's spectral radius is)",
            law.name()
        ),
    )
}

/// The monodromy matrix over one period with `steps` Magnus steps.
pub fn monodromy(
    reference: &Reference,
    law: &Law,
    k: &Gains,
    steps: usize,
) -> Result<Matrix3<f64>> {
    check(law, k)?;
    if law.is_stepwise() {
        return Err(stepwise_floquet(law));
    }
    let period = period_of(reference)?;
    if steps == 0 {
        return Err(invalid("steps", "must be >= 1, got 0"));
    }
    let [m] = monodromy_lanes(&gauss_nodes(reference, period, steps), period, law, &[*k]);
    Ok(m)
}

/// Floquet multipliers of the continuous closed loop over one period, by decreasing modulus, with
/// `steps` Magnus steps ([`FLOQUET_STEPS`] is what [`linear_map`](super::linear_map) uses; stiffer gains need more
/// for the same accuracy). The feedforward is exact for the analytic families. NaN when the
/// integration overflows: gains so stiff that `h·|A_cl|` is in the thousands.
pub fn floquet_multipliers(
    reference: &Reference,
    law: &Law,
    k: &Gains,
    steps: usize,
) -> Result<[C64; 3]> {
    let mut z = schur_eigenvalues(&monodromy(reference, law, k, steps)?);
    z.sort_by(|x, y| y.norm().total_cmp(&x.norm()).then(y.im.total_cmp(&x.im)));
    Ok(z)
}
