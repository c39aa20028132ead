//! Narrow phase of discrete contact: the pair contact force kernel between two constant-strain
//! triangles (2D, per unit thickness), after Munjiza's potential-based penalty method, with
//! contact damping and incremental Coulomb friction.
//!
//! This module owns the formulas:
//! - the potential of a triangle, `phi_T = 3 min(lambda_0, lambda_1, lambda_2)` (1 at the
//!   centroid, 0 on the boundary), linear `3 lambda_{(e+2)%3}` on the sub-triangle
//!   `(P_e, P_{e+1}, C)` of edge `e`;
//! - the normal (penalty) force: the traction `-p phi_T n_E` on the boundary of one triangle `E`
//!   inside the other `T`, with the reaction `+p phi_T n_E` on `T` at the same point, both
//!   integrated exactly piece by piece (edge clipped against each sub-triangle) and distributed
//!   to the nodes by the edge's linear shape functions on `E` and by barycentric coordinates on
//!   `T`; the pair force is `g(a, b) + g(b, a)`. It is the gradient of the energy
//!   `p * integral over the overlap of (phi_a + phi_b)` under rigid translations, and it
//!   preserves linear and angular momentum exactly (every force pair acts at one point);
//! - the contact point and contact length of the pair;
//! - the normal damping `-2 zeta sqrt(k_n m_eff) (v_rel . n) n`, `k_n = 3 p L_c / h`, which on
//!   separation at most cancels the penalty force (contact never pulls);
//! - the incremental friction `f = rotate(history) - k_t (v_rel . t) dt t`, `k_t = p_t L_c / h`,
//!   capped at `mu |F_n|` (Coulomb), applied at the contact point.
//!
//! It must not do: MPI, I/O, allocation, or panicking. [`pair_response`] is a pure,
//! deterministic function (fixed loop order) that returns zeros or finite values for any input.

/// Contact law of a pair.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactLaw {
    /// Normal penalty p (Pa): contact stress p * phi.
    pub penalty: f64,
    /// Tangential (stick) penalty p_t (Pa): tangential stiffness k_t = p_t * L_c / h.
    pub tangential_penalty: f64,
    /// Coulomb friction coefficient mu (>= 0).
    pub friction: f64,
    /// Fraction of critical damping of the normal contact stiffness (>= 0).
    pub damping_ratio: f64,
}

/// One triangle of a pair: current node coordinates and velocities (CCW), mass (kg per m of
/// thickness) and element size h (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactTriangle {
    /// Node x coordinates (m), counter-clockwise.
    pub x: [f64; 3],
    /// Node y coordinates (m), counter-clockwise.
    pub y: [f64; 3],
    /// Node x velocities (m/s).
    pub vx: [f64; 3],
    /// Node y velocities (m/s).
    pub vy: [f64; 3],
    /// Mass of the triangle (kg per m of thickness); `f64::INFINITY` for a rigid one.
    pub mass: f64,
    /// Element size h (m), used in the contact stiffness estimates.
    pub size: f64,
}

/// What a pair produces.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PairResponse {
    /// Forces on a's nodes 0,1,2 then b's nodes 0,1,2: [fx, fy] (N per m).
    pub force: [[f64; 2]; 6],
    /// Resultant normal (penalty + damping) force on a (b gets minus this).
    pub normal: [f64; 2],
    /// Updated tangential (friction) force on a: the pair's new history.
    pub tangential: [f64; 2],
    /// Contact length L_c (m): mean of the lengths of a's boundary inside b and b's boundary
    /// inside a.
    pub length: f64,
    /// Whether the triangles overlap (nonzero penalty force).
    pub touching: bool,
    /// Whether friction is at the Coulomb limit (sliding).
    pub sliding: bool,
    /// Contact point (where normal and friction forces act).
    pub point: [f64; 2],
}

/// A triangle in local coordinates (relative to the pair's origin) with twice its area.
struct Tri {
    p: [[f64; 2]; 3],
    two_area: f64,
}

impl Tri {
    /// Barycentric coordinates of `q` (affine in `q`; extrapolates outside the triangle).
    fn barycentric(&self, q: [f64; 2]) -> [f64; 3] {
        let mut lam = [0.0; 3];
        for (m, l) in lam.iter_mut().enumerate() {
            let u = self.p[(m + 1) % 3];
            let v = self.p[(m + 2) % 3];
            *l = cross([u[0] - q[0], u[1] - q[1]], [v[0] - q[0], v[1] - q[1]]) / self.two_area;
        }
        lam
    }
}

/// Accumulated over all pieces of both directions: weight, weighted point, contact length.
#[derive(Default)]
struct Accum {
    /// Sum of `L (phi_a + phi_b) / 2`.
    weight: f64,
    /// Sum of `L * I(phi, Q)` (weight times the piece's force centroid).
    moment: [f64; 2],
    /// Sum of the lengths of the pieces with positive potential.
    length: f64,
}

#[inline]
fn cross(u: [f64; 2], v: [f64; 2]) -> f64 {
    u[0] * v[1] - u[1] * v[0]
}

/// Exact integral over [0, 1] of the product of two linear functions `u` and `w` given by
/// their end values.
#[inline]
fn integ(ua: f64, ub: f64, wa: f64, wb: f64) -> f64 {
    (2.0 * ua * wa + ua * wb + ub * wa + 2.0 * ub * wb) / 6.0
}

/// `x > 0` (false for NaN).
#[inline]
fn is_positive(x: f64) -> bool {
    x > 0.0
}

#[inline]
fn lerp(a: f64, b: f64, s: f64) -> f64 {
    a + s * (b - a)
}

/// Clips the parameter interval `[s0, s1]` to `{ s : g0 + s (g1 - g0) >= 0 }`.
#[inline]
fn clip(g0: f64, g1: f64, s0: &mut f64, s1: &mut f64) {
    let dg = g1 - g0;
    if dg > 0.0 {
        let s = g0 / (g0 - g1);
        if s > *s0 {
            *s0 = s;
        }
    } else if dg < 0.0 {
        let s = g0 / (g0 - g1);
        if s < *s1 {
            *s1 = s;
        }
    } else if g0 < 0.0 {
        // parallel to the half-plane's boundary and outside it: empty
        *s1 = *s0;
    }
}

/// `g(E, T)`: E's boundary against T's potential. Adds the penalty forces on E's nodes to `fe`,
/// the reactions on T's nodes to `ft`, and the pieces' weights, points and lengths to `acc`.
fn boundary_against(
    e: &Tri,
    t: &Tri,
    p: f64,
    fe: &mut [[f64; 2]; 3],
    ft: &mut [[f64; 2]; 3],
    acc: &mut Accum,
) {
    // T's barycentric coordinates at E's vertices: along an edge of E they are linear.
    let lam = [
        t.barycentric(e.p[0]),
        t.barycentric(e.p[1]),
        t.barycentric(e.p[2]),
    ];
    for i in 0..3 {
        let j = (i + 1) % 3;
        let (qi, qj) = (e.p[i], e.p[j]);
        let (dx, dy) = (qj[0] - qi[0], qj[1] - qi[1]);
        let len = dx.hypot(dy);
        if !is_positive(len) {
            continue;
        }
        let (li, lj) = (lam[i], lam[j]);
        for k in 0..3 {
            let k1 = (k + 1) % 3;
            let k2 = (k + 2) % 3;
            // Sub-triangle (P_k, P_k1, C): left of P_k->P_k1 is lambda_k2 >= 0, left of P_k1->C
            // is lambda_k >= lambda_k2, left of C->P_k is lambda_k1 >= lambda_k2 (positive
            // multiples of the cross products of the Cyrus-Beck half-planes).
            let (mut s0, mut s1) = (0.0_f64, 1.0_f64);
            clip(li[k2], lj[k2], &mut s0, &mut s1);
            clip(li[k] - li[k2], lj[k] - lj[k2], &mut s0, &mut s1);
            clip(li[k1] - li[k2], lj[k1] - lj[k2], &mut s0, &mut s1);
            let ds = s1 - s0;
            if !is_positive(ds) {
                continue;
            }
            let phi_a = (3.0 * lerp(li[k2], lj[k2], s0)).max(0.0);
            let phi_b = (3.0 * lerp(li[k2], lj[k2], s1)).max(0.0);
            if !is_positive(phi_a + phi_b) {
                continue;
            }
            // p n_E L = p (dy, -dx) / len * ds * len
            let pnl = [p * dy * ds, -p * dx * ds];
            // E's edge nodes by the edge's linear shape functions (t = s along the full edge)
            let wj = integ(phi_a, phi_b, s0, s1);
            let wi = integ(phi_a, phi_b, 1.0 - s0, 1.0 - s1);
            for c in 0..2 {
                fe[j][c] -= pnl[c] * wj;
                fe[i][c] -= pnl[c] * wi;
            }
            // T's nodes by its barycentric coordinates at the same points
            for (m, f) in ft.iter_mut().enumerate() {
                let w = integ(phi_a, phi_b, lerp(li[m], lj[m], s0), lerp(li[m], lj[m], s1));
                f[0] += pnl[0] * w;
                f[1] += pnl[1] * w;
            }
            let l = ds * len;
            let qa = [qi[0] + s0 * dx, qi[1] + s0 * dy];
            let qb = [qi[0] + s1 * dx, qi[1] + s1 * dy];
            acc.weight += l * 0.5 * (phi_a + phi_b);
            acc.moment[0] += l * integ(phi_a, phi_b, qa[0], qb[0]);
            acc.moment[1] += l * integ(phi_a, phi_b, qa[1], qb[1]);
            acc.length += l;
        }
    }
}

/// Effective mass `m_a m_b / (m_a + m_b)`; an infinite mass is rigid; a non-positive or NaN
/// mass gives 0 (no damping).
fn effective_mass(ma: f64, mb: f64) -> f64 {
    if !is_positive(ma) || !is_positive(mb) {
        return 0.0;
    }
    match (ma.is_infinite(), mb.is_infinite()) {
        (false, false) => ma * mb / (ma + mb),
        (true, false) => mb,
        (false, true) => ma,
        (true, true) => 0.0,
    }
}

fn all_finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// Whether an edge of counter-clockwise triangle `p` has all of `q` on its outer side or on
/// its line.
#[inline]
fn separated(p: &ContactTriangle, q: &ContactTriangle) -> bool {
    (0..3).any(|e| {
        let f = (e + 1) % 3;
        let (ex, ey) = (p.x[f] - p.x[e], p.y[f] - p.y[e]);
        (0..3).all(|k| ex * (q.y[k] - p.y[e]) - ey * (q.x[k] - p.x[e]) <= 0.0)
    })
}

/// Contact forces between triangles `a` and `b` (see the module doc for the formulas).
///
/// `history` is the pair's previous tangential (friction) force on `a`; the returned
/// [`PairResponse::tangential`] is the new one. `dt` is the time step (s). Returns the zero
/// response (not touching) when the bounding boxes do not overlap, when either triangle has a
/// non-positive area (degenerate or clockwise), or when any input other than the masses is not
/// finite; never panics, and every returned value is finite.
pub fn pair_response(
    law: &ContactLaw,
    a: &ContactTriangle,
    b: &ContactTriangle,
    history: [f64; 2],
    dt: f64,
) -> PairResponse {
    let zero = PairResponse::default();

    // cheap early exit: disjoint bounding boxes
    let (ax0, ax1) = (
        a.x[0].min(a.x[1]).min(a.x[2]),
        a.x[0].max(a.x[1]).max(a.x[2]),
    );
    let (bx0, bx1) = (
        b.x[0].min(b.x[1]).min(b.x[2]),
        b.x[0].max(b.x[1]).max(b.x[2]),
    );
    if ax1 < bx0 || bx1 < ax0 {
        return zero;
    }
    let (ay0, ay1) = (
        a.y[0].min(a.y[1]).min(a.y[2]),
        a.y[0].max(a.y[1]).max(a.y[2]),
    );
    let (by0, by1) = (
        b.y[0].min(b.y[1]).min(b.y[2]),
        b.y[0].max(b.y[1]).max(b.y[2]),
    );
    if ay1 < by0 || by1 < ay0 {
        return zero;
    }
    // separating axis: an edge of one triangle with the whole other triangle on its outer
    // side (or on it) means the interiors do not overlap, so no boundary piece of either lies
    // inside the other and the force is zero (most candidate pairs end here)
    if separated(a, b) || separated(b, a) {
        return zero;
    }

    let finite = all_finite(&a.x)
        && all_finite(&a.y)
        && all_finite(&b.x)
        && all_finite(&b.y)
        && all_finite(&a.vx)
        && all_finite(&a.vy)
        && all_finite(&b.vx)
        && all_finite(&b.vy)
        && all_finite(&[
            law.penalty,
            law.tangential_penalty,
            law.friction,
            law.damping_ratio,
            history[0],
            history[1],
            dt,
            a.size,
            b.size,
        ]);
    if !finite {
        return zero;
    }

    // local coordinates relative to a's node 0 (keeps round-off independent of the position)
    let o = [a.x[0], a.y[0]];
    let local = |t: &ContactTriangle| -> Tri {
        let p = [
            [t.x[0] - o[0], t.y[0] - o[1]],
            [t.x[1] - o[0], t.y[1] - o[1]],
            [t.x[2] - o[0], t.y[2] - o[1]],
        ];
        let two_area = cross(
            [p[1][0] - p[0][0], p[1][1] - p[0][1]],
            [p[2][0] - p[0][0], p[2][1] - p[0][1]],
        );
        Tri { p, two_area }
    };
    let ta = local(a);
    let tb = local(b);
    let valid = |t: &Tri| is_positive(t.two_area) && t.two_area.is_finite();
    if !valid(&ta) || !valid(&tb) {
        return zero;
    }

    // normal (penalty) force: g(a, b) then g(b, a)
    let p = law.penalty;
    let mut fa = [[0.0; 2]; 3];
    let mut fb = [[0.0; 2]; 3];
    let mut acc = Accum::default();
    boundary_against(&ta, &tb, p, &mut fa, &mut fb, &mut acc);
    boundary_against(&tb, &ta, p, &mut fb, &mut fa, &mut acc);
    if !is_positive(acc.weight) {
        return zero;
    }
    let pc = [acc.moment[0] / acc.weight, acc.moment[1] / acc.weight];
    let length = 0.5 * acc.length;
    let fn_ = [
        fa[0][0] + fa[1][0] + fa[2][0],
        fa[0][1] + fa[1][1] + fa[2][1],
    ];
    let fn_mag = fn_[0].hypot(fn_[1]);

    let mut normal = fn_;
    let mut tangential = [0.0; 2];
    let mut sliding = false;
    if fn_mag > 0.0 {
        let n = [fn_[0] / fn_mag, fn_[1] / fn_mag];
        let t = [-n[1], n[0]];
        let la = ta.barycentric(pc);
        let lb = tb.barycentric(pc);
        let mut v_rel = [0.0; 2];
        for m in 0..3 {
            v_rel[0] += la[m] * a.vx[m] - lb[m] * b.vx[m];
            v_rel[1] += la[m] * a.vy[m] - lb[m] * b.vy[m];
        }
        let h = a.size.min(b.size);
        let inv_h = if h > 0.0 { 1.0 / h } else { 0.0 };

        // damping
        let mut fd = [0.0; 2];
        if law.damping_ratio > 0.0 {
            let kn = 3.0 * p * length * inv_h;
            let c = 2.0 * law.damping_ratio * (kn * effective_mass(a.mass, b.mass)).max(0.0).sqrt();
            let vn = v_rel[0] * n[0] + v_rel[1] * n[1];
            // on separation the damping may cancel the penalty force, never pull (no
            // adhesion)
            let m = if vn > 0.0 {
                (c * vn).min(fn_mag)
            } else {
                c * vn
            };
            fd = [-m * n[0], -m * n[1]];
        }
        normal = [fn_[0] + fd[0], fn_[1] + fd[1]];

        // friction: history rotated onto the current tangent, incremented, capped
        let kt = law.tangential_penalty * length * inv_h;
        let hmag = history[0].hypot(history[1]);
        let mut f = [0.0; 2];
        if hmag > 0.0 {
            let sign = if history[0] * t[0] + history[1] * t[1] < 0.0 {
                -1.0
            } else {
                1.0
            };
            f = [sign * hmag * t[0], sign * hmag * t[1]];
        }
        let vt = v_rel[0] * t[0] + v_rel[1] * t[1];
        f[0] -= kt * vt * dt * t[0];
        f[1] -= kt * vt * dt * t[1];
        let cap = law.friction.max(0.0) * fn_mag;
        let fmag = f[0].hypot(f[1]);
        if fmag > cap {
            let s = cap / fmag;
            f = [f[0] * s, f[1] * s];
            sliding = true;
        }
        tangential = f;

        // the non-penalty part acts at the contact point
        let g = [fd[0] + f[0], fd[1] + f[1]];
        for m in 0..3 {
            for c in 0..2 {
                fa[m][c] += la[m] * g[c];
                fb[m][c] -= lb[m] * g[c];
            }
        }
    }

    let resp = PairResponse {
        force: [fa[0], fa[1], fa[2], fb[0], fb[1], fb[2]],
        normal,
        tangential,
        length,
        touching: true,
        sliding,
        point: [pc[0] + o[0], pc[1] + o[1]],
    };
    let out_finite = resp
        .force
        .iter()
        .all(|f| f[0].is_finite() && f[1].is_finite())
        && all_finite(&[
            resp.normal[0],
            resp.normal[1],
            resp.tangential[0],
            resp.tangential[1],
            resp.length,
            resp.point[0],
            resp.point[1],
        ]);
    if out_finite {
        resp
    } else {
        zero
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn law(p: f64) -> ContactLaw {
        ContactLaw {
            penalty: p,
            tangential_penalty: 0.0,
            friction: 0.0,
            damping_ratio: 0.0,
        }
    }

    fn tri(pts: [(f64, f64); 3]) -> ContactTriangle {
        ContactTriangle {
            x: [pts[0].0, pts[1].0, pts[2].0],
            y: [pts[0].1, pts[1].1, pts[2].1],
            vx: [0.0; 3],
            vy: [0.0; 3],
            mass: 1.0,
            size: 1.0,
        }
    }

    fn with_velocity(mut t: ContactTriangle, vx: f64, vy: f64) -> ContactTriangle {
        t.vx = [vx; 3];
        t.vy = [vy; 3];
        t
    }

    fn translate(t: &ContactTriangle, dx: f64, dy: f64) -> ContactTriangle {
        let mut t = *t;
        for m in 0..3 {
            t.x[m] += dx;
            t.y[m] += dy;
        }
        t
    }

    /// Head-on case with an analytic answer: b has the vertical edge x = 0 (altitude 2 from
    /// (2,0)); a has its right edge vertical at x = d (altitude 1 from (d-1, 0)).
    fn b_head_on() -> ContactTriangle {
        tri([(0.0, 1.0), (0.0, -1.0), (2.0, 0.0)])
    }

    fn a_head_on(d: f64) -> ContactTriangle {
        tri([(d, -0.5), (d, 0.5), (d - 1.0, 0.0)])
    }

    /// Analytic x force on a for `a_head_on(d)` against `b_head_on()` (d <= 1/3): a's right
    /// edge in phi_b = 1.5 x gives -1.5 p d, a's slanted edges give +0.75 p d^2, b's edge in
    /// phi_a (3d plateau, linear flanks) gives -p (3 d - 6 d^2).
    fn head_on_force(p: f64, d: f64) -> f64 {
        -p * (4.5 * d - 6.75 * d * d)
    }

    fn sum_a(r: &PairResponse) -> [f64; 2] {
        [
            r.force[0][0] + r.force[1][0] + r.force[2][0],
            r.force[0][1] + r.force[1][1] + r.force[2][1],
        ]
    }

    fn sum_b(r: &PairResponse) -> [f64; 2] {
        [
            r.force[3][0] + r.force[4][0] + r.force[5][0],
            r.force[3][1] + r.force[4][1] + r.force[5][1],
        ]
    }

    fn max_force(r: &PairResponse) -> f64 {
        r.force.iter().map(|f| f[0].hypot(f[1])).fold(0.0, f64::max)
    }

    fn angular_momentum(r: &PairResponse, a: &ContactTriangle, b: &ContactTriangle) -> (f64, f64) {
        let mut tot = 0.0;
        let mut scale = 0.0;
        for m in 0..3 {
            let fa = r.force[m];
            let fb = r.force[m + 3];
            let t1 = a.x[m] * fa[1] - a.y[m] * fa[0];
            let t2 = b.x[m] * fb[1] - b.y[m] * fb[0];
            tot += t1 + t2;
            scale += a.x[m].hypot(a.y[m]) * fa[0].hypot(fa[1])
                + b.x[m].hypot(b.y[m]) * fb[0].hypot(fb[1]);
        }
        (tot, scale)
    }

    /// Deterministic pseudo-random numbers in [0, 1).
    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
        fn range(&mut self, lo: f64, hi: f64) -> f64 {
            lo + (hi - lo) * self.next()
        }
    }

    /// A random CCW triangle around `c` with circumradius ~ `r`.
    fn random_tri(rng: &mut Lcg, c: (f64, f64), r: f64) -> ContactTriangle {
        let t0 = rng.range(0.0, std::f64::consts::TAU);
        let mut pts = [(0.0, 0.0); 3];
        for (m, p) in pts.iter_mut().enumerate() {
            let ang = t0 + m as f64 * 2.1 + rng.range(-0.4, 0.4);
            let rr = r * rng.range(0.6, 1.2);
            *p = (c.0 + rr * ang.cos(), c.1 + rr * ang.sin());
        }
        let mut t = tri(pts);
        t.vx = [
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
        ];
        t.vy = [
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
        ];
        t.mass = rng.range(1.0e5, 1.0e6);
        t.size = rng.range(0.5, 1.5);
        t
    }

    /// Random overlapping pairs (only touching ones are returned).
    fn random_pairs(seed: u64, n: usize) -> Vec<(ContactTriangle, ContactTriangle)> {
        let mut rng = Lcg(seed);
        let mut out = Vec::new();
        while out.len() < n {
            let a = random_tri(&mut rng, (0.0, 0.0), 1.0);
            let c = (rng.range(-1.6, 1.6), rng.range(-1.6, 1.6));
            let b = random_tri(&mut rng, c, 1.0);
            if pair_response(&law(1.0), &a, &b, [0.0; 2], 0.0).touching {
                out.push((a, b));
            }
        }
        out
    }

    /// Time step of the random-pair tests: large enough that friction and damping (with the
    /// random masses and velocities) are of the order of the penalty force.
    const DT: f64 = 0.05;

    fn full_law() -> ContactLaw {
        ContactLaw {
            penalty: 1.0e9,
            tangential_penalty: 4.0e8,
            friction: 0.6,
            damping_ratio: 0.3,
        }
    }

    fn close(x: f64, y: f64, tol: f64) -> bool {
        (x - y).abs() <= tol
    }

    #[test]
    fn separated_triangles_give_zero() {
        let b = b_head_on();
        // bounding boxes disjoint
        let a = a_head_on(-0.5);
        let r = pair_response(&full_law(), &a, &b, [3.0, 4.0], 1e-3);
        assert_eq!(r, PairResponse::default());
        assert!(!r.touching);
        // bounding boxes overlap, triangles do not (a's slanted edge away from b's corner)
        let a = tri([(1.5, 0.9), (2.5, 0.9), (2.5, 1.5)]);
        let r = pair_response(&full_law(), &a, &b, [3.0, 4.0], 1e-3);
        assert!(!r.touching);
        assert_eq!(r.force, [[0.0; 2]; 6]);
        assert_eq!(r.tangential, [0.0, 0.0]);
        // just touching along an edge: zero penetration, zero force
        let r = pair_response(&full_law(), &a_head_on(0.0), &b, [0.0; 2], 1e-3);
        assert!(!r.touching);
        assert_eq!(r.force, [[0.0; 2]; 6]);
    }

    #[test]
    fn penetrating_edge_pushes_apart_equal_and_opposite() {
        let p = 1.0e9;
        let b = b_head_on();
        let a = a_head_on(0.01);
        let r = pair_response(&law(p), &a, &b, [0.0; 2], 0.0);
        assert!(r.touching);
        let (fa, fb) = (sum_a(&r), sum_b(&r));
        assert!(fa[0] < 0.0, "a pushed in -x: {fa:?}");
        assert!(fb[0] > 0.0, "b pushed in +x: {fb:?}");
        let scale = fa[0].abs();
        assert!(close(fa[0], -fb[0], 1e-13 * scale));
        assert!(close(fa[1], -fb[1], 1e-13 * scale));
        assert_eq!(r.normal, fa);
    }

    #[test]
    fn head_on_force_matches_analytic_value() {
        let p = 2.5e9;
        for &d in &[1e-4, 0.01, 0.05, 0.2, 0.3] {
            let r = pair_response(&law(p), &a_head_on(d), &b_head_on(), [0.0; 2], 0.0);
            let fa = sum_a(&r);
            let exact = head_on_force(p, d);
            assert!(
                close(fa[0], exact, 1e-12 * exact.abs()),
                "d = {d}: {} vs {exact}",
                fa[0]
            );
            assert!(fa[1].abs() <= 1e-12 * exact.abs());
            // contact length: a's boundary inside b (1 + 2 d sqrt(1.25)), b's inside a (1 - d)
            let len = 0.5 * (1.0 + 2.0 * d * 1.25f64.sqrt() + 1.0 - d);
            assert!(close(r.length, len, 1e-12), "{} vs {len}", r.length);
            // symmetric about y = 0: the contact point lies on the axis, between the edges
            assert!(r.point[1].abs() <= 1e-12);
            assert!(r.point[0] >= 0.0 && r.point[0] <= d);
        }
    }

    #[test]
    fn single_term_flat_edge_in_linear_potential_is_exact() {
        // g(a, b) alone: a's right edge (x = d, |y| <= 0.5) lies in b's sub-triangle 0 where
        // phi_b = 1.5 x, giving -p * 1 * 1.5 d in x; a's two slanted edges enter b over
        // x in [0, d] (phi_b from 1.5 d to 0, length d sqrt(1.25) each) giving +0.75 p d^2.
        let p = 3.0e9;
        let d = 0.02;
        let a = a_head_on(d);
        let b = b_head_on();
        let o = [a.x[0], a.y[0]];
        let mk = |t: &ContactTriangle| Tri {
            p: [
                [t.x[0] - o[0], t.y[0] - o[1]],
                [t.x[1] - o[0], t.y[1] - o[1]],
                [t.x[2] - o[0], t.y[2] - o[1]],
            ],
            two_area: (t.x[1] - t.x[0]) * (t.y[2] - t.y[0]) - (t.y[1] - t.y[0]) * (t.x[2] - t.x[0]),
        };
        let (ta, tb) = (mk(&a), mk(&b));
        let mut fe = [[0.0; 2]; 3];
        let mut ft = [[0.0; 2]; 3];
        let mut acc = Accum::default();
        boundary_against(&ta, &tb, p, &mut fe, &mut ft, &mut acc);
        let fx: f64 = fe.iter().map(|f| f[0]).sum();
        let exact = -p * (1.5 * d - 0.75 * d * d);
        assert!(close(fx, exact, 1e-12 * exact.abs()), "{fx} vs {exact}");
        // by symmetry the two nodes of the flat edge carry equal x forces and opposite y forces
        assert!(close(fe[0][0], fe[1][0], 1e-12 * fx.abs()));
        assert!(close(fe[0][1], -fe[1][1], 1e-12 * fx.abs()));
        assert!(fe[2][1].abs() <= 1e-12 * fx.abs());
        let ftx: f64 = ft.iter().map(|f| f[0]).sum();
        assert!(close(ftx, -fx, 1e-13 * fx.abs()));
        // pieces: the flat edge (length 1) and two flanks (d sqrt(1.25) each)
        assert!(close(acc.length, 1.0 + 2.0 * d * 1.25f64.sqrt(), 1e-13));
    }

    #[test]
    fn angular_momentum_is_conserved_for_random_oblique_overlaps() {
        for (a, b) in random_pairs(7, 200) {
            let r = pair_response(&full_law(), &a, &b, [3.0e7, -2.0e7], DT);
            let (fa, fb) = (sum_a(&r), sum_b(&r));
            let s = max_force(&r);
            assert!(s > 0.0);
            assert!(close(fa[0], -fb[0], 1e-12 * s) && close(fa[1], -fb[1], 1e-12 * s));
            let (tot, scale) = angular_momentum(&r, &a, &b);
            assert!(tot.abs() <= 1e-12 * scale, "moment {tot} vs {scale}");
            // the resultant on a is the normal plus the friction force
            assert!(close(fa[0], r.normal[0] + r.tangential[0], 1e-12 * s));
            assert!(close(fa[1], r.normal[1] + r.tangential[1], 1e-12 * s));
        }
    }

    #[test]
    fn forces_rotate_with_the_pair() {
        let (th, cx, cy, tx, ty) = (0.7_f64, 0.3, -0.2, 5.0, -3.0);
        let (c, s) = (th.cos(), th.sin());
        let rot = |v: [f64; 2]| [c * v[0] - s * v[1], s * v[0] + c * v[1]];
        let place = |t: &ContactTriangle| {
            let mut u = *t;
            for m in 0..3 {
                let q = rot([t.x[m] - cx, t.y[m] - cy]);
                u.x[m] = q[0] + cx + tx;
                u.y[m] = q[1] + cy + ty;
                let v = rot([t.vx[m], t.vy[m]]);
                u.vx[m] = v[0];
                u.vy[m] = v[1];
            }
            u
        };
        let hist = [2.0e7, -1.0e7];
        for (a, b) in random_pairs(11, 100) {
            let r0 = pair_response(&full_law(), &a, &b, hist, DT);
            let r1 = pair_response(&full_law(), &place(&a), &place(&b), rot(hist), DT);
            let sc = max_force(&r0);
            assert_eq!(r0.touching, r1.touching);
            assert_eq!(r0.sliding, r1.sliding);
            for k in 0..6 {
                let f = rot(r0.force[k]);
                assert!(
                    close(f[0], r1.force[k][0], 1e-12 * sc),
                    "{f:?} vs {:?}",
                    r1.force[k]
                );
                assert!(close(f[1], r1.force[k][1], 1e-12 * sc));
            }
            let (n, t) = (rot(r0.normal), rot(r0.tangential));
            for c in 0..2 {
                assert!(close(n[c], r1.normal[c], 1e-12 * sc));
                assert!(close(t[c], r1.tangential[c], 1e-12 * sc));
            }
            let q = rot([r0.point[0] - cx, r0.point[1] - cy]);
            assert!(close(q[0] + cx + tx, r1.point[0], 1e-12 * 10.0));
            assert!(close(q[1] + cy + ty, r1.point[1], 1e-12 * 10.0));
            assert!(close(r0.length, r1.length, 1e-12 * r0.length));
        }
    }

    #[test]
    fn swapping_a_and_b_swaps_the_forces() {
        let hist = [1.0e7, 2.5e7];
        for (a, b) in random_pairs(23, 200) {
            let r = pair_response(&full_law(), &a, &b, hist, DT);
            let q = pair_response(&full_law(), &b, &a, [-hist[0], -hist[1]], DT);
            let sc = max_force(&r);
            assert_eq!(r.touching, q.touching);
            assert_eq!(r.sliding, q.sliding);
            for k in 0..3 {
                for c in 0..2 {
                    assert!(close(r.force[k][c], q.force[k + 3][c], 1e-12 * sc));
                    assert!(close(r.force[k + 3][c], q.force[k][c], 1e-12 * sc));
                }
            }
            for c in 0..2 {
                assert!(close(r.normal[c], -q.normal[c], 1e-12 * sc));
                assert!(close(r.tangential[c], -q.tangential[c], 1e-12 * sc));
                assert!(close(r.point[c], q.point[c], 1e-12));
            }
            assert!(close(r.length, q.length, 1e-12 * r.length));
        }
    }

    #[test]
    fn friction_sticks_then_slides_at_the_coulomb_limit() {
        let p = 1.0e9;
        let d = 0.02;
        let mut lw = ContactLaw {
            penalty: p,
            tangential_penalty: 5.0e8,
            friction: 0.5,
            damping_ratio: 0.0,
        };
        let v = 0.1;
        // a slides up (+y) along b: n_hat = (-1, 0), t_hat = (0, -1)
        let a = with_velocity(a_head_on(d), 0.0, v);
        let b = b_head_on();
        let fnx = head_on_force(p, d);
        let h = 1.0; // both sizes are 1
        let dt = 1.0e-6;
        let r = pair_response(&lw, &a, &b, [0.0; 2], dt);
        assert!(r.touching && !r.sliding);
        let kt = lw.tangential_penalty * r.length / h;
        let expected = -kt * v * dt; // y component: opposes the sliding of a
        assert!(close(r.tangential[1], expected, 1e-12 * expected.abs()));
        assert!(r.tangential[0].abs() <= 1e-12 * expected.abs());
        assert!(close(r.normal[0], fnx, 1e-12 * fnx.abs()));
        // the force on a is normal + tangential
        let fa = sum_a(&r);
        assert!(close(fa[1], expected, 1e-9 * expected.abs()));
        // sticking: no relative velocity keeps the history (rotated onto the tangent)
        let still = a_head_on(d);
        let r2 = pair_response(&lw, &still, &b, [1e-3, expected], dt);
        assert!(!r2.sliding);
        let hm = 1e-3f64.hypot(expected);
        assert!(close(r2.tangential[1], -hm, 1e-12 * hm) && r2.tangential[0].abs() <= 1e-12 * hm);
        // large dt: capped at mu |F_n|
        let r3 = pair_response(&lw, &a, &b, [0.0; 2], 10.0);
        assert!(r3.sliding);
        let mag = r3.tangential[0].hypot(r3.tangential[1]);
        assert!(close(mag, 0.5 * fnx.abs(), 1e-12 * fnx.abs()));
        assert!(r3.tangential[1] < 0.0);
        // frictionless: no tangential force at all
        lw.friction = 0.0;
        let r4 = pair_response(&lw, &a, &b, [0.0; 2], dt);
        assert_eq!(r4.tangential, [0.0, 0.0]);
        let r5 = pair_response(&lw, &a, &b, [0.0, 3.0e6], 10.0);
        assert_eq!(r5.tangential, [0.0, 0.0]);
        // separation resets the history
        let r6 = pair_response(&lw, &a_head_on(-0.1), &b, [0.0, 3.0e6], dt);
        assert!(!r6.touching);
        assert_eq!(r6.tangential, [0.0, 0.0]);
    }

    #[test]
    fn damping_opposes_the_normal_approach() {
        let p = 1.0e9;
        let d = 0.02;
        let zeta = 0.4;
        let lw = ContactLaw {
            penalty: p,
            tangential_penalty: 0.0,
            friction: 0.0,
            damping_ratio: zeta,
        };
        let v = 0.5;
        let mut a = with_velocity(a_head_on(d), v, 0.0); // approaching b (+x)
        a.mass = 2.0;
        a.size = 0.8;
        let mut b = b_head_on();
        b.mass = 3.0;
        b.size = 1.2;
        let r = pair_response(&lw, &a, &b, [0.0; 2], 1e-6);
        let fnx = head_on_force(p, d);
        let kn = 3.0 * p * r.length / 0.8;
        let meff = 2.0 * 3.0 / 5.0;
        let fd = -2.0 * zeta * (kn * meff).sqrt() * v; // along -x, opposing the approach
        assert!(fd < 0.0);
        assert!(close(r.normal[0] - fnx, fd, 1e-9 * fd.abs()));
        assert!(r.normal[1].abs() <= 1e-9 * fd.abs());
        let fa = sum_a(&r);
        let fb = sum_b(&r);
        assert!(close(fa[0], fnx + fd, 1e-9 * fnx.abs()));
        assert!(close(fa[0], -fb[0], 1e-12 * fnx.abs()));
        // receding: the damping force pulls a back (opposes the relative velocity)
        let a_out = with_velocity(a, -v, 0.0);
        let r_out = pair_response(&lw, &a_out, &b, [0.0; 2], 1e-6);
        assert!(close(r_out.normal[0] - fnx, -fd, 1e-9 * fd.abs()));
        // no damping ratio: no damping force
        let r0 = pair_response(
            &ContactLaw {
                damping_ratio: 0.0,
                ..lw
            },
            &a,
            &b,
            [0.0; 2],
            1e-6,
        );
        assert_eq!(r0.normal, sum_a(&r0));
        assert!(close(r0.normal[0], fnx, 1e-12 * fnx.abs()));
        // a rigid b: the effective mass is a's
        b.mass = f64::INFINITY;
        let rr = pair_response(&lw, &a, &b, [0.0; 2], 1e-6);
        let fdr = -2.0 * zeta * (kn * 2.0).sqrt() * v;
        assert!(close(rr.normal[0] - fnx, fdr, 1e-9 * fdr.abs()));
    }

    /// Work done on a (W = -sum F_a . du, trapezoid) along a polyline of rigid translations.
    fn work_along(
        lw: &ContactLaw,
        a: &ContactTriangle,
        b: &ContactTriangle,
        path: &[[f64; 2]],
        steps: usize,
    ) -> (f64, f64) {
        let force = |u: [f64; 2]| {
            sum_a(&pair_response(
                lw,
                &translate(a, u[0], u[1]),
                b,
                [0.0; 2],
                0.0,
            ))
        };
        let mut w = 0.0;
        let mut scale = 0.0;
        for leg in path.windows(2) {
            let (u0, u1) = (leg[0], leg[1]);
            let du = [
                (u1[0] - u0[0]) / steps as f64,
                (u1[1] - u0[1]) / steps as f64,
            ];
            let mut f_prev = force(u0);
            for s in 1..=steps {
                let t = s as f64 / steps as f64;
                let f = force([u0[0] + t * (u1[0] - u0[0]), u0[1] + t * (u1[1] - u0[1])]);
                let fm = [0.5 * (f[0] + f_prev[0]), 0.5 * (f[1] + f_prev[1])];
                w -= fm[0] * du[0] + fm[1] * du[1];
                scale += fm[0].hypot(fm[1]) * du[0].hypot(du[1]);
                f_prev = f;
            }
        }
        (w, scale)
    }

    #[test]
    fn penalty_force_is_conservative_under_translation() {
        let p = 1.0e9;
        let lw = law(p);
        let b = b_head_on();
        let a = a_head_on(0.0);
        let depth = 0.1;
        // in with 1000 steps, out along the same path with 777 steps
        let (w_in, _) = work_along(&lw, &a, &b, &[[0.0, 0.0], [depth, 0.0]], 1000);
        let (w_out, _) = work_along(&lw, &a, &b, &[[depth, 0.0], [0.0, 0.0]], 777);
        assert!(w_in > 0.0);
        assert!(
            (w_in + w_out).abs() <= 1e-6 * w_in,
            "in {w_in}, out {w_out}"
        );
        // the stored energy p * integral over the overlap of (phi_a + phi_b) = 2.25 p D^2 (1 - D)
        let energy = 2.25 * p * depth * depth * (1.0 - depth);
        assert!((w_in - energy).abs() <= 1e-6 * energy, "{w_in} vs {energy}");

        // monotonic force magnitude in depth for the head-on penetration
        let mut last = 0.0;
        for i in 1..=300 {
            let d = 0.001 * i as f64;
            let f = sum_a(&pair_response(&lw, &a_head_on(d), &b, [0.0; 2], 0.0));
            let mag = f[0].hypot(f[1]);
            assert!(mag > last, "depth {d}: {mag} <= {last}");
            last = mag;
        }

        // an oblique closed loop that does not retrace itself: no net work
        let mut rng = Lcg(5);
        for _ in 0..4 {
            let b = random_tri(&mut rng, (0.0, 0.0), 1.0);
            let a = random_tri(&mut rng, (0.9, 0.4), 0.8);
            let path = [
                [0.0, 0.0],
                [-0.3, 0.0],
                [-0.3, -0.25],
                [0.05, -0.2],
                [0.0, 0.0],
            ];
            let (w, scale) = work_along(&lw, &a, &b, &path, 4000);
            assert!(scale > 0.0);
            assert!(w.abs() <= 1e-6 * scale, "loop work {w} vs {scale}");
        }
    }

    #[test]
    fn degenerate_inputs_do_not_panic() {
        let lw = full_law();
        let b = b_head_on();
        // zero-area triangle
        let flat = tri([(0.0, 0.0), (0.5, 0.0), (1.0, 0.0)]);
        assert_eq!(
            pair_response(&lw, &flat, &b, [1.0, 1.0], 1e-3),
            PairResponse::default()
        );
        assert_eq!(
            pair_response(&lw, &b, &flat, [1.0, 1.0], 1e-3),
            PairResponse::default()
        );
        // coincident nodes
        let point = tri([(0.2, 0.0); 3]);
        assert!(!pair_response(&lw, &point, &b, [0.0; 2], 1e-3).touching);
        // clockwise triangle
        let cw = tri([(0.1, 0.0), (-0.5, 0.5), (0.1, 0.5)]);
        assert!(!pair_response(&lw, &cw, &b, [0.0; 2], 1e-3).touching);
        // NaN and infinite inputs
        let mut nan = a_head_on(0.05);
        nan.x[1] = f64::NAN;
        assert_eq!(
            pair_response(&lw, &nan, &b, [0.0; 2], 1e-3),
            PairResponse::default()
        );
        let mut inf = a_head_on(0.05);
        inf.vy[2] = f64::INFINITY;
        assert_eq!(
            pair_response(&lw, &inf, &b, [0.0; 2], 1e-3),
            PairResponse::default()
        );
        let a = a_head_on(0.05);
        assert!(!pair_response(&lw, &a, &b, [f64::NAN, 0.0], 1e-3).touching);
        assert!(!pair_response(&lw, &a, &b, [0.0; 2], f64::NAN).touching);
        // zero / negative masses and sizes: finite, penalty only
        let mut odd = a;
        odd.mass = 0.0;
        odd.size = 0.0;
        let r = pair_response(&lw, &with_velocity(odd, 1.0, 1.0), &b, [0.0; 2], 1e-3);
        assert!(r.touching);
        assert!(r.force.iter().all(|f| f[0].is_finite() && f[1].is_finite()));
        odd.mass = -1.0;
        odd.size = -1.0;
        let r = pair_response(&lw, &with_velocity(odd, 1.0, 1.0), &b, [1e8, 0.0], 1e-3);
        assert!(r.force.iter().all(|f| f[0].is_finite() && f[1].is_finite()));
        // huge coordinates overflow: zeros, not NaN
        let big = tri([(0.0, 0.0), (1e300, -1e300), (1e300, 1e300)]);
        let r = pair_response(&lw, &big, &big, [0.0; 2], 1e-3);
        assert!(r.force.iter().all(|f| f[0].is_finite() && f[1].is_finite()));
        assert!(r.point[0].is_finite() && r.length.is_finite());
        // identical triangles: the boundaries carry zero potential
        let r = pair_response(&lw, &b, &b, [0.0; 2], 1e-3);
        assert!(r.force.iter().all(|f| f[0].is_finite() && f[1].is_finite()));
    }
}
