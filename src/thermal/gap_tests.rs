//! Verification of node unbinding and gap conductance: a strip cut across at mid-length (the
//! joints on the cut broken) conducts steadily through the gap conductance; the exact
//! solution is piecewise linear with a jump `q / h_gap` at the cut, which linear triangles
//! reproduce to round-off: the discrete heat rates `q - (K + H) T` of the exact temperatures
//! vanish at every free node. (The steady solve itself, PETSc's, needs the binary's MPI and is
//! verified through it: `steady_*` and `contact_heat` in `fdemtm verify`.)

use crate::comm::Comm;
use crate::mesh::{Boundary, FdemMesh, Mesh};
use crate::stars::StarIndex;
use crate::subdomain::build_subdomain;
use crate::thermal::binding::bind_nodes;
use crate::thermal::problem::{ThermalMaterial, ThermalProblem};
use crate::thermal::{BoundaryCondition, TimeFunction};

/// A structured strip of `nx x ny` squares (two triangles each), `[0, l] x [0, w]`.
fn strip(nx: usize, ny: usize, l: f64, w: f64) -> Mesh {
    let mut m = Mesh::default();
    for j in 0..=ny {
        for i in 0..=nx {
            m.x.push(l * i as f64 / nx as f64);
            m.y.push(w * j as f64 / ny as f64);
        }
    }
    let v = |i: usize, j: usize| (j * (nx + 1) + i) as u32;
    for j in 0..ny {
        for i in 0..nx {
            m.triangles.push([v(i, j), v(i + 1, j), v(i + 1, j + 1)]);
            m.triangles.push([v(i, j), v(i + 1, j + 1), v(i, j + 1)]);
        }
    }
    m.triangle_region = vec![0; m.triangles.len()];
    m.regions = vec!["rock".into()];
    m.boundaries = vec![
        Boundary {
            name: "left".into(),
            edges: (0..ny).map(|j| [v(0, j + 1), v(0, j)]).collect(),
        },
        Boundary {
            name: "right".into(),
            edges: (0..ny).map(|j| [v(nx, j), v(nx, j + 1)]).collect(),
        },
    ];
    m
}

#[test]
fn steady_conduction_through_a_broken_interface() {
    let (nx, ny, l, w) = (8, 3, 0.1, 0.03);
    let (k, h_gap, t1, t2) = (3.0, 200.0, 100.0, 0.0);
    let fdem = FdemMesh::from_mesh(&strip(nx, ny, l, w)).unwrap();
    // break every joint lying on x = l/2
    let broken: Vec<bool> = fdem
        .joints
        .iter()
        .map(|j| {
            let [a0, a1, _, _] = j.nodes();
            (fdem.node_x[a0 as usize] - 0.5 * l).abs() < 1e-12
                && (fdem.node_x[a1 as usize] - 0.5 * l).abs() < 1e-12
        })
        .collect();
    assert_eq!(broken.iter().filter(|&&b| b).count(), ny);
    let intact: Vec<bool> = broken.iter().map(|b| !b).collect();
    let mut groups = bind_nodes(fdem.n_nodes(), &fdem.joints, &intact);
    groups.sort_unstable();
    groups.dedup();
    // vertices on the cut now carry two thermal nodes each
    assert_eq!(groups.len(), (nx + 1) * (ny + 1) + (ny + 1));
    let part = vec![0; fdem.n_triangles()];
    let sub = build_subdomain(&fdem, &part, 1, 0, &StarIndex::new(&fdem), &broken);
    assert_eq!(sub.thermal.n_owned_tnodes, groups.len());
    assert_eq!(sub.thermal.gap_corner.len(), 4 * ny);
    let mat = ThermalMaterial {
        conductivity: k,
        capacity: 2e6,
        source: 0.0,
    };
    let bc = [
        Some(BoundaryCondition::Temperature(TimeFunction::Constant(t1))),
        Some(BoundaryCondition::Temperature(TimeFunction::Constant(t2))),
    ];
    let comm = Comm::Serial;
    // series resistances: l/2k + 1/h + l/2k
    let q = (t1 - t2) / (l / k + 1.0 / h_gap);
    let exact = |x: f64, left_side: bool| {
        if left_side {
            t1 - q * x / k
        } else {
            t2 + q * (l - x) / k
        }
    };
    // the jump across the cut is q / h
    assert!((exact(0.5 * l, true) - exact(0.5 * l, false) - q / h_gap).abs() < 1e-9);
    // a corner on the cut belongs to the side of its triangle's centroid
    let left_side = |c: usize| {
        let tri = c / 3;
        let cx: f64 = (0..3).map(|m| sub.node_xy[3 * tri + m][0]).sum::<f64>() / 3.0;
        cx < 0.5 * l
    };
    // the largest heat rate at a free node, relative to the heat flow through the strip
    let worst_rate = |p: &mut ThermalProblem, temp: &dyn Fn(usize) -> f64| {
        for c in 0..p.corner_tnode.len() {
            p.temperature[p.corner_tnode[c] as usize] = temp(c);
        }
        p.heat_rates(&comm);
        let worst = (0..p.n_owned)
            .filter(|&i| !p.is_fixed[i])
            .map(|i| p.node_buf[i].abs())
            .fold(0.0f64, f64::max);
        worst / (k * (t1 - t2))
    };
    let mut p = ThermalProblem::new(&sub, &[mat], &bc, &[0.0], h_gap);
    p.finish_setup(&comm, 0.0);
    assert!(p.gap_coef.iter().all(|&c| c > 0.0));
    let e = worst_rate(&mut p, &|c| exact(sub.node_xy[c][0], left_side(c)));
    assert!(e < 1e-12, "largest relative heat rate {e}");
    // a wrong temperature does not pass: the check sees the gap term
    let e = worst_rate(&mut p, &|c| exact(sub.node_xy[c][0], true));
    assert!(e > 1e-3, "{e}");
    // and with no gap conductance the cut insulates: the right half sits at t2
    let mut p0 = ThermalProblem::new(&sub, &[mat], &bc, &[0.0], 0.0);
    p0.finish_setup(&comm, 0.0);
    let e = worst_rate(&mut p0, &|c| if left_side(c) { t1 } else { t2 });
    assert!(e < 1e-12, "largest relative heat rate {e}");
}
