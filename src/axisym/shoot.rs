//! Multiple shooting on a given contact topology (docs/conventions.md §2).
//!
//! A profile runs from the south axis point to an end on the axis (or to the north pole on
//! the wall). It is a sequence of *contacts* with the unit-sphere wall, in order of the arc
//! length — a cap at the south pole `[0, t_b]`, bands `[t_a, t_b]`, rings `t` (a circle
//! touched along a line) and a cap at the north pole `[t_a, π]` — with free segments between
//! them. On the wall (polar angle t from the south pole) the state is known in closed form:
//! ρ = sin t, z = −cos t, ψ = t, p_ψ = 4 sin t, and ℋ = 0 with the constrained Hamilton
//! equations give the momenta
//!
//! ```text
//! p_ρ^w(t) = sin t cos t (2σ + e sin²t),   p_z^w(t) = sin²t (2σ + P − e(1 + cos²t)).
//! ```
//!
//! The wall reaction per unit area (pushing ≥ 0) is f(t) = −(2σ + P − 2e cos²t), and at an
//! edge or ring the momenta jump along the wall normal, p(s⁺) − p(s⁻) = 2 sin t F (sin t,
//! −cos t), F the concentrated line force per unit length (pushing ≥ 0).
//!
//! Free segments are integrated independently from a *launch* end — the south axis (series;
//! unknowns c, z₀, L), the north axis end backward (c, z_e, L), a band edge (line force F,
//! L) or a ring (p_ψ, p_ρ, p_z, L) — and matched at their far end: on arrival at a band edge
//! (ρ, z, ψ, p_ψ) = wall(t) (ψ' = 1: the contact curvature condition, supplement Eq. S19);
//! at a ring (ρ, z, ψ) = wall(t) on both sides, p_ψ continuous and the tangential part of p
//! continuous (ℋ continuous). With no contact the two axis segments meet at a match point.
//! Together with the area and volume conditions the system is square; Newton's method
//! solves it with the Jacobian of the discrete map (dual numbers through RK45).

use super::dual::{Dual, Scalar};
use super::ode::{self, Coeffs, OdeFailure, OdeOptions, Sample, NY};
use nalgebra::{DMatrix, DVector};
use std::f64::consts::PI;

/// Local parameter count of a segment (up to 6 launch parameters, L, σ, P, e).
const NL: usize = 10;
/// Slot of the segment's arc length L among its local parameters.
const SL: usize = 6;
/// Slot of σ (then P, e).
const SSIG: usize = 7;
/// Slot of P.
const SP: usize = 8;
/// Slot of e.
const SE: usize = 9;
/// Maximum number of global unknowns (plus the field e).
pub const NG: usize = 32;
type DG = Dual<NG>;

/// Arc length of the axis series pieces.
const S_AXIS: f64 = 2e-3;

/// Kinds of contact with the wall, in order along the profile.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ContactKind {
    /// Cap around the south pole, polar angles [0, t_b].
    SouthCap,
    /// Band [t_a, t_b].
    Band,
    /// A circle t touched along a line.
    Ring,
    /// Cap around the north pole, [t_a, π].
    NorthCap,
    /// The first ring of a self-contact pair (docs/self-contact.md): a circle of the
    /// profile at (ρ₁, z₁) with tangent angle ψ₁, pressed by the next [`SelfPartner`]
    /// across the gap d.
    ///
    /// [`SelfPartner`]: ContactKind::SelfPartner
    SelfRing,
    /// The second ring of the pair, at P₂ = P₁ + d·side·ν(ψ₁), ν(ψ) = (−sin ψ, cos ψ), with
    /// the antiparallel tangent ψ₂ = ψ₁ + (2·turns + 1)π (two strands of a simple closed
    /// meridian curve facing each other). The pair pushes apart: along n̂ = side·ν(ψ₁) the
    /// momenta jump by Δp₁ = G n̂ at ring 1 and Δp₂ = −G n̂ at ring 2 (equal and opposite
    /// ring forces, 2πρ₁F₁ = 2πρ₂F₂ = πG), G ≥ 0.
    SelfPartner(Facing),
    /// A ring of the profile against the *shell*, the sphere of radius 1 − d inside the
    /// part of the membrane that lies on the wall (docs/self-contact.md): an inner sheet
    /// pressed against the outer one where the wall holds that. At polar angle t it is at
    /// (1 − d)(sin t, −cos t) with the tangent reversed, ψ = t + (2·turns + 1)π (the two
    /// sheets of a simple closed meridian face each other antiparallel); it is entered and
    /// left as a wall ring (ℋ, p_ψ and the tangential momentum continuous, the momenta
    /// jumping by 2ρF(sin t, −cos t), F ≥ 0 its line force). The outer sheet carries the
    /// push to the wall: valid only where it lies on the wall, t inside a band or cap.
    ShellRing(Shell),
    /// A neck closed to the gap: the circle of the profile at ρ = d/2 with a vertical
    /// tangent, ψ = π/2 + kπ, pressed by its own mirror image across the axis (the sheets
    /// at azimuths φ and φ + π, d apart). Its unknown is the height z_n (the `RingAngle`
    /// slot); it is entered and left as a ring ((ρ, z, ψ) and p_ψ continuous, the tangential
    /// momentum p_z continuous), p_ρ jumping by −2ρF = −dF with the line force F ≥ 0 pushing
    /// the sheet away from the axis; ρ has a minimum there (ρ'' = −sin ψ ψ' ≥ 0 on both
    /// sides).
    NeckRing(Neck),
}

/// The neck of a [`ContactKind::NeckRing`]: the gap d and the tangent ψ = π/2 + kπ.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Neck {
    /// ψ = π/2 + k·π.
    pub k: i8,
    /// The gap d (bits of the f64: a topology is compared exactly).
    gap_bits: u64,
}

impl Neck {
    /// The neck with ψ = π/2 + kπ at the gap `d`.
    pub fn new(k: i8, d: f64) -> Neck {
        Neck {
            k,
            gap_bits: d.to_bits(),
        }
    }
    /// The gap d.
    pub fn gap(&self) -> f64 {
        f64::from_bits(self.gap_bits)
    }
    /// The tangent angle ψ_n = π/2 + kπ.
    pub fn psi(&self) -> f64 {
        PI / 2.0 + self.k as f64 * PI
    }
    /// sin ψ_n = ±1: the direction of the profile through the neck (+1 upwards).
    pub fn direction(&self) -> f64 {
        if self.k.rem_euclid(2) == 0 {
            1.0
        } else {
            -1.0
        }
    }
    /// The ring's (ρ, z, ψ) at height z.
    pub fn point<T: Scalar>(&self, z: T) -> [T; 3] {
        [T::cst(self.gap() / 2.0), z, T::cst(self.psi())]
    }
}

/// The shell of a [`ContactKind::ShellRing`]: the gap d and the turn of its tangent.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Shell {
    /// ψ − t = (2·turns + 1)π.
    pub turns: i8,
    /// The gap d (bits of the f64: a topology is compared exactly).
    gap_bits: u64,
}

impl Shell {
    /// The shell at the gap `d`, with `turns`.
    pub fn new(turns: i8, d: f64) -> Shell {
        Shell {
            turns,
            gap_bits: d.to_bits(),
        }
    }
    /// The gap d.
    pub fn gap(&self) -> f64 {
        f64::from_bits(self.gap_bits)
    }
    /// The shell radius 1 − d.
    pub fn radius(&self) -> f64 {
        1.0 - self.gap()
    }
    /// The ring's (ρ, z, ψ) at polar angle t.
    pub fn point<T: Scalar>(&self, t: T) -> [T; 3] {
        let r = self.radius();
        [
            t.sin() * r,
            t.cos() * (-r),
            t + (2.0 * self.turns as f64 + 1.0) * PI,
        ]
    }
}

/// How the partner of a self-contact pair faces its first ring ([`ContactKind::SelfPartner`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Facing {
    /// +1: the partner lies on the left normal ν(ψ₁) = (−sin ψ₁, cos ψ₁) of ring 1; −1: on
    /// the right.
    pub side: i8,
    /// ψ₂ − ψ₁ = (2·turns + 1)π.
    pub turns: i8,
    /// The gap d (bits of the f64: a topology is compared exactly).
    gap_bits: u64,
}

impl Facing {
    /// A facing on `side` (±1), `turns`, at the gap `d`.
    pub fn new(side: i8, turns: i8, d: f64) -> Facing {
        Facing {
            side: side.signum(),
            turns,
            gap_bits: d.to_bits(),
        }
    }
    /// The gap d.
    pub fn gap(&self) -> f64 {
        f64::from_bits(self.gap_bits)
    }
    /// ψ₂ − ψ₁.
    pub fn turn_angle(&self) -> f64 {
        (2.0 * self.turns as f64 + 1.0) * PI
    }
    /// The unit normal n̂ = side·ν(ψ₁) from ring 1 towards ring 2.
    pub fn normal<T: Scalar>(&self, psi1: T) -> [T; 2] {
        let sd = self.side as f64;
        [psi1.sin() * (-sd), psi1.cos() * sd]
    }
    /// The partner ring (ρ₂, z₂, ψ₂) of ring 1 at (ρ₁, z₁, ψ₁).
    pub fn partner<T: Scalar>(&self, rho1: T, z1: T, psi1: T) -> [T; 3] {
        let nn = self.normal(psi1);
        let d = self.gap();
        [rho1 + nn[0] * d, z1 + nn[1] * d, psi1 + self.turn_angle()]
    }
}

impl ContactKind {
    /// A contact with the container wall (not a self-contact ring).
    pub fn is_wall(&self) -> bool {
        !matches!(
            self,
            ContactKind::SelfRing
                | ContactKind::SelfPartner(_)
                | ContactKind::ShellRing(_)
                | ContactKind::NeckRing(_)
        )
    }
    /// A ring (on the wall, on the shell, or a closed neck): one unknown for its place (a
    /// polar angle; a neck's height), launched like a wall ring.
    pub fn is_ring(&self) -> bool {
        matches!(
            self,
            ContactKind::Ring | ContactKind::ShellRing(_) | ContactKind::NeckRing(_)
        )
    }
    /// The (ρ, z, ψ) of a ring at its place t: the polar angle on the wall or the shell, the
    /// height of a neck.
    pub fn ring_point<T: Scalar>(&self, t: T) -> [T; 3] {
        match self {
            ContactKind::ShellRing(sh) => sh.point(t),
            ContactKind::NeckRing(nk) => nk.point(t),
            _ => [t.sin(), -t.cos(), t],
        }
    }
}

/// A contact topology: the contacts in order from the south pole.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Topology {
    /// The contacts.
    pub contacts: Vec<ContactKind>,
}

impl Topology {
    /// No contact (free vesicle, or confined without touching).
    pub fn none() -> Self {
        Topology { contacts: vec![] }
    }
    /// The paper's family: one cap at the south pole, then one free part to the axis.
    pub fn south_cap() -> Self {
        Topology {
            contacts: vec![ContactKind::SouthCap],
        }
    }
    /// The short name of [`Display`](std::fmt::Display), e.g. `south-cap+ring`, `none`.
    pub fn name(&self) -> String {
        self.to_string()
    }
    /// True if the sequence is well formed: a south cap only first, a north cap only last,
    /// and not both caps with nothing between (the whole sphere, a = v = 1).
    pub fn is_well_formed(&self) -> bool {
        let m = self.contacts.len();
        let ends_ok = self.contacts.iter().enumerate().all(|(i, c)| match c {
            ContactKind::SouthCap => i == 0,
            ContactKind::NorthCap => i + 1 == m,
            _ => true,
        });
        // self-contact pairs: each ring followed by its partner before the next ring, not
        // last, and some wall contact (a profile without one has a free translation)
        let mut open = false;
        let mut pairs_ok = true;
        for c in &self.contacts {
            match c {
                ContactKind::SelfRing => {
                    pairs_ok &= !open;
                    open = true;
                }
                ContactKind::SelfPartner(_) => {
                    pairs_ok &= open;
                    open = false;
                }
                _ => {}
            }
        }
        let has_self = self.has_self_contact();
        pairs_ok &= !open && (!has_self || self.contacts.iter().any(|c| c.is_wall()));
        ends_ok
            && pairs_ok
            && !(m == 2 && self.contacts == [ContactKind::SouthCap, ContactKind::NorthCap])
    }
    /// Whether the topology has a self-contact pair.
    pub fn has_self_contact(&self) -> bool {
        self.contacts.iter().any(|c| !c.is_wall())
    }
    /// The gap d its self-contact rings hold (the first's; None without them).
    pub fn self_contact_gap(&self) -> Option<f64> {
        self.contacts.iter().find_map(|c| match c {
            ContactKind::SelfPartner(f) => Some(f.gap()),
            ContactKind::ShellRing(sh) => Some(sh.gap()),
            ContactKind::NeckRing(nk) => Some(nk.gap()),
            _ => None,
        })
    }
}

impl std::fmt::Display for ContactKind {
    /// `south-cap`, `band`, `ring` or `north-cap`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(match self {
            ContactKind::SouthCap => "south-cap",
            ContactKind::Band => "band",
            ContactKind::Ring => "ring",
            ContactKind::NorthCap => "north-cap",
            ContactKind::SelfRing => "self",
            ContactKind::SelfPartner(_) => "self'",
            ContactKind::ShellRing(_) => "shell-ring",
            ContactKind::NeckRing(_) => "neck",
        })
    }
}

impl std::fmt::Display for Topology {
    /// The contacts joined by `+` from the south pole (`south-cap+ring`), `none` without
    /// contact; padding and alignment flags apply to the whole name (the CLI's tables).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.contacts.is_empty() {
            return f.pad("none");
        }
        let name = self
            .contacts
            .iter()
            .map(|c| c.to_string())
            .collect::<Vec<_>>()
            .join("+");
        f.pad(&name)
    }
}

/// A topology serialises as its name (the `topology` keys of the JSON reports).
impl serde::Serialize for Topology {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_str(self)
    }
}

/// How a free segment is launched.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum SegKind {
    /// From the south axis point, forward. Params: c, z₀.
    AxisSouth,
    /// From the final axis point, backward. Params: c, z_e.
    AxisNorth,
    /// From a band edge (wall state), forward. Params: t, F.
    Wall,
    /// From a ring, forward. Params: t, q_ψ, q_ρ, q_z.
    Ring,
    /// From a shell ring, forward. Params: t, q_ψ, q_ρ, q_z.
    ShellRing(Shell),
    /// From a closed neck, forward. Params: z_n, q_ψ, q_ρ, q_z.
    NeckRing(Neck),
    /// From the first ring of a self-contact pair, forward. Params: ρ₁, z₁, ψ₁, q_ψ, q_ρ,
    /// q_z.
    SelfLaunch,
    /// From the partner ring, forward: at [`Facing::partner`] of the params ρ₁, z₁, ψ₁ (ring
    /// 1's), with q_ψ, q_ρ, q_z.
    PartnerLaunch(Facing),
}

#[derive(Clone, Debug)]
struct SegSpec {
    kind: SegKind,
    /// local parameter i ← global θ[map[i]] (None: the constant in `consts`).
    map: [Option<usize>; NL],
    consts: [f64; NL],
    /// local parameter i = scale[i] · θ[map[i]] (the split of a no-contact profile).
    scale: [f64; NL],
}

/// Where a no-contact profile is split between its two axis segments (fraction of the
/// arc length from the south pole). At the symmetry plane of an up–down symmetric shape
/// the ρ and p_ψ matching conditions see only antisymmetric perturbations, and p_ρ only
/// symmetric ones; elsewhere ℋ = 0 makes p_ρ redundant. So all five are matched and the
/// (consistent, overdetermined) system is solved by Gauss–Newton.
const SPLIT: f64 = 0.5;

/// One unknown of the shooting problem: what an entry of θ means. The layout of a topology
/// ([`Layout::unknowns`]) lists them in the order of θ; code finds an entry with
/// [`Layout::index`]. Contact indices `k` count the contacts from the south pole.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Unknown {
    /// The tension σ (Lagrange multiplier of the area).
    Sigma,
    /// The pressure multiplier P (of the volume).
    Pressure,
    /// Polar angle t_a where contact `k` starts (a band's or the north cap's first edge).
    ContactStart(usize),
    /// Polar angle t_b where contact `k` ends (a band's or the south cap's last edge).
    ContactEnd(usize),
    /// Polar angle t of ring `k`.
    RingAngle(usize),
    /// Meridional curvature c at the south axis point (series launch).
    SouthCurvature,
    /// Height z₀ of the south axis point (an unknown only with contacts; a no-contact
    /// profile has it pinned, the translation mode).
    SouthHeight,
    /// Meridional curvature c at the end axis point (backward series launch).
    EndCurvature,
    /// Height z_e of the end axis point: the one absolute position among the unknowns.
    EndHeight,
    /// Line force F (per unit length, pushing ≥ 0) at the band edge t_b of contact `k`, the
    /// launch of the free segment after it.
    LineForce(usize),
    /// Launch momentum p_ψ of the free segment after ring `k`.
    RingPPsi(usize),
    /// Launch momentum p_ρ of the free segment after ring `k`.
    RingPRho(usize),
    /// Momentum p_z (constant along a free segment) of the segment after ring `k`.
    RingPz(usize),
    /// ρ of self-contact ring `k` (the first of its pair).
    SelfRho(usize),
    /// z of self-contact ring `k`.
    SelfZ(usize),
    /// Tangent angle ψ of self-contact ring `k`.
    SelfPsi(usize),
    /// Arc length of free segment `j`, counted in profile order (`j` contacts before it).
    Length(usize),
    /// Total arc length of a no-contact profile (split at [`SPLIT`] between its two axis
    /// segments).
    TotalLength,
}

impl std::fmt::Display for Unknown {
    /// The short name of the unknown, e.g. `t_b[0]`, `q_psi[1]`, `L[total]`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Unknown::Sigma => write!(f, "sigma"),
            Unknown::Pressure => write!(f, "P"),
            Unknown::ContactStart(k) => write!(f, "t_a[{k}]"),
            Unknown::ContactEnd(k) => write!(f, "t_b[{k}]"),
            Unknown::RingAngle(k) => write!(f, "t_ring[{k}]"),
            Unknown::SouthCurvature => write!(f, "c_south"),
            Unknown::SouthHeight => write!(f, "z_south"),
            Unknown::EndCurvature => write!(f, "c_end"),
            Unknown::EndHeight => write!(f, "z_end"),
            Unknown::LineForce(k) => write!(f, "F[{k}]"),
            Unknown::RingPPsi(k) => write!(f, "q_psi[{k}]"),
            Unknown::RingPRho(k) => write!(f, "q_rho[{k}]"),
            Unknown::RingPz(k) => write!(f, "q_z[{k}]"),
            Unknown::SelfRho(k) => write!(f, "rho_self[{k}]"),
            Unknown::SelfZ(k) => write!(f, "z_self[{k}]"),
            Unknown::SelfPsi(k) => write!(f, "psi_self[{k}]"),
            Unknown::Length(j) => write!(f, "L[{j}]"),
            Unknown::TotalLength => write!(f, "L[total]"),
        }
    }
}

/// The unknowns of a topology and their meaning.
#[derive(Clone, Debug)]
pub struct Layout {
    /// The topology.
    pub topo: Topology,
    /// Number of unknowns (θ has this length; the field e sits at index `n` of θ_ext).
    pub n: usize,
    segs: Vec<SegSpec>,
    /// Per contact: indices of (t_a, t_b) in θ (equal for a ring; None at a pole).
    contact_idx: Vec<(Option<usize>, Option<usize>)>,
    /// Per contact: indices of (ρ, z, ψ) of the self-contact ring in θ (a partner: those of
    /// its ring; None for a wall contact).
    self_idx: Vec<Option<[usize; 3]>>,
    /// Per contact: the contact index of a partner's ring.
    partner_of: Vec<Option<usize>>,
    /// For each contact, the index of the free segment before / after it.
    seg_before: Vec<Option<usize>>,
    seg_after: Vec<Option<usize>>,
    /// The unknowns, in the order of θ.
    pub unknowns: Vec<Unknown>,
}

/// Index of σ in θ.
pub const I_SIGMA: usize = 0;
/// Index of P in θ.
pub const I_P: usize = 1;

impl Layout {
    /// Builds the unknown layout of a topology. `z0_fixed` pins the south axis point when
    /// there is no contact (the translation mode).
    pub fn new(topo: &Topology, z0_fixed: f64) -> Layout {
        let mut unknowns = vec![Unknown::Sigma, Unknown::Pressure];
        let push = |unknowns: &mut Vec<Unknown>, u: Unknown| {
            unknowns.push(u);
            unknowns.len() - 1
        };
        let m = topo.contacts.len();
        let mut contact_idx = Vec::with_capacity(m);
        let mut self_idx: Vec<Option<[usize; 3]>> = vec![None; m];
        let mut partner_of = vec![None; m];
        let mut ring_of_pair = None;
        for (k, c) in topo.contacts.iter().enumerate() {
            let ci = match c {
                ContactKind::SelfRing => {
                    let r = push(&mut unknowns, Unknown::SelfRho(k));
                    let z = push(&mut unknowns, Unknown::SelfZ(k));
                    let a = push(&mut unknowns, Unknown::SelfPsi(k));
                    self_idx[k] = Some([r, z, a]);
                    ring_of_pair = Some(k);
                    (None, None)
                }
                ContactKind::SelfPartner(_) => {
                    let k1 = ring_of_pair
                        .take()
                        .expect("a self-contact partner without its ring");
                    self_idx[k] = self_idx[k1];
                    partner_of[k] = Some(k1);
                    (None, None)
                }
                ContactKind::SouthCap => (None, Some(push(&mut unknowns, Unknown::ContactEnd(k)))),
                ContactKind::NorthCap => {
                    (Some(push(&mut unknowns, Unknown::ContactStart(k))), None)
                }
                ContactKind::Band => {
                    let a = push(&mut unknowns, Unknown::ContactStart(k));
                    let b = push(&mut unknowns, Unknown::ContactEnd(k));
                    (Some(a), Some(b))
                }
                ContactKind::Ring | ContactKind::ShellRing(_) | ContactKind::NeckRing(_) => {
                    let t = push(&mut unknowns, Unknown::RingAngle(k));
                    (Some(t), Some(t))
                }
            };
            contact_idx.push(ci);
        }
        let mut segs = Vec::new();
        let mut seg_before = vec![None; m];
        let mut seg_after = vec![None; m];
        let base = |unknowns: &mut Vec<Unknown>, map: &mut [Option<usize>; NL], len: Unknown| {
            map[SL] = Some(push(unknowns, len));
            map[SSIG] = Some(I_SIGMA);
            map[SP] = Some(I_P);
        };
        if m == 0 {
            let mut map = [None; NL];
            let mut consts = [0.0; NL];
            map[0] = Some(push(&mut unknowns, Unknown::SouthCurvature));
            consts[1] = z0_fixed;
            base(&mut unknowns, &mut map, Unknown::TotalLength);
            let lhalf = map[SL];
            let mut scale = [1.0; NL];
            scale[SL] = SPLIT;
            segs.push(SegSpec {
                kind: SegKind::AxisSouth,
                map,
                consts,
                scale,
            });
            let mut map2 = [None; NL];
            map2[0] = Some(push(&mut unknowns, Unknown::EndCurvature));
            map2[1] = Some(push(&mut unknowns, Unknown::EndHeight));
            map2[SL] = lhalf;
            map2[SSIG] = Some(I_SIGMA);
            map2[SP] = Some(I_P);
            let mut scale = [1.0; NL];
            scale[SL] = 1.0 - SPLIT;
            segs.push(SegSpec {
                kind: SegKind::AxisNorth,
                map: map2,
                consts: [0.0; NL],
                scale,
            });
        } else {
            if topo.contacts[0] != ContactKind::SouthCap {
                let mut map = [None; NL];
                map[0] = Some(push(&mut unknowns, Unknown::SouthCurvature));
                map[1] = Some(push(&mut unknowns, Unknown::SouthHeight));
                base(&mut unknowns, &mut map, Unknown::Length(0));
                segs.push(SegSpec {
                    kind: SegKind::AxisSouth,
                    map,
                    consts: [0.0; NL],
                    scale: [1.0; NL],
                });
                seg_before[0] = Some(0);
            }
            for k in 0..m {
                let last = k + 1 == m;
                if topo.contacts[k] == ContactKind::NorthCap {
                    continue;
                }
                let mut map = [None; NL];
                let kind = if last {
                    map[0] = Some(push(&mut unknowns, Unknown::EndCurvature));
                    map[1] = Some(push(&mut unknowns, Unknown::EndHeight));
                    SegKind::AxisNorth
                } else if topo.contacts[k].is_ring() {
                    map[0] = contact_idx[k].1;
                    map[1] = Some(push(&mut unknowns, Unknown::RingPPsi(k)));
                    map[2] = Some(push(&mut unknowns, Unknown::RingPRho(k)));
                    map[3] = Some(push(&mut unknowns, Unknown::RingPz(k)));
                    match topo.contacts[k] {
                        ContactKind::ShellRing(sh) => SegKind::ShellRing(sh),
                        ContactKind::NeckRing(nk) => SegKind::NeckRing(nk),
                        _ => SegKind::Ring,
                    }
                } else if let Some(ix) = self_idx[k] {
                    for (i, &g) in ix.iter().enumerate() {
                        map[i] = Some(g);
                    }
                    map[3] = Some(push(&mut unknowns, Unknown::RingPPsi(k)));
                    map[4] = Some(push(&mut unknowns, Unknown::RingPRho(k)));
                    map[5] = Some(push(&mut unknowns, Unknown::RingPz(k)));
                    match topo.contacts[k] {
                        ContactKind::SelfPartner(f) => SegKind::PartnerLaunch(f),
                        _ => SegKind::SelfLaunch,
                    }
                } else {
                    map[0] = contact_idx[k].1;
                    map[1] = Some(push(&mut unknowns, Unknown::LineForce(k)));
                    SegKind::Wall
                };
                base(&mut unknowns, &mut map, Unknown::Length(k + 1));
                segs.push(SegSpec {
                    kind,
                    map,
                    consts: [0.0; NL],
                    scale: [1.0; NL],
                });
                let si = segs.len() - 1;
                seg_after[k] = Some(si);
                if !last {
                    seg_before[k + 1] = Some(si);
                }
            }
        }
        let n = unknowns.len();
        for s in segs.iter_mut() {
            s.map[SE] = Some(n); // e
        }
        Layout {
            topo: topo.clone(),
            n,
            segs,
            contact_idx,
            self_idx,
            partner_of,
            seg_before,
            seg_after,
            unknowns,
        }
    }

    /// The index in θ of the unknown `u`, if the layout has it.
    pub fn index(&self, u: Unknown) -> Option<usize> {
        self.unknowns.iter().position(|&v| v == u)
    }

    /// Number of free segments.
    pub fn n_segments(&self) -> usize {
        self.segs.len()
    }
}

/// Output of one free segment: states at both ends (in the order of the profile) and the
/// integrals over it.
#[derive(Clone, Debug)]
struct SegOut<T> {
    /// State at the start (lower s).
    first: [T; NY],
    /// State at the end (higher s).
    last: [T; NY],
    /// ∫dA, ∫dV, E_b, E_f over the segment.
    integrals: [T; 4],
    /// p_z of the segment.
    pz: T,
}

/// Wall state (ρ, z, ψ, p_ψ) and momenta (p_ρ, p_z) at polar angle t.
fn wall_state<T: Scalar>(t: T, sigma: T, p: T, e: T) -> ([T; 4], [T; 2]) {
    let (s, c) = (t.sin(), t.cos());
    let prho = s * c * (sigma * 2.0 + e * s * s);
    let pz = s * s * (sigma * 2.0 + p - e * (c * c + 1.0));
    ([s, -c, t, s * 4.0], [prho, pz])
}

/// A segment launched forward from the state `y0` over the length `l`.
fn forward<T: Scalar>(
    y0: [T; NY],
    l: T,
    k: Coeffs<T>,
    opt: &OdeOptions,
    record: Option<&mut Vec<Sample>>,
) -> Result<SegOut<T>, OdeFailure> {
    let y1 = ode::integrate(y0, l, &k, opt, record)?;
    Ok(SegOut {
        first: y0,
        last: y1,
        integrals: [y1[5], y1[6], y1[7], y1[8]],
        pz: k.pz,
    })
}

fn eval_segment<T: Scalar>(
    kind: SegKind,
    lp: &[T; NL],
    opt: &OdeOptions,
    record: Option<&mut Vec<Sample>>,
) -> Result<SegOut<T>, OdeFailure> {
    let (sigma, p, e) = (lp[SSIG], lp[SP], lp[SE]);
    let zero = T::cst(0.0);
    let l = lp[SL];
    if l.re() <= 0.0 {
        return Err(OdeFailure::StepFailure);
    }
    match kind {
        SegKind::AxisSouth => {
            let k = Coeffs {
                sigma,
                p,
                e,
                pz: zero,
            };
            let s0 = S_AXIS.min(0.25 * l.re());
            let y0 = ode::axis_series(lp[0], lp[1], &k, s0);
            let y1 = ode::integrate(y0, l - s0, &k, opt, record)?;
            let mut first = [zero; NY];
            first[ode::Z] = lp[1];
            Ok(SegOut {
                first,
                last: y1,
                integrals: [y1[5], y1[6], y1[7], y1[8]],
                pz: zero,
            })
        }
        SegKind::AxisNorth => {
            let k = Coeffs {
                sigma,
                p,
                e,
                pz: zero,
            };
            let u0 = S_AXIS.min(0.25 * l.re());
            let y0 = ode::axis_series_end(lp[0], lp[1], &k, u0);
            let y1 = ode::integrate(y0, -(l - u0), &k, opt, record)?;
            let mut last = [zero; NY];
            last[ode::Z] = lp[1];
            last[ode::PSI] = T::cst(PI);
            let ig = [
                y0[5] * 2.0 - y1[5],
                y0[6] * 2.0 - y1[6],
                y0[7] * 2.0 - y1[7],
                y0[8] * 2.0 - y1[8],
            ];
            Ok(SegOut {
                first: y1,
                last,
                integrals: ig,
                pz: zero,
            })
        }
        SegKind::Wall | SegKind::Ring | SegKind::ShellRing(_) | SegKind::NeckRing(_) => {
            let t = lp[0];
            let (mut w, pw) = wall_state(t, sigma, p, e);
            let q = match kind {
                SegKind::ShellRing(sh) => Some(sh.point(t)),
                SegKind::NeckRing(nk) => Some(nk.point(t)),
                _ => None,
            };
            if let Some(q) = q {
                w = [q[0], q[1], q[2], w[3]];
            }
            let (ppsi, prho, pz) = if kind == SegKind::Wall {
                let f2 = t.sin() * lp[1] * 2.0;
                (w[3], pw[0] + f2 * t.sin(), pw[1] - f2 * t.cos())
            } else {
                (lp[1], lp[2], lp[3])
            };
            let y0 = [w[0], w[1], w[2], ppsi, prho, zero, zero, zero, zero];
            forward(y0, l, Coeffs { sigma, p, e, pz }, opt, record)
        }
        SegKind::SelfLaunch | SegKind::PartnerLaunch(_) => {
            let at = match kind {
                SegKind::PartnerLaunch(f) => f.partner(lp[0], lp[1], lp[2]),
                _ => [lp[0], lp[1], lp[2]],
            };
            let pz = lp[5];
            let y0 = [at[0], at[1], at[2], lp[3], lp[4], zero, zero, zero, zero];
            forward(y0, l, Coeffs { sigma, p, e, pz }, opt, record)
        }
    }
}

/// The wall's reaction per unit area at polar angle t (pushing ≥ 0; module doc):
/// f(t) = −(2σ + P − 2e cos²t).
pub fn wall_reaction(t: f64, sigma: f64, p: f64, e: f64) -> f64 {
    -(2.0 * sigma + p - 2.0 * e * t.cos().powi(2))
}

/// The inward radial force of that reaction on the unit wall between the polar angles a
/// and b: ∫ f dA with dA = 2π sin t dt,
/// 2π [−(2σ + P)(cos a − cos b) + (2e/3)(cos³a − cos³b)].
pub fn wall_reaction_force(sigma: f64, p: f64, e: f64, a: f64, b: f64) -> f64 {
    let (ca, cb) = (a.cos(), b.cos());
    2.0 * PI * (-(2.0 * sigma + p) * (ca - cb) + 2.0 * e / 3.0 * (ca.powi(3) - cb.powi(3)))
}

/// Analytic contributions of a wall piece [ta, tb]: (area, volume, bending, J), with
/// J = ½∫((z·n)² − 1) dA = −π∫sin³t dt.
fn wall_integrals<T: Scalar>(ta: T, tb: T) -> [T; 4] {
    let (ca, cb) = (ta.cos(), tb.cos());
    let prim = |c: T| -c + c * c * c / 3.0; // ∫ sin³
    let s3 = prim(cb) - prim(ca);
    [
        (ca - cb) * (2.0 * PI),
        s3 * PI,
        (ca - cb) * (4.0 * PI),
        -(s3 * PI),
    ]
}

/// Targets of the solve.
#[derive(Clone, Copy, Debug)]
pub struct Targets {
    /// Reduced area a.
    pub area: f64,
    /// Reduced volume v.
    pub volume: f64,
}

/// Residuals (generic): [area, volume, junction conditions...]. `segs` are the segment
/// outputs lifted to T; `th` is θ_ext (θ then e).
fn assemble<T: Scalar>(lay: &Layout, th: &[T], segs: &[SegOut<T>], tg: &Targets) -> Vec<T> {
    let mut r = Vec::with_capacity(lay.n);
    let (sigma, p, e) = (th[I_SIGMA], th[I_P], th[lay.n]);
    let mut area = T::cst(0.0);
    let mut vol = T::cst(0.0);
    for s in segs {
        area += s.integrals[0];
        vol += s.integrals[1];
    }
    for (k, c) in lay.topo.contacts.iter().enumerate() {
        let (ia, ib) = lay.contact_idx[k];
        let ta = ia.map(|i| th[i]).unwrap_or(T::cst(0.0));
        let tb = ib.map(|i| th[i]).unwrap_or(T::cst(PI));
        if c.is_wall() && *c != ContactKind::Ring {
            let w = wall_integrals(ta, tb);
            area += w[0];
            vol += w[1];
        }
    }
    r.push(area / (4.0 * PI) - tg.area);
    r.push(vol / (4.0 * PI / 3.0) - tg.volume);
    let m = lay.topo.contacts.len();
    if m == 0 {
        let (a, b) = (&segs[0].last, &segs[1].first);
        for i in 0..5 {
            r.push(a[i] - b[i]);
        }
        return r;
    }
    for k in 0..m {
        let kind = lay.topo.contacts[k];
        let (ia, ib) = lay.contact_idx[k];
        match kind {
            ContactKind::Band | ContactKind::NorthCap => {
                let ta = th[ia.unwrap()];
                let (w, _) = wall_state(ta, sigma, p, e);
                let y = &segs[lay.seg_before[k].unwrap()].last;
                for i in 0..4 {
                    r.push(y[i] - w[i]);
                }
            }
            ContactKind::Ring | ContactKind::ShellRing(_) | ContactKind::NeckRing(_) => {
                let w = kind.ring_point(th[ia.unwrap()]);
                let yl = &segs[lay.seg_before[k].unwrap()].last;
                for i in 0..3 {
                    r.push(yl[i] - w[i]);
                }
            }
            ContactKind::SouthCap => {}
            ContactKind::SelfRing | ContactKind::SelfPartner(_) => {
                self_conditions(lay, k, th, segs, &mut r);
                continue;
            }
        }
        // right side
        if let Some(si) = lay.seg_after[k] {
            let seg = &segs[si];
            match (kind, lay.segs[si].kind) {
                (ContactKind::Band | ContactKind::SouthCap, SegKind::AxisNorth) => {
                    let tb = th[ib.unwrap()];
                    let (w, _) = wall_state(tb, sigma, p, e);
                    for i in 0..4 {
                        r.push(seg.first[i] - w[i]);
                    }
                }
                (
                    ContactKind::Ring | ContactKind::ShellRing(_) | ContactKind::NeckRing(_),
                    SegKind::AxisNorth,
                ) => {
                    let w = kind.ring_point(th[ia.unwrap()]);
                    for i in 0..3 {
                        r.push(seg.first[i] - w[i]);
                    }
                    let yl = &segs[lay.seg_before[k].unwrap()].last;
                    r.push(yl[3] - seg.first[3]);
                }
                (
                    ContactKind::Ring | ContactKind::ShellRing(_) | ContactKind::NeckRing(_),
                    SegKind::Ring | SegKind::ShellRing(_) | SegKind::NeckRing(_),
                ) => {
                    let t = th[ia.unwrap()];
                    let yl = &segs[lay.seg_before[k].unwrap()].last;
                    let left_pz = segs[lay.seg_before[k].unwrap()].pz;
                    r.push(yl[3] - seg.first[3]);
                    let dpr = yl[4] - seg.first[4];
                    let dpz = left_pz - seg.pz;
                    // the tangential momentum: along (cos ψ, sin ψ) of the ring (ψ = t on
                    // the wall, the same line on the shell; vertical at a neck)
                    let tangent = if let ContactKind::NeckRing(nk) = kind {
                        [T::cst(0.0), T::cst(nk.direction())]
                    } else {
                        [t.cos(), t.sin()]
                    };
                    r.push(dpr * tangent[0] + dpz * tangent[1]);
                }
                _ => {}
            }
        }
    }
    r
}

/// The junction conditions at self-contact ring `k` (the module doc of
/// [`ContactKind::SelfPartner`]): the arriving segment ends at the ring, (ρ, z, ψ) = ring's
/// (at the partner, [`Facing::partner`] of ring 1's unknowns); the segment after it starts
/// there (built into its launch, or, for the backward end segment, matched); p_ψ and the
/// tangential part of p are continuous (for the backward end segment the latter follows
/// from ℋ = 0 on both sides); at the partner, the normal jumps of ring 1 and ring 2 cancel,
/// (Δp₁ + Δp₂)·n̂ = 0.
fn self_conditions<T: Scalar>(
    lay: &Layout,
    k: usize,
    th: &[T],
    segs: &[SegOut<T>],
    r: &mut Vec<T>,
) {
    let ix = lay.self_idx[k].expect("a self-contact ring has its unknowns");
    let ring = [th[ix[0]], th[ix[1]], th[ix[2]]];
    let kind = lay.topo.contacts[k];
    let at = match kind {
        ContactKind::SelfPartner(f) => f.partner(ring[0], ring[1], ring[2]),
        _ => ring,
    };
    let left = &segs[lay.seg_before[k].expect("a self-contact ring follows a segment")];
    for i in 0..3 {
        r.push(left.last[i] - at[i]);
    }
    let si = lay.seg_after[k].expect("a self-contact ring precedes a segment");
    let right = &segs[si];
    if lay.segs[si].kind == SegKind::AxisNorth {
        for i in 0..3 {
            r.push(right.first[i] - at[i]);
        }
    }
    r.push(left.last[ode::PPSI] - right.first[ode::PPSI]);
    let jump = |left: &SegOut<T>, right: &SegOut<T>| {
        [
            right.first[ode::PRHO] - left.last[ode::PRHO],
            right.pz - left.pz,
        ]
    };
    let dp = jump(left, right);
    if lay.segs[si].kind != SegKind::AxisNorth {
        let (s, c) = at[2].sin_cos();
        r.push(dp[0] * c + dp[1] * s);
    }
    if let ContactKind::SelfPartner(f) = kind {
        let k1 = lay.partner_of[k].expect("a partner has its ring");
        let dp1 = jump(
            &segs[lay.seg_before[k1].unwrap()],
            &segs[lay.seg_after[k1].unwrap()],
        );
        let nn = f.normal(ring[2]);
        r.push((dp1[0] + dp[0]) * nn[0] + (dp1[1] + dp[1]) * nn[1]);
    }
}

fn local_params<T: Scalar>(spec: &SegSpec, th: &[f64], lift: impl Fn(f64, usize) -> T) -> [T; NL] {
    let mut lp = [T::cst(0.0); NL];
    for i in 0..NL {
        lp[i] = match spec.map[i] {
            Some(g) => lift(th[g] * spec.scale[i], i),
            None => T::cst(spec.consts[i]),
        };
    }
    lp
}

/// Residual values at θ_ext (f64), optionally recording samples of every free segment.
pub fn residual(
    lay: &Layout,
    th: &[f64],
    tg: &Targets,
    opt: &OdeOptions,
    mut records: Option<&mut Vec<Vec<Sample>>>,
) -> Result<Vec<f64>, OdeFailure> {
    let mut outs = Vec::with_capacity(lay.segs.len());
    for spec in &lay.segs {
        let lp = local_params::<f64>(spec, th, |x, _| x);
        let rec = records.as_deref_mut().map(|r| {
            r.push(Vec::new());
            r.last_mut().unwrap()
        });
        outs.push(eval_segment(spec.kind, &lp, opt, rec)?);
    }
    Ok(assemble(lay, th, &outs, tg))
}

/// The free segments integrated at one θ_ext, with their samples: what [`evaluate`]
/// integrates again when it is not handed this.
#[derive(Clone, Debug)]
pub struct Recorded {
    theta: Vec<f64>,
    outs: Vec<SegOut<f64>>,
    recs: Vec<Vec<Sample>>,
}

/// [`residual`] keeping the segment outputs and samples for [`evaluate_recorded`].
fn residual_recorded(
    lay: &Layout,
    th: &[f64],
    tg: &Targets,
    opt: &OdeOptions,
) -> Result<(Vec<f64>, Recorded), OdeFailure> {
    let mut outs = Vec::with_capacity(lay.segs.len());
    let mut recs = Vec::with_capacity(lay.segs.len());
    for spec in &lay.segs {
        let lp = local_params::<f64>(spec, th, |x, _| x);
        let mut rec = Vec::new();
        outs.push(eval_segment(spec.kind, &lp, opt, Some(&mut rec))?);
        recs.push(rec);
    }
    let r = assemble(lay, th, &outs, tg);
    Ok((
        r,
        Recorded {
            theta: th.to_vec(),
            outs,
            recs,
        },
    ))
}

/// One free segment on dual numbers with `K` derivative directions, one per local
/// parameter that maps to an unknown (in slot order; ≤ 6 except at a ring), its outputs
/// lifted to derivatives with respect to θ_ext. Only the number of carried components
/// depends on `K`: the values and derivatives are those of the full [`NL`]-slot version.
fn segment_lifted<const K: usize>(
    spec: &SegSpec,
    th: &[f64],
    opt: &OdeOptions,
) -> Result<SegOut<DG>, OdeFailure> {
    let mut slot = [usize::MAX; NL];
    let mut k = 0;
    for i in 0..NL {
        if spec.map[i].is_some() {
            slot[i] = k;
            k += 1;
        }
    }
    assert!(k <= K, "segment has more parameters than dual directions");
    let lp = local_params::<Dual<K>>(spec, th, |x, i| Dual::variable(x, slot[i]));
    let o = eval_segment(spec.kind, &lp, opt, None)?;
    let lift = |d: Dual<K>| {
        let mut g = DG::constant(d.re);
        for i in 0..NL {
            if let Some(gi) = spec.map[i] {
                g.eps[gi] += d.eps[slot[i]] * spec.scale[i];
            }
        }
        g
    };
    Ok(SegOut {
        first: o.first.map(lift),
        last: o.last.map(lift),
        integrals: o.integrals.map(lift),
        pz: lift(o.pz),
    })
}

/// Residuals and the Jacobian with respect to θ_ext (n rows × (n + 1) columns, the last
/// column ∂R/∂e).
pub fn residual_jacobian(
    lay: &Layout,
    th: &[f64],
    tg: &Targets,
    opt: &OdeOptions,
) -> Result<(Vec<f64>, DMatrix<f64>), OdeFailure> {
    assert!(lay.n < NG, "topology has too many unknowns");
    let mut outs = Vec::with_capacity(lay.segs.len());
    for spec in &lay.segs {
        // the segment's own parameters only (axis and band-edge launches have 6 of the 8
        // slots: ~20 % less arithmetic than carrying all 8)
        let active = spec.map.iter().filter(|m| m.is_some()).count();
        outs.push(if active <= 6 {
            segment_lifted::<6>(spec, th, opt)?
        } else if active <= 8 {
            segment_lifted::<8>(spec, th, opt)?
        } else {
            segment_lifted::<NL>(spec, th, opt)?
        });
    }
    let thg: Vec<DG> = (0..=lay.n).map(|i| DG::variable(th[i], i)).collect();
    let r = assemble(lay, &thg, &outs, tg);
    let n = lay.n;
    let mut jac = DMatrix::zeros(r.len(), n + 1);
    for (i, ri) in r.iter().enumerate() {
        for j in 0..=n {
            jac[(i, j)] = ri.eps[j];
        }
    }
    Ok((r.iter().map(|x| x.re).collect(), jac))
}

/// Options of the Newton solve.
#[derive(Clone, Copy, Debug)]
pub struct NewtonOptions {
    /// Integrator tolerances.
    pub ode: OdeOptions,
    /// Converged when max |R| ≤ tol.
    pub tol: f64,
    /// Iteration limit.
    pub max_iter: usize,
    /// Fall back to Levenberg–Marquardt when Newton's method stalls (cold starts); off
    /// for continuation steps, where a failed step is simply shortened.
    pub lm_fallback: bool,
    /// Step halvings of the backtracking line search before the iteration counts as
    /// stalled (continuation steps use few: a step that needs many is too long).
    pub max_backtracks: usize,
}

impl Default for NewtonOptions {
    fn default() -> Self {
        NewtonOptions {
            ode: OdeOptions::default(),
            tol: 1e-11,
            max_iter: 60,
            lm_fallback: true,
            max_backtracks: 30,
        }
    }
}

/// How a Newton solve ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NewtonStatus {
    /// max |R| ≤ tol.
    Converged,
    /// Iteration limit.
    MaxIterations,
    /// No step decreased the residual (or the integration failed along every step).
    Stalled,
    /// The Jacobian was singular.
    Singular,
}

/// Result of a Newton solve.
#[derive(Clone, Debug)]
pub struct NewtonResult {
    /// θ_ext at the end.
    pub theta: Vec<f64>,
    /// Final max |R|.
    pub residual: f64,
    /// Iterations taken (corrections, with or without a fresh Jacobian).
    pub iterations: usize,
    /// Jacobians evaluated (the rest of the corrections were chord / Broyden steps).
    pub jacobians: usize,
    /// How it ended.
    pub status: NewtonStatus,
    /// The last Jacobian used (n × (n + 1), the last column ∂R/∂e), taken at or near the
    /// final θ: a starting Jacobian for the next solve nearby ([`newton_from`]).
    pub jacobian: Option<DMatrix<f64>>,
    /// The integration of the last residual evaluation, if it was at the final θ (for
    /// [`evaluate_recorded`]).
    pub recorded: Option<Recorded>,
}

fn norm_inf(r: &[f64]) -> f64 {
    r.iter().fold(0.0f64, |a, &b| a.max(b.abs()))
}

/// Levenberg–Marquardt on ½|R(θ)|² (globalisation when Newton's method stalls far from a
/// solution): (JᵀJ + λ diag JᵀJ) δ = −JᵀR, λ adapted by success.
pub fn levenberg_marquardt(
    lay: &Layout,
    theta: &[f64],
    tg: &Targets,
    opt: &NewtonOptions,
    iters: usize,
) -> Vec<f64> {
    let n = lay.n;
    let mut th = theta.to_vec();
    let mut lam = 1e-3;
    let Ok(mut r) = residual(lay, &th, tg, &opt.ode, None) else {
        return th;
    };
    let mut f: f64 = r.iter().map(|x| x * x).sum();
    let mut f_ref = f;
    for it in 0..iters {
        // stagnation: less than a factor 2 in ten iterations
        if it % 10 == 9 {
            if f > 0.25 * f_ref {
                break;
            }
            f_ref = f;
        }
        let Ok((_, jac)) = residual_jacobian(lay, &th, tg, &opt.ode) else {
            break;
        };
        let j = jac.columns(0, n).into_owned();
        let jt = j.transpose();
        let jtj = &jt * &j;
        let g = &jt * DVector::from_vec(r.clone());
        if norm_inf(&r) <= opt.tol {
            break;
        }
        let mut improved = false;
        for _ in 0..12 {
            let mut a = jtj.clone();
            for i in 0..n {
                a[(i, i)] += lam * jtj[(i, i)].max(1e-12);
            }
            let Some(dx) = a.lu().solve(&(-&g)) else {
                lam *= 10.0;
                continue;
            };
            let trial: Vec<f64> = th
                .iter()
                .enumerate()
                .map(|(i, &x)| if i < n { x + dx[i] } else { x })
                .collect();
            if let Ok(rt) = residual(lay, &trial, tg, &opt.ode, None) {
                let ft: f64 = rt.iter().map(|x| x * x).sum();
                if ft.is_finite() && ft < f {
                    th = trial;
                    r = rt;
                    f = ft;
                    lam = (lam / 3.0).max(1e-12);
                    improved = true;
                    break;
                }
            }
            lam *= 4.0;
        }
        if !improved {
            break;
        }
    }
    th
}

/// Damped Newton on R(θ) = 0 at fixed e (θ_ext[n]); when it stalls far from a solution,
/// Levenberg–Marquardt takes over and Newton finishes.
pub fn newton(lay: &Layout, theta: &[f64], tg: &Targets, opt: &NewtonOptions) -> NewtonResult {
    newton_from(lay, theta, tg, opt, None)
}

/// [`newton`] started with a Jacobian `jac0` (n × (n + 1)) of a nearby point, e.g. the
/// previous continuation step's: chord steps with Broyden's rank-one updates come first,
/// while each at least halves max |R|; then Newton's method with fresh Jacobians
/// takes over from the best point. The solution is the same (max |R| ≤ tol); only the
/// number of Jacobian evaluations (each ~5 residual evaluations) changes.
pub fn newton_from(
    lay: &Layout,
    theta: &[f64],
    tg: &Targets,
    opt: &NewtonOptions,
    jac0: Option<&DMatrix<f64>>,
) -> NewtonResult {
    let r = newton_plain(lay, theta, tg, opt, jac0);
    if r.status == NewtonStatus::Converged || !opt.lm_fallback {
        return r;
    }
    let th = levenberg_marquardt(lay, theta, tg, opt, 120);
    let r2 = newton_plain(lay, &th, tg, opt, None);
    if r2.status == NewtonStatus::Converged || r2.residual < r.residual {
        r2
    } else {
        r
    }
}

/// Chord / Broyden corrections from `th` with the Jacobian `jac` (updated in place), each
/// accepted while it at least halves max |R|: returns the number of steps taken and whether
/// max |R| ≤ tol was reached. `th`, `res` (and `rec`, the integration at `th`) end at the
/// best point reached. `r_th` is R(th) when already known.
#[allow(clippy::too_many_arguments)]
fn broyden_steps(
    lay: &Layout,
    th: &mut Vec<f64>,
    res: &mut f64,
    r_th: Option<Vec<f64>>,
    tg: &Targets,
    opt: &NewtonOptions,
    jac: &mut DMatrix<f64>,
    rec: &mut Option<Recorded>,
) -> (usize, bool) {
    const MAX_STEPS: usize = 10;
    const CONTRACTION: f64 = 0.5;
    let n = lay.n;
    let mut r = match r_th {
        Some(r) => r,
        None => {
            let Ok((r, r0)) = residual_recorded(lay, th, tg, &opt.ode) else {
                return (0, false);
            };
            *rec = Some(r0);
            r
        }
    };
    *res = norm_inf(&r);
    if *res <= opt.tol {
        return (0, true);
    }
    let mut j = jac.columns(0, n).into_owned();
    let mut steps = 0;
    while steps < MAX_STEPS {
        let Some(dx) = solve_step(&j, &r) else {
            break;
        };
        let trial: Vec<f64> = (0..th.len())
            .map(|i| if i < n { th[i] + dx[i] } else { th[i] })
            .collect();
        let Ok((rt, rect)) = residual_recorded(lay, &trial, tg, &opt.ode) else {
            break;
        };
        let rn = norm_inf(&rt);
        if !rn.is_finite() || rn > CONTRACTION * *res {
            break;
        }
        *rec = Some(rect);
        steps += 1;
        // Broyden's ("good") update: J ← J + (ΔR − J Δθ) Δθᵀ / (Δθᵀ Δθ)
        let dd = dx.dot(&dx);
        if dd > 0.0 {
            let dr = DVector::from_iterator(r.len(), (0..r.len()).map(|i| rt[i] - r[i]));
            let u = (dr - &j * &dx) / dd;
            j += &u * dx.transpose();
        }
        *th = trial;
        r = rt;
        *res = rn;
        if rn <= opt.tol {
            break;
        }
    }
    jac.columns_mut(0, n).copy_from(&j);
    (steps, *res <= opt.tol)
}

/// The Newton step δ with J δ = −R: by LU when J is square, else in the least-squares sense
/// (the consistent overdetermined system of a no-contact profile). None if it fails.
pub fn solve_step(j: &DMatrix<f64>, r: &[f64]) -> Option<DVector<f64>> {
    let rhs = DVector::from_vec(r.iter().map(|x| -x).collect());
    let sol = if j.nrows() == j.ncols() {
        j.clone().lu().solve(&rhs)
    } else {
        j.clone().svd(true, true).solve(&rhs, 1e-14).ok()
    };
    sol.filter(|d| d.iter().all(|x| x.is_finite()))
}

/// Window (iterations) of the stall test of Newton's method.
const STALL_WINDOW: usize = 15;
/// The stall test applies only above this max |R| (slow but steady convergence near a
/// singular point, e.g. a free vesicle close to the sphere, is left alone).
const STALL_FLOOR: f64 = 1e-2;

fn newton_plain(
    lay: &Layout,
    theta: &[f64],
    tg: &Targets,
    opt: &NewtonOptions,
    jac0: Option<&DMatrix<f64>>,
) -> NewtonResult {
    let n = lay.n;
    let mut th = theta.to_vec();
    let mut res = f64::INFINITY;
    let mut jacobians = 0;
    let mut last_jac: Option<DMatrix<f64>> = None;
    let mut recorded: Option<Recorded> = None;
    let mut first = 0;
    if let Some(j0) = jac0.filter(|j| j.ncols() == n + 1) {
        let mut j = j0.clone();
        let (steps, done) =
            broyden_steps(lay, &mut th, &mut res, None, tg, opt, &mut j, &mut recorded);
        if done {
            return NewtonResult {
                theta: th,
                residual: res,
                iterations: steps,
                jacobians,
                status: NewtonStatus::Converged,
                jacobian: Some(j),
                recorded,
            };
        }
        first = steps;
        last_jac = Some(j);
    }
    // corrections taken (Newton and chord steps)
    let mut taken = first;
    let mut history: Vec<f64> = Vec::new();
    for _ in first..opt.max_iter {
        let (r, mut jac) = match residual_jacobian(lay, &th, tg, &opt.ode) {
            Ok(x) => {
                jacobians += 1;
                x
            }
            Err(_) => {
                return NewtonResult {
                    theta: th,
                    residual: res,
                    iterations: taken,
                    jacobians,
                    status: NewtonStatus::Stalled,
                    recorded,
                    jacobian: last_jac,
                }
            }
        };
        res = norm_inf(&r);
        if res <= opt.tol {
            return NewtonResult {
                theta: th,
                residual: res,
                iterations: taken,
                jacobians,
                status: NewtonStatus::Converged,
                recorded,
                jacobian: Some(jac),
            };
        }
        // no tenfold decrease over the last STALL_WINDOW iterations at a large residual:
        // stalled (damped steps that keep max |R| at O(1) are far from any solution of this
        // topology; the cold solve has other candidates)
        history.push(res);
        let k = history.len();
        if k > STALL_WINDOW && res > STALL_FLOOR && res > 0.1 * history[k - 1 - STALL_WINDOW] {
            return NewtonResult {
                theta: th,
                residual: res,
                iterations: taken,
                jacobians,
                status: NewtonStatus::Stalled,
                recorded,
                jacobian: Some(jac),
            };
        }
        let dx = match solve_step(&jac.columns(0, n).into_owned(), &r) {
            Some(d) => d,
            None => {
                return NewtonResult {
                    theta: th,
                    residual: res,
                    iterations: taken,
                    jacobians,
                    status: NewtonStatus::Singular,
                    recorded,
                    jacobian: last_jac,
                }
            }
        };
        // limit angle-like steps, then backtrack on max |R|
        let mut lam = 1.0f64;
        for i in 0..n {
            let cap = 0.3 * th[i].abs().max(1.0);
            if dx[i].abs() * lam > cap {
                lam = cap / dx[i].abs();
            }
        }
        let mut accepted = false;
        let mut r_acc: Option<Vec<f64>> = None;
        for _ in 0..opt.max_backtracks {
            let trial: Vec<f64> = th
                .iter()
                .enumerate()
                .map(|(i, &x)| if i < n { x + lam * dx[i] } else { x })
                .collect();
            if let Ok((rt, rect)) = residual_recorded(lay, &trial, tg, &opt.ode) {
                let rn = norm_inf(&rt);
                if rn.is_finite() && (rn < res * (1.0 - 1e-4 * lam) || (lam < 1e-3 && rn < res)) {
                    recorded = Some(rect);
                    r_acc = Some(rt);
                    th = trial;
                    res = rn;
                    accepted = true;
                    break;
                }
            }
            lam *= 0.5;
        }
        if !accepted {
            return NewtonResult {
                theta: th,
                residual: res,
                iterations: taken,
                jacobians,
                status: NewtonStatus::Stalled,
                recorded,
                jacobian: Some(jac),
            };
        }
        taken += 1;
        if res <= opt.tol {
            // converged at the accepted point: no further Jacobian needed
            return NewtonResult {
                theta: th,
                residual: res,
                iterations: taken,
                jacobians,
                status: NewtonStatus::Converged,
                recorded,
                jacobian: Some(jac),
            };
        }
        if lam == 1.0 {
            // a full step: in Newton's region of fast convergence, where chord / Broyden
            // steps with this Jacobian are much cheaper than a fresh one
            let (steps, done) = broyden_steps(
                lay,
                &mut th,
                &mut res,
                r_acc.take(),
                tg,
                opt,
                &mut jac,
                &mut recorded,
            );
            taken += steps;
            if done {
                return NewtonResult {
                    theta: th,
                    residual: res,
                    iterations: taken,
                    jacobians,
                    status: NewtonStatus::Converged,
                    recorded,
                    jacobian: Some(jac),
                };
            }
        }
        last_jac = Some(jac);
    }
    let r = residual(lay, &th, tg, &opt.ode, None)
        .map(|r| norm_inf(&r))
        .unwrap_or(f64::INFINITY);
    let status = if r <= opt.tol {
        NewtonStatus::Converged
    } else {
        NewtonStatus::MaxIterations
    };
    NewtonResult {
        theta: th,
        residual: r,
        iterations: opt.max_iter,
        jacobians,
        status,
        recorded,
        jacobian: last_jac,
    }
}

/// Physical read-out of a solved θ: energies, forces, profile samples.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Evaluation {
    /// Total energy E/κ.
    pub energy: f64,
    /// Bending part.
    pub bending: f64,
    /// Flexoelectric part.
    pub flexo: f64,
    /// Reduced area reached.
    pub area: f64,
    /// Reduced volume reached.
    pub volume: f64,
    /// The wall's contact segments [from, to] (polar angles from the south pole; from = to:
    /// ring), in profile order; self-contact rings are in `self_rings` (so with them these
    /// do not line up with the topology's contacts).
    pub contacts: Vec<[f64; 2]>,
    /// Line force at every contact edge and ring, with its polar angle: (t, F).
    pub line_forces: Vec<[f64; 2]>,
    /// Smallest reaction per unit area over the contact set (None without bands/caps).
    pub contact_pressure_min: Option<f64>,
    /// Smallest line force (None without edges).
    pub line_force_min: Option<f64>,
    /// Norm of the total wall force (its z component; the others vanish by symmetry).
    pub wall_force_total: f64,
    /// max |ℋ| over the free segments' samples.
    pub hamiltonian_max: f64,
    /// Largest |x| of the free segments.
    pub max_radius: f64,
    /// Smallest ρ inside free segments away from the axis ends (negative: crossed).
    pub min_rho_interior: f64,
    /// Whether the profile crosses itself.
    pub self_intersecting: bool,
    /// Smallest meridional curvature ψ' at a wall ring minus 1 (must be ≥ 0 to stay
    /// inside).
    pub ring_curvature_margin: Option<f64>,
    /// Smallest margin of a self-contact ring's curvature condition (must be ≥ 0): at a
    /// shell ring −ψ' − 1/(1 − d) (inside the shell), at a neck −sin ψ ψ' (ρ minimal).
    pub self_ring_margin: Option<f64>,
    /// The self-contact rings, in profile order (a pair: ring, then partner).
    pub self_rings: Vec<SelfRingForce>,
    /// Profile samples: (s, ρ, z, ψ, u, contact).
    #[serde(skip)]
    pub samples: Vec<ProfileSample>,
    /// ∂E*/∂e by Hellmann–Feynman: J = ½∫((z·n)² − 1) dA (integrated along the profile).
    pub flexo_integral: f64,
}

/// A self-contact ring of a solved profile ([`ContactKind::SelfRing`], its partner).
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct SelfRingForce {
    /// Arc length from the south axis point.
    pub s: f64,
    /// Distance from the axis.
    pub rho: f64,
    /// Height.
    pub z: f64,
    /// Tangent angle.
    pub psi: f64,
    /// Line force per unit length pushing it away from its partner, F = G/(2ρ) (κ/R; ≥ 0
    /// in a valid state), G the normal momentum jump (π-scaled: the pair's ring forces
    /// 2πρF are equal and opposite).
    pub force: f64,
    /// The momentum jump along the pair's normal n̂, G (ring 1: Δp·n̂; the partner:
    /// −Δp·n̂): equal on both rings of a solved pair. A shell ring: Δp·(sin t, −cos t).
    pub jump: f64,
    /// A ring on the shell ([`ContactKind::ShellRing`]): its polar angle t.
    pub shell_angle: Option<f64>,
    /// A closed neck ([`ContactKind::NeckRing`]; G = −Δp_ρ).
    pub neck: bool,
}

impl SelfRingForce {
    /// Its kind as the JSON `contact_zones` name it: "neck", "shell_ring" or "self_ring".
    pub fn kind(&self) -> &'static str {
        if self.neck {
            "neck"
        } else if self.shell_angle.is_some() {
            "shell_ring"
        } else {
            "self_ring"
        }
    }
    /// The ring at (ρ, z, ψ) = `at` with the momentum jump G along its push: F = G/(2ρ).
    fn new(at: [f64; 3], g: f64, shell_angle: Option<f64>, neck: bool) -> SelfRingForce {
        SelfRingForce {
            s: f64::NAN,
            rho: at[0],
            z: at[1],
            psi: at[2],
            force: g / (2.0 * at[0]),
            jump: g,
            shell_angle,
            neck,
        }
    }
}

/// The meridional curvature ψ' = p_ψ/(2ρ) − sin ψ/ρ of a state.
fn meridional_curvature(y: &[f64; NY]) -> f64 {
    y[3] / (2.0 * y[0]) - y[2].sin() / y[0]
}

/// Self-contact ring `k` of a solved θ_ext (its place `t` among the contacts): where it
/// is, its momentum jump along its push and line force, and the margin of its curvature
/// condition (a shell ring: −ψ' − 1/(1 − d), inside the shell; a neck: −sin ψ ψ', ρ
/// minimal; a ring pair: none), the smaller of its two sides.
fn self_ring_at(
    lay: &Layout,
    k: usize,
    th: &[f64],
    outs: &[SegOut<f64>],
    t: f64,
) -> (SelfRingForce, Option<f64>) {
    let left = &outs[lay.seg_before[k].expect("a self-contact ring follows a segment")];
    let right = &outs[lay.seg_after[k].expect("a self-contact ring precedes a segment")];
    let dp = [right.first[4] - left.last[4], right.pz - left.pz];
    let both = |m: &dyn Fn(&[f64; NY]) -> f64| Some(m(&left.last).min(m(&right.first)));
    match lay.topo.contacts[k] {
        ContactKind::NeckRing(nk) => {
            // pushed away from the axis by its mirror image
            let r = SelfRingForce::new(nk.point(t), -dp[0], None, true);
            (r, both(&|y| -nk.direction() * meridional_curvature(y)))
        }
        ContactKind::ShellRing(sh) => {
            // pushed inwards, along −(sin t, −cos t), by the sheet on the wall
            let g = dp[0] * t.sin() + dp[1] * (-t.cos());
            let r = SelfRingForce::new(sh.point(t), g, Some(t), false);
            (r, both(&|y| -meridional_curvature(y) - 1.0 / sh.radius()))
        }
        kind => {
            // a ring pair: the normal n̂ is its partner's facing, the ring pushed along −n̂
            // and the partner along n̂
            let ix = lay.self_idx[k].expect("a ring of a pair has its unknowns");
            let ring = [th[ix[0]], th[ix[1]], th[ix[2]]];
            let (at, nn, sign) = match kind {
                ContactKind::SelfPartner(f) => (
                    f.partner(ring[0], ring[1], ring[2]),
                    f.normal(ring[2]),
                    -1.0,
                ),
                _ => {
                    let f = lay.topo.contacts[k + 1..]
                        .iter()
                        .find_map(|c| match c {
                            ContactKind::SelfPartner(f) => Some(*f),
                            _ => None,
                        })
                        .expect("a self-contact ring has a partner");
                    (ring, f.normal(ring[2]), 1.0)
                }
            };
            let g = sign * (dp[0] * nn[0] + dp[1] * nn[1]);
            (SelfRingForce::new(at, g, None, false), None)
        }
    }
}

/// One sample of the profile.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct ProfileSample {
    /// Arc length from the south axis point.
    pub s: f64,
    /// Distance from the axis.
    pub rho: f64,
    /// Height.
    pub z: f64,
    /// Tangent angle.
    pub psi: f64,
    /// Energy density u = 2H² + (e/2)((z·n)² − 1).
    pub u: f64,
    /// On the wall.
    pub contact: bool,
    /// The momenta (p_ψ, p_ρ, p_z) of a free segment's sample (None on the wall and at
    /// the axis points): the seeds of a ring inserted there by continuation.
    #[serde(skip)]
    pub momenta: Option<[f64; 3]>,
}

/// Evaluates a (solved) θ_ext: energies, reactions and samples.
pub fn evaluate(
    lay: &Layout,
    th: &[f64],
    tg: &Targets,
    opt: &OdeOptions,
) -> Result<Evaluation, OdeFailure> {
    evaluate_recorded(lay, th, tg, opt, None)
}

/// [`evaluate`], reusing the integration `rec` of the last residual evaluation when it was
/// made at this very θ_ext (a Newton solve's final point: see [`NewtonResult::recorded`]).
pub fn evaluate_recorded(
    lay: &Layout,
    th: &[f64],
    tg: &Targets,
    opt: &OdeOptions,
    rec: Option<&Recorded>,
) -> Result<Evaluation, OdeFailure> {
    let fresh;
    let rec = match rec.filter(|r| r.theta == th) {
        Some(r) => r,
        None => {
            fresh = residual_recorded(lay, th, tg, opt)?.1;
            &fresh
        }
    };
    let (outs, recs) = (&rec.outs, &rec.recs);
    let (sigma, p, e) = (th[I_SIGMA], th[I_P], th[lay.n]);
    let mut area = 0.0;
    let mut vol = 0.0;
    let mut eb = 0.0;
    let mut ef = 0.0;
    for o in outs {
        area += o.integrals[0];
        vol += o.integrals[1];
        eb += o.integrals[2];
        ef += o.integrals[3];
    }
    let mut contacts = Vec::new();
    let mut self_rings: Vec<SelfRingForce> = Vec::new();
    let mut line_forces = Vec::new();
    let mut pmin: Option<f64> = None;
    let mut fz = 0.0;
    let mut ring_margin: Option<f64> = None;
    let mut self_margin: Option<f64> = None;
    let g0 = 2.0 * sigma + p;
    let react = |t: f64| wall_reaction(t, sigma, p, e);
    let nhat = |t: f64| [t.sin(), -t.cos()];
    let m = lay.topo.contacts.len();
    for k in 0..m {
        let kind = lay.topo.contacts[k];
        let (ia, ib) = lay.contact_idx[k];
        let ta = ia.map(|i| th[i]).unwrap_or(0.0);
        let tb = ib.map(|i| th[i]).unwrap_or(PI);
        contacts.push([ta, tb]);
        if !kind.is_wall() {
            let (r, margin) = self_ring_at(lay, k, th, outs, ta);
            if let Some(t) = r.shell_angle {
                // a shell ring's push goes through the outer sheet to the wall
                fz += r.force * t.cos() * 2.0 * PI * r.rho;
            }
            self_rings.push(r);
            if let Some(mg) = margin {
                self_margin = Some(self_margin.map_or(mg, |x: f64| x.min(mg)));
            }
            continue;
        }
        let line = |t: f64, dp: [f64; 2]| {
            let nn = nhat(t);
            (dp[0] * nn[0] + dp[1] * nn[1]) / (2.0 * t.sin())
        };
        if kind == ContactKind::Ring {
            let left = &outs[lay.seg_before[k].unwrap()];
            let ri = lay.seg_after[k].unwrap();
            let right = &outs[ri];
            let dp = [right.first[4] - left.last[4], right.pz - left.pz];
            let f = line(ta, dp);
            line_forces.push([ta, f]);
            fz += f * ta.cos() * 2.0 * PI * ta.sin();
            // ψ' = p_ψ/(2ρ) − sinψ/ρ on both sides
            for y in [&left.last, &right.first] {
                let dpsi = y[3] / (2.0 * y[0]) - y[2].sin() / y[0];
                let mg = dpsi - 1.0;
                ring_margin = Some(ring_margin.map_or(mg, |x: f64| x.min(mg)));
            }
            continue;
        }
        let w = wall_integrals(ta, tb);
        area += w[0];
        vol += w[1];
        eb += w[2];
        ef += w[3];
        // reactions on [ta, tb]
        let mut fmin = react(ta).min(react(tb));
        if ta < PI / 2.0 && tb > PI / 2.0 {
            fmin = fmin.min(react(PI / 2.0));
        }
        pmin = Some(pmin.map_or(fmin, |x: f64| x.min(fmin)));
        let (ua, ub) = (ta.cos(), tb.cos());
        let prim = |u: f64| g0 * u * u / 2.0 - e * u.powi(4) / 2.0;
        fz += 2.0 * PI * (prim(ub) - prim(ua));
        if let Some(si) = lay.seg_before[k] {
            let fr = &outs[si];
            let (_, pw) = wall_state(ta, sigma, p, e);
            let f = line(ta, [pw[0] - fr.last[4], pw[1] - fr.pz]);
            line_forces.push([ta, f]);
            fz += f * ta.cos() * 2.0 * PI * ta.sin();
        }
        if let Some(si) = lay.seg_after[k] {
            let fr = &outs[si];
            let (_, pw) = wall_state(tb, sigma, p, e);
            let f = line(tb, [fr.first[4] - pw[0], fr.pz - pw[1]]);
            line_forces.push([tb, f]);
            fz += f * tb.cos() * 2.0 * PI * tb.sin();
        }
    }
    // samples, in profile order
    let mut samples: Vec<ProfileSample> = Vec::new();
    let mut hmax = 0.0f64;
    let mut rmax = 0.0f64;
    let mut rho_min = f64::INFINITY;
    let mut s_acc = 0.0;
    // the wall's samples are chords of the unit circle, 1.25e-5 inside it at a spacing of
    // 0.01: around a shell ring pressing on the wall from inside they are graded down to
    // 4.7e-6 (sagitta 3e-12) over ±0.03, so that the gap measured on the samples is the ring's d
    let shell_angles: Vec<f64> = self_rings.iter().filter_map(|r| r.shell_angle).collect();
    let push_wall = |samples: &mut Vec<ProfileSample>, s0: f64, ta: f64, tb: f64| {
        let nn = (((tb - ta) / 0.01).ceil() as usize).max(2);
        let mut ts: Vec<f64> = (0..=nn)
            .map(|i| ta + (tb - ta) * i as f64 / nn as f64)
            .collect();
        for &tr in shell_angles.iter().filter(|&&t| t > ta && t < tb) {
            const J: usize = 80;
            for j in 0..=J {
                let off = 0.03 * (j as f64 / J as f64).powi(2);
                ts.extend(
                    [tr - off, tr + off]
                        .into_iter()
                        .filter(|&t| t > ta && t < tb),
                );
            }
        }
        ts.sort_by(f64::total_cmp);
        ts.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
        for t in ts {
            let u = 2.0 - 0.5 * e * t.sin().powi(2);
            samples.push(ProfileSample {
                s: s0 + (t - ta),
                rho: t.sin(),
                z: -t.cos(),
                psi: t,
                u,
                contact: true,
                momenta: None,
            });
        }
    };
    // profile order: [south segment] contact 0 [segment] contact 1 ... [end segment]
    let mut order: Vec<(bool, usize)> = Vec::new(); // (is_contact, index)
    if m == 0 {
        order.push((false, 0));
        order.push((false, 1));
    } else {
        if let Some(s0) = lay.seg_before[0] {
            order.push((false, s0));
        }
        for k in 0..m {
            order.push((true, k));
            if let Some(sa) = lay.seg_after[k] {
                order.push((false, sa));
            }
        }
    }
    for &(is_contact, idx) in &order {
        if is_contact {
            let [ta, tb] = contacts[idx];
            let kind = lay.topo.contacts[idx];
            if kind.is_wall() && kind != ContactKind::Ring {
                push_wall(&mut samples, s_acc, ta, tb);
                s_acc += tb - ta;
            }
            if !kind.is_wall() {
                let j = lay.topo.contacts[..idx]
                    .iter()
                    .filter(|c| !c.is_wall())
                    .count();
                self_rings[j].s = s_acc;
            }
            continue;
        }
        let si = idx;
        let spec = &lay.segs[si];
        let lp = local_params::<f64>(spec, th, |x, _| x);
        let len = lp[SL];
        let o = &outs[si];
        let k = Coeffs {
            sigma,
            p,
            e,
            pz: o.pz,
        };
        let rec = &recs[si];
        let backward = spec.kind == SegKind::AxisNorth;
        let s_off = if spec.kind == SegKind::AxisSouth {
            S_AXIS.min(0.25 * len)
        } else {
            0.0
        };
        let u_off = if backward {
            S_AXIS.min(0.25 * len)
        } else {
            0.0
        };
        let mut pts: Vec<(f64, [f64; NY])> = rec
            .iter()
            .map(|(tau, y)| {
                let s = if backward {
                    len - u_off - tau * (len - u_off)
                } else {
                    s_off + tau * (len - s_off)
                };
                (s, *y)
            })
            .collect();
        if backward {
            pts.reverse();
        }
        if spec.kind == SegKind::AxisSouth {
            samples.push(ProfileSample {
                s: s_acc,
                rho: 0.0,
                z: o.first[1],
                psi: 0.0,
                u: f64::NAN,
                contact: false,
                momenta: None,
            });
        }
        for (s, y) in &pts {
            let h = ode::hamiltonian(y, &k);
            hmax = hmax.max(h.abs());
            rmax = rmax.max((y[0] * y[0] + y[1] * y[1]).sqrt());
            rho_min = rho_min.min(y[0]);
            let u = y[3] * y[3] / (8.0 * y[0] * y[0]) - 0.5 * e * y[2].sin().powi(2);
            samples.push(ProfileSample {
                s: s_acc + s,
                rho: y[0],
                z: y[1],
                psi: y[2],
                u,
                contact: false,
                momenta: Some([y[3], y[4], o.pz]),
            });
        }
        if backward {
            samples.push(ProfileSample {
                s: s_acc + len,
                rho: 0.0,
                z: o.last[1],
                psi: PI,
                u: f64::NAN,
                contact: false,
                momenta: None,
            });
        }
        s_acc += len;
    }
    // fill the axis-point energy densities from their neighbours
    for i in 0..samples.len() {
        if samples[i].u.is_nan() {
            let j = if i + 1 < samples.len() {
                i + 1
            } else {
                i.saturating_sub(1)
            };
            samples[i].u = samples[j].u;
        }
    }
    // the evaluation's contacts are the wall's
    let contacts: Vec<[f64; 2]> = contacts
        .into_iter()
        .zip(&lay.topo.contacts)
        .filter(|(_, k)| k.is_wall())
        .map(|(c, _)| c)
        .collect();
    let self_intersecting = polyline_self_intersects(&samples);
    let lf_min = line_forces
        .iter()
        .map(|x| x[1])
        .fold(None, |a: Option<f64>, b| Some(a.map_or(b, |a| a.min(b))));
    let flexo_integral = ef;
    let ef = e * ef;
    let _ = tg;
    Ok(Evaluation {
        energy: eb + ef,
        bending: eb,
        flexo: ef,
        area: area / (4.0 * PI),
        volume: vol / (4.0 * PI / 3.0),
        contacts,
        line_forces,
        contact_pressure_min: pmin,
        line_force_min: lf_min,
        wall_force_total: fz.abs(),
        hamiltonian_max: hmax,
        max_radius: rmax,
        min_rho_interior: rho_min,
        self_intersecting,
        ring_curvature_margin: ring_margin,
        self_ring_margin: self_margin,
        self_rings,
        samples,
        flexo_integral,
    })
}

/// Whether the meridian polyline (ρ ≥ 0 half-plane) crosses itself. Adjacent segments and
/// the reflected copy across the axis are not considered (ρ < 0 is flagged separately).
pub fn polyline_self_intersects(samples: &[ProfileSample]) -> bool {
    // drop near-coincident consecutive points (segment junctions match to ~1e-14; a tiny
    // zig-zag there is not a crossing)
    let mut pts: Vec<[f64; 2]> = Vec::with_capacity(samples.len());
    for p in samples {
        let q = [p.rho, p.z];
        if let Some(l) = pts.last() {
            if (l[0] - q[0]).hypot(l[1] - q[1]) < 1e-9 {
                continue;
            }
        }
        pts.push(q);
    }
    let n = pts.len();
    if n < 4 {
        return false;
    }
    // sort segments by min z for a sweep
    let mut idx: Vec<usize> = (0..n - 1).collect();
    let zmin = |i: usize| pts[i][1].min(pts[i + 1][1]);
    let zmax = |i: usize| pts[i][1].max(pts[i + 1][1]);
    idx.sort_by(|&a, &b| {
        zmin(a)
            .partial_cmp(&zmin(b))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    for (ii, &i) in idx.iter().enumerate() {
        let top = zmax(i);
        for &j in &idx[ii + 1..] {
            if zmin(j) > top {
                break;
            }
            if i.abs_diff(j) <= 1 {
                continue;
            }
            if segments_cross(pts[i], pts[i + 1], pts[j], pts[j + 1]) {
                return true;
            }
        }
    }
    false
}

fn segments_cross(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> bool {
    let orient = |p: [f64; 2], q: [f64; 2], r: [f64; 2]| {
        (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])
    };
    let d1 = orient(a, b, c);
    let d2 = orient(a, b, d);
    let d3 = orient(c, d, a);
    let d4 = orient(c, d, b);
    (d1 * d2 < 0.0) && (d3 * d4 < 0.0)
}
