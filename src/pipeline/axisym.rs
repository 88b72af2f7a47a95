//! Method (i) behind the entry point: the options of [`AxisymMethod`] into
//! [`AxisymOptions`], the solution into a [`Solution`].

use super::problem::AxisymMethod;
use super::solution::{Detail, EnergyParts, MethodKind, Reason, Solution, Summary, WallSummary};
use crate::axisym::{self, AxisymOptions, AxisymSolution};
use crate::error::{Error, Result};
use crate::model::{Confinement, Params, Status};

impl AxisymMethod {
    /// The solver options these stand for (the integrator's relative and absolute
    /// tolerance both `rtol`).
    pub fn options(&self) -> AxisymOptions {
        let mut opts = AxisymOptions::default();
        opts.newton.ode.rtol = self.rtol;
        opts.newton.ode.atol = self.rtol;
        opts.contact = self.contact;
        opts.branch = self.branch;
        opts.gap = self.gap;
        opts
    }
}

/// A cold method-(i) solve reports its stages to the observer once it has run this long.
const PROGRESS_AFTER: std::time::Duration = std::time::Duration::from_secs(2);

/// Method (i) at `params`; a search that finds no stationary state is the outcome
/// [`Status::NotFound`].
pub(crate) fn solve(
    params: &Params,
    m: &AxisymMethod,
    observer: &mut dyn super::Observer,
) -> Result<Solution> {
    if params.confinement == Confinement::Confined && m.branch.is_some() {
        return Err(Error::Infeasible(
            "--branch selects a free-vesicle branch; a confined vesicle has none (use --free)"
                .into(),
        ));
    }
    // progress: the stages of a cold solve that begin after PROGRESS_AFTER, with the time
    // into the solve
    let t0 = std::time::Instant::now();
    let mut stage = |what: &str| {
        let t = t0.elapsed();
        if t >= PROGRESS_AFTER {
            observer.stage(&format!("[{:.1} s] {what}", t.as_secs_f64()));
        }
    };
    Ok(
        match axisym::solve_observed(params, &m.options(), &mut stage)? {
            Ok(s) => solution(s),
            Err(nf) => Solution {
                method: MethodKind::Axisym,
                params: *params,
                status: Status::NotFound,
                reason: Reason::NotFound(nf),
                state: None,
                detail: Detail::None,
                timings: Default::default(),
            },
        },
    )
}

/// A method-(i) solution as a [`Solution`].
pub fn solution(s: AxisymSolution) -> Solution {
    let free = s.params.confinement == Confinement::Free;
    let state = Summary {
        energy: EnergyParts {
            total: s.eval.energy,
            bending: s.eval.bending,
            flexo: s.eval.flexo,
        },
        area: s.eval.area,
        volume: s.eval.volume,
        sigma: s.sigma,
        pressure: s.pressure,
        residual: s.residual,
        wall: (!free).then_some(WallSummary {
            pressure_min: s.eval.contact_pressure_min,
            line_force_min: s.eval.line_force_min,
            force_total: s.eval.wall_force_total,
        }),
    };
    Solution {
        method: MethodKind::Axisym,
        params: s.params,
        status: s.status,
        reason: if s.status.is_valid() && s.reason.is_empty() {
            Reason::Converged
        } else {
            Reason::Axisym(s.reason.clone())
        },
        state: Some(state),
        detail: Detail::Axisym(Box::new(s)),
        timings: Default::default(),
    }
}
