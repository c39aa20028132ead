//! The force evaluation of one mechanical step, as plain kernels over slices that the step
//! (`MechanicalProblem::compute_forces`) runs on ranges in parallel and the unit tests run as
//! they are:
//!
//! 1. [`joint_pass`]: the Munjiza/Yan law of every joint in a range, its forces written
//!    straight into its slot: `[fx, fy]` on its node 0 then on its node 1 (face A's ends; face
//!    B's nodes 2 and 3 carry minus those of nodes 0 and 1), zero where it is broken. Each
//!    joint writes only its own slot, so ranges run in parallel without locks; damage grows
//!    and breakages are collected in joint order.
//! 2. [`triangle_pass`]: per triangle of a range, in one sweep over memory, the node forces
//!    `f = f_ext + f_CST + slot(edge 0) + slot(edge 1) + slot(edge 2) + f_contact`, summed in
//!    this fixed order (so a node's force does not depend on the partition), the largest
//!    unbalanced free component and the force scale of the relative residual. Edge `e` of
//!    triangle `t` finds its joint's slot by [`edge_slot_refs`] (one entry per edge: face A's
//!    slot as it is, face B's negated and in reverse node order, or a slot that stays zero).
//!
//! One slot per joint (32 B) rather than one per triangle edge (2 per joint): half the joint
//! pass's stores, all of them in joint order (the per-edge stores were its largest cost at
//! 10^6 triangles: write-allocate misses), and 36 B per triangle less state.
//!
//! Kernels never see MPI and never allocate (except a breakage pushing onto its vector).

use super::conditions::NodeConditions;
use super::cst::{cst_forces, cst_forces_lanes, CstGeometry, CST_LANES};
use super::joint::{
    intact_joint_forces, intact_joint_forces_lanes, joint_response, joint_response_frozen,
    with_offset, BreakMode, IntactConstants, JointGeometry, LANES,
};
use super::material::{Assignment, ElasticConstants, JointMaterial};
use std::ops::Range;

/// The triangle pass's reference of every edge of triangles `0 .. n_tri` to its joint's slot:
/// `2 j` where the triangle is face A of joint `j` (node 0 is corner `e`), `2 j + 1` where it
/// is face B (node 3 is corner `e`), `2 geom.len()` where the edge carries no joint (slot
/// `geom.len()`, which stays zero). Joints whose faces lie beyond `n_tri` (ghosts) are skipped.
pub fn edge_slot_refs(geom: &JointGeometry, n_tri: usize) -> Vec<[u32; 3]> {
    assert!(
        2 * geom.len() < u32::MAX as usize,
        "edge_slot_refs: too many joints for 32-bit slot references"
    );
    let none = 2 * geom.len() as u32;
    let mut refs = vec![[none; 3]; n_tri];
    for (j, nd) in geom.nodes.iter().enumerate() {
        for (side, node) in [(0, nd[0]), (1, nd[3])] {
            let (t, e) = (node as usize / 3, node as usize % 3);
            if t < n_tri {
                refs[t][e] = 2 * j as u32 + side;
            }
        }
    }
    refs
}

/// A joint that broke in a pass: local joint id, the law's verdict, and the midpoint of its
/// four nodes (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointBreak {
    pub joint: usize,
    pub mode: BreakMode,
    pub d_mode1: f64,
    pub d_mode2: f64,
    pub x: f64,
    pub y: f64,
}

/// What the joint pass reads.
#[derive(Clone, Copy)]
pub struct JointInputs<'a> {
    pub geom: &'a JointGeometry,
    pub mats: Assignment<'a, JointMaterial>,
    /// The intact branch's constants of the same materials (same assignment).
    pub intact: Assignment<'a, IntactConstants>,
    pub x: &'a [f64],
    pub y: &'a [f64],
    /// Newton's frozen law: damage held, shear strength at these compressions (per joint);
    /// `None`: the full law, damage grows, joints break.
    pub frozen_sigma_n: Option<&'a [[f64; 2]]>,
    /// Adaptive joints (`mechanics::ties`): per joint, tied (no force: its corners move as
    /// one) and the opening and slip an activated joint's law starts from.
    pub ties: Option<(&'a [bool], &'a [[f64; 2]])>,
}

/// Joints `range`: forces into `slots`, damage and breakage into `damage` and `broken` (the
/// range's entries: `slots[k]` and `damage[k]` are joint `range.start + k`'s), breakages
/// appended to `breaks` in joint order.
pub fn joint_pass(
    inp: &JointInputs<'_>,
    range: Range<usize>,
    damage: &mut [f64],
    broken: &mut [bool],
    slots: &mut [[f64; 4]],
    breaks: &mut Vec<JointBreak>,
) {
    let g = inp.geom;
    assert!(
        damage.len() == range.len()
            && broken.len() == range.len()
            && slots.len() == range.len()
            && range.end <= g.len(),
        "joint_pass: state slices must cover the range"
    );
    let (x, y) = (inp.x, inp.y);
    let first = range.start;
    // batches of LANES joints that are all undamaged and unbroken (the common case; full
    // law, no ties): the intact branch vectorised, a lane that left it by the scalar path
    let batched = inp.frozen_sigma_n.is_none() && inp.ties.is_none();
    let far = x.len() >= PREFETCH_FROM_NODES;
    let mut done = 0;
    if batched {
        while done + LANES <= range.len() {
            let b = done..done + LANES;
            if broken[b.clone()].iter().any(|&v| v) || damage[b.clone()].iter().any(|&d| d != 0.0) {
                for k in b {
                    joint_one(inp, first + k, k, damage, broken, slots, breaks);
                }
                done += LANES;
                continue;
            }
            if far {
                // face B's triangle lies anywhere along the joint order (face A's streams)
                for j in
                    first + done + JOINTS_AHEAD..(first + done + JOINTS_AHEAD + LANES).min(g.len())
                {
                    let b = g.nodes[j][2] as usize;
                    prefetch(&x[b]);
                    prefetch(&y[b]);
                }
            }
            let mut px = [[0.0; LANES]; 4];
            let mut py = [[0.0; LANES]; 4];
            let mut h = [0.0; LANES];
            let mut orient = [0.0; LANES];
            for l in 0..LANES {
                let j = first + done + l;
                let nd = g.nodes[j];
                for n in 0..4 {
                    px[n][l] = x[nd[n] as usize];
                    py[n][l] = y[nd[n] as usize];
                }
                h[l] = g.h[j];
                orient[l] = g.orient[j];
            }
            let kc: [IntactConstants; LANES] =
                std::array::from_fn(|l| *inp.intact.get(first + done + l));
            let (f, ok) = intact_joint_forces_lanes(&kc, &h, &orient, &px, &py);
            for l in 0..LANES {
                let (k, j) = (done + l, first + done + l);
                if ok[l] {
                    slots[k] = [f[0][l], f[1][l], f[2][l], f[3][l]];
                } else {
                    joint_one(inp, j, k, damage, broken, slots, breaks);
                }
            }
            done += LANES;
        }
    }
    for k in done..range.len() {
        joint_one(inp, first + k, k, damage, broken, slots, breaks);
    }
}

/// From this many nodes on (200,000 triangles: the mechanical state, ~90 MB, leaves the
/// last-level cache) the passes prefetch what they gather: the joint pass the positions of
/// face B's first node [`JOINTS_AHEAD`] joints ahead, the triangle pass the joint slots of its
/// edges [`TRIANGLES_AHEAD`] triangles ahead. Measured on one thread (BENCHMARKS.md, session
/// 13): 10^6 triangles 12.5 -> 15.4 M triangle-steps/s (joint pass 41 -> 29 ns per triangle),
/// 3 x 10^5 15.2 -> 16.2 M; at 10^5, where the state is cache-resident, it cost 7 %.
const PREFETCH_FROM_NODES: usize = 600_000;
const JOINTS_AHEAD: usize = 32;
const TRIANGLES_AHEAD: usize = 16;

/// A hint to bring `v`'s cache line into the cache (no effect on any result).
#[inline(always)]
fn prefetch(v: &f64) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch hint reads nothing and cannot fault; the pointer is a reference's
    unsafe {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        _mm_prefetch::<_MM_HINT_T0>(v as *const f64 as *const i8);
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = v;
}

/// Joint `j` (entry `k` of the range's state slices) by the scalar path of [`joint_pass`].
#[inline(always)]
fn joint_one(
    inp: &JointInputs<'_>,
    j: usize,
    k: usize,
    damage: &mut [f64],
    broken: &mut [bool],
    slots: &mut [[f64; 4]],
    breaks: &mut Vec<JointBreak>,
) {
    let g = inp.geom;
    let (x, y) = (inp.x, inp.y);
    let nd = g.nodes[j];
    if inp.ties.is_some_and(|(tied, _)| tied[j]) {
        // a tied joint's slot stays as it was made: zero (a joint is tied only from the
        // start)
        return;
    }
    if broken[k] {
        slots[k] = [0.0; 4];
        return;
    }
    // (written out: `nd.map` is not always inlined, and a call per joint costs)
    let at = |i: u32| [x[i as usize], y[i as usize]];
    let mut p = [at(nd[0]), at(nd[1]), at(nd[2]), at(nd[3])];
    if let Some((_, off)) = inp.ties {
        p = with_offset(p, g.orient[j], off[j]);
    }
    if damage[k] == 0.0 && inp.frozen_sigma_n.is_none() {
        // the common case: undamaged and before the peak
        if let Some(f) = intact_joint_forces(inp.intact.get(j), g.h[j], g.orient[j], p) {
            slots[k] = [f[0], f[1], f[2], f[3]];
            return;
        }
    }
    let m = inp.mats.get(j);
    let r = match inp.frozen_sigma_n {
        Some(sn) => joint_response_frozen(m, g.h[j], g.orient[j], damage[k], sn[j], p),
        None => {
            let r = joint_response(m, g.h[j], g.orient[j], damage[k], p);
            if r.damage != damage[k] {
                damage[k] = r.damage;
            }
            if let Some((mode, d1, d2)) = r.broke {
                broken[k] = true;
                breaks.push(JointBreak {
                    joint: j,
                    mode,
                    d_mode1: d1,
                    d_mode2: d2,
                    x: 0.25 * (p[0][0] + p[1][0] + p[2][0] + p[3][0]),
                    y: 0.25 * (p[0][1] + p[1][1] + p[2][1] + p[3][1]),
                });
            }
            r
        }
    };
    let f = r.force;
    slots[k] = [f[0], f[1], f[2], f[3]];
}

/// What the triangle pass reads (owned triangles; node arrays indexed `3t + corner`).
#[derive(Clone, Copy)]
pub struct TriangleInputs<'a> {
    pub geom: &'a CstGeometry,
    pub mats: &'a [ElasticConstants],
    pub tri_mat: &'a [u32],
    /// Temperature rise per triangle (K).
    pub delta_t: &'a [f64],
    pub x: &'a [f64],
    pub y: &'a [f64],
    /// Triangle masses (a node carries a third: its gravity force).
    pub tri_mass: &'a [f64],
    /// Loads and supports where a node has them.
    pub conditions: &'a NodeConditions,
    /// Joint forces, one slot per joint and a last one that stays zero (see the module
    /// comment).
    pub slots: &'a [[f64; 4]],
    /// Each triangle edge's slot reference ([`edge_slot_refs`]).
    pub edge_slot: &'a [[u32; 3]],
    /// Contact node forces, where contact runs.
    pub contact: Option<(&'a [f64], &'a [f64])>,
}

/// Node forces of triangles `first .. first + fx.len() / 3` into `fx`, `fy` (their entries);
/// returns `[largest unbalanced free component, force scale]`: the scale is the largest of the
/// internal, external and contact node forces and of the thermal force `|beta dT| sqrt(2 A) / 2`.
pub fn triangle_pass(
    inp: &TriangleInputs<'_>,
    first: usize,
    fx: &mut [f64],
    fy: &mut [f64],
) -> [f64; 2] {
    let n = fx.len() / 3;
    assert!(
        fx.len() == 3 * n && fy.len() == 3 * n && first + n <= inp.conditions.row.len(),
        "triangle_pass: force slices must cover whole triangles in range"
    );
    let g = inp.geom;
    let mut maxima = [0.0f64; 2];
    let far = inp.x.len() >= PREFETCH_FROM_NODES;
    // the CST forces in batches of CST_LANES triangles (vectorised, bitwise the scalar
    // function's), the rest per triangle
    let mut k = 0;
    while k + CST_LANES <= n {
        let t0 = first + k;
        if far {
            let ahead = t0 + TRIANGLES_AHEAD;
            for t in ahead..(ahead + CST_LANES).min(inp.edge_slot.len()) {
                for r in inp.edge_slot[t] {
                    prefetch(&inp.slots[(r >> 1) as usize][0]);
                }
            }
        }
        let mut inv0 = [[0.0; 4]; CST_LANES];
        let mut area = [0.0; CST_LANES];
        let mut mats = [&inp.mats[0]; CST_LANES];
        let mut xs = [[0.0; 3]; CST_LANES];
        let mut ys = [[0.0; 3]; CST_LANES];
        let mut dt = [0.0; CST_LANES];
        for l in 0..CST_LANES {
            let t = t0 + l;
            mats[l] = &inp.mats[inp.tri_mat[t] as usize];
            inv0[l] = g.inv0[t];
            area[l] = g.area[t];
            xs[l] = [inp.x[3 * t], inp.x[3 * t + 1], inp.x[3 * t + 2]];
            ys[l] = [inp.y[3 * t], inp.y[3 * t + 1], inp.y[3 * t + 2]];
            dt[l] = inp.delta_t[t];
        }
        let forces = cst_forces_lanes(&inv0, &area, mats, &xs, &ys, &dt);
        for (l, force) in forces.into_iter().enumerate() {
            finish_triangle(inp, first, k + l, force, fx, fy, &mut maxima);
        }
        k += CST_LANES;
    }
    for k in k..n {
        let t = first + k;
        let i0 = 3 * t;
        let m = &inp.mats[inp.tri_mat[t] as usize];
        let xs = [inp.x[i0], inp.x[i0 + 1], inp.x[i0 + 2]];
        let ys = [inp.y[i0], inp.y[i0 + 1], inp.y[i0 + 2]];
        let force = cst_forces(&g.inv0[t], g.area[t], m, xs, ys, inp.delta_t[t]);
        finish_triangle(inp, first, k, force, fx, fy, &mut maxima);
    }
    maxima
}

/// The rest of triangle `first + k`'s node forces after its CST forces `force`: loads, joint
/// slots and contact summed in the fixed order into entry `k` of `fx`, `fy`, and the maxima
/// `[rmax, fmax]` updated (see [`triangle_pass`]).
#[inline(always)]
fn finish_triangle(
    inp: &TriangleInputs<'_>,
    first: usize,
    k: usize,
    force: [[f64; 2]; 3],
    fx: &mut [f64],
    fy: &mut [f64],
    [rmax, fmax]: &mut [f64; 2],
) {
    let g = inp.geom;
    let t = first + k;
    let i0 = 3 * t;
    let m = &inp.mats[inp.tri_mat[t] as usize];
    let th = m.beta * inp.delta_t[t];
    if th != 0.0 {
        *fmax = maxf(*fmax, 0.5 * th.abs() * (2.0 * g.area[t]).sqrt());
    }
    let row = inp.conditions.of_triangle(t);
    let mut f = force;
    *fmax = maxf(*fmax, max_abs6(force));
    let ext = match row {
        Some(r) => Some(r.ext),
        None if inp.conditions.has_gravity() => {
            let g = inp.conditions.gravity_force(inp.tri_mass[t] / 3.0);
            Some([g; 3])
        }
        None => None,
    };
    if let Some(ext) = ext {
        for c in 0..3 {
            let [ex, ey] = ext[c];
            let [ix, iy] = force[c];
            *fmax = maxf(*fmax, maxf(ex.abs(), ey.abs()));
            f[c] = [ex + ix, ey + iy];
        }
    }
    // the joints on edges 0, 1, 2 in turn: edge e acts on corners e and e + 1
    // (face B: minus face A's forces, node 3's on corner e, node 2's on corner e + 1; the
    // sign by a multiplication, exact, and the order by an index: no branch)
    for e in 0..3 {
        let r = inp.edge_slot[t][e];
        let s = &inp.slots[(r >> 1) as usize];
        let face_b = (r & 1) as usize;
        let sign = 1.0 - 2.0 * face_b as f64;
        let (ia, ib) = (2 * face_b, 2 - 2 * face_b);
        let (a, b) = (e, (e + 1) % 3);
        f[a][0] += sign * s[ia];
        f[a][1] += sign * s[ia + 1];
        f[b][0] += sign * s[ib];
        f[b][1] += sign * s[ib + 1];
    }
    if let Some((cfx, cfy)) = inp.contact {
        for c in 0..3 {
            let (cx, cy) = (cfx[i0 + c], cfy[i0 + c]);
            *fmax = maxf(*fmax, maxf(cx.abs(), cy.abs()));
            f[c][0] += cx;
            f[c][1] += cy;
        }
    }
    for c in 0..3 {
        fx[3 * k + c] = f[c][0];
        fy[3 * k + c] = f[c][1];
    }
    match row {
        Some(r) if r.supported => {
            for (c, [a, b]) in f.iter().enumerate() {
                if r.fixed[c][0].is_nan() {
                    *rmax = maxf(*rmax, a.abs());
                }
                if r.fixed[c][1].is_nan() {
                    *rmax = maxf(*rmax, b.abs());
                }
            }
        }
        _ => *rmax = maxf(*rmax, max_abs6(f)),
    }
}

/// `max(a, b)` as `f64::max` gives it where `a` is not NaN (a NaN `b` is ignored), in one
/// instruction: the maxima here start at 0 and are never NaN.
#[inline(always)]
fn maxf(a: f64, b: f64) -> f64 {
    if b > a {
        b
    } else {
        a
    }
}

/// The largest magnitude of three node forces, as a tree (no long dependency chain).
#[inline(always)]
fn max_abs6(f: [[f64; 2]; 3]) -> f64 {
    let a = maxf(f[0][0].abs(), f[0][1].abs());
    let b = maxf(f[1][0].abs(), f[1][1].abs());
    let c = maxf(f[2][0].abs(), f[2][1].abs());
    maxf(maxf(a, b), c)
}
