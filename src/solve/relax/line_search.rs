//! The backtracking (Armijo) line search of the 3D solver on the merit
//! `m(x) = Φ(x) + Σ_k λ_k c_k(x)` (λ of the contact step; `m = Φ` without contacts):
//! accept `α` when `m(x + αd) ≤ m(x) + 10⁻⁴ α ∇mᵀd`, else halve it (at most 30 times).
//! Near convergence Φ's change is at rounding level: a full step whose predicted decrease
//! is below what Φ can resolve (`|∇mᵀd| ≤ 10⁻¹² |Φ|`) is accepted if `m` rises by at most
//! `10⁻¹³ |m|`. The iterate is split, `x = hi + lo` ([`shifted_split`]).

use crate::solve::augmented::AugmentedLagrangian;

/// `x + α d` for a split iterate `x = hi + lo`: per coordinate `t = lo + α d`, then
/// `(hi', lo') = TwoSum(hi, t)` (Knuth), so `hi' + lo' = hi + t` exactly and `hi'` is the
/// iterate rounded to f64.
pub(super) fn shifted_split(
    hi: &[[f64; 3]],
    lo: &[[f64; 3]],
    d: &[f64],
    alpha: f64,
) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
    let mut h = hi.to_vec();
    let mut l = lo.to_vec();
    for i in 0..hi.len() {
        for c in 0..3 {
            let t = lo[i][c] + alpha * d[3 * i + c];
            let a = hi[i][c];
            let s = a + t;
            let bb = s - a;
            h[i][c] = s;
            l[i][c] = (a - (s - bb)) + (t - bb);
        }
    }
    (h, l)
}

/// An accepted trial point: `(hi, lo, α)`.
pub(super) type Accepted = (Vec<[f64; 3]>, Vec<[f64; 3]>, f64);

/// Backtracks from `alpha` along `d` from the split iterate `(x, x_lo)` with merit value
/// `m0` and slope `gd` (`phi0` = Φ(x)); `merit(x_t, Φ(x_t))` is the merit at a trial
/// point. Returns the accepted point (None after 30 halvings) and whether `α` was halved.
#[allow(clippy::too_many_arguments)]
pub(super) fn backtrack(
    al: &AugmentedLagrangian,
    x: &[[f64; 3]],
    x_lo: &[[f64; 3]],
    d: &[f64],
    mut alpha: f64,
    phi0: f64,
    m0: f64,
    gd: f64,
    merit: impl Fn(&[[f64; 3]], f64) -> f64,
) -> (Option<Accepted>, bool) {
    let tiny = gd.abs() <= 1e-12 * phi0.abs().max(1.0);
    let mut halved = false;
    for _ in 0..30 {
        let (xt, xt_lo) = shifted_split(x, x_lo, d, alpha);
        let phit = al.value_split(&xt, Some(&xt_lo));
        let ok = match phit {
            Ok(p) if p.is_finite() => {
                let mt = merit(&xt, p);
                alpha == 0.0
                    || mt <= m0 + 1e-4 * alpha * gd
                    || (tiny && mt <= m0 + 1e-13 * m0.abs().max(1.0))
            }
            _ => false,
        };
        if !ok && alpha < 1e-3 {
            if let Some(t) = al.self_contact.as_ref() {
                crate::axisym::trace(|| self_contact_jump(t, x, &xt, alpha));
            }
        }
        if ok {
            return (Some((xt, xt_lo, alpha)), halved);
        }
        alpha *= 0.5;
        halved = true;
    }
    (None, halved)
}

/// A trace line on the self-contact term between `x` and the rejected trial point `xt`
/// of a short step: its change and the rows (slot, point, c) that appear or vanish (a row
/// that comes and goes between neighbouring points makes `S` jump and stalls the search).
fn self_contact_jump(
    t: &crate::solve::self_term::SelfTerm,
    x: &[[f64; 3]],
    xt: &[[f64; 3]],
    alpha: f64,
) -> String {
    let (e0, e1) = (t.evaluate(x), t.evaluate(xt));
    let key = |r: &crate::solve::self_term::SelfRow| (r.slot, r.point);
    let diff = |a: &[crate::solve::self_term::SelfRow], b: &[crate::solve::self_term::SelfRow]| {
        a.iter()
            .filter(|r| !b.iter().any(|q| key(q) == key(r)))
            .map(|r| format!("({}, {}, c {:.3e})", r.slot, r.point, r.constraint.value))
            .collect::<Vec<_>>()
            .join(" ")
    };
    format!(
        "line search: rejected α = {alpha:.3e}, ΔS = {:.3e}; rows vanishing [{}], appearing [{}]",
        e1.value - e0.value,
        diff(&e0.rows, &e1.rows),
        diff(&e1.rows, &e0.rows)
    )
}
