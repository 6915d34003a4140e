//! The per-step gains of the stepwise laws (SPEC §10): WPILib's LTV law, exact at every sample,
//! and the time-varying LQR of the sampled loop along the reference.

use super::sampled::open_loop_step;
use crate::control::{bryson, ltv_gains, Gains, Law};
use crate::error::{invalid, Result};
use crate::reference::Reference;
use crate::riccati;
use nalgebra::Matrix2x3;
use std::collections::hash_map::DefaultHasher;
use std::collections::{HashMap, VecDeque};
use std::hash::{Hash, Hasher};
use std::sync::{Arc, Mutex, OnceLock};

/// A stepwise law's gains, one row per step, shared.
pub type Steps = Arc<[Gains]>;

/// Tables kept (the last ones computed): a sweep's tiles, a batch's validation and run, and the
/// blocks of one call all ask for the same table.
const KEPT: usize = 64;

/// The gain of each step `0..N` for a stepwise law (`None` for the others, whose gains are the
/// rollout's own or a closed form). Memoised per process, keyed by the law and a 64-bit hash of
/// every sample of the reference (a collision among the few tables kept is as likely as
/// ~2⁻⁵⁸).
pub fn step_gains(law: &Law, reference: &Reference) -> Result<Option<Steps>> {
    type Cache = Mutex<VecDeque<((u64, Law), Steps)>>;
    static CACHE: OnceLock<Cache> = OnceLock::new();
    let (q, r, lqr) = match *law {
        Law::Ltv { q, r } => (q, r, false),
        Law::Lqr { q, r } => (q, r, true),
        _ => return Ok(None),
    };
    let key = (samples_hash(reference), *law);
    let cache = CACHE.get_or_init(Default::default);
    let lock = || cache.lock().unwrap_or_else(|p| p.into_inner());
    if let Some((_, s)) = lock().iter().find(|(k, _)| *k == key) {
        return Ok(Some(s.clone()));
    }
    let table: Steps = if lqr {
        lqr_schedule(reference, &q, &r)?
    } else {
        ltv_schedule(reference, &q, &r)?
    }
    .into();
    let mut kept = lock();
    if kept.len() == KEPT {
        kept.pop_front();
    }
    kept.push_back((key, table.clone()));
    Ok(Some(table))
}

fn samples_hash(reference: &Reference) -> u64 {
    let mut h = DefaultHasher::new();
    reference.ts.to_bits().hash(&mut h);
    for a in [
        &reference.x,
        &reference.y,
        &reference.theta,
        &reference.v,
        &reference.w,
    ] {
        a.len().hash(&mut h);
        for x in a.iter() {
            x.to_bits().hash(&mut h);
        }
    }
    h.finish()
}

/// The law's gain at zero error, `∂u/∂e` at `e = 0` ([`Law::gain_at_zero`]), at each step
/// `0..N`: `k` itself for the linear law, the closed forms of the scheduled ones, and the
/// stepwise laws' own gains.
pub fn law_gains(reference: &Reference, law: &Law, k: &Gains) -> Result<Vec<Gains>> {
    super::check(law, k)?;
    let steps = step_gains(law, reference)?;
    Ok((0..reference.steps())
        .map(|i| {
            let k = steps.as_ref().map_or(k, |s| &s[i]);
            law.gain_at_zero(k, reference.v[i], reference.w[i])
        })
        .collect())
}

/// [`ltv_gains`] at each sample's `v_r` (one Riccati solution per distinct speed).
fn ltv_schedule(reference: &Reference, q: &[f64; 3], r: &[f64; 2]) -> Result<Vec<Gains>> {
    let mut seen: HashMap<u64, Gains> = HashMap::new();
    reference.v[..reference.steps()]
        .iter()
        .map(|&v| {
            if let Some(k) = seen.get(&v.to_bits()) {
                return Ok(*k);
            }
            let k = ltv_gains(v, reference.ts, q, r).ok_or_else(|| no_solution("ltv", v))?;
            seen.insert(v.to_bits(), k);
            Ok(k)
        })
        .collect()
}

/// The finite-horizon LQR of the sampled loop linearised along the reference
/// ([`open_loop_step`]): minimises `Σ eᵀQe + u_Bᵀ R u_B` (Bryson's `Q`, `R`) with the terminal
/// weight the algebraic Riccati solution of the last step (`Q` where it has none), by the
/// backward recursion. The gain
/// acts as `u_B = K_k e` (the recursion's `−K`).
fn lqr_schedule(reference: &Reference, q: &[f64; 3], r: &[f64; 2]) -> Result<Vec<Gains>> {
    let n = reference.steps();
    let (qm, rm) = bryson(q, r);
    let (a_last, b_last) = open_loop_step(reference, n - 1);
    // A reference that ends at rest leaves the sideways error uncontrollable there, and the
    // algebraic equation without a solution: then the terminal weight is `Q` itself.
    let mut s = riccati::dare(&a_last, &b_last, &qm, &rm).unwrap_or(qm);
    let mut out = vec![[0.0; 6]; n];
    for k in (0..n).rev() {
        let (a, b) = open_loop_step(reference, k);
        let gain: Matrix2x3<f64> =
            riccati::gain(&a, &b, &rm, &s).ok_or_else(|| no_solution("lqr", reference.v[k]))?;
        s = riccati::step_back(&a, &b, &qm, &s, &gain);
        let g = -gain;
        out[k] = [
            g[(0, 0)],
            g[(0, 1)],
            g[(0, 2)],
            g[(1, 0)],
            g[(1, 1)],
            g[(1, 2)],
        ];
    }
    Ok(out)
}

fn no_solution(law: &str, v_r: f64) -> crate::error::WmrError {
    invalid(
        "law",
        format!("{law}: the Riccati equation has no solution (at v_r = {v_r})"),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::{eigenvalues3, sampled_spectral_radius, step_jacobian};

    fn lqr() -> Law {
        Law::Lqr {
            q: Law::LTV_Q,
            r: Law::LTV_R,
        }
    }

    #[test]
    fn ltv_schedule_follows_the_speed() {
        let r = Reference::figure_eight(0.05, 4.0, [0.0, 0.0], [1.0, 1.0], 20.0, 1).unwrap();
        let law = Law::Ltv {
            q: Law::LTV_Q,
            r: Law::LTV_R,
        };
        let k = step_gains(&law, &r).unwrap().unwrap();
        assert_eq!(k.len(), r.steps());
        // Memoised: the same table again.
        assert!(Arc::ptr_eq(&k, &step_gains(&law, &r).unwrap().unwrap()));
        for (i, g) in k.iter().enumerate() {
            assert_eq!(
                *g,
                ltv_gains(r.v[i], r.ts, &Law::LTV_Q, &Law::LTV_R).unwrap()
            );
        }
    }

    /// A long straight line at constant speed: away from the end the finite-horizon gain is the
    /// infinite-horizon one, whose closed loop is stable.
    #[test]
    fn lqr_on_a_line_reaches_the_stationary_gain() {
        let r = Reference::line(0.02, 40.0, [0.0, 0.0], 0.0, 0.5, 1).unwrap();
        let k = step_gains(&lqr(), &r).unwrap().unwrap();
        let (a, b) = open_loop_step(&r, 0);
        let (qm, rm) = bryson(&Law::LTV_Q, &Law::LTV_R);
        let s = riccati::dare(&a, &b, &qm, &rm).unwrap();
        let g = -riccati::gain(&a, &b, &rm, &s).unwrap();
        for (i, x) in g.transpose().iter().enumerate() {
            // Row-major in ours, column-major in nalgebra's iterator over the transpose.
            assert!((k[0][i] - x).abs() < 1e-9, "{i}: {:?} vs {g}", k[0]);
        }
        let j = step_jacobian(&r, &Law::Linear, &k[0], 0).unwrap();
        let rho = eigenvalues3(&j)
            .iter()
            .map(|z| z.norm())
            .fold(0.0, f64::max);
        assert!(rho < 1.0, "{rho}");
    }

    /// The recursion's gains make the sampled loop stable on a figure-eight, and differ from
    /// step to step.
    #[test]
    fn lqr_stabilises_the_sampled_loop() {
        let r = Reference::figure_eight(0.05, 4.0, [0.0, 0.0], [1.0, 1.0], 20.0, 1).unwrap();
        let k = step_gains(&lqr(), &r).unwrap().unwrap();
        assert_ne!(k[0], k[r.steps() / 4]);
        let rho = sampled_spectral_radius(&r, &lqr(), &[0.0; 6], 0).unwrap();
        assert!(rho < 1.0, "{rho}");
    }
}
