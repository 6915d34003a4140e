//! Time parameterisation of a path's knots (SPEC §11): a forward pass under the acceleration limit
//! and a backward pass under the deceleration limit, each capped by every velocity limit at the
//! knots; constant acceleration between knots.

/// Speed and acceleration caps at one knot [m/s], [m/s²].
#[derive(Clone, Copy, Debug)]
pub(crate) struct Caps {
    pub v: f64,
    pub a: f64,
}

/// The time profile: at knot `i`, time `t[i]` and speed `v[i]` (≥ 0); `a[i]` is the constant
/// acceleration from knot `i` to `i + 1`.
#[derive(Clone, Debug)]
pub(crate) struct Profile {
    pub t: Vec<f64>,
    pub v: Vec<f64>,
    pub a: Vec<f64>,
}

/// Forward and backward passes over arc lengths `s` (increasing) with per-knot caps; the
/// acceleration between two knots is capped by the smaller of their caps. Returns the speeds.
pub(crate) fn speeds(s: &[f64], caps: &[Caps], start: f64, end: f64) -> Vec<f64> {
    let n = s.len();
    let mut v: Vec<f64> = caps.iter().map(|c| c.v).collect();
    v[0] = v[0].min(start);
    for i in 1..n {
        let a = caps[i - 1].a.min(caps[i].a);
        let reach = (v[i - 1] * v[i - 1] + 2.0 * a * (s[i] - s[i - 1])).sqrt();
        v[i] = v[i].min(reach);
    }
    v[n - 1] = v[n - 1].min(end);
    for i in (0..n - 1).rev() {
        let a = caps[i].a.min(caps[i + 1].a);
        let reach = (v[i + 1] * v[i + 1] + 2.0 * a * (s[i + 1] - s[i])).sqrt();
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
        let caps = vec![Caps { v: 1.0, a: 0.5 }; s.len()];
        let v = speeds(&s, &caps, 0.0, 0.0);
        let p = integrate(&s, &v);
        assert!(
            (p.t.last().unwrap() - 6.0).abs() < 1e-9,
            "{}",
            p.t.last().unwrap()
        );
        assert!(v[0] == 0.0 && *v.last().unwrap() == 0.0);
    }
}
