//! Time parameterisation of a path's knots (SPEC §11): a forward pass under the acceleration limit
//! and a backward pass under the deceleration limit, each capped by every velocity limit at the
//! knots; constant acceleration between knots.

/// What limits the speed change over one knot interval: the along-path acceleration `a`
/// [m/s²], and a wheel acceleration `wheel` [m/s²] against `|dv/dt|·b + v²·c`, where
/// `b = 1 + max|κ|·L/2` and `c = max|dκ/ds|·L/2` over the interval (a wheel's speed is
/// `v(1 ± κL/2)`, its rate `a(1 ± κL/2) ± v² (dκ/ds) L/2`).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Interval {
    pub a: f64,
    pub wheel: f64,
    pub b: f64,
    pub c: f64,
}

impl Interval {
    /// The largest `v1²` reachable from `v0` over `ds` at constant acceleration within both
    /// limits. With `c > 0` the wheel limit's acceleration `(wheel − v²c)/b` shrinks as `v`
    /// grows; taking it at the end speed `v1` (the largest of the interval when speeding up)
    /// gives `v1² (1 + 2 ds c/b) = v0² + 2 ds wheel/b`, linear in `v1²`.
    fn reach(&self, v0: f64, ds: f64) -> f64 {
        let path = v0 * v0 + 2.0 * self.a * ds;
        let wheel = if self.wheel.is_finite() {
            (v0 * v0 + 2.0 * ds * self.wheel / self.b) / (1.0 + 2.0 * ds * self.c / self.b)
        } else {
            f64::INFINITY
        };
        path.min(wheel).sqrt()
    }
}

/// The time profile: at knot `i`, time `t[i]` and speed `v[i]` (≥ 0); `a[i]` is the constant
/// acceleration from knot `i` to `i + 1`.
#[derive(Clone, Debug)]
pub(crate) struct Profile {
    pub t: Vec<f64>,
    pub v: Vec<f64>,
    pub a: Vec<f64>,
}

/// Forward and backward passes over arc lengths `s` (increasing) with per-knot speed caps `cap`
/// and per-interval acceleration limits (`intervals[i]` from knot `i` to `i + 1`). The caps must
/// keep `v² c ≤ wheel` on both intervals beside a knot (so that a knot can always be left at its
/// speed). Returns the speeds.
pub(crate) fn speeds(
    s: &[f64],
    cap: &[f64],
    intervals: &[Interval],
    start: f64,
    end: f64,
) -> Vec<f64> {
    let n = s.len();
    let mut v = cap.to_vec();
    v[0] = v[0].min(start);
    for i in 1..n {
        let reach = intervals[i - 1].reach(v[i - 1], s[i] - s[i - 1]);
        v[i] = v[i].min(reach);
    }
    v[n - 1] = v[n - 1].min(end);
    for i in (0..n - 1).rev() {
        let reach = intervals[i].reach(v[i + 1], s[i + 1] - s[i]);
        v[i] = v[i].min(reach);
    }
    v
}

/// Times and accelerations for speeds `v` at arc lengths `s`, constant acceleration in between.
pub(crate) fn integrate(s: &[f64], v: &[f64]) -> Profile {
    let n = s.len();
    let mut t = vec![0.0; n];
    let mut a = vec![0.0; n];
    for i in 1..n {
        let ds = s[i] - s[i - 1];
        let (v0, v1) = (v[i - 1], v[i]);
        let (dt, acc) = if ds <= 0.0 {
            (0.0, 0.0)
        } else {
            // dt = 2 ds / (v0 + v1) is exact for constant acceleration and never divides by 0
            // here (v0 + v1 > 0 whenever ds > 0, as a knot past the start is reached moving).
            let dt = 2.0 * ds / (v0 + v1);
            (dt, (v1 - v0) / dt)
        };
        t[i] = t[i - 1] + dt;
        a[i - 1] = acc;
    }
    Profile {
        t,
        v: v.to_vec(),
        a,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trapezoid_on_a_straight_line() {
        // 4 m at v_max = 1, a = 0.5: 2 s up (1 m), 2 m cruise (2 s), 2 s down: 6 s.
        let s: Vec<f64> = (0..=400).map(|k| k as f64 * 0.01).collect();
        let cap = vec![1.0; s.len()];
        let iv = Interval {
            a: 0.5,
            wheel: f64::INFINITY,
            b: 1.0,
            c: 0.0,
        };
        let v = speeds(&s, &cap, &vec![iv; s.len() - 1], 0.0, 0.0);
        let p = integrate(&s, &v);
        assert!(
            (p.t.last().unwrap() - 6.0).abs() < 1e-9,
            "{}",
            p.t.last().unwrap()
        );
        assert!(v[0] == 0.0 && *v.last().unwrap() == 0.0);
    }
}
