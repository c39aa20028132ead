//! The report of a generated mesh's features (`fdemtm mesh`): its grains as measured on the
//! mesh (count, mean area and equivalent diameter against the target, spread, mineral
//! fractions against the targets) and its fracture network (segments, P21, clusters,
//! percolation between opposite boundaries). Text only; the figures come from `grains` and
//! `network`.

use super::generate::{MeshFeatures, Shape};
use super::network::{self, FractureNetwork, NetworkStats};
use super::segments::Polygons;
use super::{grains, Mesh};
use std::f64::consts::PI;

/// The figures of `net` in `shape` meshed at element size `h`.
pub fn network_stats(shape: &Shape, h: f64, net: &FractureNetwork) -> NetworkStats {
    let (points, edges) = shape.loops(h);
    let domain = Polygons {
        points: &points,
        edges: &edges,
    };
    let extent = points
        .iter()
        .fold(0.0f64, |e, p| e.max(p[0].abs()).max(p[1].abs()));
    let on = |p: [f64; 2]| shape.boundary_at(&domain, p, 1e-9 * extent);
    network::stats(
        net,
        shape.area(),
        &on,
        shape.boundary_names(),
        &shape.percolation_pairs(),
    )
}

/// Report lines of the features of `mesh` (generated from `shape`, `h`, `features`).
pub fn report(
    shape: &Shape,
    h: f64,
    features: &MeshFeatures,
    mesh: &Mesh,
) -> Result<String, String> {
    let mut out = String::new();
    if let Some(g) = &features.grains {
        let grain = grains::triangle_grains(mesh, g)?;
        let s = grains::stats(mesh, &grain, g.spec.minerals.len());
        let d = g.spec.grain_size;
        let target_area = 0.25 * PI * d * d;
        out.push_str(&format!(
            "grains: {} (Poisson-Voronoi seeds, {} Lloyd steps)\n  mean area {:.4e} m^2 \
             (target {:.4e}, {:+.1}%), coefficient of variation {:.3}\n  mean equivalent \
             diameter {:.4e} m (grain_size {:.4e}, {:+.1}%)\n  minerals (area fraction, \
             target):",
            s.n_grains,
            g.spec.lloyd_iterations,
            s.mean_area,
            target_area,
            100.0 * (s.mean_area / target_area - 1.0),
            s.cv_area,
            s.mean_diameter,
            d,
            100.0 * (s.mean_diameter / d - 1.0),
        ));
        for ((name, f), t) in g
            .spec
            .minerals
            .iter()
            .zip(&s.fractions)
            .zip(&g.spec.fractions)
        {
            out.push_str(&format!(" {name} {f:.4} ({t:.4})"));
        }
        out.push_str(&format!(
            "\n  grain-boundary segments: {}\n",
            g.boundaries.len()
        ));
    }
    if let Some(net) = &features.fractures {
        let s = network_stats(shape, h, net);
        let from_file = net.set.iter().filter(|k| k.is_none()).count();
        out.push_str(&format!(
            "fracture network: {} segments ({} from the file), length {:.4e} m\n  P21 {:.4e} \
             1/m (length per area), {} clusters of connected fractures\n  percolation:",
            s.n_segments, from_file, s.total_length, s.p21, s.n_clusters
        ));
        if s.percolation.is_empty() {
            out.push_str(" not defined for this shape");
        }
        for (a, b, joined) in &s.percolation {
            out.push_str(&format!(" {a}-{b} {}", if *joined { "yes" } else { "no" }));
        }
        out.push('\n');
    }
    Ok(out)
}
