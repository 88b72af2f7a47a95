//! Self-contact in method (i) (docs/conventions.md §7, docs/self-contact.md): the gap
//! between distinct parts of the profile as a validity condition, and the coarse
//! discretised minimisation with the gap as an inequality.

use flexovesicle::axisym::{self, AxisymOptions};
use flexovesicle::model::{Confinement, Params, Status};

mod common;
use common::run;

/// (1.2, 0.8, 0), the paper's invagination, is valid with the default gap d = 0.01: its
/// closest facing parts are the two sides of its neck, 2ρ_n ≈ 0.273 apart across the axis.
/// The same state re-solved with d above that is `self_contact` (reason: gap_min and
/// where), and with d just below it valid again.
#[test]
fn the_gap_is_a_validity_condition_of_a_solved_state() {
    let p = Params::new(1.2, Some(0.8), 0.0, Confinement::Confined).unwrap();
    let s = axisym::solve(&p, &AxisymOptions::default())
        .unwrap()
        .unwrap();
    assert_eq!(s.status, Status::Converged, "{}", s.reason);
    let g = s.gap_min().expect("facing parts");
    // validity reads the closest parts within 2d only: none here
    assert!(s.gap.is_none());
    assert_eq!(g.d, 0.01);
    assert!(g.across_axis, "{g:?}");
    assert!((g.gap_min - 0.2734).abs() < 1e-3, "{}", g.gap_min);
    for (d, valid) in [(g.gap_min + 0.01, false), (g.gap_min - 0.01, true)] {
        let o = AxisymOptions {
            gap: d,
            ..Default::default()
        };
        let r = s.resolve(1.2, 0.8, 0.0, &o).unwrap();
        assert!(r.residual < 1e-10);
        if valid {
            assert_eq!(r.status, Status::Converged, "d = {d}: {}", r.reason);
        } else {
            assert_eq!(r.status, Status::SelfContact, "d = {d}");
            assert!(
                r.reason.starts_with("self_contact: ") && r.reason.contains("gap_min = 0.27"),
                "{}",
                r.reason
            );
        }
    }
}

/// `--gap` outside (0, 0.1], or not finite, is refused in one line naming the value and
/// range, exit 2, nothing written; a valid `--gap` is reported as `gap` with `gap_min`.
#[test]
fn a_bad_gap_is_refused_and_a_good_one_reported() {
    let dir = std::env::temp_dir().join(format!("fv-gap-{}", std::process::id()));
    let d = dir.to_str().unwrap();
    for (g, needle) in [
        ("0", "gap = 0"),
        ("-0.01", "gap = -0.01"),
        ("0.5", "(0, 0.1]"),
        ("nan", "finite"),
        ("inf", "finite"),
    ] {
        let (code, out, err) = run(&["axisym", "--gap", g, "--out", d]);
        assert_eq!(code, 2, "{g}: {err}");
        assert!(out.is_empty());
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains(needle), "{g}: {err}");
        assert!(!dir.exists());
    }
    let (code, out, err) = run(&[
        "axisym", "--area", "1.2", "--volume", "0.8", "--gap", "0.02", "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["gap"], 0.02);
    // the neck, across the axis
    assert!(
        (v["gap_min"].as_f64().unwrap() - 0.2734).abs() < 1e-3,
        "{}",
        v["gap_min"]
    );
    assert_eq!(v["gap_min_at"]["across_axis"], true);
    assert!(v["gap_min"].as_f64().unwrap() > 0.02);
    assert_eq!(v["contact_zones"][0]["kind"], "wall");
    assert_eq!(v["self_contact_pairs"], 0);
}

/// (1.5, 0.7, 0): the discrete minimiser of contact-set discovery, without the gap, ends in
/// a profile whose inner sheet passes through the outer one (gap 0); with the gap d = 0.01
/// as an inequality it ends with the inner sheet held at d from the outer: a self-contact
/// zone whose distance is d to the minimiser's tolerance, with pressure ≥ 0 and equal and
/// opposite forces, and no crossing.
#[test]
fn the_discrete_minimiser_holds_distinct_sheets_at_the_gap() {
    use flexovesicle::axisym::gap;
    let p = Params::new(1.5, Some(0.7), 0.0, Confinement::Confined).unwrap();
    let nodes_gap = |dp: &flexovesicle::axisym::discrete::DiscreteProfile| {
        let nodes = dp.nodes();
        let h = dp.length / dp.psi.len() as f64;
        let s: Vec<f64> = (0..nodes.len()).map(|i| i as f64 * h).collect();
        gap::profile_gap(&nodes, &s, 0.01).unwrap().gap_min
    };
    let free = axisym::discovery_profile(&p, 0.7, None);
    assert!(free.converged);
    assert!(nodes_gap(&free) < 1e-12, "{}", nodes_gap(&free));
    let dp = axisym::discovery_profile(&p, 0.7, Some(0.01));
    assert!(dp.converged, "violation {}", dp.violation);
    assert!((nodes_gap(&dp) - 0.01).abs() < 1e-6, "{}", nodes_gap(&dp));
    let zones = dp.self_zones();
    assert!(!zones.is_empty());
    for z in &zones {
        assert!(!z.across_axis);
        assert!(
            (z.gap[0] - 0.01).abs() < 1e-6 && (z.gap[1] - 0.01).abs() < 1e-6,
            "{z:?}"
        );
        assert!(z.pressure[0] > 0.0 && z.force > 0.0, "{z:?}");
        assert!(z.force_total_z.abs() < 1e-12 * z.force.max(1.0), "{z:?}");
        // an inner sheet (far along the profile) against the outer one
        assert!(z.partner_s[0] - z.s[1] > 1.0, "{z:?}");
    }
}

/// The cold solve of (1.4, 0.8, 0) ends with its reason: no valid state found, the
/// discrete minimiser's self-contact state in `discrete_self_contact` (zones of kind "self"
/// at gap d with pressure ≥ 0 beside the wall's), and what shooting on its ring contacts
/// found (a band of self-contact is not a ring topology: `south-cap+self+self'+shell-ring`
/// read off it stalls), exit 1. ((1.5, 0.7, 0), once such a case, is solved on its shell
/// ring: tests/axisym_self_contact.rs.)
#[test]
fn a_case_that_needs_self_contact_says_so() {
    let (code, out, err) = run(&[
        "axisym", "--area", "1.4", "--volume", "0.8", "--field", "0", "--json",
    ]);
    assert_eq!(code, 1, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["status"], "self_contact");
    assert_eq!(v["converged"], false);
    let reason = v["reason"].as_str().unwrap();
    assert!(reason.starts_with("self_contact: "), "{reason}");
    assert!(
        reason.contains("shooting on its ring contacts: 64 segments: "),
        "{reason}"
    );
    let sc = &v["discrete_self_contact"];
    let zones = sc["contact_zones"].as_array().unwrap();
    assert!(zones.iter().any(|z| z["kind"] == "wall"));
    let selfz: Vec<&serde_json::Value> = zones.iter().filter(|z| z["kind"] == "self").collect();
    assert!(!selfz.is_empty());
    for z in selfz {
        assert!((z["gap"][0].as_f64().unwrap() - 0.01).abs() < 1e-6, "{z}");
        assert!(z["pressure"][0].as_f64().unwrap() >= 0.0, "{z}");
    }
    assert!(sc["self_contact_pairs"].as_u64().unwrap() >= 1);
    assert!(sc["self_contact_pressure_min"].as_f64().unwrap() >= 0.0);
    assert!(sc["self_contact_force_total"].as_f64().unwrap() < 1e-9);
}

/// Method (ii) checks a relaxed state for self-contact (docs/conventions.md §7; not yet a
/// constraint of its solve): at (1.2, 0.8, e = −10), level 3, the converged state's closest
/// facing parts (the arms of the neck's fold) are 0.077 apart, so it is valid with the
/// default gap (no facing parts within 2d: `gap_min` null) and `self_contact` (exit 1, the
/// distance in the reason, no stability analysis) with d = 0.1; `--gap` is refused out of
/// range and with the damped baseline.
#[test]
fn relax_checks_a_converged_state_for_self_contact() {
    let args = [
        "relax", "--area", "1.2", "--volume", "0.8", "--field", "-10", "--level", "3", "--json",
    ];
    let (code, out, err) = run(&args);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["status"], "converged");
    assert_eq!(v["gap"], 0.01);
    assert!(v["gap_min"].is_null(), "{}", v["gap_min"]);
    let mut wide = args.to_vec();
    wide.extend(["--gap", "0.1"]);
    let (code, out, err) = run(&wide);
    assert_eq!(code, 1, "{err}");
    let w: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(w["status"], "self_contact");
    let g = w["gap_min"].as_f64().unwrap();
    assert!(g > 0.05 && g < 0.1, "{g}");
    assert!(w["reason"]
        .as_str()
        .unwrap()
        .contains("closer than the gap d = 0.1"));
    assert!(w["lowest_eigenvalues"].is_null());
    // the same shape either way: the check does not change the solve
    assert_eq!(w["energy"], v["energy"]);
    for bad in [["--gap", "0.5"], ["--gap", "0"]] {
        let (code, _, err) = run(&["relax", "--volume", "0.8", bad[0], bad[1]]);
        assert_eq!(code, 2);
        assert!(err.contains("gap") && err.contains("(0, 0.1]"), "{err}");
    }
    let (code, _, err) = run(&[
        "relax", "--method", "damped", "--volume", "0.8", "--gap", "0.02",
    ]);
    assert_eq!(code, 2);
    assert!(
        err.contains("--gap is an option of --method newton"),
        "{err}"
    );
}

/// The check one subdivision finer measures between points of the limit surface: the
/// pairs are found on the twice-subdivided proxy, the distance is that of its points to
/// the other sheet's limit surface. A state of the growth path to (1.5, 0.7, e = 0) held
/// at d by the rows (level 3, an outer sheet curving around the invagination;
/// `tests/data/held_invagination_a1.3535_v0.6812_e0_level3.off`): on the limit surface
/// ≥ d (the rows 0.9999999999996 d, the finer points 1.0009 d), where the proxy's chords
/// measured 0.99922 d and the state was refused. The invagination with a pair between the
/// samples 6 % below d (`invagination_a1.3_v0.7_e10_level3.off`) stays below d on the
/// finer points too.
#[test]
fn the_finer_gap_check_measures_on_the_limit_surface() {
    use flexovesicle::solve::self_contact::{SelfContactOptions, SelfContactSet};
    use flexovesicle::solve::self_term::SelfTerm;
    let gap = 0.01;
    let data = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/");
    let measure = |name: &str| {
        let (mesh, x) = flexovesicle::meshio::load_mesh(format!("{data}{name}")).unwrap();
        let finer = SelfContactSet::new(&mesh, SelfContactOptions::default())
            .unwrap()
            .gap_min(&x, 2.0 * gap)
            .unwrap()
            .expect("a close pair");
        let rows = SelfContactSet::for_solve(&mesh).unwrap();
        let smooth = SelfTerm::smooth_gap_min(&rows, &x, gap, 2.0 * gap).expect("rows");
        (finer, smooth)
    };
    let (finer, smooth) = measure("held_invagination_a1.3535_v0.6812_e0_level3.off");
    assert!(finer >= gap * (1.0 - 1e-6), "{finer}");
    assert!(smooth >= gap * (1.0 - 1e-6), "{smooth}");
    // distances between surface points: here not below the closest pair the rows find
    assert!(finer >= smooth - 1e-12, "{finer} {smooth}");
    let (finer, smooth) = measure("invagination_a1.3_v0.7_e10_level3.off");
    assert!(
        finer < 0.97 * gap && smooth < 0.95 * gap,
        "{finer} {smooth}"
    );
}

/// The state where the growth path to Fig. 4 stalled before the finer collision check
/// (level 3, (1.3, 0.7, e = 67.5), a sharp neck; `tests/data/neck_a1.3_v0.7_e67.5_level3.off`)
/// and its self-contact set.
fn neck() -> (
    flexovesicle::surface::Mesh,
    Vec<[f64; 3]>,
    flexovesicle::solve::self_contact::SelfContactSet,
) {
    use flexovesicle::solve::self_contact::{SelfContactOptions, SelfContactSet};
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/neck_a1.3_v0.7_e67.5_level3.off"
    );
    let (mesh, x) = flexovesicle::meshio::load_mesh(path).unwrap();
    let set = SelfContactSet::new(&mesh, SelfContactOptions::default()).unwrap();
    (mesh, x, set)
}

/// The start check measures on the limit surface too: the state where the growth path to
/// Fig. 4 stops (level 3, (1.3, 0.7, e = 67.5), the sharp neck of the invagination;
/// `tests/data/neck_a1.3_v0.7_e67.5_level3.off`) has proxy chords that meet (a distinct
/// point–triangle pair of the once-subdivided proxy closer than 1e-9) while its limit
/// surface keeps the gap (≥ 0.99 d, the start check's slack; 1.025 d one subdivision
/// finer): accepted as a start with d = 0.01. Measured on the chords it was refused, and
/// the growth path ended in an error ("invalid gap") instead of its status.
#[test]
fn the_start_check_measures_on_the_limit_surface() {
    use flexovesicle::solve::self_contact::check_start;
    let (mesh, x, set) = neck();
    let gap = 0.01;
    let chords = set
        .constraints(&x, gap, 0.0)
        .iter()
        .map(|c| c.distance)
        .fold(f64::INFINITY, f64::min);
    assert!(chords < 1e-9, "{chords}");
    let finer = set.gap_min(&x, 2.0 * gap).unwrap().expect("a close pair");
    assert!(finer >= 0.99 * gap, "{finer}");
    check_start(&mesh, &x, gap).unwrap();
    // a gap the surface does not keep is still refused (the check samples the fine
    // points, the constraint points: the finer points see the neck closer)
    let e = check_start(&mesh, &x, 2.0 * finer).unwrap_err().to_string();
    assert!(e.starts_with("invalid gap"), "{e}");
}

/// A step that closes the sharp neck of the growth path to (1.3, 0.7, e = 100) by 0.3 d:
/// the once-subdivided proxy's chords there meet (closer than 1e-9) while the limit surface
/// keeps 1.025 d, and the step makes them cross. The collision check and the crossing test
/// look one subdivision finer there: the step is allowed (it was cut to half of the chords'
/// distance, α ~ 1e-9, and a state stalled so), its end does not cross itself, and the
/// limit surface stays clear of the other sheet.
#[test]
fn a_neck_the_chords_close_is_checked_one_subdivision_finer() {
    use flexovesicle::surface::intersect::crossing_faces;
    use flexovesicle::surface::{limit_positions, loop_subdivide, self_intersections};
    let (mesh, x, set) = neck();
    let gap = 0.01;
    let c = set
        .constraints(&x, gap, 0.0)
        .into_iter()
        .min_by(|a, b| a.distance.total_cmp(&b.distance))
        .expect("a close pair");
    assert!(c.distance < 1e-9, "{}", c.distance);
    // along ∇c the pair's distance falls at the rate |∇c|²
    let grad = set.gradient(&c);
    let rate: f64 = grad
        .iter()
        .map(|(_, g)| g.iter().map(|v| v * v).sum::<f64>())
        .sum();
    let t = 0.3 * gap / rate;
    let mut dx = vec![[0.0; 3]; x.len()];
    for (i, g) in grad {
        for k in 0..3 {
            dx[i][k] = t * g[k];
        }
    }
    let end: Vec<[f64; 3]> = x
        .iter()
        .zip(&dx)
        .map(|(a, b)| [a[0] + b[0], a[1] + b[1], a[2] + b[2]])
        .collect();
    // the once-subdivided chords cross at the end
    let (fine, fx) = loop_subdivide(&mesh, &end).unwrap();
    let chords = crossing_faces(fine.faces(), &limit_positions(&fine, &fx));
    assert!(!chords.is_empty());
    // the surface does not
    assert!(self_intersections(&mesh, &end).unwrap().is_empty());
    let finer = set.gap_min(&end, 2.0 * gap).unwrap().expect("a close pair");
    assert!(finer > 0.5 * gap, "{finer}");
    let lim = set.max_step(&x, &dx, 0.25 * gap);
    assert!(lim.alpha >= 0.5, "{lim:?}");
    // a step four times as long would close the neck on the limit surface too: the finer
    // check stops it, where the surface still keeps apart
    let far: Vec<[f64; 3]> = dx
        .iter()
        .map(|v| [4.0 * v[0], 4.0 * v[1], 4.0 * v[2]])
        .collect();
    let lim = set.max_step(&x, &far, 0.25 * gap);
    assert!(lim.alpha < 0.9, "{lim:?}");
    let stop: Vec<[f64; 3]> = x
        .iter()
        .zip(&far)
        .map(|(a, b)| {
            [
                a[0] + lim.alpha * b[0],
                a[1] + lim.alpha * b[1],
                a[2] + lim.alpha * b[2],
            ]
        })
        .collect();
    assert!(self_intersections(&mesh, &stop).unwrap().is_empty());
    let kept = set
        .gap_min(&stop, 2.0 * gap)
        .unwrap()
        .expect("a close pair");
    assert!(kept > 0.1 * gap, "{kept}");
}
