//! Real roots of polynomials of degree ≤ 4 in an interval, in f64, after Yuksel 2022,
//! "High-Performance Polynomial Root Finding for Graphics" (HPG): the roots of the derivative
//! split the interval into pieces where the polynomial is monotonic, and each piece whose ends
//! differ in sign holds exactly one root, found by bisection. The torus's quartic uses it; the
//! kernels run the same scheme in f32 (glsl/common/shapes/poly.glsl).

/// `c[0] + c[1]·x + c[2]·x² + …`, by Horner's rule.
pub fn eval(c: &[f64], x: f64) -> f64 {
    c.iter().rev().fold(0.0, |acc, &k| acc * x + k)
}

fn derivative(c: &[f64]) -> Vec<f64> {
    c.iter()
        .enumerate()
        .skip(1)
        .map(|(i, &k)| i as f64 * k)
        .collect()
}

/// The root of a monotonic piece [lo, hi] whose ends differ in sign, to f64 precision.
fn bisect(c: &[f64], mut lo: f64, mut hi: f64) -> f64 {
    let rising = eval(c, lo) < 0.0;
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if (eval(c, mid) < 0.0) == rising {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The real roots in [lo, hi] of the polynomial with coefficients `c` (lowest degree first),
/// in increasing order. A root where the polynomial only touches zero without changing sign
/// (a tangent) is found only when it is exactly zero at a derivative root.
pub fn roots_in(c: &[f64], lo: f64, hi: f64) -> Vec<f64> {
    let mut c = c.to_vec();
    while c.len() > 1 && c[c.len() - 1] == 0.0 {
        c.pop();
    }
    match c.len() {
        0 | 1 => return Vec::new(),
        2 => {
            let x = -c[0] / c[1];
            return if (lo..=hi).contains(&x) {
                vec![x]
            } else {
                Vec::new()
            };
        }
        _ => {}
    }
    let mut ends = vec![lo];
    ends.extend(roots_in(&derivative(&c), lo, hi));
    ends.push(hi);
    let mut roots: Vec<f64> = Vec::new();
    for pair in ends.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        let (fa, fb) = (eval(&c, a), eval(&c, b));
        let root = if fa == 0.0 {
            Some(a)
        } else if (fa < 0.0) != (fb < 0.0) && fb != 0.0 {
            Some(bisect(&c, a, b))
        } else {
            None
        };
        if let Some(x) = root {
            if roots.last().is_none_or(|&last| x > last) {
                roots.push(x);
            }
        }
    }
    if eval(&c, hi) == 0.0 && roots.last().is_none_or(|&last| hi > last) {
        roots.push(hi);
    }
    roots
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_every_simple_root_of_a_quartic() {
        // (x + 2)(x − 0.5)(x − 1)(x − 3)
        let expand = |roots: &[f64]| {
            let mut c = vec![1.0];
            for r in roots {
                let mut next = vec![0.0; c.len() + 1];
                for (i, k) in c.iter().enumerate() {
                    next[i] -= r * k;
                    next[i + 1] += k;
                }
                c = next;
            }
            c
        };
        let c = expand(&[-2.0, 0.5, 1.0, 3.0]);
        let found = roots_in(&c, -10.0, 10.0);
        assert_eq!(found.len(), 4, "{found:?}");
        for (f, e) in found.iter().zip([-2.0, 0.5, 1.0, 3.0]) {
            assert!((f - e).abs() < 1e-12, "{found:?}");
        }
        assert_eq!(roots_in(&c, 0.0, 2.0).len(), 2);
        assert!(roots_in(&expand(&[]), 0.0, 1.0).is_empty());
        // x² + 1 has none.
        assert!(roots_in(&[1.0, 0.0, 1.0], -5.0, 5.0).is_empty());
    }
}
