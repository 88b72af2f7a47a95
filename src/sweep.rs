//! Grid sweeps of method (i) over (a, v, e) for phase diagrams (the paper's Fig. 2;
//! docs/conventions.md §9): every grid point started from a solved neighbour by the
//! one-parameter continuation of [`crate::axisym::continuation`], cold solves only where no
//! neighbour is solved, one JSON record per point and branch appended whole, resumable, and
//! split into contiguous shards that merge into the one-process table.
//!
//! **Order.** Points are indexed row-major, `point = (i_e·n_a + i_a)·n_v + i_v`, and solved
//! in boustrophedon order ([`Grid::order`]): v runs forward and backward on alternate rows,
//! a forward and backward on alternate field layers, so consecutive points are always grid
//! neighbours and a contiguous block of that order (a shard, [`Grid::shard`]) continues
//! from point to point as the whole grid does.
//!
//! **Branches.** A point is continued from each of its solved neighbours (the previous point
//! of the order first, at most [`MAX_SOURCES`]); valid states that differ in energy by more
//! than [`SAME_STATE`] (relative) are distinct branches, listed
//! lowest first (`branch` 0 is the one a diagram marks). A point no continuation reaches
//! with a valid state is solved cold (the strategies of [`crate::axisym::solve`]); if that
//! finds no valid state either, its one record carries the status and reason.

use crate::axisym::continuation::{self, Param};
use crate::axisym::{AxisymOptions, AxisymSolution};
use crate::error::{Error, Result};
use crate::model::{Confinement, Params};
use crate::pipeline::{self, Problem};
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;
use std::time::Instant;

/// Most grid points of one sweep (a larger request is refused before any work).
pub const MAX_GRID_POINTS: usize = 1_000_000;

/// Neighbours a point is continued from, at most.
pub const MAX_SOURCES: usize = 2;

/// Relative energy difference below which two valid states at one point are the same
/// branch. Their classes may differ: at e = 0 the wall reaction is uniform and a contact
/// piece of zero reaction has an undetermined width, so a cap and a band of one energy (to
/// 1e-12) are one degenerate family; the first found (continuation before cold) is kept.
pub const SAME_STATE: f64 = 1e-8;

/// One axis of a grid: a name (`a`, `v` or `e`) and its values, ascending or descending.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    /// `a`, `v` or `e`.
    pub name: &'static str,
    /// The values, in the order given.
    pub values: Vec<f64>,
    /// The specification as written (`1.0:1.6:0.05` or `0.8`).
    pub spec: String,
}

impl Axis {
    /// Parses `x` (one value) or `from:to:step` (from, from ± step, ... to, both ends
    /// included; (to − from)/step must be a whole number to 1e-9, step > 0 in either
    /// direction). Values are rounded to 12 decimals (1.15, not 1.1500000000000001).
    pub fn parse(name: &'static str, spec: &str) -> Result<Axis> {
        let num = |s: &str| -> Result<f64> {
            match s.trim().parse::<f64>() {
                Ok(x) if x.is_finite() => Ok(x),
                _ => Err(Error::Infeasible(format!(
                    "--{}: {s:?} is not a finite number (an axis is `x` or `from:to:step`)",
                    long_name(name)
                ))),
            }
        };
        let parts: Vec<&str> = spec.split(':').collect();
        let values = match parts.as_slice() {
            [x] => vec![num(x)?],
            [from, to, step] => {
                let (from, to, step) = (num(from)?, num(to)?, num(step)?);
                if step <= 0.0 {
                    return Err(Error::Infeasible(format!(
                        "--{} {spec}: the step must be > 0 (the direction is from `from` to \
                         `to`)",
                        long_name(name)
                    )));
                }
                let n = (to - from).abs() / step;
                if n > MAX_GRID_POINTS as f64 || (n - n.round()).abs() > 1e-9 * n.max(1.0) {
                    return Err(Error::Infeasible(format!(
                        "--{} {spec}: (to − from)/step = {n} must be a whole number of at most \
                         {MAX_GRID_POINTS}",
                        long_name(name)
                    )));
                }
                let n = n.round() as usize;
                let round = |x: f64| (x * 1e12).round() / 1e12;
                (0..=n)
                    .map(|i| {
                        if n == 0 {
                            from
                        } else {
                            round(from + (to - from) * i as f64 / n as f64)
                        }
                    })
                    .collect()
            }
            _ => {
                return Err(Error::Infeasible(format!(
                    "--{} {spec}: an axis is one value `x` or a range `from:to:step`",
                    long_name(name)
                )))
            }
        };
        Ok(Axis {
            name,
            values,
            spec: spec.trim().to_string(),
        })
    }
}

/// The long option of an axis name (`a` → `area`, `v` → `volume`, else `field`).
pub fn long_name(name: &str) -> &'static str {
    match name {
        "a" => "area",
        "v" => "volume",
        _ => "field",
    }
}

/// A grid over (a, v, e), confined or free.
#[derive(Clone, Debug, PartialEq)]
pub struct Grid {
    /// Reduced areas.
    pub a: Axis,
    /// Reduced volumes.
    pub v: Axis,
    /// Fields.
    pub e: Axis,
    /// No container.
    pub free: bool,
}

/// A grid point: its index, its axis indices and its parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Point {
    /// Row-major index `(i_e·n_a + i_a)·n_v + i_v`.
    pub index: usize,
    /// (i_a, i_v, i_e).
    pub at: [usize; 3],
    /// (a, v, e).
    pub values: [f64; 3],
}

impl Grid {
    /// The grid of three axes; refused when it has more than [`MAX_GRID_POINTS`] points
    /// or a point that is not a valid parameter set (the message names it).
    pub fn new(a: Axis, v: Axis, e: Axis, free: bool) -> Result<Grid> {
        let g = Grid { a, v, e, free };
        let n = g.a.values.len() * g.v.values.len() * g.e.values.len();
        if n > MAX_GRID_POINTS {
            return Err(Error::Infeasible(format!(
                "the grid has {n} points, more than {MAX_GRID_POINTS}"
            )));
        }
        for p in g.points() {
            g.params(&p)?;
        }
        Ok(g)
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.a.values.len() * self.v.values.len() * self.e.values.len()
    }

    /// True for a grid without points (never: every axis has a value).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The point of axis indices (i_a, i_v, i_e).
    pub fn point(&self, at: [usize; 3]) -> Point {
        let (na, nv) = (self.a.values.len(), self.v.values.len());
        Point {
            index: (at[2] * na + at[0]) * nv + at[1],
            at,
            values: [
                self.a.values[at[0]],
                self.v.values[at[1]],
                self.e.values[at[2]],
            ],
        }
    }

    /// All points by index.
    pub fn points(&self) -> Vec<Point> {
        let (na, nv, ne) = (
            self.a.values.len(),
            self.v.values.len(),
            self.e.values.len(),
        );
        let mut out = Vec::with_capacity(self.len());
        for ie in 0..ne {
            for ia in 0..na {
                for iv in 0..nv {
                    out.push(self.point([ia, iv, ie]));
                }
            }
        }
        out
    }

    /// The solving order: boustrophedon over v (fastest), a, e, so that consecutive points
    /// are grid neighbours.
    pub fn order(&self) -> Vec<Point> {
        let (na, nv, ne) = (
            self.a.values.len(),
            self.v.values.len(),
            self.e.values.len(),
        );
        let mut out = Vec::with_capacity(self.len());
        let mut row = 0usize;
        for ie in 0..ne {
            for k in 0..na {
                let ia = if ie % 2 == 0 { k } else { na - 1 - k };
                for j in 0..nv {
                    let iv = if row % 2 == 0 { j } else { nv - 1 - j };
                    out.push(self.point([ia, iv, ie]));
                }
                row += 1;
            }
        }
        out
    }

    /// Shard k of n (1-based): the k-th of n contiguous blocks of [`Grid::order`], their
    /// sizes differing by at most one.
    pub fn shard(&self, k: usize, n: usize) -> Vec<Point> {
        let order = self.order();
        let len = order.len();
        let lo = (k - 1) * len / n;
        let hi = k * len / n;
        order[lo..hi].to_vec()
    }

    /// The grid neighbours of `p` (one axis index ±1) with the parameter they differ in.
    pub fn neighbours(&self, p: &Point) -> Vec<(Point, Param)> {
        let dims = [
            self.a.values.len(),
            self.v.values.len(),
            self.e.values.len(),
        ];
        let params = [Param::Area, Param::Volume, Param::Field];
        let mut out = Vec::new();
        for d in 0..3 {
            for up in [false, true] {
                let mut at = p.at;
                if up {
                    if at[d] + 1 >= dims[d] {
                        continue;
                    }
                    at[d] += 1;
                } else {
                    if at[d] == 0 {
                        continue;
                    }
                    at[d] -= 1;
                }
                out.push((self.point(at), params[d]));
            }
        }
        out
    }

    /// The parameters of a point.
    pub fn params(&self, p: &Point) -> Result<Params> {
        let conf = if self.free {
            Confinement::Free
        } else {
            Confinement::Confined
        };
        Params::new(p.values[0], Some(p.values[1]), p.values[2], conf)
    }

    /// The signature every record carries (`sweep_grid`): a resumed or merged file must
    /// have been written for the same grid.
    pub fn signature(&self) -> String {
        format!(
            "a={};v={};e={};{}",
            self.a.spec,
            self.v.spec,
            self.e.spec,
            if self.free { "free" } else { "confined" }
        )
    }
}

/// Polar angle (rad) within which a contact interval's edge counts as at the pole: 0.01,
/// a hole in the contact of the radius of the bilayer thickness d. Near the pole a band's
/// inner edge is exponentially sensitive to the parameters and carries a vanishing line
/// force: at (1.2, 0.85, 0) a cold solve ends on a band from 3.3e-4 rad (line force
/// 3.5e-5) and continuation on one from 9.6e-5 (1.0e-5), both with the cap's energy to
/// 1e-14; at (1.1, 0.9, 0) continuation carries one from 4e-7.
pub const POLE: f64 = 0.01;

/// Line force below which a ring is a touch (class `free`): at (1.25, 0.75, 0) the cold
/// solve finds a ring with F = 2e-12 and continuation the same state (to 1e-11 in E) as
/// a free one tangent to the wall.
pub const TOUCH: f64 = 1e-8;

/// The phase-diagram class of a state (docs/conventions.md §9): `free` without contact,
/// else the kinds of its contact intervals in the order cap, band, ring joined by `+`
/// (`cap+ring`) — a cap an interval reaching a pole (within [`POLE`]), a ring one of zero
/// width, a band any other; a ring of line force below [`TOUCH`] does not count — and
/// `self` for self-contact (a state that needs it, status `self_contact`, or a valid one
/// on self-contact rings: shell rings, necks, ring pairs); None for a state that is not
/// valid.
pub fn class_of(s: &AxisymSolution) -> Option<String> {
    if s.status == crate::model::Status::SelfContact
        || (s.status.is_valid() && s.topology.has_self_contact())
    {
        return Some("self".into());
    }
    if !s.status.is_valid() {
        return None;
    }
    // a ring carrying no line force (below TOUCH) is a touch, not a contact
    let touch = |x: &[f64; 2]| {
        x[0] == x[1]
            && s.eval
                .line_forces
                .iter()
                .any(|f| f[0] == x[0] && f[1].abs() < TOUCH)
    };
    let c: Vec<[f64; 2]> = s
        .eval
        .contacts
        .iter()
        .copied()
        .filter(|x| !touch(x))
        .collect();
    if c.is_empty() {
        return Some("free".into());
    }
    let pi = std::f64::consts::PI;
    let cap = |x: &[f64; 2]| x[0] < POLE || x[1] > pi - POLE;
    let ring = |x: &[f64; 2]| !cap(x) && x[0] == x[1];
    let mut parts = Vec::new();
    if c.iter().any(cap) {
        parts.push("cap");
    }
    if c.iter().any(|x| !cap(x) && !ring(x)) {
        parts.push("band");
    }
    if c.iter().any(ring) {
        parts.push("ring");
    }
    Some(parts.join("+"))
}

/// Where a state came from: a neighbour's index, or a cold solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Source {
    /// Continued from this point.
    Neighbour(usize),
    /// Solved cold.
    Cold,
}

/// The outcome at one point: its valid branches lowest first (with their sources), or the
/// cold solve's failure.
pub struct PointResult {
    /// The point.
    pub point: Point,
    /// Valid states, lowest energy first.
    pub branches: Vec<(AxisymSolution, Source)>,
    /// Without a valid state: the cold solve's solution (its status and reason).
    pub failure: Option<pipeline::Solution>,
    /// Wall time of the point (s).
    pub seconds: f64,
}

/// Solves one point: continued from each solved neighbour in `sources` (at most
/// [`MAX_SOURCES`], in the order given), cold where none reaches a valid state — or
/// always with `cold_check`, so that a lower branch continuation does not reach is found
/// too.
pub fn solve_point(
    grid: &Grid,
    point: &Point,
    sources: &[(Point, Param, &AxisymSolution)],
    opts: &AxisymOptions,
    cold_check: bool,
) -> Result<PointResult> {
    let t0 = Instant::now();
    let mut found: Vec<(AxisymSolution, Source)> = Vec::new();
    for (q, param, s) in sources.iter().take(MAX_SOURCES) {
        let target = match param {
            Param::Area => point.values[0],
            Param::Volume => point.values[1],
            _ => point.values[2],
        };
        let c = continuation::continue_to(s, *param, target, opts);
        if c.reached && c.solution.status.is_valid() {
            found.push((c.solution, Source::Neighbour(q.index)));
        }
    }
    let mut failure = None;
    if found.is_empty() || cold_check {
        let params = grid.params(point)?;
        let problem = Problem {
            free: grid.free,
            ..Problem::axisym(params.area, params.volume.unwrap_or(1.0), params.field)
        };
        let sol = pipeline::solve(&problem)?;
        match sol.axisym().filter(|s| s.status.is_valid()) {
            Some(s) => found.push((s.clone(), Source::Cold)),
            None if found.is_empty() => failure = Some(sol),
            None => {}
        }
    }
    // distinct branches, lowest first
    found.sort_by(|x, y| x.0.eval.energy.total_cmp(&y.0.eval.energy));
    let mut branches: Vec<(AxisymSolution, Source)> = Vec::new();
    for (s, src) in found {
        let same = branches.iter().any(|(b, _)| {
            (b.eval.energy - s.eval.energy).abs() <= SAME_STATE * b.eval.energy.abs().max(1.0)
        });
        if !same {
            branches.push((s, src));
        }
    }
    Ok(PointResult {
        point: *point,
        branches,
        failure,
        seconds: t0.elapsed().as_secs_f64(),
    })
}

/// Physical units for the records (issue 17; the paper's discussion): σ in κ/R², P in
/// κ/R³ converted with a container radius R and bending rigidity κ, and a flag for
/// tensions above a rupture tension.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Units {
    /// Container radius R (m); default 0.5 µm.
    pub radius: f64,
    /// Bending rigidity κ (J); default 20 k_BT at 298.15 K (8.23e-20 J).
    pub kappa: f64,
    /// Rupture tension (N/m); default 5 mN/m (a fluid phospholipid bilayer).
    pub rupture: f64,
}

/// k_BT at 298.15 K (J).
pub const KBT_298: f64 = 1.380649e-23 * 298.15;

impl Default for Units {
    fn default() -> Self {
        Units {
            radius: 0.5e-6,
            kappa: 20.0 * KBT_298,
            rupture: 5e-3,
        }
    }
}

impl Units {
    /// The keys `sigma_mn_per_m` (σ κ/R² in mN/m), `pressure_pa` (P κ/R³ in Pa),
    /// `rupture_risk` (|σ| κ/R² above the rupture tension; the magnitude, whatever the
    /// sign convention of the multiplier) and `units` (R in µm, κ in k_BT, rupture in
    /// mN/m) on a record with `sigma` and `pressure`.
    pub fn annotate(&self, v: &mut Value) {
        let (Some(sigma), Some(p)) = (v["sigma"].as_f64(), v["pressure"].as_f64()) else {
            return;
        };
        let tension = sigma * self.kappa / (self.radius * self.radius);
        v["sigma_mn_per_m"] = json!(tension * 1e3);
        v["pressure_pa"] = json!(p * self.kappa / self.radius.powi(3));
        v["rupture_risk"] = json!(tension.abs() > self.rupture);
        v["units"] = json!({
            "radius_um": self.radius * 1e6,
            "kappa_kt": self.kappa / KBT_298,
            "rupture_mn_per_m": self.rupture * 1e3,
        });
    }
}

/// The options of a sweep run.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SweepOptions {
    /// Solve every point cold as well as by continuation ([`solve_point`]).
    pub cold_check: bool,
    /// Method (ii) at the points of a sub-grid as well ([`FemSweep`]).
    pub fem: Option<FemSweep>,
    /// Physical units of the records.
    pub units: Units,
}

/// Method (ii) at chosen points of a grid sweep (docs/conventions.md §9): at level `level`,
/// on the points whose grid indices in a and v are multiples of `every`, started from the
/// revolved method-(i) state of the point with the pipeline's descent from saddles, so
/// that a non-axisymmetric state below the axisymmetric one is found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FemSweep {
    /// Mesh level (1..=5).
    pub level: usize,
    /// Sub-grid spacing in grid steps (≥ 1).
    pub every: usize,
}

impl FemSweep {
    /// Largest level of a sweep's method (ii).
    pub const MAX_LEVEL: usize = 5;

    /// Whether method (ii) runs at `p`.
    pub fn chosen(&self, p: &Point) -> bool {
        p.at[0] % self.every == 0 && p.at[1] % self.every == 0
    }
}

/// True for a point group with a rotation axis of infinite order (C∞v, D∞h, C∞, D∞) or
/// the sphere's Kh: an axisymmetric shape.
pub fn axisymmetric_group(group: &str) -> bool {
    group.contains('∞') || group == "Kh"
}

/// Method (ii) at `p` ([`FemSweep`]) as a record after the point's method-(i) `lines`: the
/// §5 keys of the solve (`method` "fem"), `from` "axisym" (started from the revolved
/// method-(i) branch 0 of the point, [`pipeline::solve_fem_from`]) or, where method (i) has
/// no valid state, "continue" (method (ii)'s
/// growth path from method (i) at e = 0, `--init continue`), `class` "nonaxisymmetric" for a valid state without a
/// rotation axis of infinite order, `self` for an axisymmetric one with self-contact rows
/// pressed, else the class of the method-(i) branch 0 (the same state, to the FE error;
/// null after a growth path), null when not valid. After a growth path the gap is a
/// constraint (`--self-contact`), and a valid state is the point's only one (branch 0). A non-axisymmetric state is the point's lowest (the
/// pipeline returns the lowest valid equilibrium it met, the axisymmetric one among them):
/// it becomes branch 0, else the record is the last. `branch` and `branches` renumbered.
fn add_fem_record(
    grid: &Grid,
    r: &PointResult,
    fem: &FemSweep,
    units: &Units,
    lines: &mut Vec<Value>,
) {
    let t0 = Instant::now();
    let p = &r.point;
    // without a valid method-(i) state (a `self` class is not valid): method (ii) by its
    // growth path
    let grow = r.branches.is_empty();
    let solved = grid
        .params(p)
        .and_then(|params| fem_solve(grid.free, &params, fem, r.branches.first().map(|b| &b.0)));
    let mut v = match &solved {
        Ok(sol) => pipeline::report::json(sol),
        Err(e) => json!({
            "method": "fem",
            "status": "numerical_error",
            "reason": e.to_string(),
            "level": fem.level,
        }),
    };
    let valid = solved.as_ref().is_ok_and(|s| s.is_valid());
    let nonaxisymmetric = valid
        && v["symmetry"]
            .as_str()
            .is_some_and(|g| !axisymmetric_group(g));
    let pressed = v["self_contact_pairs"].as_u64().is_some_and(|n| n > 0);
    let class = if nonaxisymmetric {
        json!("nonaxisymmetric")
    } else if valid && pressed {
        json!("self")
    } else if valid && !grow {
        lines.first().map_or(Value::Null, |l| l["class"].clone())
    } else {
        Value::Null
    };
    if let Some(o) = v.as_object_mut() {
        o.remove("timings");
    }
    v["point"] = json!(p.index);
    v["grid_index"] = json!(p.at);
    v["from"] = json!(if grow { "continue" } else { "axisym" });
    v["class"] = class;
    v["time_s"] = json!(t0.elapsed().as_secs_f64());
    v["sweep_grid"] = json!(grid.signature());
    units.annotate(&mut v);
    if nonaxisymmetric || (grow && valid) {
        lines.insert(0, v);
    } else {
        lines.push(v);
    }
    let n = lines.len();
    for (i, l) in lines.iter_mut().enumerate() {
        l["branch"] = json!(i);
        l["branches"] = json!(n);
    }
}

/// Method (ii) at `params` as a sweep runs it ([`FemSweep`]): from the revolved method-(i)
/// state `axis` where there is one, else by the growth path of `--init continue` with the
/// gap as a constraint.
fn fem_solve(
    free: bool,
    params: &Params,
    fem: &FemSweep,
    axis: Option<&AxisymSolution>,
) -> Result<pipeline::Solution> {
    let mut problem = Problem {
        free,
        ..Problem::fem(params.area, params.volume, params.field, fem.level)
    };
    match (axis, &mut problem.method) {
        // from the branch the continuation found
        (Some(s), _) => pipeline::solve_fem_from(&problem, s),
        // where an invagination grows, with the gap as a constraint
        (None, pipeline::Method::Fem(m)) => {
            m.start = Some(pipeline::Start::Continue);
            m.newton.self_contact_gap = Some(m.gap);
            pipeline::solve(&problem)
        }
        (None, _) => pipeline::solve(&problem),
    }
}

/// Whether a method-(ii) solution is valid and has no rotation axis of infinite order
/// (None: not valid).
fn nonaxisymmetric(sol: &pipeline::Solution) -> Option<bool> {
    if !sol.is_valid() {
        return None;
    }
    let v = pipeline::report::json(sol);
    Some(
        v["symmetry"]
            .as_str()
            .is_some_and(|g| !axisymmetric_group(g)),
    )
}

/// The symmetry-breaking boundaries of a sweep with method (ii) ([`FemSweep`]): between
/// neighbours of its sub-grid (`every` grid steps apart in a or v) whose method-(ii)
/// records (in `table`, the records of each point) are valid, one `nonaxisymmetric` and one
/// not, bisected along their grid line until the bracket is shorter than `tol`: at each
/// midpoint method (ii) as at a grid point ([`fem_solve`]), from the lowest valid method-(i)
/// state continued there from the bracket's ends (`states`, then the midpoints'), else by
/// the growth path. A midpoint without a valid method-(ii) state stops the bisection
/// (`resolved` false). `method` "fem" in each point.
pub fn fem_boundaries(
    grid: &Grid,
    table: &BTreeMap<usize, Vec<Value>>,
    states: &BTreeMap<usize, AxisymSolution>,
    fem: &FemSweep,
    opts: &AxisymOptions,
    tol: f64,
    progress: &mut dyn FnMut(usize, usize),
) -> Vec<BoundaryPoint> {
    let side = |p: &Point| -> Option<bool> {
        let line = table.get(&p.index)?.iter().find(|l| l["method"] == "fem")?;
        let valid = line["status"] == "converged";
        valid.then(|| line["class"] == "nonaxisymmetric")
    };
    let pts = grid.points();
    let mut pairs = Vec::new();
    for p in pts.iter().filter(|p| fem.chosen(p)) {
        for q in pts.iter().filter(|q| fem.chosen(q) && q.index > p.index) {
            let da = q.at[0].abs_diff(p.at[0]);
            let dv = q.at[1].abs_diff(p.at[1]);
            let param = match (da, dv, q.at[2] == p.at[2]) {
                (k, 0, true) if k == fem.every => Param::Area,
                (0, k, true) if k == fem.every => Param::Volume,
                _ => continue,
            };
            if let (Some(sp), Some(sq)) = (side(p), side(q)) {
                if sp != sq {
                    pairs.push((*p, *q, param, sp));
                }
            }
        }
    }
    let label = |nonaxi: bool| {
        if nonaxi {
            "nonaxisymmetric".to_string()
        } else {
            "axisymmetric".to_string()
        }
    };
    let mut out = Vec::new();
    let n = pairs.len();
    for (k, (p, q, param, side_lo)) in pairs.into_iter().enumerate() {
        progress(k, n);
        let d = if param == Param::Area { 0 } else { 1 };
        let (mut lo, mut hi) = (p.values[d], q.values[d]);
        let (mut s_lo, mut s_hi) = (states.get(&p.index).cloned(), states.get(&q.index).cloned());
        let mut resolved = true;
        while (hi - lo).abs() > tol {
            let mid = 0.5 * (lo + hi);
            let mut at = p.values;
            at[d] = mid;
            let from: Vec<&AxisymSolution> = s_lo.iter().chain(s_hi.iter()).collect();
            let axis = lowest_at(&from, param, mid, opts);
            let nonaxi = Params::new(
                at[0],
                Some(at[1]),
                at[2],
                if grid.free {
                    Confinement::Free
                } else {
                    Confinement::Confined
                },
            )
            .and_then(|params| fem_solve(grid.free, &params, fem, axis.as_ref()))
            .ok()
            .and_then(|sol| nonaxisymmetric(&sol));
            match nonaxi {
                None => {
                    resolved = false;
                    break;
                }
                Some(c) if c == side_lo => {
                    lo = mid;
                    s_lo = axis.or(s_lo);
                }
                Some(_) => {
                    hi = mid;
                    s_hi = axis.or(s_hi);
                }
            }
        }
        out.push(BoundaryPoint::at(
            &p,
            d,
            [lo, hi],
            [label(side_lo), label(!side_lo)],
            resolved,
            "fem",
        ));
    }
    out
}

/// The JSON lines of a point (docs/conventions.md §9): one per branch (or one for a point
/// without a valid state), each the §5 keys of the state plus `point`, `grid_index`
/// ([i_a, i_v, i_e]), `from` (a neighbour's index or "cold"), `branch` (0 lowest; a free
/// vesicle's branch label moves to `free_branch`), `branches`, `class`, `time_s` (the
/// point's wall time) and `sweep_grid`, and the physical values of [`Units::annotate`];
/// `timings` and `candidates` are left out.
pub fn records(grid: &Grid, r: &PointResult, units: &Units) -> Vec<Value> {
    let base = |mut v: Value, from: Value, branch: usize, class: Option<String>| {
        if let Some(o) = v.as_object_mut() {
            o.remove("timings");
            o.remove("candidates");
            if let Some(label) = o.remove("branch") {
                o.insert("free_branch".into(), label);
            }
        }
        v["point"] = json!(r.point.index);
        v["grid_index"] = json!(r.point.at);
        v["from"] = from;
        v["branch"] = json!(branch);
        v["branches"] = json!(r.branches.len().max(1));
        v["class"] = json!(class);
        v["time_s"] = json!(r.seconds);
        v["sweep_grid"] = json!(grid.signature());
        units.annotate(&mut v);
        v
    };
    if let Some(f) = &r.failure {
        let class = f.axisym().and_then(class_of);
        return vec![base(pipeline::report::json(f), json!("cold"), 0, class)];
    }
    r.branches
        .iter()
        .enumerate()
        .map(|(i, (s, src))| {
            let from = match src {
                Source::Neighbour(q) => json!(q),
                Source::Cold => json!("cold"),
            };
            base(pipeline::report::axisym_json(s), from, i, class_of(s))
        })
        .collect()
}

/// The finished points of a sweep file: its complete records grouped by point (a point
/// counts when all its `branches` lines are there). Records of another grid are refused.
pub fn read_records(path: &Path, grid: Option<&Grid>) -> Result<BTreeMap<usize, Vec<Value>>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::Io {
        path: path.display().to_string(),
        source: e,
    })?;
    let mut by_point: BTreeMap<usize, Vec<Value>> = BTreeMap::new();
    let sig = grid.map(Grid::signature);
    for (i, line) in text.split_inclusive('\n').enumerate() {
        // a last line without its newline was cut off mid-write: not a record
        if !line.ends_with('\n') || line.trim().is_empty() {
            continue;
        }
        let v: Value = serde_json::from_str(line).map_err(|e| Error::Parse {
            path: path.display().to_string(),
            line: i + 1,
            msg: format!("not a sweep record: {e}"),
        })?;
        let (Some(p), Some(s)) = (v["point"].as_u64(), v["sweep_grid"].as_str()) else {
            return Err(Error::Parse {
                path: path.display().to_string(),
                line: i + 1,
                msg: "not a sweep record (no `point` or `sweep_grid`)".into(),
            });
        };
        if let Some(sig) = &sig {
            if s != sig {
                return Err(Error::Infeasible(format!(
                    "{}:{}: written for the grid {s}, not {sig}",
                    path.display(),
                    i + 1
                )));
            }
        }
        by_point.entry(p as usize).or_default().push(v);
    }
    by_point.retain(|_, lines| {
        let n = lines[0]["branches"].as_u64().unwrap_or(0) as usize;
        let mut b: Vec<u64> = lines.iter().filter_map(|l| l["branch"].as_u64()).collect();
        b.sort_unstable();
        b.dedup();
        b.len() == n && lines.len() == n
    });
    Ok(by_point)
}

/// Appends the lines of one point to an open sweep file in one write, then flushes it to
/// disk: a point is in the file whole or (cut off mid-write) as a last line without its
/// newline, which [`read_records`] skips and [`prepare_file`] removes.
pub fn append_point(file: &mut std::fs::File, lines: &[Value]) -> std::io::Result<()> {
    let mut buf = String::new();
    for l in lines {
        buf.push_str(&l.to_string());
        buf.push('\n');
    }
    file.write_all(buf.as_bytes())?;
    file.sync_data()
}

/// Opens the sweep file for appending. Without `resume` an existing non-empty file is
/// refused; with it, the file's finished points (of this grid) are kept, rewritten
/// atomically when it held anything else (a cut-off line, an incomplete point), and
/// returned so that the sweep skips them.
pub fn prepare_file(
    path: &Path,
    grid: &Grid,
    resume: bool,
) -> Result<(std::fs::File, BTreeMap<usize, Vec<Value>>)> {
    let io = |e| Error::Io {
        path: path.display().to_string(),
        source: e,
    };
    let exists = path.metadata().map(|m| m.len() > 0).unwrap_or(false);
    let mut done = BTreeMap::new();
    if exists {
        if !resume {
            return Err(Error::Infeasible(format!(
                "{} exists: --resume continues it, or remove it",
                path.display()
            )));
        }
        done = read_records(path, Some(grid))?;
        let kept: String = done.values().flatten().map(|v| format!("{v}\n")).collect();
        let now = std::fs::read_to_string(path).map_err(io)?;
        if kept.len() != now.len() {
            crate::io::write_atomic(path, kept.as_bytes())?;
        }
    }
    let file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .map_err(io)?;
    Ok((file, done))
}

/// The outcome of merging shard files.
pub struct Merged {
    /// The records of every point found, by point then branch.
    pub records: Vec<Value>,
    /// Grid points with no finished record in any file.
    pub missing: Vec<usize>,
    /// Points finished in more than one file (the first file's records are kept).
    pub duplicates: Vec<usize>,
    /// The grid size the records state.
    pub grid_points: usize,
}

/// Merges shard files (all of one grid) into one table, sorted by point and branch,
/// listing missing and duplicate points.
pub fn merge(paths: &[&Path]) -> Result<Merged> {
    let mut all: BTreeMap<usize, Vec<Value>> = BTreeMap::new();
    let mut duplicates = Vec::new();
    let mut sig: Option<String> = None;
    let mut grid_points = 0;
    for p in paths {
        let recs = read_records(p, None)?;
        for (point, lines) in recs {
            let s = lines[0]["sweep_grid"].as_str().unwrap_or("").to_string();
            match &sig {
                None => {
                    grid_points = grid_size(&s)?;
                    sig = Some(s);
                }
                Some(first) if *first != s => {
                    return Err(Error::Infeasible(format!(
                        "{}: records of the grid {s}, not {first} as in the files before",
                        p.display()
                    )))
                }
                _ => {}
            }
            match all.entry(point) {
                std::collections::btree_map::Entry::Occupied(_) => duplicates.push(point),
                std::collections::btree_map::Entry::Vacant(slot) => {
                    slot.insert(lines);
                }
            }
        }
    }
    let missing = (0..grid_points).filter(|p| !all.contains_key(p)).collect();
    let mut records: Vec<Value> = Vec::new();
    for (_, mut lines) in all {
        lines.sort_by_key(|l| l["branch"].as_u64());
        records.extend(lines);
    }
    duplicates.sort_unstable();
    duplicates.dedup();
    Ok(Merged {
        records,
        missing,
        duplicates,
        grid_points,
    })
}

/// The grid a signature (`a=..;v=..;e=..;confined`) describes.
pub fn grid_of(sig: &str) -> Result<Grid> {
    let bad = || Error::Infeasible(format!("{sig:?} is not a sweep grid signature"));
    let parts: Vec<&str> = sig.split(';').collect();
    let [a, v, e, conf] = parts.as_slice() else {
        return Err(bad());
    };
    let ax = |name: &'static str, s: &str| {
        s.strip_prefix(&format!("{name}="))
            .ok_or_else(bad)
            .and_then(|x| Axis::parse(name, x))
    };
    Grid::new(ax("a", a)?, ax("v", v)?, ax("e", e)?, *conf == "free")
}

fn grid_size(sig: &str) -> Result<usize> {
    Ok(grid_of(sig)?.len())
}

/// Progress of a sweep, for the caller to show.
pub struct SweepProgress<'a> {
    /// Points done (this run and resumed).
    pub done: usize,
    /// Points of this run's share.
    pub total: usize,
    /// The point just finished.
    pub last: &'a PointResult,
    /// Seconds this run has taken.
    pub elapsed: f64,
    /// Points solved by this run (for the rate).
    pub solved: usize,
    /// Method (ii) at this point: starting (`Some(None)`), its record (`Some(Some)`).
    pub fem: Option<Option<&'a Value>>,
}

/// Summary of a sweep run.
pub struct SweepSummary {
    /// Points solved by this run.
    pub solved: usize,
    /// Points skipped as finished (resume).
    pub skipped: usize,
    /// Points without a valid state.
    pub failed: usize,
    /// Points with more than one branch.
    pub multi_branch: usize,
    /// Cold solves.
    pub cold: usize,
    /// Warm-ups: points without a solved neighbour (a shard's first, or the first after
    /// a resume's skipped ones) reached from earlier points of the order.
    pub warm_up: usize,
    /// Points where method (ii) ran.
    pub fem: usize,
    /// The lowest valid state of every point this run solved (for [`boundaries`]).
    pub states: BTreeMap<usize, AxisymSolution>,
}

/// Points of the order a warm-up goes back at most.
pub const MAX_WARM_UP: usize = 4;

/// The parameter two grid neighbours differ in.
fn param_between(p: &Point, q: &Point) -> Param {
    if p.at[0] != q.at[0] {
        Param::Area
    } else if p.at[1] != q.at[1] {
        Param::Volume
    } else {
        Param::Field
    }
}

/// The state at `order[pos − 1]` as the one-process sweep reaches it, near enough: from
/// each of the [`MAX_WARM_UP`] points before `pos` where a cold solve is valid, continued
/// forward point by point, the lowest-energy arrival (a cold solve alone can land on a
/// higher branch: at (1.15, 0.7, 0) it returns a free state of E = 99.5 where the sweep
/// continues one of 49.8). None at the order's start, or when no start gets through.
fn warm_up(
    grid: &Grid,
    order: &[Point],
    pos: usize,
    opts: &AxisymOptions,
) -> Result<Option<AxisymSolution>> {
    let mut best: Option<AxisymSolution> = None;
    'start: for back in 1..=MAX_WARM_UP.min(pos) {
        let j = pos - back;
        let r = solve_point(grid, &order[j], &[], opts, false)?;
        let Some((mut cur, _)) = r.branches.into_iter().next() else {
            continue;
        };
        for i in j + 1..pos {
            let (q, p) = (&order[i - 1], &order[i]);
            let r = solve_point(grid, p, &[(*q, param_between(q, p), &cur)], opts, false)?;
            match r.branches.into_iter().next() {
                Some((s, _)) => cur = s,
                None => continue 'start,
            }
        }
        if best
            .as_ref()
            .is_none_or(|b| cur.eval.energy < b.eval.energy)
        {
            best = Some(cur);
        }
    }
    Ok(best)
}

/// Runs a sweep over `points` (the whole order, or a shard), handing each point's records
/// to `sink` (e.g. [`append_point`]) as soon as it is solved; `done` holds finished points
/// to skip. Each point is continued from its neighbours solved in this run; a point
/// without one (a shard's first, the first after skipped points) is warmed up from the
/// points before it in the order, so that shards and resumed runs continue as the
/// one-process sweep does (see `warm_up`); with `cold_check` solved cold too
/// ([`solve_point`]); the lowest branch is what later points continue from.
pub fn run(
    grid: &Grid,
    points: &[Point],
    opts: &AxisymOptions,
    so: &SweepOptions,
    done: &BTreeMap<usize, Vec<Value>>,
    sink: &mut dyn FnMut(&[Value]) -> Result<()>,
    progress: &mut dyn FnMut(&SweepProgress),
) -> Result<SweepSummary> {
    let t0 = Instant::now();
    let mut states: BTreeMap<usize, AxisymSolution> = BTreeMap::new();
    let mut sum = SweepSummary {
        solved: 0,
        skipped: 0,
        failed: 0,
        multi_branch: 0,
        cold: 0,
        warm_up: 0,
        fem: 0,
        states: BTreeMap::new(),
    };
    let mut solved_here = std::collections::BTreeSet::new();
    let mut prev: Option<usize> = None;
    let order = grid.order();
    for (k, p) in points.iter().enumerate() {
        if done.contains_key(&p.index) {
            sum.skipped += 1;
            prev = None;
            continue;
        }
        // the first point of a shard, or after a resume's skipped points: warm up from
        // the points before it in the order (not recorded), so that it is continued as
        // in the one-process sweep
        let has_source = grid
            .neighbours(p)
            .iter()
            .any(|(q, _)| states.contains_key(&q.index));
        if !has_source {
            let pos = order.iter().position(|q| q.index == p.index).unwrap_or(0);
            if let Some(s) = warm_up(grid, &order, pos, opts)? {
                states.insert(order[pos - 1].index, s);
                prev = Some(order[pos - 1].index);
                sum.warm_up += 1;
            }
        }
        // solved neighbours: the previous point of the order first
        let mut srcs: Vec<(Point, Param, &AxisymSolution)> = grid
            .neighbours(p)
            .into_iter()
            .filter_map(|(q, par)| states.get(&q.index).map(|s| (q, par, s)))
            .collect();
        srcs.sort_by_key(|(q, _, _)| Some(q.index) != prev);
        let r = solve_point(grid, p, &srcs, opts, so.cold_check)?;
        let mut lines = records(grid, &r, &so.units);
        if let Some(fem) = so.fem.as_ref().filter(|f| f.chosen(p)) {
            progress(&SweepProgress {
                done: k,
                total: points.len(),
                last: &r,
                elapsed: t0.elapsed().as_secs_f64(),
                solved: sum.solved,
                fem: Some(None),
            });
            add_fem_record(grid, &r, fem, &so.units, &mut lines);
            sum.fem += 1;
        }
        sink(&lines)?;
        sum.solved += 1;
        if r.branches.is_empty() {
            sum.failed += 1;
        }
        if r.branches.len() > 1 {
            sum.multi_branch += 1;
        }
        if r.branches.first().is_some_and(|b| b.1 == Source::Cold) || r.failure.is_some() {
            sum.cold += 1;
        }
        let fem_line = lines.iter().find(|l| l["method"] == "fem");
        progress(&SweepProgress {
            done: k + 1,
            total: points.len(),
            last: &r,
            elapsed: t0.elapsed().as_secs_f64(),
            solved: sum.solved,
            fem: fem_line.map(Some),
        });
        if let Some((s, _)) = r.branches.into_iter().next() {
            states.insert(p.index, s);
            solved_here.insert(p.index);
        }
        prev = Some(p.index);
    }
    states.retain(|k, _| solved_here.contains(k));
    sum.states = states;
    Ok(sum)
}

/// A point of a phase boundary: where the class of the lowest valid state changes between
/// two grid neighbours, located by bisection along their grid line.
#[derive(Clone, Debug, serde::Serialize)]
pub struct BoundaryPoint {
    /// The classes on the lower and upper side of the bracket (in the swept parameter).
    pub classes: [String; 2],
    /// The parameter bisected: `a` or `v`.
    pub along: &'static str,
    /// (a, v, e) at the middle of the final bracket.
    pub at: [f64; 3],
    /// The final bracket in the bisected parameter.
    pub bracket: [f64; 2],
    /// False when the bisection stopped early: no valid state at a midpoint (the bracket is
    /// then the last one with valid states at both ends).
    pub resolved: bool,
    /// The method whose classes differ: "axisym" (method (i)) or "fem" (the
    /// symmetry-breaking line of method (ii), [`fem_boundaries`]).
    pub method: &'static str,
}

impl BoundaryPoint {
    /// The boundary point of the bracket `bracket` in parameter `d` (0: a, 1: v) of the
    /// grid line through `p`, at the bracket's middle.
    fn at(
        p: &Point,
        d: usize,
        bracket: [f64; 2],
        classes: [String; 2],
        resolved: bool,
        method: &'static str,
    ) -> BoundaryPoint {
        let mut at = p.values;
        at[d] = 0.5 * (bracket[0] + bracket[1]);
        BoundaryPoint {
            classes,
            along: if d == 0 { "a" } else { "v" },
            at,
            bracket,
            resolved,
            method,
        }
    }
}

/// The lowest valid state at `x` of the parameter `param`, continued from each of `from`.
fn lowest_at(
    from: &[&AxisymSolution],
    param: Param,
    x: f64,
    opts: &AxisymOptions,
) -> Option<AxisymSolution> {
    from.iter()
        .map(|s| continuation::continue_to(s, param, x, opts))
        .filter(|c| c.reached && c.solution.status.is_valid())
        .map(|c| c.solution)
        .min_by(|a, b| a.eval.energy.total_cmp(&b.eval.energy))
}

/// The phase boundaries between grid neighbours (along a and v) whose lowest valid states
/// (`states`) differ in class: at each midpoint of the bracket the lowest valid state
/// continued from both ends decides which end it joins, until the bracket is shorter than
/// `tol`; with a third class at a midpoint the bracket follows the upper side's change.
/// Neighbours without a valid state are skipped (a coverage gap, not a boundary).
pub fn boundaries(
    grid: &Grid,
    states: &BTreeMap<usize, AxisymSolution>,
    opts: &AxisymOptions,
    tol: f64,
    progress: &mut dyn FnMut(usize, usize),
) -> Vec<BoundaryPoint> {
    let mut pairs = Vec::new();
    for p in grid.points() {
        for (q, param) in grid.neighbours(&p) {
            if q.index <= p.index || param == Param::Field {
                continue;
            }
            let (Some(sp), Some(sq)) = (states.get(&p.index), states.get(&q.index)) else {
                continue;
            };
            let (cp, cq) = (class_of(sp), class_of(sq));
            if cp != cq {
                pairs.push((p, q, param, sp, sq));
            }
        }
    }
    let mut out = Vec::new();
    let n = pairs.len();
    for (k, (p, q, param, sp, sq)) in pairs.into_iter().enumerate() {
        progress(k, n);
        let d = if param == Param::Area { 0 } else { 1 };
        let (mut lo, mut hi) = (p.values[d], q.values[d]);
        let (mut s_lo, mut s_hi) = (sp.clone(), sq.clone());
        let class_lo = class_of(sp).unwrap_or_default();
        let mut class_hi = class_of(sq).unwrap_or_default();
        let mut resolved = true;
        while (hi - lo).abs() > tol {
            let mid = 0.5 * (lo + hi);
            let Some(s) = lowest_at(&[&s_lo, &s_hi], param, mid, opts) else {
                resolved = false;
                break;
            };
            let c = class_of(&s).unwrap_or_default();
            if c == class_lo {
                lo = mid;
                s_lo = s;
            } else {
                hi = mid;
                class_hi = c;
                s_hi = s;
            }
        }
        out.push(BoundaryPoint::at(
            &p,
            d,
            [lo, hi],
            [class_lo, class_hi],
            resolved,
            "axisym",
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(a: &str, v: &str, e: &str) -> Grid {
        Grid::new(
            Axis::parse("a", a).unwrap(),
            Axis::parse("v", v).unwrap(),
            Axis::parse("e", e).unwrap(),
            false,
        )
        .unwrap()
    }

    #[test]
    fn axes_parse_ranges_with_both_ends_and_refuse_bad_ones() {
        let a = Axis::parse("a", "1.0:1.6:0.05").unwrap();
        assert_eq!(a.values.len(), 13);
        assert_eq!(a.values[3], 1.15);
        assert_eq!(*a.values.last().unwrap(), 1.6);
        let d = Axis::parse("v", "0.9:0.7:0.1").unwrap();
        assert_eq!(d.values, vec![0.9, 0.8, 0.7]);
        assert_eq!(Axis::parse("e", "-10").unwrap().values, vec![-10.0]);
        for bad in [
            "1:2:0.3",
            "1:2:0",
            "1:2:-0.5",
            "1:2",
            "x",
            "1:nan:0.1",
            "0:1e9:1e-3",
        ] {
            assert!(Axis::parse("a", bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn the_order_visits_every_point_once_stepping_between_neighbours() {
        let g = grid("1.1:1.3:0.1", "0.7:0.9:0.05", "-1:1:1");
        let order = g.order();
        assert_eq!(order.len(), g.len());
        let mut seen: Vec<usize> = order.iter().map(|p| p.index).collect();
        seen.sort_unstable();
        assert_eq!(seen, (0..g.len()).collect::<Vec<_>>());
        for w in order.windows(2) {
            let d: usize = (0..3).map(|i| w[0].at[i].abs_diff(w[1].at[i])).sum();
            assert_eq!(d, 1, "{:?} → {:?}", w[0].at, w[1].at);
        }
        // shards: contiguous, covering, sizes within one
        let n = 4;
        let shards: Vec<Vec<Point>> = (1..=n).map(|k| g.shard(k, n)).collect();
        let joined: Vec<usize> = shards.iter().flatten().map(|p| p.index).collect();
        assert_eq!(joined, order.iter().map(|p| p.index).collect::<Vec<_>>());
        let sizes: Vec<usize> = shards.iter().map(Vec::len).collect();
        assert!(sizes.iter().max().unwrap() - sizes.iter().min().unwrap() <= 1);
        // the signature describes the same grid
        assert_eq!(grid_of(&g.signature()).unwrap(), g);
    }

    #[test]
    fn physical_units_follow_kappa_over_r_squared_and_flag_rupture() {
        // κ/R² = 20 k_BT / (0.5 µm)² = 3.29e-7 N/m: the paper's σ ≈ 3000 is about 1 mN/m
        let u = Units::default();
        let mut v = json!({"sigma": 3000.0, "pressure": 1.0});
        u.annotate(&mut v);
        let t = v["sigma_mn_per_m"].as_f64().unwrap();
        assert!((t - 3000.0 * 20.0 * KBT_298 / 0.25e-12 * 1e3).abs() < 1e-12);
        assert!((t - 0.988).abs() < 1e-3, "{t}");
        let pa = v["pressure_pa"].as_f64().unwrap();
        assert!((pa - 20.0 * KBT_298 / 0.125e-18).abs() < 1e-9, "{pa}");
        assert_eq!(v["rupture_risk"], false);
        let mut w = json!({"sigma": -20000.0, "pressure": 0.0});
        u.annotate(&mut w);
        assert_eq!(w["rupture_risk"], true, "6.6 mN/m > 5");
    }

    #[test]
    fn a_point_outside_the_parameter_range_is_refused_naming_it() {
        let err = Grid::new(
            Axis::parse("a", "1.0:1.2:0.1").unwrap(),
            Axis::parse("v", "0.8:1.1:0.1").unwrap(),
            Axis::parse("e", "0").unwrap(),
            false,
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("1.1"), "{err}");
    }
}
