//! The force evaluation of one mechanical step, as plain kernels over slices that the step
//! (`MechanicalProblem::compute_forces`) runs on ranges in parallel and the unit tests run as
//! they are:
//!
//! 1. [`joint_pass`]: the Munjiza/Yan law of every joint in a range, its forces written
//!    straight into per-edge slots ([`EdgeSlots`]): slot `3t + e` holds the forces of the joint
//!    on edge `e` of triangle `t` on that edge's two nodes, `[fx, fy]` of node `3t + e` then of
//!    node `3t + (e + 1) % 3` (zero where the edge carries no intact joint). Every edge carries
//!    at most one joint (`JointGeometry::new` checks it), so joint ranges never write the same
//!    slot and need no locks; damage grows and breakages are collected in joint order.
//! 2. [`triangle_pass`]: per triangle of a range, in one sweep over memory, the node forces
//!    `f = f_ext + f_CST + slot(edge 0) + slot(edge 1) + slot(edge 2) + f_contact`, summed in
//!    this fixed order (so a node's force does not depend on the partition), the largest
//!    unbalanced free component and the force scale of the relative residual.
//!
//! Kernels never see MPI and never allocate (except a breakage pushing onto its vector).

use super::conditions::NodeConditions;
use super::cst::{cst_forces, CstGeometry};
use super::joint::{
    intact_joint_forces, intact_joint_forces_lanes, joint_response, joint_response_frozen,
    with_offset, BreakMode, IntactConstants, JointGeometry, LANES,
};
use super::material::{Assignment, ElasticConstants, JointMaterial};
use std::marker::PhantomData;
use std::ops::Range;

/// Shared write access to the per-edge slots of the joint forces (length: node entries).
///
/// Soundness: a slot is written only by the joint on its edge, and no edge carries two joints
/// (`JointGeometry::new` refuses that), so kernels on disjoint joint ranges write disjoint
/// slots. Reads happen only after the joint pass has finished (the `&mut` borrow this was made
/// from ends then).
#[derive(Clone, Copy)]
pub struct EdgeSlots<'a> {
    ptr: *mut [f64; 4],
    len: usize,
    _borrow: PhantomData<&'a mut [[f64; 4]]>,
}

// SAFETY: see the type's comment: concurrent writers never touch the same slot.
unsafe impl Send for EdgeSlots<'_> {}
unsafe impl Sync for EdgeSlots<'_> {}

impl<'a> EdgeSlots<'a> {
    /// A shared handle on `slots`.
    ///
    /// # Safety
    /// Whoever uses the handle concurrently must write disjoint slots: run [`joint_pass`] on
    /// disjoint joint ranges of one `JointGeometry` made by `JointGeometry::new` (which refuses
    /// two joints on one edge) and not changed since. A serial caller is always safe.
    pub unsafe fn new(slots: &'a mut [[f64; 4]]) -> Self {
        EdgeSlots {
            ptr: slots.as_mut_ptr(),
            len: slots.len(),
            _borrow: PhantomData,
        }
    }

    #[inline(always)]
    fn write(&self, i: usize, v: [f64; 4]) {
        assert!(i < self.len, "edge slot {i} out of range ({})", self.len);
        // SAFETY: in range (checked); exclusive per slot (the type's comment)
        unsafe { self.ptr.add(i).write(v) }
    }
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
/// range's entries: `damage[k]` is joint `range.start + k`), breakages appended to `breaks`
/// in joint order.
pub fn joint_pass(
    inp: &JointInputs<'_>,
    range: Range<usize>,
    damage: &mut [f64],
    broken: &mut [bool],
    slots: EdgeSlots<'_>,
    breaks: &mut Vec<JointBreak>,
) {
    let g = inp.geom;
    assert!(
        damage.len() == range.len() && broken.len() == range.len() && range.end <= g.len(),
        "joint_pass: state slices must cover the range"
    );
    let (x, y) = (inp.x, inp.y);
    let first = range.start;
    // batches of LANES joints that are all undamaged and unbroken (the common case; full
    // law, no ties): the intact branch vectorised, a lane that left it by the scalar path
    let batched = inp.frozen_sigma_n.is_none() && inp.ties.is_none();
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
            let mut px = [[0.0; LANES]; 4];
            let mut py = [[0.0; LANES]; 4];
            let mut h = [0.0; LANES];
            let mut orient = [0.0; LANES];
            let mut kc = [*inp.intact.get(first + done); LANES];
            for l in 0..LANES {
                let j = first + done + l;
                let nd = g.nodes[j];
                for n in 0..4 {
                    px[n][l] = x[nd[n] as usize];
                    py[n][l] = y[nd[n] as usize];
                }
                h[l] = g.h[j];
                orient[l] = g.orient[j];
                kc[l] = *inp.intact.get(j);
            }
            let (f, ok) = intact_joint_forces_lanes(&kc, &h, &orient, &px, &py);
            for l in 0..LANES {
                let (k, j) = (done + l, first + done + l);
                if ok[l] {
                    let nd = g.nodes[j];
                    slots.write(nd[0] as usize, [f[0][l], f[1][l], f[2][l], f[3][l]]);
                    slots.write(nd[3] as usize, [f[6][l], f[7][l], f[4][l], f[5][l]]);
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

/// Joint `j` (entry `k` of the range's state slices) by the scalar path of [`joint_pass`].
#[inline(always)]
fn joint_one(
    inp: &JointInputs<'_>,
    j: usize,
    k: usize,
    damage: &mut [f64],
    broken: &mut [bool],
    slots: EdgeSlots<'_>,
    breaks: &mut Vec<JointBreak>,
) {
    let g = inp.geom;
    let (x, y) = (inp.x, inp.y);
    {
        let nd = g.nodes[j];
        let (s0, s3) = (nd[0] as usize, nd[3] as usize);
        if inp.ties.is_some_and(|(tied, _)| tied[j]) {
            // a tied joint's slots stay as they were made: zero (a joint is tied only from
            // the start, and no other joint writes them)
            return;
        }
        if broken[k] {
            slots.write(s0, [0.0; 4]);
            slots.write(s3, [0.0; 4]);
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
                slots.write(s0, [f[0], f[1], f[2], f[3]]);
                slots.write(s3, [f[6], f[7], f[4], f[5]]);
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
        slots.write(s0, [f[0], f[1], f[2], f[3]]);
        slots.write(s3, [f[6], f[7], f[4], f[5]]);
    }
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
    /// Joint forces per edge (see the module comment).
    pub slots: &'a [[f64; 4]],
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
    let (mut rmax, mut fmax) = (0.0f64, 0.0f64);
    for k in 0..n {
        let t = first + k;
        let i0 = 3 * t;
        let m = &inp.mats[inp.tri_mat[t] as usize];
        let xs = [inp.x[i0], inp.x[i0 + 1], inp.x[i0 + 2]];
        let ys = [inp.y[i0], inp.y[i0 + 1], inp.y[i0 + 2]];
        let force = cst_forces(&g.inv0[t], g.area[t], m, xs, ys, inp.delta_t[t]);
        let th = m.beta * inp.delta_t[t];
        if th != 0.0 {
            fmax = maxf(fmax, 0.5 * th.abs() * (2.0 * g.area[t]).sqrt());
        }
        let row = inp.conditions.of_triangle(t);
        let mut f = force;
        fmax = maxf(fmax, max_abs6(force));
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
                fmax = maxf(fmax, maxf(ex.abs(), ey.abs()));
                f[c] = [ex + ix, ey + iy];
            }
        }
        // the joints on edges 0, 1, 2 in turn: edge e acts on corners e and e + 1
        for e in 0..3 {
            let s = &inp.slots[i0 + e];
            let (a, b) = (e, (e + 1) % 3);
            f[a][0] += s[0];
            f[a][1] += s[1];
            f[b][0] += s[2];
            f[b][1] += s[3];
        }
        if let Some((cfx, cfy)) = inp.contact {
            for c in 0..3 {
                let (cx, cy) = (cfx[i0 + c], cfy[i0 + c]);
                fmax = maxf(fmax, maxf(cx.abs(), cy.abs()));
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
                        rmax = maxf(rmax, a.abs());
                    }
                    if r.fixed[c][1].is_nan() {
                        rmax = maxf(rmax, b.abs());
                    }
                }
            }
            _ => rmax = maxf(rmax, max_abs6(f)),
        }
    }
    [rmax, fmax]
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
