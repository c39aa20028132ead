//! Heat kernels over slices: the linear-triangle conduction matrix of each triangle, the corner
//! contributions of a triangle (each triangle writes only its own three corner slots), and the
//! gather of corner contributions onto thermal nodes in fixed slot order.

use rayon::prelude::*;

/// Triangles per rayon task: large enough to amortise scheduling.
const CHUNK: usize = 4096;

/// The symmetric 3x3 conduction matrix of a linear triangle, `k / (4 A) (b_i b_j + c_i c_j)`,
/// stored as `[k00, k11, k22, k01, k12, k20]`, and the triangle's area.
pub fn conduction_matrix(p: &[[f64; 2]; 3], k: f64) -> ([f64; 6], f64) {
    let area = 0.5
        * ((p[1][0] - p[0][0]) * (p[2][1] - p[0][1]) - (p[2][0] - p[0][0]) * (p[1][1] - p[0][1]));
    let b = [p[1][1] - p[2][1], p[2][1] - p[0][1], p[0][1] - p[1][1]];
    let c = [p[2][0] - p[1][0], p[0][0] - p[2][0], p[1][0] - p[0][0]];
    let s = k / (4.0 * area);
    let m = |i: usize, j: usize| s * (b[i] * b[j] + c[i] * c[j]);
    ([m(0, 0), m(1, 1), m(2, 2), m(0, 1), m(1, 2), m(2, 0)], area)
}

#[inline(always)]
fn apply_ke(ke: &[f64; 6], t: [f64; 3]) -> [f64; 3] {
    [
        ke[0] * t[0] + ke[3] * t[1] + ke[5] * t[2],
        ke[3] * t[0] + ke[1] * t[1] + ke[4] * t[2],
        ke[5] * t[0] + ke[4] * t[1] + ke[2] * t[2],
    ]
}

/// Corner heat rates of the explicit residual: `out_c = -(K_e T_e)_c - hL_c T_c + q_c`
/// (`hl`: lumped convection coefficient at the corner, `q`: lumped flux, convection ambient
/// and source heat at the corner, W).
pub fn corner_heat_rates(
    ke: &[[f64; 6]],
    corner_tnode: &[u32],
    hl: &[f64],
    q: &[f64],
    temperature: &[f64],
    out: &mut [f64],
) {
    out.par_chunks_mut(3 * CHUNK)
        .enumerate()
        .for_each(|(chunk, out)| {
            let t0 = chunk * CHUNK;
            for (i, o) in out.chunks_exact_mut(3).enumerate() {
                let t = t0 + i;
                let n = &corner_tnode[3 * t..3 * t + 3];
                let te = [
                    temperature[n[0] as usize],
                    temperature[n[1] as usize],
                    temperature[n[2] as usize],
                ];
                let f = apply_ke(&ke[t], te);
                for k in 0..3 {
                    o[k] = q[3 * t + k] - f[k] - hl[3 * t + k] * te[k];
                }
            }
        });
}

/// Corner products of the operator `theta (K + H) x` (H: lumped convection).
pub fn corner_operator(
    ke: &[[f64; 6]],
    corner_tnode: &[u32],
    hl: &[f64],
    theta: f64,
    x: &[f64],
    out: &mut [f64],
) {
    out.par_chunks_mut(3 * CHUNK)
        .enumerate()
        .for_each(|(chunk, out)| {
            let t0 = chunk * CHUNK;
            for (i, o) in out.chunks_exact_mut(3).enumerate() {
                let t = t0 + i;
                let n = &corner_tnode[3 * t..3 * t + 3];
                let xe = [x[n[0] as usize], x[n[1] as usize], x[n[2] as usize]];
                let f = apply_ke(&ke[t], xe);
                for k in 0..3 {
                    o[k] = theta * (f[k] + hl[3 * t + k] * xe[k]);
                }
            }
        });
}

/// Sums, for each owned thermal node, its contributions in slot order: sources below
/// `local.len()` are local corners, the others index `received`.
pub fn gather_slots(
    slot_ptr: &[u32],
    slot_src: &[u32],
    local: &[f64],
    received: &[f64],
    out: &mut [f64],
) {
    let nl = local.len() as u32;
    out.par_chunks_mut(CHUNK)
        .enumerate()
        .for_each(|(chunk, out)| {
            let i0 = chunk * CHUNK;
            for (k, o) in out.iter_mut().enumerate() {
                let i = i0 + k;
                let mut s = 0.0;
                for &src in &slot_src[slot_ptr[i] as usize..slot_ptr[i + 1] as usize] {
                    s += if src < nl {
                        local[src as usize]
                    } else {
                        received[(src - nl) as usize]
                    };
                }
                *o = s;
            }
        });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conduction_matrix_rows_sum_to_zero_and_match_hand_values() {
        let p = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
        let (ke, a) = conduction_matrix(&p, 2.0);
        assert!((a - 0.5).abs() < 1e-15);
        // right triangle, k = 2: K = k/2 [[2,-1,-1],[-1,1,0],[-1,0,1]]
        let expect = [2.0, 1.0, 1.0, -1.0, 0.0, -1.0];
        for (g, e) in ke.iter().zip(expect) {
            assert!((g - e).abs() < 1e-14, "{ke:?}");
        }
        let r = apply_ke(&ke, [1.0, 1.0, 1.0]);
        assert!(r.iter().all(|v| v.abs() < 1e-14));
    }
}
