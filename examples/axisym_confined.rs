//! Method (i): the confined vesicle of the paper at (a, v) = (1.2, 0.8) in a field e = −1.
//!
//! Run with `cargo run --release --example axisym_confined`.

use flexovesicle::pipeline::{solve, Problem};

fn main() -> Result<(), flexovesicle::Error> {
    let s = solve(&Problem::axisym(1.2, 0.8, -1.0))?;
    println!("status   {:?} {}", s.status, s.reason);
    if let (Some(st), Some(ax)) = (s.state, s.axisym()) {
        println!(
            "energy   {:.10} (bending {:.10}, flexo {:.10})",
            st.energy.total, st.energy.bending, st.energy.flexo
        );
        println!("sigma, P {:.8} {:.8}", st.sigma, st.pressure);
        let deg: Vec<[f64; 2]> = ax
            .eval
            .contacts
            .iter()
            .map(|c| [c[0].to_degrees(), c[1].to_degrees()])
            .collect();
        println!(
            "contacts {} at {deg:.3?} (degrees from the south pole)",
            ax.topology.name()
        );
    }
    Ok(())
}
