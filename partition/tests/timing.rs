//! Timing of METIS k-way on ~1e6 triangles (708 x 708 squares) into 2 and 8 parts. Ignored by
//! default; run with `cargo test --release -p fdemtm-partition -- --ignored --nocapture`.

mod common;

use std::time::Instant;

use common::{grid, part_sizes};
use fdemtm_partition::{partition_kway_csr, Csr, PartitionReport};

#[test]
#[ignore = "timing: ~1e6 triangles"]
fn partition_one_million_triangles() {
    let t0 = Instant::now();
    let g = grid(708, 708);
    let t_mesh = t0.elapsed();
    let t0 = Instant::now();
    let csr = Csr::from_joints(g.n_triangles, &g.joints).unwrap();
    let t_csr = t0.elapsed();
    println!(
        "{} triangles, {} joints: grid {:.2?}, CSR {:.2?}",
        g.n_triangles,
        g.joints.len(),
        t_mesh,
        t_csr
    );
    for n_parts in [2u32, 8] {
        let t0 = Instant::now();
        let part = partition_kway_csr(&csr, n_parts, None).unwrap();
        let t_metis = t0.elapsed();
        let r = PartitionReport::new(&part, n_parts, &g.joints, None).unwrap();
        println!(
            "{n_parts} parts: METIS k-way {:.2?}, cut {} ({:.3} %), imbalance {:.4}",
            t_metis,
            r.cut_joints,
            100.0 * r.edge_cut_fraction,
            r.imbalance
        );
        assert!(part_sizes(&part, n_parts).iter().all(|&s| s > 0));
        assert!(r.imbalance < 1.05);
        assert!(r.edge_cut_fraction < 0.01);
    }
}
