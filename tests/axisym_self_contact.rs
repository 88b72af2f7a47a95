//! Self-contact in method (i)'s shooting (docs/self-contact.md): an inner sheet resting on
//! the shell inside the wall-held outer sheet ([`ContactKind::ShellRing`]) and two free
//! sheets pressing on each other ([`ContactKind::SelfRing`] and its partner). The geometry
//! of the pair and the shell, the exact Jacobian of the shooting residual on these
//! topologies (Taylor test), and the shell-ring equilibrium at (1.5, 0.7, 0): the gap held
//! exactly, the push ≥ 0, the envelope identities ∂E*/∂a = −4πσ and ∂E*/∂e = J on its
//! branch, below the branch without self-contact.

use flexovesicle::axisym::continuation::{continue_to, Param};
use flexovesicle::axisym::discover;
use flexovesicle::axisym::ode::OdeOptions;
use flexovesicle::axisym::shoot::{self, ContactKind, Facing, Layout, Shell, Targets, Topology};
use flexovesicle::axisym::{self as axi, AxisymOptions, AxisymSolution};
use flexovesicle::model::{Confinement, Params, Status};
use std::f64::consts::PI;

fn params(a: f64, v: f64, e: f64) -> Params {
    Params::new(a, Some(v), e, Confinement::Confined).unwrap()
}

/// The cold solve at (1.5, 0.7, 0) with the default gap.
fn shell_state() -> AxisymSolution {
    axi::solve(&params(1.5, 0.7, 0.0), &AxisymOptions::default())
        .unwrap()
        .unwrap()
}

/// The partner of a ring lies at the gap d along its normal, with the reversed tangent;
/// the shell's ring lies on the sphere of radius 1 − d with the reversed tangent.
#[test]
fn a_pair_faces_across_the_gap_and_the_shell_lies_inside_the_wall() {
    let d = 0.0125;
    for (side, turns) in [(1i8, 0i8), (-1, 1), (1, -1)] {
        let f = Facing::new(side, turns, d);
        let (r1, z1, p1) = (0.4, -0.2, 0.7);
        let [r2, z2, p2] = f.partner(r1, z1, p1);
        assert!(((r2 - r1).hypot(z2 - z1) - d).abs() < 1e-15);
        // the joining line is normal to both tangents
        let (dr, dz) = (r2 - r1, z2 - z1);
        assert!((dr * p1.cos() + dz * p1.sin()).abs() < 1e-15);
        assert!((dr * p2.cos() + dz * p2.sin()).abs() < 1e-15);
        // antiparallel tangents, on the side asked for
        assert!((p2 - p1 - (2 * turns as i32 + 1) as f64 * PI).abs() < 1e-14);
        let nu = [-p1.sin(), p1.cos()];
        assert_eq!((dr * nu[0] + dz * nu[1]).signum(), side as f64);
    }
    let sh = Shell::new(0, d);
    let t = 2.1;
    let [r, z, psi] = sh.point(t);
    assert!((r.hypot(z) - (1.0 - d)).abs() < 1e-15);
    assert!((psi - t - PI).abs() < 1e-15);
    assert!(!ContactKind::ShellRing(sh).is_wall() && ContactKind::Band.is_wall());
    // a pair must close before the next opens, after a wall contact exists
    let pair = |c: Vec<ContactKind>| Topology { contacts: c }.is_well_formed();
    let p = ContactKind::SelfPartner(Facing::new(1, 0, d));
    assert!(pair(vec![ContactKind::SouthCap, ContactKind::SelfRing, p]));
    assert!(!pair(vec![ContactKind::SelfRing, p]));
    assert!(!pair(vec![ContactKind::SouthCap, ContactKind::SelfRing]));
    assert!(!pair(vec![ContactKind::SouthCap, p, ContactKind::SelfRing]));
}

/// Taylor test of the shooting Jacobian (dual numbers through RK45) at θ along a fixed
/// direction δ: ‖R(θ + hδ) − R(θ) − h J δ‖ falls as h² (ratio ≈ 4 per halving), and R has
/// as many rows as unknowns (the system is square).
fn taylor(lay: &Layout, th: &[f64], tg: &Targets) {
    let ode = OdeOptions::default();
    let (r0, jac) = shoot::residual_jacobian(lay, th, tg, &ode).unwrap();
    assert_eq!(r0.len(), lay.n, "{}: not square", lay.topo);
    // a deterministic direction, scaled to the unknowns
    let delta: Vec<f64> = (0..lay.n)
        .map(|i| {
            let u = ((i as f64 + 1.0) * 0.618_033_988_75).fract() - 0.5;
            u * th[i].abs().max(0.1)
        })
        .collect();
    let err = |h: f64| {
        let t: Vec<f64> = (0..=lay.n)
            .map(|i| {
                if i < lay.n {
                    th[i] + h * delta[i]
                } else {
                    th[i]
                }
            })
            .collect();
        let r = shoot::residual(lay, &t, tg, &ode, None).unwrap();
        (0..lay.n)
            .map(|i| {
                let lin: f64 = (0..lay.n).map(|j| jac[(i, j)] * delta[j]).sum();
                (r[i] - r0[i] - h * lin).powi(2)
            })
            .sum::<f64>()
            .sqrt()
    };
    let hs = [1e-3, 5e-4, 2.5e-4];
    let e: Vec<f64> = hs.iter().map(|&h| err(h)).collect();
    for k in 0..2 {
        let ratio = e[k] / e[k + 1];
        assert!(
            (3.5..4.5).contains(&ratio),
            "{}: Taylor remainders {e:?} (ratio {ratio})",
            lay.topo
        );
    }
}

#[test]
fn the_shooting_jacobian_is_exact_on_self_contact_topologies() {
    // the shell ring, at its solved state
    let s = shell_state();
    assert_eq!(s.topology.name(), "south-cap+shell-ring");
    let lay = Layout::new(&s.topology, 0.0);
    let tg = Targets {
        area: 1.5,
        volume: 0.7,
    };
    taylor(&lay, &s.theta, &tg);
    // a free ring pair, at the seed read off the discrete minimiser at (1.4, 0.9, 0)
    let p = params(1.4, 0.9, 0.0);
    let dp = axi::discovery_profile(&p, 0.9, Some(0.01));
    let (topo, th) = discover::seed_self(&dp, 0.01, 0.0).expect("a self-contact seed");
    assert!(
        topo.contacts.contains(&ContactKind::SelfRing),
        "{topo}: no free ring pair"
    );
    let lay = Layout::new(&topo, dp.z0);
    taylor(
        &lay,
        &th,
        &Targets {
            area: 1.4,
            volume: 0.9,
        },
    );
}

/// (1.5, 0.7, 0): the invaginated bud rests on the shell inside the south cap. Method (i)
/// solves it: converged to max |R| ≤ 1e-11 with ℋ = 0, the gap held at d on the samples
/// (graded on the wall around the ring), the ring pushing (F > 0) from inside the cap, and
/// below the state without self-contact that continuation in a from (1.48, 0.7) reaches.
#[test]
fn method_i_solves_the_shell_ring_state_at_1_5_0_7() {
    let s = shell_state();
    assert_eq!(s.status, Status::Converged, "{}", s.reason);
    assert!(s.residual <= 1e-11 && s.eval.hamiltonian_max < 1e-9);
    assert!((s.eval.area - 1.5).abs() < 1e-10 && (s.eval.volume - 0.7).abs() < 1e-10);
    let g = s.gap_min().expect("facing parts");
    assert!((g.gap_min - 0.01).abs() < 1e-9, "{g:?}");
    let rings = &s.eval.self_rings;
    assert_eq!(rings.len(), 1);
    let r = rings[0];
    let t = r.shell_angle.expect("a shell ring");
    assert!(r.force > 0.1, "{r:?}");
    let cap = s.eval.contacts[0];
    assert!(
        cap[0] == 0.0 && t < cap[1] - 0.1,
        "ring at {t}, cap {cap:?}"
    );
    assert!((r.rho.hypot(r.z) - 0.99).abs() < 1e-12);
    // the phase diagram's class: self-contact
    assert_eq!(flexovesicle::sweep::class_of(&s).as_deref(), Some("self"));
    // the branch without self-contact, from (1.48, 0.7)
    let o = AxisymOptions::default();
    let s0 = axi::solve(&params(1.48, 0.7, 0.0), &o).unwrap().unwrap();
    assert_eq!(s0.topology.name(), "south-cap");
    let c = continue_to(&s0, Param::Area, 1.5, &o);
    assert!(c.reached);
    let e_free = c.solution.eval.energy;
    assert!(
        s.eval.energy < e_free - 4.0,
        "{} vs {e_free}",
        s.eval.energy
    );
}

/// The envelope identities on the shell-ring branch (docs/conventions.md §1):
/// dE*/da = −4πσ and dE*/de = J = ½∫((f·n)² − 1) dA, by central differences of states
/// continued on the same topology (Richardson-extrapolated; relative error ≤ 1e-6).
#[test]
fn the_shell_ring_branch_satisfies_the_envelope_identities() {
    let s = shell_state();
    let o = AxisymOptions::default();
    let at = |param: Param, x: f64| {
        let c = continue_to(&s, param, x, &o);
        assert!(c.reached, "{param} = {x}");
        assert_eq!(c.solution.topology, s.topology);
        c.solution
    };
    // central differences at h and h/2, Richardson-extrapolated (error O(h⁴))
    let slope = |param: Param, x0: f64| {
        let d =
            |h: f64| (at(param, x0 + h).eval.energy - at(param, x0 - h).eval.energy) / (2.0 * h);
        (4.0 * d(5e-4) - d(1e-3)) / 3.0
    };
    let de_da = slope(Param::Area, 1.5);
    let want = -4.0 * PI * s.sigma;
    assert!(
        ((de_da - want) / want).abs() < 1e-6,
        "dE/da = {de_da}, −4πσ = {want}"
    );
    let de_de = slope(Param::Field, 0.0);
    let j = s.eval.flexo_integral;
    assert!(((de_de - j) / j).abs() < 1e-6, "dE/de = {de_de}, J = {j}");
}

/// Continuation in a from the shell-ring state at (1.5, 0.7, 0) down to 1.455 passes
/// through the events of self-contact, each located and switched (docs/self-contact.md
/// §4): the neck closes to the gap (a neck ring forms, a ≈ 1.46446), the shell ring's line
/// force reaches zero (released, a ≈ 1.46165); at a = 1.455 the state is valid on
/// `south-cap+neck`: its neck at ρ = d/2 exactly, pushed apart (F > 0), the gap across the
/// axis d, and its Jacobian exact (Taylor). The energy is continuous across the switches
/// (their rings carry no force there).
#[test]
fn continuation_closes_the_neck_and_releases_the_shell_ring() {
    let s = shell_state();
    let o = AxisymOptions::default();
    let c = continue_to(&s, Param::Area, 1.455, &o);
    assert!(
        c.reached,
        "{:?}",
        c.events.iter().map(|e| e.to_string()).collect::<Vec<_>>()
    );
    let ev: Vec<String> = c.events.iter().map(|e| e.to_string()).collect();
    assert!(ev.len() == 2, "{ev:?}");
    assert!(
        ev[0].contains("closed to the gap: neck ring formed"),
        "{ev:?}"
    );
    assert!(ev[1].contains("released (line force < 0)"), "{ev:?}");
    let n = &c.solution;
    assert_eq!(n.topology.name(), "south-cap+neck");
    assert_eq!(n.status, Status::Converged, "{}", n.reason);
    let r = n.eval.self_rings[0];
    assert!(
        r.neck && (r.rho - 0.005).abs() < 1e-15 && r.force > 0.0,
        "{r:?}"
    );
    let g = n.gap_min().expect("the neck faces its mirror image");
    assert!(g.across_axis && (g.gap_min - 0.01).abs() < 1e-9, "{g:?}");
    // the energy is continuous across each switch: the states on both sides of an event
    // (located to 1e-8 in a) differ by the slope −4πσ times their distance in a
    let mut across = 0;
    for w in c.path.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        if (b.value - a.value).abs() < 1e-4 {
            across += 1;
            let slope = -4.0 * PI * 0.5 * (a.sigma + b.sigma);
            let jump = (b.energy - a.energy) - slope * (b.value - a.value);
            assert!(jump.abs() < 1e-7, "energy jump {jump} at a = {}", a.value);
        }
    }
    assert!(across >= 2, "{across} switches seen on the path");
    let lay = Layout::new(&n.topology, 0.0);
    taylor(
        &lay,
        &n.theta,
        &Targets {
            area: 1.455,
            volume: 0.7,
        },
    );
}
