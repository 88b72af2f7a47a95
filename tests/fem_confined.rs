//! Method (ii) in the container: the (1.2, 0.8) vesicle against method (i)'s non-adhesive
//! equilibria, the wall forces, exact symmetries and the envelope identities of the
//! discrete solution. Small meshes (levels 2–3) keep this fast; the level-4 numbers are in
//! validation/REPORT.md.

use flexovesicle::axisym::{self, AxisymOptions, AxisymSolution};
use flexovesicle::model::{Confinement, Params, Status};
use flexovesicle::solve::{relax, start, RelaxOptions, RelaxState, Relaxed, Relaxer};
use flexovesicle::surface::{limit_positions, Mesh};
use std::f64::consts::PI;

mod common;

fn params(a: f64, v: f64, e: f64) -> Params {
    Params::new(a, Some(v), e, Confinement::Confined).unwrap()
}

fn axisym_at(p: &Params) -> AxisymSolution {
    let s = axisym::solve(p, &AxisymOptions::default())
        .unwrap()
        .unwrap();
    assert_eq!(s.status, Status::Converged, "{}", s.reason);
    s
}

fn fem(level: usize, p: &Params, ax: &AxisymSolution) -> (Mesh, Relaxed) {
    let (mesh, x0) = start::revolve(level, &ax.eval.samples).unwrap();
    let r = relax(&mesh, &x0, p, &RelaxOptions::default(), None).unwrap();
    (mesh, r)
}

/// Converged, inside the container, every multiplier ≥ 0 and only on the wall.
fn valid(mesh: &Mesh, r: &Relaxed) {
    assert_eq!(r.status, Status::Converged, "{}", r.reason);
    assert!(r.residual <= 1e-8 && r.area_error <= 1e-10 && r.volume_error.unwrap() <= 1e-10);
    let c = r
        .contact
        .as_ref()
        .expect("confined state has a contact report");
    let lim = limit_positions(mesh, &r.positions);
    for (k, p) in lim.iter().enumerate() {
        let rad = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
        assert!(rad <= 1.0 + 1e-9, "vertex {k} outside: {rad}");
        assert!(c.forces[k] >= 0.0, "vertex {k}: the wall pulls");
        if c.forces[k] > 0.0 {
            assert!(
                rad >= 1.0 - 1e-9,
                "vertex {k} feels the wall at |x| = {rad}"
            );
            assert!(c.pressures[k] >= 0.0);
        }
    }
}

fn total_force_ratio(r: &Relaxed) -> f64 {
    let c = r.contact.as_ref().unwrap();
    let t = c.total_force;
    (t[0] * t[0] + t[1] * t[1] + t[2] * t[2]).sqrt() / c.force_sum
}

/// `|Σ F − P ∂V_h/∂t| / Σ λ`: what of the total wall force the volume quadrature's net
/// pressure force does not explain (zero at a stationary point under rigid translations).
fn unexplained_force_ratio(r: &Relaxed) -> f64 {
    let c = r.contact.as_ref().unwrap();
    let (t, v) = (c.total_force, c.volume_force);
    ((t[0] - v[0]).powi(2) + (t[1] - v[1]).powi(2) + (t[2] - v[2]).powi(2)).sqrt() / c.force_sum
}

/// e = 0 and e = −1 (a ring at the equator in method (i)): the FE energy approaches
/// method (i)'s from level 2 to 3, the contact vertices straddle the ring's polar angle,
/// the total wall force is the volume quadrature's net pressure force `P ∂V_h/∂t` (the
/// solver is stationary under rigid translations) and so ≤ 1e-7 of the summed forces,
/// falling with refinement.
#[test]
fn ring_contacts_match_the_axisymmetric_equilibrium() {
    for e in [0.0, -1.0] {
        let p = params(1.2, 0.8, e);
        let ax = axisym_at(&p);
        assert_eq!(ax.eval.contacts.len(), 1, "method (i): one ring");
        let ring = ax.eval.contacts[0][0];
        let mut err = Vec::new();
        let mut balance = Vec::new();
        for level in [2usize, 3] {
            let (mesh, r) = fem(level, &p, &ax);
            valid(&mesh, &r);
            err.push((r.energy - ax.eval.energy).abs() / ax.eval.energy);
            balance.push(total_force_ratio(&r));
            let unexplained = unexplained_force_ratio(&r);
            assert!(
                unexplained <= 1e-9,
                "e = {e}, level {level}: |ΣF − P∂V_h/∂t|/Σλ = {unexplained:.2e}"
            );
            let c = r.contact.as_ref().unwrap();
            assert_eq!(
                c.segments.len(),
                1,
                "e = {e}, level {level}: {:?}",
                c.segments
            );
            let [lo, hi] = c.segments[0];
            let tol = if level == 3 { 0.1 } else { 0.25 };
            assert!(
                lo - tol <= ring && ring <= hi + tol,
                "e = {e}, level {level}: contact [{lo}, {hi}] vs ring at {ring}"
            );
            // The wall force against method (i)'s ring: its λ-weighted mean polar angle
            // (measured 90.000° at levels 2 and 3 for both e; 94° at e = 0 before the rigid
            // translation was a step variable) and, at e = −1, its total inward radial part
            // Σ λ_k |p_k| against the ring's 2π sin θ F (measured +3.8 % at level 3; at
            // e = 0 the ring's line force is small, 0.14, and level 3 is 18 % off).
            let lim = limit_positions(&mesh, &r.positions);
            let (mut radial, mut moment) = (0.0, 0.0);
            for (k, &l) in c.forces.iter().enumerate() {
                radial += l * (lim[k][0].powi(2) + lim[k][1].powi(2) + lim[k][2].powi(2)).sqrt();
                moment += l * flexovesicle::solve::contact::polar_angle(lim[k], p.field_dir);
            }
            let mean_angle = moment / c.force_sum;
            assert!(
                (mean_angle - ring).abs() < 0.5f64.to_radians(),
                "e = {e}, level {level}: mean polar angle {}° vs ring {}°",
                mean_angle.to_degrees(),
                ring.to_degrees()
            );
            if level == 3 && e != 0.0 {
                let lf = ax.eval.line_forces[0];
                let ring_force = lf[1] * 2.0 * PI * lf[0].sin();
                assert!(
                    (radial - ring_force).abs() < 0.1 * ring_force,
                    "e = {e}: radial wall force {radial} vs method (i) {ring_force}"
                );
            }
            if level == 3 {
                assert!(
                    (r.sigma - ax.sigma).abs() < 0.05,
                    "σ {} vs {}",
                    r.sigma,
                    ax.sigma
                );
                assert!(
                    (r.pressure - ax.pressure).abs() < 0.1,
                    "P {} vs {}",
                    r.pressure,
                    ax.pressure
                );
            }
        }
        assert!(err[1] < err[0] && err[1] < 1e-2, "e = {e}: {err:?}");
        assert!(
            balance[1] < balance[0] && balance[0] < 1e-7,
            "e = {e}: |ΣF|/Σλ {balance:?}"
        );
    }
}

/// e = 1: method (i)'s stomatocyte just fits without touching; so does the FE shape.
#[test]
fn contact_free_equilibrium_stays_off_the_wall() {
    let p = params(1.2, 0.8, 1.0);
    let ax = axisym_at(&p);
    assert!(ax.eval.contacts.is_empty());
    let (mesh, r) = fem(3, &p, &ax);
    valid(&mesh, &r);
    let c = r.contact.as_ref().unwrap();
    assert_eq!(c.contact_vertices, 0);
    // zero, not −0 (an empty f64 sum is −0 and was printed as "contact_fraction": -0.0)
    assert!(c.contact_fraction == 0.0 && c.contact_fraction.is_sign_positive());
    assert!((r.energy - ax.eval.energy).abs() / ax.eval.energy < 1e-2);
}

/// Without contact forces the wall does not act and a confined shape is a free one: its
/// translations are zero modes, pinned in the step and left out of the residual as for a
/// free vesicle (unpinned, the weakly shifted Newton steps drifted along their normal
/// traces into the wall at level 6, e = 1). So the e = 1 state converges off the wall with
/// the residual it reports ≤ the tolerance (the same modes in the report as in the step),
/// and a translated start ends at the same energy up to the path dependence of the normal
/// step space (which tangential parametrisation the mesh keeps: 6.5e-6 relative at level
/// 3, within the discretisation error of 8e-3).
#[test]
fn a_contact_free_confined_state_keeps_its_place() {
    let p = params(1.2, 0.8, 1.0);
    let ax = axisym_at(&p);
    let (mesh, x0) = start::revolve(3, &ax.eval.samples).unwrap();
    let opts = RelaxOptions::default();
    let r = relax(&mesh, &x0, &p, &opts, None).unwrap();
    valid(&mesh, &r);
    assert_eq!(r.contact.as_ref().unwrap().contact_vertices, 0);
    // the same start moved by t, still inside the wall
    let t = [2e-3, -1e-3, 1.5e-3];
    let xt: Vec<[f64; 3]> = x0
        .iter()
        .map(|q| [q[0] + t[0], q[1] + t[1], q[2] + t[2]])
        .collect();
    let rt = relax(&mesh, &xt, &p, &opts, None).unwrap();
    valid(&mesh, &rt);
    let rel = (rt.energy - r.energy).abs() / r.energy;
    assert!(
        rel < 1e-4,
        "E {} vs translated start {}",
        r.energy,
        rt.energy
    );
    let disc = (r.energy - ax.eval.energy) / ax.eval.energy;
    assert!(
        disc > 0.0 && rel < 1e-2 * disc,
        "{rel:.2e} against {disc:.2e}"
    );
}

/// The container is a sphere: at e = 0, rotating the start mesh is an exact symmetry of
/// the discrete problem, so E, σ, P and the contact polar angles about the rotated axis
/// agree to solver accuracy.
#[test]
fn rotating_the_start_mesh_changes_nothing_at_zero_field() {
    let p = params(1.2, 0.8, 0.0);
    let ax = axisym_at(&p);
    let (mesh, x0) = start::revolve(2, &ax.eval.samples).unwrap();
    let axis = [0.48, -0.6, 0.64];
    let xr = start::rotate_z_to(&x0, axis);
    // Default steps follow the normals of each iterate: the relaxed state depends a little
    // on the path (tangential drift), and rounding differences between the rotated runs
    // can change it (measured 7e-8 relative; the level-2 discretisation error is 4e-2).
    let pair = |opts: &RelaxOptions| {
        let a = relax(&mesh, &x0, &p, opts, None).unwrap();
        let b = relax(&mesh, &xr, &p, opts, None).unwrap();
        valid(&mesh, &a);
        valid(&mesh, &b);
        (a, b)
    };
    let (a, b) = pair(&RelaxOptions::default());
    assert!(
        (a.energy - b.energy).abs() < 1e-6 * a.energy,
        "{} vs {}",
        a.energy,
        b.energy
    );
    // On a fixed normal graph the problem is one function of the step: the rotated runs
    // agree to solver accuracy.
    let (a, b) = pair(&RelaxOptions {
        fixed_normals: true,
        ..RelaxOptions::default()
    });
    assert!(
        (a.energy - b.energy).abs() < 1e-8 * a.energy,
        "{} vs {}",
        a.energy,
        b.energy
    );
    assert!((a.sigma - b.sigma).abs() < 1e-6 && (a.pressure - b.pressure).abs() < 1e-6);
    let (ca, cb) = (a.contact.unwrap(), b.contact.unwrap());
    assert_eq!(ca.contact_vertices, cb.contact_vertices);
    let lb = limit_positions(&mesh, &b.positions);
    let mut angles_b: Vec<f64> = (0..lb.len())
        .filter(|&k| cb.forces[k] > 0.0)
        .map(|k| flexovesicle::solve::contact::polar_angle(lb[k], axis))
        .collect();
    angles_b.sort_by(|x, y| x.total_cmp(y));
    let (lo, hi) = (angles_b[0], *angles_b.last().unwrap());
    assert!((lo - ca.segments[0][0]).abs() < 1e-6 && (hi - ca.segments[0][1]).abs() < 1e-6);
}

/// Envelope identities of the discrete problem (docs/conventions.md §1): with E*(a, v, e) the
/// stationary energy on the normal graph over the relaxed state r0 (`fixed_normals`: a
/// fixed step space, so E* is a function of the parameters), dE*/da = −4πσ,
/// dE*/dv = −(4π/3)P and dE*/de = ½∫((f·n)² − 1) dA = E_flexo/e, by central differences
/// with h = 2.5e-4 (the contact set the same at both sides). Measured: 7e-8, 1.2e-6 and
/// 2e-10 relative, the first two the O(h²) truncation (1.2e-6 and 4.7e-6 at h = 1e-3). With
/// normals that move with the iterate the relaxed state depends on the path, and the
/// differences agreed only to 6.5e-5 and 2.2e-4.
#[test]
fn envelope_identities_hold_for_the_discrete_solution() {
    let e = -1.0;
    let p = params(1.2, 0.8, e);
    let ax = axisym_at(&p);
    let (mesh, x0) = start::revolve(2, &ax.eval.samples).unwrap();
    let opts = RelaxOptions::default();
    let r0 = relax(&mesh, &x0, &p, &opts, None).unwrap();
    valid(&mesh, &r0);
    let n0 = r0.contact.as_ref().unwrap().contact_vertices;
    let h = 2.5e-4;
    let graph = RelaxOptions {
        fixed_normals: true,
        ..opts.clone()
    };
    let err = common::envelope_errors(&r0, (1.2, 0.8, e), h, |a, v, f| {
        let r = relax(&mesh, &r0.positions, &params(a, v, f), &graph, None).unwrap();
        assert_eq!(r.status, Status::Converged, "{}", r.reason);
        assert_eq!(r.contact.as_ref().unwrap().contact_vertices, n0);
        r.energy
    });
    assert!(
        err[0] <= 5e-6 && err[1] <= 5e-6 && err[2] <= 1e-8,
        "{err:?}"
    );
}

/// The same run on one and on two threads gives the same bits.
#[test]
fn confined_relax_is_independent_of_the_thread_count() {
    let p = params(1.2, 0.8, -1.0);
    let ax = axisym_at(&p);
    let (mesh, x0) = start::revolve(2, &ax.eval.samples).unwrap();
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| relax(&mesh, &x0, &p, &RelaxOptions::default(), None).unwrap())
    };
    let (a, b) = (run(1), run(2));
    assert_eq!(a.energy.to_bits(), b.energy.to_bits());
    assert_eq!(a.sigma.to_bits(), b.sigma.to_bits());
}

/// A start that pokes out of the container is refused with the vertex named.
#[test]
fn a_start_outside_the_container_is_refused() {
    let p = params(1.2, 0.8, 0.0);
    let (mesh, x0) = start::sphere(2, 1.2).unwrap();
    let err = relax(&mesh, &x0, &p, &RelaxOptions::default(), None).unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.contains("leaves the container") && msg.contains("vertex"),
        "{msg}"
    );
}

/// Checkpoints: resuming from the state saved at Newton step 10 ends in the same bits as
/// the uninterrupted run; a state for other parameters is refused.
#[test]
fn resuming_from_a_checkpoint_gives_the_same_result() {
    let p = params(1.2, 0.8, -1.0);
    let ax = axisym_at(&p);
    let (mesh, x0) = start::revolve(2, &ax.eval.samples).unwrap();
    let opts = RelaxOptions {
        checkpoint_every: 5,
        ..Default::default()
    };
    let mut states = Vec::new();
    let mut save = |s: &RelaxState| states.push(s.clone());
    let mut relaxer = Relaxer::new(&mesh).unwrap();
    let full = relaxer
        .relax_with(&x0, &p, &opts, None, None, Some(&mut save))
        .unwrap();
    assert_eq!(full.status, Status::Converged);
    let mid = states
        .iter()
        .find(|s| s.newton == 10)
        .expect("a checkpoint at step 10");
    // through JSON, as the CLI stores it
    let text = serde_json::to_string(mid).unwrap();
    let mid: RelaxState = serde_json::from_str(&text).unwrap();
    let again = Relaxer::new(&mesh)
        .unwrap()
        .relax_with(&x0, &p, &opts, None, Some(&mid), None)
        .unwrap();
    assert_eq!(again.energy.to_bits(), full.energy.to_bits());
    assert_eq!(again.iterations, full.iterations);
    assert!(again
        .positions
        .iter()
        .zip(&full.positions)
        .all(|(a, b)| (0..3).all(|c| a[c].to_bits() == b[c].to_bits())));
    let other = params(1.2, 0.8, 1.0);
    let err = Relaxer::new(&mesh)
        .unwrap()
        .relax_with(&x0, &other, &opts, None, Some(&mid), None)
        .unwrap_err();
    assert!(err.to_string().contains("checkpoint"), "{err}");
}

/// The relaxed confined states are stable: the lowest eigenvalues of the constrained
/// second variation (contacts' tangent space and curvature included) are positive.
#[test]
fn confined_minimisers_are_stable() {
    for e in [-1.0, 1.0] {
        let p = params(1.2, 0.8, e);
        let ax = axisym_at(&p);
        let (mesh, x0) = start::revolve(2, &ax.eval.samples).unwrap();
        let mut relaxer = Relaxer::new(&mesh).unwrap();
        let r = relaxer
            .relax(&x0, &p, &RelaxOptions::default(), None)
            .unwrap();
        valid(&mesh, &r);
        let ev = relaxer.lowest_eigenvalues(&r, &p, 4).unwrap().unwrap();
        assert_eq!(ev.len(), 4);
        // the sparse path (for meshes too large for the dense one) agrees, contacts included
        let es = relaxer
            .lowest_eigenvalues_sparse(&r, &p, 4)
            .unwrap()
            .unwrap();
        for (a, b) in ev.iter().zip(&es) {
            assert!(
                (a - b).abs() <= 1e-7 * a.abs().max(1.0),
                "dense {ev:?} vs sparse {es:?}"
            );
        }
        assert!(
            ev[0] > 0.0 && ev.windows(2).all(|w| w[0] <= w[1]),
            "e = {e}: {ev:?}"
        );
    }
}

/// The normal part of `∇E + σ∇A + P∇V + Σ λ_k ∇c_k` at f64 positions `x`, in the solver's
/// scaled norm `‖·‖_{M⁻¹} A / E_ref` (the rigid rotation's normal trace is negligible on an
/// axisymmetric shape about the field axis).
fn residual_at(mesh: &Mesh, x: &[[f64; 3]], p: &Params, r: &Relaxed) -> f64 {
    use flexovesicle::solve::contact::Wall;
    use flexovesicle::surface::{limit_normals, Discretization, QuadratureSpec};
    use flexovesicle::terms::{energy_gradient, Area, Bending, Flexo, Scaled, Term, Volume};
    let disc = Discretization::new(mesh, &QuadratureSpec::default()).unwrap();
    let fl = Flexo::new(p.field, p.field_dir);
    let sa = Scaled {
        term: &Area,
        factor: r.sigma,
    };
    let sv = Scaled {
        term: &Volume,
        factor: r.pressure,
    };
    let terms: [&dyn Term; 4] = [&Bending, &fl, &sa, &sv];
    let (_, mut g) = energy_gradient(&disc, x, &terms).unwrap();
    let wall = Wall::new(mesh);
    let lam = &r.contact.as_ref().unwrap().forces;
    for (a, b) in g
        .iter_mut()
        .zip(wall.constraint_gradient(&wall.points(x), lam))
    {
        *a += b;
    }
    let n = limit_normals(mesh, x);
    let m = flexovesicle::solve::lumped_areas(&disc, x);
    let area: f64 = m.iter().sum();
    let s: f64 = (0..n.len())
        .map(|i| {
            (g[3 * i] * n[i][0] + g[3 * i + 1] * n[i][1] + g[3 * i + 2] * n[i][2]).powi(2) / m[i]
        })
        .sum();
    s.sqrt() * area / (8.0 * PI + p.field.abs() * area)
}

/// The iterate is kept as f64 positions plus their low parts: at 2562 vertices the solver
/// reaches a residual of 1e-10, while the same state rounded to f64 has a residual several
/// times larger (the control points' f64 resolution ε|x| times the stiffness; about 1e-8
/// at 10242 vertices, where the tolerance could not be met before).
#[test]
fn the_split_iterate_resolves_the_residual_below_f64_rounding() {
    let p = params(1.2, 0.8, -1.0);
    let ax = axisym_at(&p);
    let (mesh, x0) = start::revolve(4, &ax.eval.samples).unwrap();
    let opts = RelaxOptions {
        tolerance: 1e-10,
        ..Default::default()
    };
    let r = relax(&mesh, &x0, &p, &opts, None).unwrap();
    assert_eq!(r.status, Status::Converged, "{}", r.reason);
    assert!(r.residual <= 1e-10);
    let rounded = residual_at(&mesh, &r.positions, &p, &r);
    eprintln!(
        "residual: split iterate {:e}, rounded to f64 {rounded:e}",
        r.residual
    );
    assert!(
        rounded > 2.0 * r.residual,
        "at f64 positions {rounded:e}, split iterate {:e}",
        r.residual
    );
}

/// The contact subproblem by the interior-point method on the solver's own LDLᵀ (the
/// default from 20,000 vertices on) gives the equilibrium that Clarabel's gives: at
/// (1.2, 0.8, e = −1), level 3, a contact band that changes on the way, both
/// valid, the same energy to 1e-8 (relative) and the same contact set size within 2
/// vertices (the active-set iterations may take different paths to it; measured: the same
/// 44 vertices and the same energy to the last digit).
#[test]
fn interior_point_contact_subproblem_matches_clarabel() {
    use flexovesicle::solve::ContactSolver;
    let p = params(1.2, 0.8, -1.0);
    let ax = axisym_at(&p);
    let (mesh, x0) = start::revolve(3, &ax.eval.samples).unwrap();
    let run = |contact_solver| {
        let opts = RelaxOptions {
            contact_solver,
            ..RelaxOptions::default()
        };
        relax(&mesh, &x0, &p, &opts, None).unwrap()
    };
    let (a, b) = (
        run(ContactSolver::Clarabel),
        run(ContactSolver::InteriorPoint),
    );
    valid(&mesh, &a);
    valid(&mesh, &b);
    let rel = (a.energy - b.energy).abs() / a.energy.abs();
    assert!(
        rel <= 1e-8,
        "E = {} (Clarabel) vs {} (IPM)",
        a.energy,
        b.energy
    );
    let (ca, cb) = (
        a.contact.as_ref().unwrap().contact_vertices,
        b.contact.as_ref().unwrap().contact_vertices,
    );
    assert!(ca.abs_diff(cb) <= 2, "{ca} vs {cb} contact vertices");
    assert!(ca >= 30, "a contact band: {ca}");
}

/// The continuation in e with an adaptive step (`Relaxer::relax_in_field`): at (1.2, 0.8,
/// e = −18.5), level 3, method (i)'s neck is narrower than the mesh, so the start is the
/// revolved e = −1 shape. The direct step to −18.5 does not converge; the continuation
/// halves it (−9.75, then −14.125 on the way back to the target) and ends in a converged,
/// stable equilibrium that pushes on the wall everywhere, within 3 % of method (i)'s energy
/// (1.7 % measured: 139.328 against 136.983). Each state on the way is an equilibrium of its
/// own field, so the envelope identity dE*/de = F/e (F the flexoelectric part) holds along
/// the path: the chord slope between the last two states lies between their F/e.
#[test]
fn continuation_in_e_halves_the_step_where_the_direct_one_fails() {
    let p = params(1.2, 0.8, -18.5);
    let ax = axisym_at(&p);
    let st = start::axisym_start(3, &p, &ax).unwrap().unwrap();
    assert_eq!(st.from_field, Some(-1.0), "ratio {}", st.bending_ratio);
    let mut rl = Relaxer::new(&st.mesh).unwrap();
    let o = RelaxOptions::default();
    let fp = rl.relax_in_field(&st.x, &p, -1.0, &o, None, None).unwrap();
    let r = &fp.relaxed;
    assert_eq!(fp.field, -18.5);
    assert_eq!(r.status, Status::Converged, "{}", r.reason);
    assert!(
        r.residual <= 1e-8 && r.area_error <= 1e-10,
        "{} {}",
        r.residual,
        r.area_error
    );
    assert!(
        !fp.failed.is_empty(),
        "the direct step converged: {:?}",
        fp.taken
    );
    assert!(fp.failed.contains(&-18.5));
    assert_eq!(fp.taken[0], -1.0);
    assert!(fp.taken.len() >= 2, "{:?}", fp.taken);
    // the taken fields approach the target monotonically
    assert!(fp.taken.windows(2).all(|w| w[1] < w[0]), "{:?}", fp.taken);
    let rel = (r.energy - ax.eval.energy) / ax.eval.energy;
    assert!(
        rel > 0.0 && rel < 0.03,
        "FE {} against method (i) {}",
        r.energy,
        ax.eval.energy
    );
    let c = r.contact.as_ref().expect("confined");
    assert!(c.contact_vertices > 0 && c.forces.iter().all(|&l| l >= 0.0));
    // envelope identity along the path: the last intermediate state, relaxed again at its
    // own field from the target's state, and the chord slope between the two
    let e1 = *fp.taken.last().unwrap();
    let p1 = params(1.2, 0.8, e1);
    let r1 = rl.relax(&r.positions, &p1, &o, None).unwrap();
    assert_eq!(r1.status, Status::Converged, "{}", r1.reason);
    let chord = (r.energy - r1.energy) / (-18.5 - e1);
    let (d0, d1) = (r1.flexo / e1, r.flexo / -18.5);
    assert!(
        chord >= d0.min(d1) && chord <= d0.max(d1),
        "chord {chord} outside [{d0}, {d1}]"
    );
}

/// A state held by the wall at e = 0 (a disc pressed at two patches, from the growth path
/// to (1.5, 0.7); `tests/data/held_disc_a0.7673_v0.6062_e0_level3.off`, relaxed) whose
/// contact forces have parts along the normal traces q of the three rotations about the
/// centre: its tangential residual is large (the control points are far from their own
/// optimum along the surface), so `qᵀGλ ≠ 0`. The active-set step holds `qᵀu = 0`
/// exactly: relaxed again (from the default penalty and zero multipliers, so the first
/// inner solves move it) it converges, 115 steps, E = 30.72448, 43 contact vertices. With
/// only the stiff pins on q every step near the end drifted by `qᵀGλ/(10³ s)` along them
/// at a constant fall of Φ: 300 steps, residual 2.0e-8, not converged (from the growth
/// path's previous state, 3000 steps at residual 4.5e-8).
#[test]
fn a_held_state_does_not_drift_along_the_rotations() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/held_disc_a0.7673_v0.6062_e0_level3.off"
    );
    let (mesh, x) = flexovesicle::meshio::load_mesh(path).unwrap();
    let p = params(0.7673, 0.6062, 0.0);
    let r = relax(&mesh, &x, &p, &RelaxOptions::default(), None).unwrap();
    valid(&mesh, &r);
    let c = r.contact.as_ref().unwrap();
    assert!(c.contact_vertices >= 10, "{}", c.contact_vertices);
    assert!(r.tangential_residual > 0.1, "{}", r.tangential_residual);
    assert!(r.iterations <= 200, "{} Newton steps", r.iterations);
    eprintln!(
        "E = {:.10}, {} steps, {} contacts, tangential residual {:.3e}",
        r.energy, r.iterations, c.contact_vertices, r.tangential_residual
    );
}
