//! The linear figures of a gain map: every verdict for many gain rows on one reference.

use super::eigen::spectral_radius;
use super::floquet::{gauss_nodes, monodromy_kernel, FLOQUET_STEPS};
use super::frozen::frozen_kernel;
use super::lanes::{LANES, ROWS};
use super::sampled::{all_step_terms, check_delay, delayed_radius, sampled_kernel};
use crate::control::{Gains, Law};
use crate::error::{all_finite, Result};
use crate::reference::Reference;
use crate::rollout::Config;
use crate::threads::with_threads;
use rayon::prelude::*;

/// One cell of a gain map.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MapCell {
    /// Max over samples of the largest real part of the frozen poles.
    pub frozen_max_real: f64,
    /// As [`super::sampled_spectral_radius`], with the map's delay.
    pub sampled_spectral_radius: f64,
    /// The paper's rule holds at every sample.
    pub paper_ok: bool,
    /// Spectral radius of the monodromy matrix; NaN for a non-periodic reference.
    pub floquet_radius: f64,
}

/// The linear figures for many gain rows on one reference, parallel over rows. What depends on
/// the reference alone (step terms, Gauss-node feedforward) is computed once. `delay_steps`
/// (`d < N`) moves only the sampled loop's verdict (the state augmented with the command FIFO,
/// see [`super::delayed_step_jacobian`]); the frozen poles, the paper's rule and the Floquet
/// multipliers are continuous-time figures without delay.
pub fn linear_map(
    reference: &Reference,
    law: &Law,
    gains: &[Gains],
    delay_steps: usize,
    threads: Option<usize>,
) -> Result<Vec<MapCell>> {
    Config {
        law: *law,
        ..Config::default()
    }
    .validate()?;
    all_finite("gains", gains.as_flattened())?;
    check_delay(reference, delay_steps)?;
    let terms = all_step_terms(reference, law)?;
    let steps = super::step_gains(law, reference)?;
    // The continuous loop needs gains between the samples, which a stepwise law lacks.
    let period = reference.period().filter(|_| !law.is_stepwise());
    let nodes = period.map(|p| gauss_nodes(reference, p, FLOQUET_STEPS));
    let floquet = nodes.as_deref().zip(period);
    // Each pass in items of up to its width of rows, the last padded by repeating its final row.
    fn padded<const W: usize>(ks: &[Gains]) -> [Gains; W] {
        std::array::from_fn(|l| ks[l.min(ks.len() - 1)])
    }
    let frozen = |ks: &[Gains]| frozen_kernel(reference, law, steps.as_deref(), &padded(ks));
    let products = |ks: &[Gains]| {
        let k = padded(ks);
        let floquet = floquet.map_or([f64::NAN; LANES], |(nodes, period)| {
            monodromy_kernel(nodes, period, law, &k).map(|m| spectral_radius(&m))
        });
        let sampled = if delay_steps == 0 {
            sampled_kernel(&terms, law, &k)
        } else {
            k.map(|k| delayed_radius(&terms, law, &k, delay_steps))
        };
        (sampled, floquet)
    };
    let (frozen, products): (Vec<_>, Vec<_>) = with_threads(threads, |par| {
        if par {
            (
                gains.par_chunks(ROWS).map(frozen).collect(),
                gains.par_chunks(LANES).map(products).collect(),
            )
        } else {
            (
                gains.chunks(ROWS).map(frozen).collect(),
                gains.chunks(LANES).map(products).collect(),
            )
        }
    })?;
    Ok((0..gains.len())
        .map(|i| {
            let (f, p) = (&frozen[i / ROWS], &products[i / LANES]);
            let (fl, pl) = (i % ROWS, i % LANES);
            MapCell {
                frozen_max_real: f.0[fl],
                sampled_spectral_radius: p.0[pl],
                paper_ok: f.1[fl],
                floquet_radius: p.1[pl],
            }
        })
        .collect())
}
