//! Method (i): physics tests of the axisymmetric solver.

use flexovesicle::axisym::{self, AxisymOptions, AxisymSolution, Branch};
use flexovesicle::model::{sphere_energy, Confinement, Params, Status};
use std::f64::consts::PI;

fn free(v: f64, e: f64, b: Branch) -> AxisymSolution {
    let p = Params::new(1.0, Some(v), e, Confinement::Free).unwrap();
    let opts = AxisymOptions {
        branch: Some(b),
        ..Default::default()
    };
    axisym::solve(&p, &opts).unwrap().unwrap()
}

fn confined(a: f64, v: f64, e: f64) -> AxisymSolution {
    let p = Params::new(a, Some(v), e, Confinement::Confined).unwrap();
    axisym::solve(&p, &AxisymOptions::default())
        .unwrap()
        .unwrap()
}

/// Seifert, Berndl & Lipowsky, Phys. Rev. A 44, 1182 (1991), Fig. 8 (read off the figure:
/// about 1 %).
#[test]
fn free_vesicles_match_seifert_berndl_lipowsky_1991() {
    for (v, b, f8) in [
        (0.851, Branch::Prolate, 1.285),
        (0.749, Branch::Prolate, 1.507),
        (0.861, Branch::Oblate, 1.305),
        (0.765, Branch::Oblate, 1.537),
    ] {
        let s = free(v, 0.0, b);
        assert_eq!(s.status, Status::Converged, "{b:?} {v}: {}", s.reason);
        let got = s.eval.energy / (8.0 * PI);
        assert!(
            (got - f8).abs() / f8 < 0.01,
            "{b:?} v={v}: F/8π = {got}, figure {f8}"
        );
        assert!(s.eval.hamiltonian_max < 1e-9);
        assert!((s.eval.area - 1.0).abs() < 1e-10 && (s.eval.volume - v).abs() < 1e-10);
    }
}

/// Reduced volume → 1: the free vesicle tends to the sphere, E = E_b + eJ →
/// 8π − (4π/3) e r² (r = 1 for a = 1). The bending excess falls linearly in 1 − v, and the
/// field integral J = ½∫((z·n)² − 1) dA → −4π/3 as the deformation amplitude, ∝ √(1 − v)
/// (the sphere is not stationary for J at fixed area and volume).
#[test]
fn free_vesicle_tends_to_the_sphere() {
    let o = AxisymOptions::default();
    for e in [0.0, 1.0] {
        let s1 = free(0.99, e, Branch::Prolate);
        assert!(s1.status.is_valid(), "{}", s1.reason);
        let s2 = s1.resolve(1.0, 0.995, e, &o).unwrap();
        let s3 = s2.resolve(1.0, 0.998, e, &o).unwrap();
        let s4 = s3.resolve(1.0, 0.999, e, &o).unwrap();
        assert!(
            s3.status.is_valid() && s4.status.is_valid(),
            "{} {}",
            s3.reason,
            s4.reason
        );
        let db = |s: &AxisymSolution| s.eval.bending - 8.0 * PI;
        let dj = |s: &AxisymSolution| s.eval.flexo_integral + 4.0 * PI / 3.0;
        let rb = db(&s3) / db(&s4);
        let rj = dj(&s3) / dj(&s4);
        assert!(
            (rb - 2.0).abs() < 0.15,
            "e={e}: bending excess ratio {rb} (linear in 1-v: 2)"
        );
        assert!(
            (rj - 2f64.sqrt()).abs() < 0.1,
            "e={e}: J excess ratio {rj} (sqrt law: 1.414)"
        );
        let total = s4.eval.energy - sphere_energy(1.0, e);
        assert!(total.abs() < 0.1 + 0.2 * e.abs(), "e={e}: {total}");
        assert!((s4.eval.bending + e * s4.eval.flexo_integral - s4.eval.energy).abs() < 1e-12);
    }
}

fn check_valid_confined(s: &AxisymSolution) {
    assert_eq!(s.status, Status::Converged, "{}", s.reason);
    assert!(
        s.eval.hamiltonian_max <= 1e-9,
        "|H| = {}",
        s.eval.hamiltonian_max
    );
    assert!((s.eval.area - s.params.area).abs() <= 1e-10);
    assert!((s.eval.volume - s.params.volume.unwrap()).abs() <= 1e-10);
    if let Some(f) = s.eval.contact_pressure_min {
        assert!(f >= -1e-8, "pressure {f}");
    }
    if let Some(f) = s.eval.line_force_min {
        assert!(f >= -1e-8, "line force {f}");
    }
    assert!(
        s.eval.wall_force_total <= 1e-8,
        "wall force {}",
        s.eval.wall_force_total
    );
    assert!(s.eval.max_radius <= 1.0 + 1e-9);
    assert!(!s.eval.self_intersecting);
}

/// The true non-adhesive equilibrium at (1.2, 0.8): at e = 0 and e = −1 a stomatocyte
/// touching the wall along its equator (a ring: with p_z = 0 on both free parts the line
/// force has no z component only at t = π/2), lower in energy than every other valid state.
#[test]
fn confined_paper_case_is_a_valid_nonadhesive_equilibrium() {
    for e in [0.0, -1.0] {
        let s = confined(1.2, 0.8, e);
        check_valid_confined(&s);
        assert_eq!(s.topology.name(), "ring");
        assert!((s.eval.contacts[0][0] - PI / 2.0).abs() < 1e-8);
        // energy and force-free checks passed; the single cap is not a valid alternative
        for c in &s.candidates {
            if c.status.is_valid() {
                assert!(c.energy >= s.eval.energy - 1e-9);
            }
        }
    }
}

/// e = ±10: valid equilibria with the contact sets found (e = 10: a south cap and a ring
/// with a free part between them — the paper's "additional detachment"; e = −10: a band
/// across the equator), reactions pushing everywhere.
#[test]
fn strong_fields_have_valid_contact_sets() {
    let s = confined(1.2, 0.8, 10.0);
    check_valid_confined(&s);
    assert_eq!(s.topology.name(), "south-cap+ring");
    let s = confined(1.2, 0.8, -10.0);
    check_valid_confined(&s);
    assert_eq!(s.topology.name(), "band");
    let c = s.eval.contacts[0];
    assert!(c[0] < PI / 2.0 && c[1] > PI / 2.0);
}

/// Envelope identities (docs/conventions.md §1) by central differences with Richardson
/// extrapolation on the same topology at both sides of each difference (ring at e = 0, −1;
/// south-cap+ring at e = 10; band at e = −10; none at e = 1, where the free shape just
/// touches the wall and one side of the difference is marginally outside, so only the
/// identity is checked there).
#[test]
fn envelope_identities_at_the_paper_case() {
    let o = AxisymOptions::default();
    for e in [0.0, -1.0, 1.0, 10.0, -10.0] {
        let s = confined(1.2, 0.8, e);
        check_valid_confined(&s);
        let strict = e != 1.0;
        let (a, v) = (1.2, 0.8);
        let d = |f: &dyn Fn(f64) -> f64, h: f64| {
            let d1 = (f(h) - f(-h)) / (2.0 * h);
            let d2 = (f(h / 2.0) - f(-h / 2.0)) / h;
            (4.0 * d2 - d1) / 3.0
        };
        let energy = |aa: f64, vv: f64, ee: f64| {
            let t = s.resolve(aa, vv, ee, &o).unwrap();
            assert!(t.residual < 1e-10, "{}", t.reason);
            assert!(t.status.is_valid() || !strict, "{}", t.reason);
            assert_eq!(t.topology, s.topology);
            t.eval.energy
        };
        let de = d(&|h| energy(a, v, e + h), 1e-3);
        let da = d(&|h| energy(a + h, v, e), 1e-4);
        let dv = d(&|h| energy(a, v + h, e), 1e-4);
        let rel = |x: f64, y: f64| (x - y).abs() / y.abs().max(1.0);
        assert!(
            rel(de, s.eval.flexo_integral) < 1e-6,
            "dE/de {de} vs {}",
            s.eval.flexo_integral
        );
        assert!(
            rel(da, -4.0 * PI * s.sigma) < 1e-6,
            "dE/da {da} vs {}",
            -4.0 * PI * s.sigma
        );
        assert!(
            rel(dv, -4.0 * PI / 3.0 * s.pressure) < 1e-6,
            "dE/dv {dv} vs {}",
            -4.0 * PI / 3.0 * s.pressure
        );
    }
}

/// Energies converge under tolerance halving (and more): the change falls below 1e-9.
#[test]
fn energy_converges_under_tolerance_refinement() {
    let s = confined(1.2, 0.8, 0.0);
    let mut o = AxisymOptions::default();
    o.newton.ode.rtol = 1e-13;
    o.newton.ode.atol = 1e-13;
    let t = s.resolve(1.2, 0.8, 0.0, &o).unwrap();
    assert!(
        (t.eval.energy - s.eval.energy).abs() < 1e-9,
        "{} vs {}",
        t.eval.energy,
        s.eval.energy
    );
}

/// e > 0 elongates the invagination along z, e < 0 widens it (the paper's observation):
/// the invagination's depth-to-width ratio grows with e.
#[test]
fn field_sign_elongates_or_widens_the_invagination() {
    let s0 = confined(1.2, 0.8, 0.0);
    let aspect = |s: &AxisymSolution| {
        let smp = &s.eval.samples;
        let ztop = smp.iter().map(|q| q.z).fold(f64::MIN, f64::max);
        let zbot = smp.last().unwrap().z;
        // width of the bud: the largest ρ below the neck on the last part of the profile
        let n = smp.len();
        let mut w: f64 = 0.0;
        for q in smp[n / 2..].iter() {
            if q.z < ztop - 0.3 && q.z > zbot {
                w = w.max(q.rho);
            }
        }
        (ztop - zbot) / (2.0 * w)
    };
    let o = AxisymOptions::default();
    let sp = s0.resolve(1.2, 0.8, 0.5, &o).unwrap();
    let sm = s0.resolve(1.2, 0.8, -0.5, &o).unwrap();
    let (a0, ap, am) = (aspect(&s0), aspect(&sp), aspect(&sm));
    assert!(ap > a0 && a0 > am, "aspect e=+0.5 {ap}, 0 {a0}, -0.5 {am}");
}

/// The paper's single-cap model (`ContactMode::Cap`): at e = 0 it exists with α ≈ 70° but
/// the wall would have to pull (f = −(2σ + P) < 0); continued in e by pseudo-arclength the
/// family folds near e ≈ 0.31 (docs/conventions.md §2), beyond which it has no solution.
#[test]
fn paper_single_cap_family_pulls_and_folds() {
    let o = AxisymOptions {
        contact: axisym::ContactMode::Cap,
        ..Default::default()
    };
    let p = Params::new(1.2, Some(0.8), 0.0, Confinement::Confined).unwrap();
    let s = axisym::solve(&p, &o).unwrap().unwrap();
    assert_eq!(s.topology.name(), "south-cap");
    assert!(s.residual < 1e-11);
    assert_eq!(s.status, Status::NegativeReaction);
    assert!((s.eval.contact_pressure_min.unwrap() + 2.0 * s.sigma + s.pressure).abs() < 1e-12);
    assert!(s.eval.contact_pressure_min.unwrap() < 0.0);
    let alpha = s.alpha().unwrap();
    assert!(alpha > 1.0 && alpha < 1.4, "alpha {alpha}");
    // the cap family lies above the true (ring) equilibrium in energy
    let auto = confined(1.2, 0.8, 0.0);
    assert!(s.eval.energy > auto.eval.energy);
    let p = Params::new(1.2, Some(0.8), 0.5, Confinement::Confined).unwrap();
    let s = axisym::solve(&p, &o).unwrap().unwrap();
    assert_eq!(s.status, Status::NoSolutionOnBranch);
    let fold: f64 = s
        .reason
        .split("folds at e = ")
        .nth(1)
        .unwrap()
        .split(':')
        .next()
        .unwrap()
        .trim()
        .parse()
        .unwrap();
    assert!(fold > 0.29 && fold < 0.32, "fold at {fold}");
}

/// Free vesicles at e = 0: the stomatocyte and the oblate (discocyte) branches cross near
/// v ≈ 0.59 (Seifert, Berndl & Lipowsky 1991: the stomatocyte is the ground state below
/// it): stomatocyte lower at v = 0.58, higher at v = 0.60.
#[test]
fn stomatocyte_oblate_transition_near_v_059() {
    let e = |v: f64, b: Branch| {
        let s = free(v, 0.0, b);
        assert!(s.status.is_valid(), "{b:?} {v}: {}", s.reason);
        s.eval.energy
    };
    assert!(e(0.58, Branch::Stomatocyte) < e(0.58, Branch::Oblate));
    assert!(e(0.60, Branch::Stomatocyte) > e(0.60, Branch::Oblate));
}

/// Continuation in e at (1.2, 0.8) through the south pole's touch (e ≈ 1.335): the free
/// shape, translated inside as it grows against the wall (one ring off the equator cannot
/// carry force, so a lone off-equator ring on the path must carry none), meets the wall at the
/// pole and at t ≈ 131° at once, and a south cap opens whose width is
/// exponentially small near the touch. The path passes it, every accepted point is a valid
/// equilibrium, the energy is continuous across the stretch left out (its jump matches
/// ∫ dE/de de with dE/de = ½∫((z·n)² − 1) dA, the envelope identity, by the trapezoid
/// rule), and the state reached at e = 2 is the one that continuation down from e = 10
/// reaches: the same topology and energy to 1e-9.
#[test]
fn continuation_in_e_opens_a_south_cap_at_the_pole_touch() {
    use flexovesicle::axisym::continuation::{self, Param};
    let o = AxisymOptions::default();
    let s0 = confined(1.2, 0.8, 1.2);
    check_valid_confined(&s0);
    let grid: Vec<f64> = (1..=8).map(|i| 1.2 + 0.1 * i as f64).collect();
    let mut seen = Vec::new();
    let c =
        continuation::sweep_observed(&s0, Param::Field, &grid, &o, &mut |i, g| seen.push((i, g)));
    assert!(c.reached, "events: {:?}", c.events);
    // the progress hook saw every grid value in order, with the count done before it
    assert_eq!(
        seen,
        grid.iter().copied().enumerate().collect::<Vec<_>>(),
        "progress calls"
    );
    check_valid_confined(&c.solution);
    assert_eq!(c.solution.topology.name(), "south-cap+ring");
    assert!(
        c.events
            .iter()
            .any(|e| e.to_string().contains("south pole reached the wall")),
        "{:?}",
        c.events
    );
    for q in &c.path {
        // a single ring off the equator cannot carry force (force balance): it is only the
        // free shape touching the wall, within the last 1e-6 of fitting inside
        if q.topology.name() == "ring" && (q.contacts[0][0] - PI / 2.0).abs() > 1e-6 {
            let f = q.line_force_min.unwrap();
            assert!(
                f.abs() <= 1e-8,
                "a lone ring at {}° carrying {f} at e = {}",
                q.contacts[0][0].to_degrees(),
                q.value
            );
        }
        if let Some(f) = q.contact_pressure_min {
            assert!(f >= -1e-8, "pressure {f} at e = {}", q.value);
        }
        if let Some(f) = q.line_force_min {
            assert!(f >= -1e-8, "line force {f} at e = {}", q.value);
        }
    }
    // the largest gap between consecutive points: the stretch left out
    let k = (1..c.path.len())
        .max_by(|&i, &j| {
            let gi = c.path[i].value - c.path[i - 1].value;
            let gj = c.path[j].value - c.path[j - 1].value;
            gi.total_cmp(&gj)
        })
        .unwrap();
    let (l, r) = (&c.path[k - 1], &c.path[k]);
    let de = r.value - l.value;
    let trap = 0.5 * de * (l.flexo_integral + r.flexo_integral);
    assert!(
        (r.energy - l.energy - trap).abs() <= 1e-3 * de.max(1e-3),
        "energy jump {} against ∫dE/de {} over [{}, {}]",
        r.energy - l.energy,
        trap,
        l.value,
        r.value
    );
    let s10 = confined(1.2, 0.8, 10.0);
    let d = continuation::continue_to(&s10, Param::Field, 2.0, &o);
    assert!(d.reached, "{:?}", d.events);
    assert_eq!(d.solution.topology.name(), "south-cap+ring");
    assert!(
        (d.solution.eval.energy - c.solution.eval.energy).abs() <= 1e-9,
        "{} vs {}",
        d.solution.eval.energy,
        c.solution.eval.energy
    );
    // the grid point e = 1.6, a thin cap (α ≈ 0.007 rad) that the sweep interpolates between
    // two states of the cap opening, is the state continued down to it from e = 2
    let at16 = c
        .path
        .iter()
        .find(|q| (q.value - 1.6).abs() < 1e-12)
        .expect("the grid point e = 1.6 on the path");
    let down = continuation::continue_to(&d.solution, Param::Field, 1.6, &o);
    assert!(down.reached, "{:?}", down.events);
    check_valid_confined(&down.solution);
    assert!(
        (down.solution.eval.energy - at16.energy).abs() <= 1e-9,
        "{} vs {}",
        down.solution.eval.energy,
        at16.energy
    );
    let width = |c: &[[f64; 2]]| c[0][1];
    assert!(
        (width(&down.solution.eval.contacts) - width(&at16.contacts)).abs() <= 1e-8,
        "cap {} vs {}",
        width(&down.solution.eval.contacts),
        width(&at16.contacts)
    );
}
