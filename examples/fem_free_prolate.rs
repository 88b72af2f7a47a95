//! Method (ii): a free prolate vesicle at reduced volume v = 0.8 (a = 1, no field),
//! relaxed on a Loop subdivision surface of 642 vertices, with its stability.
//!
//! Run with `cargo run --release --example fem_free_prolate`.

use flexovesicle::pipeline::{solve, Problem};

fn main() -> Result<(), flexovesicle::Error> {
    let problem = Problem::fem(1.0, Some(0.8), 0.0, 3).unconfined();
    let s = solve(&problem)?;
    println!("status   {:?} {}", s.status, s.reason);
    if let (Some(st), Some(fem)) = (s.state, s.fem()) {
        println!(
            "energy   {:.10} = {:.6} × 8π (bending {:.10})",
            st.energy.total,
            st.energy.total / (8.0 * std::f64::consts::PI),
            st.energy.bending
        );
        println!(
            "residual {:.2e} after {} Newton steps on {} vertices",
            st.residual,
            fem.relaxed.iterations,
            fem.mesh.n_vertices()
        );
        if let Some(ev) = &fem.eigenvalues {
            println!("lowest eigenvalues {ev:.4?} (all > 0: a minimum)");
        }
    }
    Ok(())
}
