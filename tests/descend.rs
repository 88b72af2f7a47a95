//! From a saddle to a minimum (issue 16, docs/conventions.md §8): the free prolate
//! (1, 0.8) relaxed at e = 0 and then put in a field e = −1 along its axis is a saddle of
//! index 2 (e < 0 favours normals along f: the two tilts of the axis lower the energy);
//! the solve steps along the unstable modes, reaches a minimum whose long axis has turned
//! away from f, and reports every equilibrium it met.

use flexovesicle::pipeline::{self, Detail, FemMethod, Method, Problem, Start};

fn fem(field: f64, start: Option<Start>, descend: bool) -> Problem {
    let mut p = Problem::fem(1.0, Some(0.8), field, 3);
    p.free = true;
    p.method = Method::Fem(FemMethod {
        level: 3,
        start,
        descend,
        ..FemMethod::default()
    });
    p
}

/// The axis of the largest area second moment of the vertex limit points (the prolate's
/// long axis).
fn long_axis(d: &pipeline::FemDetail) -> [f64; 3] {
    let p = flexovesicle::surface::limit_positions(&d.mesh, &d.relaxed.positions);
    let n = p.len() as f64;
    let c = [0, 1, 2].map(|k| p.iter().map(|q| q[k]).sum::<f64>() / n);
    let mut m = nalgebra::Matrix3::<f64>::zeros();
    for q in &p {
        for a in 0..3 {
            for b in 0..3 {
                m[(a, b)] += (q[a] - c[a]) * (q[b] - c[b]);
            }
        }
    }
    let e = nalgebra::SymmetricEigen::new(m);
    let k = e.eigenvalues.imax();
    let v = e.eigenvectors.column(k);
    [v[0], v[1], v[2]]
}

#[test]
fn a_saddle_in_a_field_descends_to_a_turned_minimum() {
    let dir = std::env::temp_dir().join(format!("fv-descend-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let start = pipeline::solve(&fem(0.0, None, true)).unwrap();
    let Detail::Fem(d0) = &start.detail else {
        panic!("a method-(ii) solution")
    };
    assert_eq!(d0.stability_index, Some(0), "the free prolate is a minimum");
    assert_eq!(d0.symmetry.as_ref().unwrap().group, "D∞h");
    let path = dir.join("prolate.off");
    flexovesicle::meshio::save_mesh(&path, &d0.mesh, &d0.relaxed.positions).unwrap();

    // kept at the saddle: index 2, its two lowest eigenvalues negative
    let saddle = pipeline::solve(&fem(-1.0, Some(Start::Mesh(path.clone())), false)).unwrap();
    assert!(saddle.is_valid(), "{}", saddle.reason);
    let Detail::Fem(ds) = &saddle.detail else {
        panic!()
    };
    assert_eq!(ds.stability_index, Some(2), "{:?}", ds.eigenvalues);
    let ev = ds.eigenvalues.as_ref().unwrap();
    assert!(ev[0] < -0.1 && ev[1] < -0.1 && ev[2] > 1.0, "{ev:?}");
    let es = saddle.energy().unwrap();
    assert!(
        long_axis(ds)[2].abs() > 0.99,
        "the saddle keeps its axis along f"
    );

    // stepped off: a valid minimum, lower by far more than the tolerance
    let down = pipeline::solve(&fem(-1.0, Some(Start::Mesh(path)), true)).unwrap();
    assert!(down.is_valid(), "{}", down.reason);
    let Detail::Fem(dd) = &down.detail else {
        panic!()
    };
    assert_eq!(dd.stability_index, Some(0), "{:?}", dd.eigenvalues);
    let e = down.energy().unwrap();
    assert!(e < es - 1.0, "E = {e} against the saddle's {es}");
    let tilt = long_axis(dd)[2].abs();
    assert!(
        tilt < 0.9,
        "the long axis turned away from f: |a·f| = {tilt}"
    );
    // every equilibrium met, lowest first; the answer is the lowest valid one; the saddle
    // is among them with its index
    let eq = &dd.equilibria;
    assert!(eq.len() >= 2, "{eq:?}");
    assert!(eq.windows(2).all(|w| w[0].energy <= w[1].energy));
    let lowest = eq.iter().find(|q| q.valid).unwrap();
    assert_eq!(lowest.energy, e);
    assert!(eq.iter().any(|q| q.origin == "start"
        && q.stability_index == Some(2)
        && (q.energy - es).abs() < 1e-9 * es));
    // the JSON carries the §8 keys
    let js = pipeline::report::json(&down);
    assert_eq!(js["stability_index"], 0);
    assert!(js["symmetry"].is_string());
    assert_eq!(js["equilibria"].as_array().unwrap().len(), eq.len());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Reorientation (issue 16, the paper's footnote): a prolate whose axis is not along the
/// field (e = 1 favours normals ⊥ f, so the prolate along f) turns until its axis and f
/// coincide, and its energy is that of the prolate started along f up to the distortion of
/// the control mesh by the rotation (normal steps; 2.1e-4 relative measured at level 3);
/// the aligned solve itself does not depend on the direction of f (the start is rotated
/// with it) to rounding.
#[test]
fn a_tilted_prolate_turns_to_the_field() {
    let dir = std::env::temp_dir().join(format!("fv-turn-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let start = pipeline::solve(&fem(0.0, None, true)).unwrap();
    let Detail::Fem(d0) = &start.detail else {
        panic!()
    };
    let path = dir.join("prolate.off");
    flexovesicle::meshio::save_mesh(&path, &d0.mesh, &d0.relaxed.positions).unwrap();
    let f = [0.5, 0.0, 0.75f64.sqrt()];
    let with_dir = |start: Option<Start>, dir: [f64; 3]| {
        let mut p = fem(1.0, start, true);
        p.field_dir = dir;
        pipeline::solve(&p).unwrap()
    };
    let turned = with_dir(Some(Start::Mesh(path)), f);
    assert!(turned.is_valid(), "{}", turned.reason);
    let Detail::Fem(dt) = &turned.detail else {
        panic!()
    };
    // the symmetry axis (the vertex limit points' own moments are biased by the mesh's
    // spacing, which the rotation left uneven)
    let sym = dt.symmetry.as_ref().unwrap();
    assert_eq!(sym.group, "D∞h");
    let a = sym.axis.unwrap();
    let cos = (a[0] * f[0] + a[1] * f[1] + a[2] * f[2]).abs();
    assert!(cos > 1f64.to_radians().cos(), "axis {a:?} against f {f:?}");
    let aligned = with_dir(None, f);
    let along_z = with_dir(None, [0.0, 0.0, 1.0]);
    let (et, ea, ez) = (
        turned.energy().unwrap(),
        aligned.energy().unwrap(),
        along_z.energy().unwrap(),
    );
    assert!((ea - ez).abs() < 1e-10 * ez, "{ea} against {ez}");
    assert!(
        et >= ea - 1e-9 && (et - ea) / ea < 5e-4,
        "{et} against {ea}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
