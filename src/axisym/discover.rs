//! From a discrete minimiser to a shooting problem: identify the contact set, build the
//! topology and the starting unknowns (docs/conventions.md §2, contact-set discovery).

use super::discrete::DiscreteProfile;
use super::shoot::{ContactKind, Facing, Layout, Neck, Shell, Topology, Unknown, I_P, I_SIGMA};
use std::f64::consts::PI;

/// Polar angle from the south pole of a point (ρ, z).
pub fn polar(p: [f64; 2]) -> f64 {
    p[0].atan2(-p[1])
}

/// Node-level contact flags of a discrete profile: multiplier > 0 and within `tol` of the
/// wall.
pub fn contact_nodes(dp: &DiscreteProfile, tol: f64) -> Vec<bool> {
    let nodes = dp.nodes();
    nodes
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let r = (p[0] * p[0] + p[1] * p[1]).sqrt();
            dp.wall.get(i).copied().unwrap_or(0.0) > 1e-9 && r > 1.0 - tol
        })
        .collect()
}

/// A contact run in node indices [i0, i1].
#[derive(Clone, Copy, Debug)]
struct Run {
    i0: usize,
    i1: usize,
}

fn runs_of(flags: &[bool]) -> Vec<Run> {
    let n = flags.len() - 1;
    let mut runs: Vec<Run> = Vec::new();
    let mut i = 0;
    while i <= n {
        if flags[i] {
            let i0 = i;
            while i < n && flags[i + 1] {
                i += 1;
            }
            runs.push(Run { i0, i1: i });
        }
        i += 1;
    }
    runs
}

/// The topology and the starting θ_ext (θ then e) read off a discrete profile: contact
/// runs of nodes with positive wall multipliers; a run at the south axis point is a cap
/// (a single touching pole node is dropped: a point contact at the axis carries no force
/// in the continuum), one at the north pole a cap, a run of ≤ 2 nodes a ring, else a band.
pub fn seed(dp: &DiscreteProfile, e: f64) -> (Topology, Vec<f64>) {
    let (kinds, runs) = wall_runs(dp);
    let topo = Topology { contacts: kinds };
    let th = fill(dp, &topo, &runs, e);
    (topo, th)
}

/// The wall contacts of a discrete profile as [`seed`] reads them: their kinds and node runs.
fn wall_runs(dp: &DiscreteProfile) -> (Vec<ContactKind>, Vec<Run>) {
    let nodes = dp.nodes();
    let n = dp.psi.len();
    let flags = contact_nodes(dp, 2e-3);
    let mut runs = runs_of(&flags);
    // merge runs separated by short gaps that stay near the wall (discretisation noise:
    // between active nodes the coarse polyline dips slightly inside)
    let r_of = |i: usize| (nodes[i][0] * nodes[i][0] + nodes[i][1] * nodes[i][1]).sqrt();
    let mut merged: Vec<Run> = Vec::new();
    for r in runs.drain(..) {
        if let Some(last) = merged.last_mut() {
            let gap_ok = r.i0 - last.i1 <= 6 && (last.i1..=r.i0).all(|i| r_of(i) > 0.995);
            if gap_ok {
                last.i1 = r.i1;
                continue;
            }
        }
        merged.push(r);
    }
    let mut runs = merged;
    runs.retain(|r| !((r.i0 == 0 && r.i1 < 2) || (r.i1 == n && r.i1 - r.i0 < 2)));
    // drop rings too close to the axis (their line force is ill-defined there)
    runs.retain(|r| {
        let t = polar(nodes[(r.i0 + r.i1) / 2]);
        r.i1 - r.i0 >= 2 || (t > 0.15 && t < PI - 0.15)
    });
    let kinds = classify(&runs, n, &nodes);
    (kinds, runs)
}

/// The topology and starting θ_ext of a discrete profile minimised with the self-contact
/// gap `d` ([`DiscreteProfile::self_zones`]): its wall contacts as [`seed`] reads them, and
/// each self-contact zone as a ring at the zone's middle nodes: a neck (across the axis) as
/// a [`ContactKind::NeckRing`], a zone with one sheet on the wall as a
/// [`ContactKind::ShellRing`] of the other, else a ring pair ([`ContactKind::SelfRing`] and
/// its [`ContactKind::SelfPartner`], the partner's facing — side and turn of the tangent —
/// from the nodes). None when the profile has no zone, a neck lies within 2 nodes of an end
/// or on the wall, both sheets of a zone lie on the wall, or the topology is not well
/// formed.
pub fn seed_self(dp: &DiscreteProfile, d: f64, e: f64) -> Option<(Topology, Vec<f64>)> {
    let nodes = dp.nodes();
    let n = dp.psi.len();
    let h = dp.length / n as f64;
    let zones = dp.self_zones();
    if zones.is_empty() {
        return None;
    }
    let (kinds, runs) = wall_runs(dp);
    let mut items: Vec<(usize, ContactKind, Run)> = kinds
        .into_iter()
        .zip(runs)
        .map(|(k, r)| (r.i0, k, r))
        .collect();
    let psi_node = |i: usize| psi_at_node(dp, i);
    for z in &zones {
        let node = |s: [f64; 2]| (((s[0] + s[1]) / 2.0 / h).round() as usize).clamp(1, n - 1);
        let on_wall = |i: usize| {
            items
                .iter()
                .any(|(_, k, r)| k.is_wall() && r.i0 <= i + 1 && i <= r.i1 + 1)
        };
        if z.across_axis {
            // a neck closed to the gap: its narrowest node, with the vertical tangent
            // nearest to the node's
            let i = node(z.s);
            if i < 2 || i + 2 > n || on_wall(i) {
                return None;
            }
            let k = ((psi_node(i) - PI / 2.0) / PI).round() as i8;
            items.push((
                i,
                ContactKind::NeckRing(Neck::new(k, d)),
                Run { i0: i, i1: i },
            ));
            continue;
        }
        let (ia, ib) = (node(z.s), node(z.partner_s));
        if ib <= ia + 1 {
            return None;
        }
        match (on_wall(ia), on_wall(ib)) {
            (true, true) => return None,
            (false, false) => {}
            (wa, _) => {
                // one sheet on the wall: the other rests on the shell there
                let i = if wa { ib } else { ia };
                let t = polar(nodes[i]);
                let turns = ((psi_node(i) - t - PI) / (2.0 * PI)).round() as i8;
                items.push((
                    i,
                    ContactKind::ShellRing(Shell::new(turns, d)),
                    Run { i0: i, i1: i },
                ));
                continue;
            }
        }
        let (pa, pb) = (nodes[ia], nodes[ib]);
        let (psa, psb) = (psi_node(ia), psi_node(ib));
        let nu = [-psa.sin(), psa.cos()];
        let side = if (pb[0] - pa[0]) * nu[0] + (pb[1] - pa[1]) * nu[1] >= 0.0 {
            1
        } else {
            -1
        };
        let turns = ((psb - psa - PI) / (2.0 * PI)).round() as i8;
        let f = Facing::new(side, turns, d);
        items.push((ia, ContactKind::SelfRing, Run { i0: ia, i1: ia }));
        items.push((ib, ContactKind::SelfPartner(f), Run { i0: ib, i1: ib }));
    }
    items.sort_by_key(|x| x.0);
    let topo = Topology {
        contacts: items.iter().map(|x| x.1).collect(),
    };
    if !topo.is_well_formed() {
        return None;
    }
    let runs: Vec<Run> = items.iter().map(|x| x.2).collect();
    let th = fill(dp, &topo, &runs, e);
    Some((topo, th))
}

fn classify(runs: &[Run], n: usize, nodes: &[[f64; 2]]) -> Vec<ContactKind> {
    runs.iter()
        .enumerate()
        .map(|(k, r)| {
            if r.i0 == 0 {
                ContactKind::SouthCap
            } else if r.i1 == n && k + 1 == runs.len() && nodes[n][1] > 0.9 {
                ContactKind::NorthCap
            } else if r.i1 - r.i0 < 2 {
                ContactKind::Ring
            } else {
                ContactKind::Band
            }
        })
        .collect()
}

/// Starting θ_ext for a free (no-contact) profile.
pub fn seed_free(dp: &DiscreteProfile, e: f64) -> (Topology, Vec<f64>) {
    let topo = Topology::none();
    let th = fill(dp, &topo, &[], e);
    (topo, th)
}

/// Starting θ_ext for a prescribed topology, placing its contacts where the discrete
/// profile comes closest to the wall (near-wall runs, distance < 0.03).
pub fn seed_topology(dp: &DiscreteProfile, topo: &Topology, e: f64) -> (Topology, Vec<f64>) {
    let nodes = dp.nodes();
    let n = dp.psi.len();
    let d: Vec<f64> = nodes
        .iter()
        .map(|p| 1.0 - (p[0] * p[0] + p[1] * p[1]).sqrt())
        .collect();
    let near: Vec<bool> = d.iter().map(|&x| x < 0.03).collect();
    let all = runs_of(&near);
    let mut runs = Vec::new();
    let mut cursor = 0usize;
    for kind in &topo.contacts {
        let r = match kind {
            ContactKind::SouthCap => {
                let end = all
                    .iter()
                    .find(|r| r.i0 <= 2)
                    .map(|r| r.i1)
                    .unwrap_or(n / 4)
                    .max(2);
                Run { i0: 0, i1: end }
            }
            ContactKind::NorthCap => {
                let start = all
                    .iter()
                    .rev()
                    .find(|r| r.i1 >= n - 2)
                    .map(|r| r.i0)
                    .unwrap_or(3 * n / 4);
                Run {
                    i0: start.max(cursor + 2),
                    i1: n,
                }
            }
            ContactKind::Band => {
                let best = all
                    .iter()
                    .filter(|r| r.i0 > cursor && r.i1 < n)
                    .max_by_key(|r| r.i1 - r.i0)
                    .copied();
                best.unwrap_or(Run {
                    i0: cursor + 2,
                    i1: (cursor + 6).min(n - 2),
                })
            }
            ContactKind::SelfRing
            | ContactKind::SelfPartner(_)
            | ContactKind::ShellRing(_)
            | ContactKind::NeckRing(_) => {
                // a prescribed self-contact pair has no place on the wall: its rings start
                // just after the previous contact ([`seed_self`] places them properly)
                let i = (cursor + 2).min(n.saturating_sub(2));
                Run { i0: i, i1: i }
            }
            ContactKind::Ring => {
                let lo = cursor + 2;
                let hi = n.saturating_sub(2);
                let i = (lo..hi.max(lo + 1))
                    .min_by(|&a, &b| d[a].total_cmp(&d[b]))
                    .unwrap_or(lo);
                Run { i0: i, i1: i }
            }
        };
        let i0 = r.i0.min(n);
        let r = Run {
            i0,
            i1: r.i1.clamp(i0, n),
        };
        cursor = r.i1;
        runs.push(r);
    }
    let th = fill(dp, topo, &runs, e);
    (topo.clone(), th)
}

/// Neighbouring topologies worth trying when the read-off one fails: each ring removed,
/// every ring widened to a band, and every band shrunk to a ring.
pub fn neighbours(topo: &Topology) -> Vec<Topology> {
    let mut out = Vec::new();
    for (k, c) in topo.contacts.iter().enumerate() {
        let mut t = topo.clone();
        match c {
            ContactKind::Ring => {
                t.contacts.remove(k);
                out.push(t.clone());
                let mut w = topo.clone();
                w.contacts[k] = ContactKind::Band;
                out.push(w);
            }
            ContactKind::Band => {
                t.contacts[k] = ContactKind::Ring;
                out.push(t);
            }
            _ => {}
        }
    }
    out
}

/// Topologies with a polar cap added where the discrete profile's pole lies on (or
/// within 3 % of) the wall and the read-off topology has none: a cap opening at a pole is
/// exponentially thin at first (see `continuation`), below what the coarse profile shows
/// as contact.
pub fn with_polar_caps(dp: &DiscreteProfile, topo: &Topology) -> Vec<Topology> {
    let nodes = dp.nodes();
    let r = |p: [f64; 2]| (p[0] * p[0] + p[1] * p[1]).sqrt();
    let mut out = Vec::new();
    if topo.contacts.first() != Some(&ContactKind::SouthCap) && r(nodes[0]) > 0.97 {
        let mut t = topo.clone();
        t.contacts.insert(0, ContactKind::SouthCap);
        out.push(t);
    }
    if topo.contacts.last() != Some(&ContactKind::NorthCap) && r(nodes[nodes.len() - 1]) > 0.97 {
        let mut t = topo.clone();
        t.contacts.push(ContactKind::NorthCap);
        out.push(t);
    }
    out
}

/// The discrete ψ at node `i` (the average of the adjacent segments' angles; the end
/// segment's at an end).
fn psi_at_node(dp: &DiscreteProfile, i: usize) -> f64 {
    let n = dp.psi.len();
    if i == 0 {
        dp.psi[0]
    } else if i >= n {
        dp.psi[n - 1]
    } else {
        0.5 * (dp.psi[i - 1] + dp.psi[i])
    }
}

fn fill(dp: &DiscreteProfile, topo: &Topology, runs: &[Run], e: f64) -> Vec<f64> {
    let nodes = dp.nodes();
    let n = dp.psi.len();
    let h = dp.length / n as f64;
    let kinds = &topo.contacts;
    let lay = Layout::new(topo, dp.z0);
    let mut th = vec![0.0; lay.n + 1];
    th[lay.n] = e;
    th[I_SIGMA] = dp.sigma;
    th[I_P] = dp.pressure;
    // the discrete ψ at node i (average of the adjacent segments)
    let psi_node = |i: usize| psi_at_node(dp, i);
    let curv_node = |i: usize| -> f64 {
        let i = i.clamp(1, n - 1);
        (dp.psi[i] - dp.psi[i - 1]) / h
    };
    for (idx, &u) in lay.unknowns.iter().enumerate() {
        // axis curvature from the parallel curvature sinψ/ρ a few nodes away from the axis
        // (the first segment angle of the coarse polyline is unreliable)
        let axis_c = |i: usize| psi_node(i).sin() / nodes[i][0];
        let val = match u {
            Unknown::SouthCurvature => axis_c(3),
            Unknown::SouthHeight => dp.z0,
            Unknown::EndCurvature => axis_c(n - 3),
            Unknown::EndHeight => nodes[n][1],
            Unknown::SelfRho(k) => nodes[runs[k].i0][0],
            Unknown::SelfZ(k) => nodes[runs[k].i0][1],
            Unknown::SelfPsi(k) => psi_node(runs[k].i0),
            Unknown::ContactStart(k) => polar(nodes[runs[k].i0]),
            Unknown::ContactEnd(k) => polar(nodes[runs[k].i1]),
            Unknown::RingAngle(k) if matches!(kinds[k], ContactKind::NeckRing(_)) => {
                nodes[runs[k].i0][1] // a neck's place is its height
            }
            Unknown::RingAngle(k) => {
                let r = runs[k];
                0.5 * (polar(nodes[r.i0]) + polar(nodes[r.i1]))
            }
            Unknown::RingPPsi(k) => {
                // p_ψ = 2ρ(ψ' + sinψ/ρ) from the discrete curvatures at the ring node
                let r = runs[k];
                let ic = (r.i0 + r.i1) / 2;
                let rho = nodes[ic][0];
                2.0 * rho * (curv_node(ic) + psi_node(ic).sin() / rho)
            }
            Unknown::TotalLength | Unknown::Length(_) => {
                // arc length of the free segment following contact k − 1 (or before the
                // first, k = 0; the whole profile without contacts)
                let (s0, s1) = match u {
                    Unknown::Length(k) => {
                        let start = if k == 0 { 0 } else { runs[k - 1].i1 };
                        let end = if k < runs.len() { runs[k].i0 } else { n };
                        (start as f64 * h, end as f64 * h)
                    }
                    _ => (0.0, dp.length),
                };
                (s1 - s0).max(2.0 * h)
            }
            Unknown::LineForce(k) => {
                // line force at the end of contact k from the wall multiplier of its last
                // node: the node force 2λ|x| spread over the ring 2πρ (π-scaled momenta:
                // F = λ/(πρ))
                let r = runs[k];
                let i = r.i1;
                let rho = nodes[i][0].max(1e-3);
                dp.wall.get(i).copied().unwrap_or(0.0) / (PI * rho)
            }
            // ring momenta p_ρ, p_z start at zero (p_ρ is set from ℋ = 0 below); σ and P
            // are not touched here
            Unknown::RingPRho(_) | Unknown::RingPz(_) | Unknown::Sigma | Unknown::Pressure => 0.0,
        };
        if idx != I_SIGMA && idx != I_P {
            th[idx] = val;
        }
    }
    // ring momenta: p_z = 0 and p_ρ from ℋ = 0 (a self-contact ring: p_z from it where
    // the tangent is nearly vertical)
    for (k, kind) in kinds.iter().enumerate() {
        // a self-contact ring's point (ρ, ψ): a pair's from its ring's unknowns (the
        // partner's turned), a shell ring's or neck's from its place
        let at = |u: Unknown| th[lay.index(u).unwrap()];
        let point = match kind {
            ContactKind::SelfRing | ContactKind::SelfPartner(_) => {
                let k1 = (0..=k)
                    .rev()
                    .find(|&j| kinds[j] == ContactKind::SelfRing)
                    .expect("a well-formed pair");
                let (rho, z, psi) = (
                    at(Unknown::SelfRho(k1)),
                    at(Unknown::SelfZ(k1)),
                    at(Unknown::SelfPsi(k1)),
                );
                Some(match kind {
                    ContactKind::SelfPartner(f) => f.partner(rho, z, psi),
                    _ => [rho, z, psi],
                })
            }
            ContactKind::ShellRing(_) | ContactKind::NeckRing(_) => {
                Some(kind.ring_point(at(Unknown::RingAngle(k))))
            }
            _ => None,
        };
        if let Some([rho, _, psi]) = point {
            let Some(iq) = lay.index(Unknown::RingPPsi(k)) else {
                continue; // the end segment is launched from the axis
            };
            // ℋ = 0 at the launch with q_z = 0 (q_ρ solved), or with q_ρ = 0 where the
            // tangent is nearly vertical (q_z solved)
            let qpsi = th[iq];
            let (s, c) = psi.sin_cos();
            let (sg, p) = (th[I_SIGMA], th[I_P]);
            let rest =
                qpsi * qpsi / (4.0 * rho) - qpsi * s / rho - 2.0 * sg * rho - p * rho * rho * s
                    + e * rho * s * s;
            if c.abs() > 0.3 {
                th[lay.index(Unknown::RingPRho(k)).unwrap()] = -rest / c;
            } else {
                th[lay.index(Unknown::RingPz(k)).unwrap()] = -rest / s;
            }
            continue;
        }
        if *kind == ContactKind::Ring {
            let ti = lay.index(Unknown::RingAngle(k)).unwrap();
            if let Some(qi) = lay.index(Unknown::RingPRho(k)) {
                let t: f64 = th[ti];
                let qpsi = th[lay.index(Unknown::RingPPsi(k)).unwrap()];
                let (rho, s, c) = (t.sin(), t.sin(), t.cos());
                let (sg, p) = (th[I_SIGMA], th[I_P]);
                let rest =
                    qpsi * qpsi / (4.0 * rho) - qpsi * s / rho - 2.0 * sg * rho - p * rho * rho * s
                        + e * rho * s * s;
                th[qi] = if c.abs() > 1e-3 { -rest / c } else { 0.0 };
            }
        }
    }
    th
}

/// Starting θ_ext for `topo` from a solved profile's samples (a fine polyline), with the
/// contacts at the given polar angles `(t_a, t_b)` (equal for a ring) and the multipliers
/// σ, P carried over: the re-seeding step of continuation when the topology switches.
pub fn seed_with_angles(
    pts: &[[f64; 2]],
    topo: &Topology,
    angles: &[(f64, f64)],
    sigma: f64,
    pressure: f64,
    e: f64,
) -> Vec<f64> {
    const N_FINE: usize = 800;
    let mut dp = super::discrete::from_polyline(pts, N_FINE);
    dp.sigma = sigma;
    dp.pressure = pressure;
    let nodes = dp.nodes();
    let n = dp.psi.len();
    let mut runs = Vec::new();
    let mut cursor = 0usize;
    let nearest = |t: f64, from: usize| -> usize {
        (from..=n)
            .filter(|&i| {
                let p = nodes[i];
                (p[0] * p[0] + p[1] * p[1]).sqrt() > 0.97
            })
            .min_by(|&a, &b| {
                (polar(nodes[a]) - t)
                    .abs()
                    .total_cmp(&(polar(nodes[b]) - t).abs())
            })
            .unwrap_or(from.min(n))
    };
    for (k, kind) in topo.contacts.iter().enumerate() {
        let (ta, tb) = angles[k];
        let r = match kind {
            ContactKind::SouthCap => Run {
                i0: 0,
                i1: nearest(tb, 0).max(1),
            },
            ContactKind::NorthCap => Run {
                i0: nearest(ta, cursor),
                i1: n,
            },
            ContactKind::ShellRing(_) | ContactKind::NeckRing(_) => {
                // the node nearest to the ring's point, past the previous contact
                let q = kind.ring_point(ta);
                let i = (cursor..=n)
                    .min_by(|&a, &b| {
                        let da = (nodes[a][0] - q[0]).hypot(nodes[a][1] - q[1]);
                        let db = (nodes[b][0] - q[0]).hypot(nodes[b][1] - q[1]);
                        da.total_cmp(&db)
                    })
                    .unwrap_or(cursor.min(n));
                Run { i0: i, i1: i }
            }
            _ => {
                let i0 = nearest(ta, cursor);
                let i1 = nearest(tb, i0).max(i0);
                Run { i0, i1 }
            }
        };
        cursor = r.i1;
        runs.push(r);
    }
    let mut th = fill(&dp, topo, &runs, e);
    let lay = Layout::new(topo, dp.z0);
    for (k, _) in topo.contacts.iter().enumerate() {
        let (ta, tb) = angles[k];
        for (u, val) in [
            (Unknown::ContactStart(k), ta),
            (Unknown::ContactEnd(k), tb),
            (Unknown::RingAngle(k), ta),
        ] {
            if let Some(i) = lay.index(u) {
                th[i] = val;
            }
        }
    }
    th
}
