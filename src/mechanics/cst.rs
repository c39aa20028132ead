//! Constant-strain triangles (CST) with finite rotations and thermal stress.
//!
//! Triangle `t` owns nodes `3t, 3t+1, 3t+2`. From the initial coordinates `CstGeometry` keeps the
//! inverse of the initial edge matrix `D0 = [X1 - X0, X2 - X0]` (edge vectors as columns), the
//! area `A0` and the mass `rho A0` (per unit thickness). Each step the deformation gradient is
//! `F = D D0^-1` with `D` the current edge matrix (Munjiza's formulation).
//!
//! Strain measure (co-rotational / Biot): `F = R U` with `R` the rotation maximising `tr(R^T F)`,
//! `R = [[a, -b], [b, a]] / sqrt(a^2 + b^2)`, `a = F11 + F22`, `b = F21 - F12` (the polar
//! rotation when `det F > 0`; for an inverted triangle `U` gets a negative eigenvalue, so the
//! element pushes back instead of settling into its mirror image). The strain is `eps = U - I`
//! and the (Biot) stress
//!
//! `T = lambda_2d tr(eps) I + 2 mu eps - beta dT I`, `beta = 3 K* alpha`,
//!
//! i.e. the linear plane stress / plane strain law with the FLAC thermal term. This is the
//! derivative of the hyperelastic energy `W = A0 / 2 (eps - eps_th) : C : (eps - eps_th)` with
//! `eps_th = beta dT / (2 (lambda_2d + mu)) I` the free thermal strain (`alpha dT` plane stress,
//! `(1 + nu) alpha dT` plane strain). Because `T` is a polynomial in `U`, the first
//! Piola-Kirchhoff stress is `P = R T` exactly, and the nodal forces are
//! `[f1 f2] = -A0 P D0^-T`, `f0 = -(f1 + f2)` (the exact gradient of `W`: the scheme conserves
//! energy). Properties (all tested): a rigid motion of any angle gives zero force and stress to
//! round-off; a stretch `1 + e` gives the strain `e` exactly, so a free triangle expanded by the
//! sheet's free thermal strain carries exactly zero force; small strains reduce to the linear
//! CST. (The Green-Lagrange / St Venant alternative shares the first two properties but balances
//! the thermal stress at a stretch of `sqrt(1 + 2 alpha dT)`, not `1 + alpha dT`.)
//!
//! Reported per triangle: the Cauchy stress `sigma = P F^T / J` (for `J <= 0`, an inverted
//! triangle, the rotated stress `R T R^T`), with `szz = 0` in plane stress and
//! `szz = (lambda tr(eps) - beta dT) / J` in plane strain; and the spatial strain
//! `R eps R^T = V - I` (tensor components; `exy` is half the engineering shear strain).
//!
//! Temperature enters as one value per triangle, `dT = T - T0` (the caller averages the nodal
//! temperatures; `None` means isothermal). Kernels write only the triangle's own node and
//! output slots, so a parallel caller may split the triangle range (or call `cst_response` per
//! triangle); they never allocate.

use super::material::{Assignment, ElasticConstants};

/// Read-only node coordinates (length = number of nodes).
#[derive(Clone, Copy, Debug)]
pub struct Coords<'a> {
    pub x: &'a [f64],
    pub y: &'a [f64],
}

/// Node force accumulators; kernels add to them.
#[derive(Debug)]
pub struct Forces<'a> {
    pub fx: &'a mut [f64],
    pub fy: &'a mut [f64],
}

/// Per-triangle output slices (length = number of triangles): Cauchy stress (Pa) and spatial
/// strain (tensor components).
#[derive(Debug)]
pub struct TriangleFields<'a> {
    pub sxx: &'a mut [f64],
    pub syy: &'a mut [f64],
    pub sxy: &'a mut [f64],
    pub szz: &'a mut [f64],
    pub exx: &'a mut [f64],
    pub eyy: &'a mut [f64],
    pub exy: &'a mut [f64],
}

/// Per-triangle constants computed from the initial coordinates.
#[derive(Clone, Debug, Default)]
pub struct CstGeometry {
    /// Inverse of the initial edge matrix, row-major `[i00, i01, i10, i11]`.
    pub inv0: Vec<[f64; 4]>,
    /// Initial area `A0` (m^2, positive whatever the orientation).
    pub area: Vec<f64>,
    /// Mass `rho A0` (kg per m of thickness); each node carries a third.
    pub mass: Vec<f64>,
    /// Smallest altitude of each initial triangle (m): the length of the time step estimate.
    pub size: Vec<f64>,
}

impl CstGeometry {
    /// Precomputes the constants of the `x0.len() / 3` triangles. Fails on a degenerate
    /// triangle (area below `1e-12` of its longest edge squared) or inconsistent lengths.
    pub fn new(
        x0: &[f64],
        y0: &[f64],
        mats: Assignment<'_, ElasticConstants>,
    ) -> Result<Self, String> {
        if x0.len() != y0.len() || !x0.len().is_multiple_of(3) {
            return Err(format!(
                "CST geometry: {} x and {} y coordinates (need equal multiples of 3)",
                x0.len(),
                y0.len()
            ));
        }
        let n = x0.len() / 3;
        if let Some(l) = mats.n_elements() {
            if l != n {
                return Err(format!(
                    "CST geometry: material index has {l} entries for {n} triangles"
                ));
            }
        }
        let mut g = CstGeometry {
            inv0: Vec::with_capacity(n),
            area: Vec::with_capacity(n),
            mass: Vec::with_capacity(n),
            size: Vec::with_capacity(n),
        };
        for t in 0..n {
            let (a, c) = (x0[3 * t + 1] - x0[3 * t], y0[3 * t + 1] - y0[3 * t]);
            let (b, d) = (x0[3 * t + 2] - x0[3 * t], y0[3 * t + 2] - y0[3 * t]);
            let det = a * d - b * c;
            let l2max = [
                a * a + c * c,
                b * b + d * d,
                (a - b) * (a - b) + (c - d) * (c - d),
            ]
            .into_iter()
            .fold(0.0, f64::max);
            if det.abs() <= 1e-12 * l2max || !det.is_finite() {
                return Err(format!(
                    "CST geometry: triangle {t} is degenerate (area {})",
                    0.5 * det.abs()
                ));
            }
            let area = 0.5 * det.abs();
            g.inv0.push([d / det, -b / det, -c / det, a / det]);
            g.area.push(area);
            g.mass.push(mats.get(t).density * area);
            g.size.push(2.0 * area / l2max.sqrt());
        }
        Ok(g)
    }

    /// Number of triangles.
    pub fn len(&self) -> usize {
        self.area.len()
    }

    pub fn is_empty(&self) -> bool {
        self.area.is_empty()
    }

    /// Writes the lumped node masses (a third of the triangle's mass each) into `mass` (length
    /// `3 * len()`).
    pub fn node_masses(&self, mass: &mut [f64]) {
        assert_eq!(mass.len(), 3 * self.len(), "node_masses: wrong length");
        for (t, &m) in self.mass.iter().enumerate() {
            mass[3 * t..3 * t + 3].fill(m / 3.0);
        }
    }
}

/// Everything one triangle produces.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CstResponse {
    /// Forces on the three nodes, `[[fx, fy]; 3]` (N per m of thickness).
    pub force: [[f64; 2]; 3],
    /// Cauchy stress `[sxx, syy, sxy, szz]` (Pa).
    pub stress: [f64; 4],
    /// Spatial strain `[exx, eyy, exy]` (tensor components).
    pub strain: [f64; 3],
    /// Stored elastic energy `A0 / 2 (eps - eps_th) : C : (eps - eps_th)` (J per m).
    pub energy: f64,
}

/// The kinematics and Biot stress of one triangle (what forces, stress and energy share).
#[derive(Clone, Copy)]
struct CstState {
    f: [f64; 4],
    cs: f64,
    sn: f64,
    u: [f64; 3],
    e: [f64; 3],
    tr: f64,
    th: f64,
    t: [f64; 3],
}

#[inline(always)]
fn cst_state(
    inv0: &[f64; 4],
    mat: &ElasticConstants,
    xs: [f64; 3],
    ys: [f64; 3],
    dt: f64,
) -> CstState {
    // Current edge matrix D = [[a, b], [c, d]] (columns: edges 0->1, 0->2).
    let (a, c) = (xs[1] - xs[0], ys[1] - ys[0]);
    let (b, d) = (xs[2] - xs[0], ys[2] - ys[0]);
    let [i00, i01, i10, i11] = *inv0;
    // F = D D0^-1.
    let f11 = a * i00 + b * i10;
    let f12 = a * i01 + b * i11;
    let f21 = c * i00 + d * i10;
    let f22 = c * i01 + d * i11;
    // Rotation maximising tr(R^T F).
    let (ra, rb) = (f11 + f22, f21 - f12);
    let rn = (ra * ra + rb * rb).sqrt();
    let (cs, sn) = if rn > 0.0 {
        (ra / rn, rb / rn)
    } else {
        (1.0, 0.0)
    };
    // U = R^T F, symmetric by construction (average the off-diagonal round-off).
    let u11 = cs * f11 + sn * f21;
    let u22 = -sn * f12 + cs * f22;
    let u12 = 0.5 * ((cs * f12 + sn * f22) + (-sn * f11 + cs * f21));
    let (e11, e22, e12) = (u11 - 1.0, u22 - 1.0, u12);
    let tr = e11 + e22;
    let th = mat.beta * dt;
    // Biot stress T (symmetric, coaxial with U).
    let p = mat.lambda_2d * tr - th;
    let t11 = p + 2.0 * mat.mu * e11;
    let t22 = p + 2.0 * mat.mu * e22;
    let t12 = 2.0 * mat.mu * e12;
    CstState {
        f: [f11, f12, f21, f22],
        cs,
        sn,
        u: [u11, u22, u12],
        e: [e11, e22, e12],
        tr,
        th,
        t: [t11, t22, t12],
    }
}

/// Node forces `[f0, f1, f2]` of a triangle in state `st`.
#[inline(always)]
fn forces_of(st: &CstState, inv0: &[f64; 4], area: f64) -> [[f64; 2]; 3] {
    let [i00, i01, i10, i11] = *inv0;
    let (cs, sn) = (st.cs, st.sn);
    let [t11, t22, t12] = st.t;
    // P = R T.
    let p11 = cs * t11 - sn * t12;
    let p12 = cs * t12 - sn * t22;
    let p21 = sn * t11 + cs * t12;
    let p22 = sn * t12 + cs * t22;
    // [f1 f2] = -A0 P D0^-T: column k of D0^-T is row k of D0^-1.
    let f1 = [
        -area * (p11 * i00 + p12 * i01),
        -area * (p21 * i00 + p22 * i01),
    ];
    let f2 = [
        -area * (p11 * i10 + p12 * i11),
        -area * (p21 * i10 + p22 * i11),
    ];
    let f0 = [-(f1[0] + f2[0]), -(f1[1] + f2[1])];
    [f0, f1, f2]
}

/// The node forces of one triangle alone (what the mechanical step needs): equal to
/// `cst_response(..).force`, without the stress and energy.
#[inline(always)]
pub fn cst_forces(
    inv0: &[f64; 4],
    area: f64,
    mat: &ElasticConstants,
    xs: [f64; 3],
    ys: [f64; 3],
    dt: f64,
) -> [[f64; 2]; 3] {
    forces_of(&cst_state(inv0, mat, xs, ys, dt), inv0, area)
}

/// Triangles per batch of [`cst_forces_lanes`]: one AVX2 vector of f64.
pub const CST_LANES: usize = 4;

/// [`cst_forces`] of `CST_LANES` triangles at once: the scalar function's own steps per lane,
/// inlined into one loop without branches (the zero-rotation case becomes a select) so that the
/// compiler vectorises it; each lane's forces equal the scalar function's bitwise (tested).
#[inline(always)]
pub fn cst_forces_lanes(
    inv0: &[[f64; 4]; CST_LANES],
    area: &[f64; CST_LANES],
    mats: [&ElasticConstants; CST_LANES],
    xs: &[[f64; 3]; CST_LANES],
    ys: &[[f64; 3]; CST_LANES],
    dt: &[f64; CST_LANES],
) -> [[[f64; 2]; 3]; CST_LANES] {
    let mut out = [[[0.0; 2]; 3]; CST_LANES];
    for l in 0..CST_LANES {
        out[l] = forces_of(
            &cst_state(&inv0[l], mats[l], xs[l], ys[l], dt[l]),
            &inv0[l],
            area[l],
        );
    }
    out
}

/// The stress of one triangle for criteria (activation of adaptive joints): the Biot stress
/// rotated to the current frame, `R T R^T` (the Cauchy stress to first order in the strain),
/// `[sxx, syy, sxy]`, without the forces, the Jacobian or the energy.
#[inline(always)]
pub fn cst_rotated_stress(
    inv0: &[f64; 4],
    mat: &ElasticConstants,
    xs: [f64; 3],
    ys: [f64; 3],
    dt: f64,
) -> [f64; 3] {
    let st = cst_state(inv0, mat, xs, ys, dt);
    let [t11, t22, t12] = st.t;
    let (a, b, c) = rotate_sym(st.cs, st.sn, t11, t22, t12);
    [a, b, c]
}

/// The response of one triangle: `inv0` and `area` from `CstGeometry`, current corner
/// coordinates `xs`, `ys`, temperature rise `dt` (K) above the stress-free temperature.
#[inline]
pub fn cst_response(
    inv0: &[f64; 4],
    area: f64,
    mat: &ElasticConstants,
    xs: [f64; 3],
    ys: [f64; 3],
    dt: f64,
) -> CstResponse {
    let st = cst_state(inv0, mat, xs, ys, dt);
    let force = forces_of(&st, inv0, area);
    let [f11, f12, f21, f22] = st.f;
    let (cs, sn) = (st.cs, st.sn);
    let [u11, u22, u12] = st.u;
    let [e11, e22, e12] = st.e;
    let [t11, t22, t12] = st.t;
    let (tr, th) = (st.tr, st.th);
    // Cauchy stress sigma = P F^T / J = R (T U) R^T / J.
    let j = f11 * f22 - f12 * f21;
    let (m11, m22, m12, jd) = if j > 0.0 {
        (
            t11 * u11 + t12 * u12,
            t12 * u12 + t22 * u22,
            0.5 * ((t11 * u12 + t12 * u22) + (t12 * u11 + t22 * u12)),
            j,
        )
    } else {
        (t11, t22, t12, 1.0)
    };
    let (s11, s22, s12) = rotate_sym(cs, sn, m11 / jd, m22 / jd, m12 / jd);
    let szz = match mat.mode {
        super::material::PlaneMode::Stress => 0.0,
        super::material::PlaneMode::Strain => (mat.lambda_3d * tr - th) / jd,
    };
    let (g11, g22, g12) = rotate_sym(cs, sn, e11, e22, e12);
    // Energy of the strain above the free thermal strain.
    let eth = th / (2.0 * (mat.lambda_2d + mat.mu));
    let (d11, d22) = (e11 - eth, e22 - eth);
    let energy = 0.5
        * area
        * (mat.lambda_2d * (d11 + d22) * (d11 + d22)
            + 2.0 * mat.mu * (d11 * d11 + d22 * d22 + 2.0 * e12 * e12));
    CstResponse {
        force,
        stress: [s11, s22, s12, szz],
        strain: [g11, g22, g12],
        energy,
    }
}

/// `R S R^T` for the rotation `[[c, -s], [s, c]]` and symmetric `S`.
#[inline]
fn rotate_sym(c: f64, s: f64, s11: f64, s22: f64, s12: f64) -> (f64, f64, f64) {
    let r11 = c * c * s11 - 2.0 * c * s * s12 + s * s * s22;
    let r22 = s * s * s11 + 2.0 * c * s * s12 + c * c * s22;
    let r12 = c * s * (s11 - s22) + (c * c - s * s) * s12;
    (r11, r22, r12)
}

#[inline]
fn corners(c: Coords<'_>, t: usize) -> ([f64; 3], [f64; 3]) {
    (
        [c.x[3 * t], c.x[3 * t + 1], c.x[3 * t + 2]],
        [c.y[3 * t], c.y[3 * t + 1], c.y[3 * t + 2]],
    )
}

/// Adds the elastic + thermal forces of every triangle to its own three nodes and, when `out`
/// is given, writes the per-triangle stress and strain. `delta_t`: `T - T0` per triangle
/// (`None`: isothermal). Panics on inconsistent slice lengths.
pub fn triangle_forces(
    geom: &CstGeometry,
    mats: Assignment<'_, ElasticConstants>,
    pos: Coords<'_>,
    delta_t: Option<&[f64]>,
    forces: Forces<'_>,
    mut out: Option<TriangleFields<'_>>,
) {
    let n = geom.len();
    check_lengths(n, mats, pos, delta_t);
    assert!(
        forces.fx.len() == 3 * n && forces.fy.len() == 3 * n,
        "triangle_forces: force arrays must have 3 * {n} entries"
    );
    if let Some(o) = &out {
        for s in [&o.sxx, &o.syy, &o.sxy, &o.szz, &o.exx, &o.eyy, &o.exy] {
            assert_eq!(
                s.len(),
                n,
                "triangle_forces: output slices must have {n} entries"
            );
        }
    }
    for t in 0..n {
        let (xs, ys) = corners(pos, t);
        let dt = delta_t.map_or(0.0, |d| d[t]);
        let r = cst_response(&geom.inv0[t], geom.area[t], mats.get(t), xs, ys, dt);
        for k in 0..3 {
            forces.fx[3 * t + k] += r.force[k][0];
            forces.fy[3 * t + k] += r.force[k][1];
        }
        if let Some(o) = out.as_mut() {
            o.sxx[t] = r.stress[0];
            o.syy[t] = r.stress[1];
            o.sxy[t] = r.stress[2];
            o.szz[t] = r.stress[3];
            o.exx[t] = r.strain[0];
            o.eyy[t] = r.strain[1];
            o.exy[t] = r.strain[2];
        }
    }
}

/// Writes the stored elastic energy of every triangle into `energy` and returns the sum.
pub fn triangle_energies(
    geom: &CstGeometry,
    mats: Assignment<'_, ElasticConstants>,
    pos: Coords<'_>,
    delta_t: Option<&[f64]>,
    energy: &mut [f64],
) -> f64 {
    let n = geom.len();
    check_lengths(n, mats, pos, delta_t);
    assert_eq!(
        energy.len(),
        n,
        "triangle_energies: output must have {n} entries"
    );
    let mut sum = 0.0;
    for (t, e) in energy.iter_mut().enumerate() {
        let (xs, ys) = corners(pos, t);
        let dt = delta_t.map_or(0.0, |d| d[t]);
        *e = cst_response(&geom.inv0[t], geom.area[t], mats.get(t), xs, ys, dt).energy;
        sum += *e;
    }
    sum
}

fn check_lengths(
    n: usize,
    mats: Assignment<'_, ElasticConstants>,
    pos: Coords<'_>,
    delta_t: Option<&[f64]>,
) {
    mats.check_len(n, "CST kernel");
    assert!(
        pos.x.len() == 3 * n && pos.y.len() == 3 * n,
        "CST kernel: coordinates must have 3 * {n} entries"
    );
    if let Some(d) = delta_t {
        assert_eq!(d.len(), n, "CST kernel: temperature must have {n} entries");
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mechanics::material::{ElasticMaterial, PlaneMode};

    const E: f64 = 50e9;
    const NU: f64 = 0.25;
    const ALPHA: f64 = 1e-5;

    fn consts(mode: PlaneMode) -> ElasticConstants {
        ElasticMaterial {
            young: E,
            poisson: NU,
            density: 2700.0,
            expansion: ALPHA,
        }
        .constants(mode)
        .unwrap()
    }

    /// A scalene reference triangle (counter-clockwise), size ~1 cm.
    const X0: [f64; 3] = [0.001, 0.012, 0.004];
    const Y0: [f64; 3] = [-0.002, 0.001, 0.009];

    fn geom(mat: &ElasticConstants) -> CstGeometry {
        CstGeometry::new(&X0, &Y0, Assignment::uniform(mat)).unwrap()
    }

    /// Maps the reference corners by `x -> M x + c`.
    fn mapped(m: [[f64; 2]; 2], c: [f64; 2]) -> ([f64; 3], [f64; 3]) {
        let mut xs = [0.0; 3];
        let mut ys = [0.0; 3];
        for k in 0..3 {
            xs[k] = m[0][0] * X0[k] + m[0][1] * Y0[k] + c[0];
            ys[k] = m[1][0] * X0[k] + m[1][1] * Y0[k] + c[1];
        }
        (xs, ys)
    }

    /// The vectorised CST forces equal the scalar ones bitwise in every lane: random
    /// stretches, rotations (past a half turn), inversions, a collapse to a point (zero
    /// rotation) and temperature rises, both plane modes.
    #[test]
    fn cst_lanes_equal_scalar_bitwise() {
        let mut seed = 99u64;
        let mut rnd = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for mode in [PlaneMode::Strain, PlaneMode::Stress] {
            let mat = consts(mode);
            let g = geom(&mat);
            for batch in 0..500 {
                let mut xs = [[0.0; 3]; CST_LANES];
                let mut ys = [[0.0; 3]; CST_LANES];
                let mut dt = [0.0; CST_LANES];
                for l in 0..CST_LANES {
                    let (sn, cs) = (4.0 * rnd()).sin_cos();
                    let (a, b, c) = (1.0 + 0.5 * rnd(), 0.3 * rnd(), 1.0 + 0.5 * rnd());
                    let m = [[cs * a - sn * b, -sn * c], [sn * a + cs * b, cs * c]];
                    (xs[l], ys[l]) = mapped(m, [rnd(), rnd()]);
                    if batch == l {
                        // every corner on one point: no rotation (the select)
                        (xs[l], ys[l]) = ([0.5; 3], [0.25; 3]);
                    }
                    dt[l] = 300.0 * rnd();
                }
                let lanes = cst_forces_lanes(
                    &[g.inv0[0]; CST_LANES],
                    &[g.area[0]; CST_LANES],
                    [&mat; CST_LANES],
                    &xs,
                    &ys,
                    &dt,
                );
                for l in 0..CST_LANES {
                    let one = cst_forces(&g.inv0[0], g.area[0], &mat, xs[l], ys[l], dt[l]);
                    for c in 0..3 {
                        for d in 0..2 {
                            assert_eq!(
                                one[c][d].to_bits(),
                                lanes[l][c][d].to_bits(),
                                "batch {batch} lane {l} corner {c} component {d}"
                            );
                        }
                    }
                }
            }
        }
    }

    fn response(mat: &ElasticConstants, m: [[f64; 2]; 2], dt: f64) -> CstResponse {
        let g = geom(mat);
        let (xs, ys) = mapped(m, [0.3, -0.7]);
        cst_response(&g.inv0[0], g.area[0], mat, xs, ys, dt)
    }

    fn rot(deg: f64) -> [[f64; 2]; 2] {
        let (s, c) = deg.to_radians().sin_cos();
        [[c, -s], [s, c]]
    }

    fn mul(a: [[f64; 2]; 2], b: [[f64; 2]; 2]) -> [[f64; 2]; 2] {
        let mut r = [[0.0; 2]; 2];
        for i in 0..2 {
            for j in 0..2 {
                r[i][j] = a[i][0] * b[0][j] + a[i][1] * b[1][j];
            }
        }
        r
    }

    fn max_force(r: &CstResponse) -> f64 {
        r.force
            .iter()
            .flatten()
            .fold(0.0, |m: f64, v| m.max(v.abs()))
    }

    /// Force scale of a stress `s` on this triangle (s times an edge length).
    fn force_scale(s: f64) -> f64 {
        s * 0.01
    }

    #[test]
    fn rigid_rotation_gives_zero_force_and_stress() {
        for mode in [PlaneMode::Stress, PlaneMode::Strain] {
            let mat = consts(mode);
            for deg in [30.0, 90.0, 180.0, -135.0] {
                let r = response(&mat, rot(deg), 0.0);
                // Round-off relative to what a strain of 1 would give: E * 1e-15.
                assert!(
                    max_force(&r) < force_scale(E) * 1e-14,
                    "{deg}: {:?}",
                    r.force
                );
                for s in r.stress {
                    assert!(s.abs() < E * 1e-14, "{deg}: stress {:?}", r.stress);
                }
                assert!(r.energy.abs() < 1e-20);
            }
        }
    }

    #[test]
    fn uniaxial_stretch_plane_stress_and_strain() {
        let eps = 1e-4;
        // Plane stress, free lateral contraction: sigma_xx = E eps, sigma_yy = 0.
        let ps = consts(PlaneMode::Stress);
        let r = response(&ps, [[1.0 + eps, 0.0], [0.0, 1.0 - NU * eps]], 0.0);
        // Exact finite-strain value: Biot stress E eps, Cauchy = Biot U_xx / J.
        let exact = E * eps / (1.0 - NU * eps);
        assert!((r.stress[0] - exact).abs() < 1e-9 * exact, "{:?}", r.stress);
        assert!((r.stress[0] - E * eps).abs() < 1e-3 * E * eps);
        assert!(r.stress[1].abs() < 1e-6 * E * eps && r.stress[2].abs() < 1e-6 * E * eps);
        assert_eq!(r.stress[3], 0.0);
        assert!((r.strain[0] - eps).abs() < 1e-12 && (r.strain[1] + NU * eps).abs() < 1e-12);
        // Plane strain, uniaxial strain: sigma_xx = (lambda + 2 mu) eps, sigma_yy = szz
        // = lambda eps.
        let pe = consts(PlaneMode::Strain);
        let (lam, mu) = (pe.lambda_3d, pe.mu);
        let r = response(&pe, [[1.0 + eps, 0.0], [0.0, 1.0]], 0.0);
        let j = 1.0 + eps;
        let want = [(lam + 2.0 * mu) * eps, lam * eps / j, 0.0, lam * eps / j];
        for (g, w) in r.stress.iter().zip(want) {
            assert!((g - w).abs() < 1e-9 * E * eps, "{:?} vs {want:?}", r.stress);
        }
        // Plane strain, uniaxial stress (sigma_yy = 0 needs eps_yy = -nu/(1-nu) eps):
        // sigma_xx = E / (1 - nu^2) eps, szz = nu sigma_xx.
        let eyy = -NU / (1.0 - NU) * eps;
        let r = response(&pe, [[1.0 + eps, 0.0], [0.0, 1.0 + eyy]], 0.0);
        let sxx = E / (1.0 - NU * NU) * eps;
        assert!((r.stress[0] - sxx).abs() < 1e-3 * sxx);
        assert!(r.stress[1].abs() < 1e-9 * sxx);
        assert!((r.stress[3] - NU * sxx).abs() < 1e-3 * sxx);
        // Sum of nodal forces vanishes; a rotated stretch gives the rotated stress.
        let rr = response(
            &ps,
            mul(rot(30.0), [[1.0 + eps, 0.0], [0.0, 1.0 - NU * eps]]),
            0.0,
        );
        let f = rr.force;
        assert!((f[0][0] + f[1][0] + f[2][0]).abs() < 1e-12 * force_scale(E * eps));
        let (c, s) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
        let sx = E * eps / (1.0 - NU * eps);
        let want = [c * c * sx, s * s * sx, c * s * sx];
        for (k, w) in want.iter().enumerate() {
            assert!((rr.stress[k] - w).abs() < 1e-9 * sx, "{:?}", rr.stress);
        }
    }

    #[test]
    fn free_thermal_expansion_is_force_free() {
        let dt = 100.0;
        for (mode, strain) in [
            (PlaneMode::Stress, ALPHA * dt),
            (PlaneMode::Strain, (1.0 + NU) * ALPHA * dt),
        ] {
            let mat = consts(mode);
            let s = 1.0 + strain;
            for m in [[[s, 0.0], [0.0, s]], mul(rot(40.0), [[s, 0.0], [0.0, s]])] {
                let r = response(&mat, m, dt);
                assert!(
                    max_force(&r) < force_scale(E) * 1e-14,
                    "{mode:?}: {:?}",
                    r.force
                );
                assert!(r.stress[..3].iter().all(|v| v.abs() < E * 1e-14));
                assert!(r.energy.abs() < 1e-20);
            }
            // Unexpanded, the heated triangle pushes its nodes outward.
            let r = response(&mat, [[1.0, 0.0], [0.0, 1.0]], dt);
            assert!(max_force(&r) > force_scale(E * ALPHA * dt) * 0.1);
        }
    }

    #[test]
    fn restrained_heated_triangle() {
        let dt = 100.0;
        let ps = consts(PlaneMode::Stress);
        let r = response(&ps, [[1.0, 0.0], [0.0, 1.0]], dt);
        let want = -E * ALPHA * dt / (1.0 - NU);
        assert!((r.stress[0] - want).abs() < 1e-9 * want.abs());
        assert!((r.stress[1] - want).abs() < 1e-9 * want.abs());
        assert!(r.stress[2].abs() < 1e-6);
        let pe = consts(PlaneMode::Strain);
        let r = response(&pe, [[1.0, 0.0], [0.0, 1.0]], dt);
        let want = -E * ALPHA * dt / (1.0 - 2.0 * NU);
        assert!((r.stress[0] - want).abs() < 1e-9 * want.abs());
        assert!((r.stress[1] - want).abs() < 1e-9 * want.abs());
        // sigma_zz = -E alpha dT / (1 - 2 nu) too (fully restrained in 3-D).
        assert!((r.stress[3] - want).abs() < 1e-9 * want.abs());
        // Energy: 2 (lambda_2d + mu) eth^2 A0 / 2 ... equals -sigma eth A0 (eth: free strain).
        let g = geom(&pe);
        let eth = (1.0 + NU) * ALPHA * dt;
        assert!((r.energy - (-want) * eth * g.area[0]).abs() < 1e-9 * r.energy);
    }

    /// Forces are minus the gradient of the energy (checked by central differences) for a
    /// general deformation with heating, in both modes: the triangle is hyperelastic.
    #[test]
    fn forces_are_energy_gradient() {
        for mode in [PlaneMode::Stress, PlaneMode::Strain] {
            let mat = consts(mode);
            let g = geom(&mat);
            let m = mul(rot(70.0), [[1.03, 0.02], [-0.01, 0.97]]);
            let (xs, ys) = mapped(m, [0.0, 0.0]);
            let dt = 50.0;
            let r = cst_response(&g.inv0[0], g.area[0], &mat, xs, ys, dt);
            let h = 1e-9;
            for k in 0..3 {
                for dim in 0..2 {
                    let (mut xp, mut yp, mut xm, mut ym) = (xs, ys, xs, ys);
                    if dim == 0 {
                        xp[k] += h;
                        xm[k] -= h;
                    } else {
                        yp[k] += h;
                        ym[k] -= h;
                    }
                    let ep = cst_response(&g.inv0[0], g.area[0], &mat, xp, yp, dt).energy;
                    let em = cst_response(&g.inv0[0], g.area[0], &mat, xm, ym, dt).energy;
                    let fd = -(ep - em) / (2.0 * h);
                    let f = r.force[k][dim];
                    assert!(
                        (fd - f).abs() < 1e-5 * max_force(&r),
                        "{mode:?} node {k} dim {dim}: {fd} vs {f}"
                    );
                }
            }
        }
    }

    #[test]
    fn slice_kernel_matches_single_triangle_and_orientation() {
        let mat = consts(PlaneMode::Stress);
        // Triangle 0 as above; triangle 1 the same one listed clockwise.
        let x0 = [X0[0], X0[1], X0[2], X0[0], X0[2], X0[1]];
        let y0 = [Y0[0], Y0[1], Y0[2], Y0[0], Y0[2], Y0[1]];
        let g = CstGeometry::new(&x0, &y0, Assignment::uniform(&mat)).unwrap();
        assert!((g.area[0] - g.area[1]).abs() < 1e-20);
        let mut nm = [0.0; 6];
        g.node_masses(&mut nm);
        assert!((nm.iter().sum::<f64>() - 2.0 * 2700.0 * g.area[0]).abs() < 1e-12);
        let m = [[1.001, 0.0004], [0.0002, 0.9995]];
        let (xs, ys) = mapped(m, [0.0, 0.0]);
        let x = [xs[0], xs[1], xs[2], xs[0], xs[2], xs[1]];
        let y = [ys[0], ys[1], ys[2], ys[0], ys[2], ys[1]];
        let (mut fx, mut fy) = ([0.0; 6], [0.0; 6]);
        let mut s = [[0.0; 2]; 7];
        let [a, b, c, d, e, f, h] = &mut s;
        let out = TriangleFields {
            sxx: a,
            syy: b,
            sxy: c,
            szz: d,
            exx: e,
            eyy: f,
            exy: h,
        };
        triangle_forces(
            &g,
            Assignment::uniform(&mat),
            Coords { x: &x, y: &y },
            Some(&[10.0, 10.0]),
            Forces {
                fx: &mut fx,
                fy: &mut fy,
            },
            Some(out),
        );
        let r = cst_response(&g.inv0[0], g.area[0], &mat, xs, ys, 10.0);
        for k in 0..3 {
            assert!((fx[k] - r.force[k][0]).abs() < 1e-9 && (fy[k] - r.force[k][1]).abs() < 1e-9);
        }
        // Same physical triangle, other node order: same forces per physical corner.
        assert!((fx[3] - fx[0]).abs() < 1e-6 && (fx[4] - fx[2]).abs() < 1e-6);
        assert!((fy[5] - fy[1]).abs() < 1e-6);
        for q in &s {
            assert!((q[0] - q[1]).abs() < 1e-6 * (1.0 + q[0].abs()), "{s:?}");
        }
        assert!((s[0][0] - r.stress[0]).abs() < 1e-6);
        let mut en = [0.0; 2];
        let tot = triangle_energies(
            &g,
            Assignment::uniform(&mat),
            Coords { x: &x, y: &y },
            Some(&[10.0, 10.0]),
            &mut en,
        );
        assert!((tot - 2.0 * r.energy).abs() < 1e-9 * tot);
    }

    #[test]
    fn degenerate_triangle_is_rejected() {
        let mat = consts(PlaneMode::Stress);
        let e = CstGeometry::new(
            &[0.0, 1.0, 2.0],
            &[0.0, 1.0, 2.0],
            Assignment::uniform(&mat),
        );
        assert!(e.unwrap_err().contains("degenerate"));
    }

    /// An inverted triangle pushes back (it does not relax into its mirror image).
    #[test]
    fn inverted_triangle_resists() {
        let mat = consts(PlaneMode::Stress);
        let r = response(&mat, [[1.0, 0.0], [0.0, -1.0]], 0.0);
        assert!(r.energy > 0.0 && max_force(&r) > 0.0);
    }
}
