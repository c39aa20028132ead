//! Validation and realisation of the mesh's features: `[mesh.grains]` (a Voronoi grain
//! structure with minerals) and `[mesh.fractures]` (a fracture network from a CSV file and/or
//! stochastic sets), and `[fracture.grain_boundary]`. The features are drawn here, once, from
//! their seeds, so that the scene carries the very segments the mesh follows and that every
//! rank tests its joints against. Errors name the key (and the CSV line).

use super::scene::{CaseError, Validator};
use super::schema::{CaseFile, FractureSetTable, GrainBoundaryTable};
use crate::mesh::generate::{MeshFeatures, Shape};
use crate::mesh::grains::{GrainSpec, MIN_EDGE_FRACTION};
use crate::mesh::network::{self, Count, FractureNetwork, FractureSet, Orientation};
use crate::mesh::random::PowerLaw;
use crate::mesh::segments::Polygons;
use std::path::Path;

/// How far the mineral fractions may sum from 1.
const FRACTION_SUM_TOLERANCE: f64 = 1e-6;
/// Most fractures (expected) in a network.
const MAX_FRACTURES: f64 = 1e6;

/// The features of `raw`'s `[mesh]` for `shape` at element size `h`, drawn and checked.
pub(super) fn realise(
    v: &Validator<'_>,
    raw: &CaseFile,
    shape: &Shape,
    h: f64,
    dir: &Path,
) -> Result<MeshFeatures, CaseError> {
    let m = &raw.mesh;
    let (points, edges) = shape.loops(h);
    let domain = Polygons {
        points: &points,
        edges: &edges,
    };
    let grains = match &m.grains {
        None => None,
        Some(_) => {
            let Shape::Rectangle { width, height } = *shape else {
                return Err(v.err(
                    "mesh.grains",
                    "a grain structure needs generator = \"rectangle\"",
                ));
            };
            let spec = grain_spec(&v.table("mesh.grains"), raw, h)?;
            Some(
                crate::mesh::grains::build(&spec, width, height, h, &points)
                    .map_err(|e| v.err("mesh.grains", &e))?,
            )
        }
    };
    let fractures = match &m.fractures {
        None => None,
        Some(_) => {
            if matches!(shape, Shape::Block { .. }) {
                return Err(v.err(
                    "mesh.fractures",
                    "the structured block cannot follow fractures: use generator = \"rectangle\"",
                ));
            }
            if !raw.physics.fracture {
                return Err(v.err(
                    "mesh.fractures",
                    "the fractures start as broken joints: set physics.fracture = true (and \
                     physics.contact = true for friction between their faces)",
                ));
            }
            Some(network(
                &v.table("mesh.fractures"),
                raw,
                shape,
                h,
                &domain,
                dir,
            )?)
        }
    };
    if let Some(gb) = raw
        .fracture
        .as_ref()
        .and_then(|f| f.grain_boundary.as_ref())
    {
        if grains.is_none() {
            return Err(v.err(
                "fracture.grain_boundary",
                "grain-boundary joints need a grain structure: add [mesh.grains]",
            ));
        }
        grain_boundary(&v.table("fracture.grain_boundary"), gb)?;
    }
    Ok(MeshFeatures { grains, fractures })
}

fn grain_spec(v: &Validator<'_>, raw: &CaseFile, h: f64) -> Result<GrainSpec, CaseError> {
    let Some(g) = &raw.mesh.grains else {
        unreachable!("called with [mesh.grains]")
    };
    v.positive("grain_size", g.grain_size)?;
    if g.grain_size < 2.0 * h {
        return Err(v.err(
            "grain_size",
            &format!(
                "grains of {} m are not meshed by elements of {h} m: grain_size must be at \
                 least twice mesh.element_size",
                g.grain_size
            ),
        ));
    }
    if g.lloyd_iterations > 1000 {
        return Err(v.err(
            "lloyd_iterations",
            &format!("at most 1000, got {}", g.lloyd_iterations),
        ));
    }
    if g.minerals.is_empty() {
        return Err(v.err(
            "mineral",
            "at least one [[mesh.grains.mineral]] (name, fraction) is required",
        ));
    }
    let mut names: Vec<String> = Vec::new();
    for (i, mi) in g.minerals.iter().enumerate() {
        let w = v.within("mesh.grains.mineral", i);
        w.text_name("name", &mi.name)?;
        if names.contains(&mi.name) {
            return Err(w.err("name", &format!("mineral '{}' is listed twice", mi.name)));
        }
        if !(mi.fraction > 0.0 && mi.fraction <= 1.0) {
            return Err(w.err(
                "mesh.grains.mineral.fraction",
                &format!("must lie in (0, 1], got {}", mi.fraction),
            ));
        }
        names.push(mi.name.clone());
    }
    let sum: f64 = g.minerals.iter().map(|m| m.fraction).sum();
    if (sum - 1.0).abs() > FRACTION_SUM_TOLERANCE {
        let terms: Vec<String> = g
            .minerals
            .iter()
            .map(|m| format!("{} {}", m.name, m.fraction))
            .collect();
        return Err(v.within("mesh.grains.mineral", 0).err(
            "mesh.grains.mineral.fraction",
            &format!(
                "the mineral area fractions must sum to 1, got {sum} ({})",
                terms.join(" + ")
            ),
        ));
    }
    Ok(GrainSpec {
        grain_size: g.grain_size,
        lloyd_iterations: g.lloyd_iterations as usize,
        seed: g.seed,
        minerals: names,
        fractions: g.minerals.iter().map(|m| m.fraction / sum).collect(),
    })
}

fn network(
    v: &Validator<'_>,
    raw: &CaseFile,
    shape: &Shape,
    h: f64,
    domain: &Polygons<'_>,
    dir: &Path,
) -> Result<FractureNetwork, CaseError> {
    let Some(f) = &raw.mesh.fractures else {
        unreachable!("called with [mesh.fractures]")
    };
    if f.file.is_none() && f.sets.is_empty() {
        return Err(v.err(
            "mesh.fractures",
            "give a `file` of segments and/or [[mesh.fractures.set]] tables",
        ));
    }
    let extent = domain
        .points
        .iter()
        .fold(0.0f64, |e, p| e.max(p[0].abs()).max(p[1].abs()));
    let tol = 1e-9 * extent;
    let min_length = 1e-3 * h;
    let sets = f
        .sets
        .iter()
        .enumerate()
        .map(|(i, s)| fracture_set(&v.within("mesh.fractures.set", i), s, shape))
        .collect::<Result<Vec<_>, _>>()?;
    let mut net = network::draw(&sets, f.seed, domain, tol, min_length);
    if let Some(file) = &f.file {
        let path = dir.join(file);
        let text = std::fs::read_to_string(&path).map_err(|e| {
            v.err(
                "file",
                &format!("cannot read the fracture file '{}': {e}", path.display()),
            )
        })?;
        let rows = network::read_csv(&text)
            .map_err(|e| v.err("file", &format!("{}: {e}", path.display())))?;
        for (line, s) in rows {
            if let Some(p) = [s.a, s.b].into_iter().find(|&p| !shape.contains(p, tol)) {
                return Err(v.err(
                    "file",
                    &format!(
                        "{}: line {line}: the fracture ({}, {}) - ({}, {}) lies outside the \
                         domain: its end ({}, {}) is not in the mesh's {}",
                        path.display(),
                        s.a[0],
                        s.a[1],
                        s.b[0],
                        s.b[1],
                        p[0],
                        p[1],
                        shape_words(shape)
                    ),
                ));
            }
            // trimmed to the discretised boundary (chords of circles)
            for piece in domain.clip(&s, tol, min_length) {
                net.segments.push(piece);
                net.set.push(None);
            }
        }
    }
    network::snap_to_boundary(&mut net, domain, tol, MIN_EDGE_FRACTION * h);
    Ok(net)
}

fn shape_words(shape: &Shape) -> String {
    match *shape {
        Shape::Rectangle { width, height } | Shape::Block { width, height } => {
            format!("rectangle [0, {width}] x [0, {height}]")
        }
        Shape::Disk { radius } => format!("disk of radius {radius} around the origin"),
        Shape::Annulus {
            inner_radius,
            outer_radius,
        } => format!("annulus {inner_radius} <= r <= {outer_radius}"),
        Shape::PlateWithHole {
            width,
            height,
            radius,
        } => format!(
            "plate [{}, {}] x [{}, {}] outside the hole of radius {radius}",
            -0.5 * width,
            0.5 * width,
            -0.5 * height,
            0.5 * height
        ),
    }
}

fn fracture_set(
    v: &Validator<'_>,
    s: &FractureSetTable,
    shape: &Shape,
) -> Result<FractureSet, CaseError> {
    v.positive("length_min", s.length_min)?;
    v.positive("length_max", s.length_max)?;
    if s.length_max < s.length_min {
        return Err(v.err(
            "length_max",
            &format!(
                "length_max = {} is below length_min = {}",
                s.length_max, s.length_min
            ),
        ));
    }
    if !(s.length_exponent > 0.0 && s.length_exponent.is_finite()) {
        return Err(v.err(
            "length_exponent",
            &format!(
                "must be positive (lengths l have density ~ l^-length_exponent), got {}",
                s.length_exponent
            ),
        ));
    }
    let length = PowerLaw {
        min: s.length_min,
        max: s.length_max,
        exponent: s.length_exponent,
    };
    let (lo, hi) = bounding_box(shape);
    let box_area = (hi[0] - lo[0]) * (hi[1] - lo[1]);
    let count = match (s.count, s.density, s.p21) {
        (Some(n), None, None) => Count::Exact(n as usize),
        (None, Some(d), None) => {
            v.positive("density", d)?;
            Count::Density(d)
        }
        (None, None, Some(p)) => {
            v.positive("p21", p)?;
            Count::Density(p / length.mean())
        }
        _ => {
            return Err(v.err(
                "count",
                "give exactly one of `count` (fractures), `density` (fractures per m^2) or \
                 `p21` (fracture length per m^2)",
            ))
        }
    };
    let expected = match count {
        Count::Exact(n) => n as f64,
        Count::Density(d) => d * box_area,
    };
    if expected > MAX_FRACTURES {
        return Err(v.err(
            "count",
            &format!("about {expected:.3e} fractures, more than the limit of {MAX_FRACTURES:.0e}"),
        ));
    }
    let orientation = match s.orientation.as_deref().unwrap_or("uniform") {
        "uniform" => {
            if s.mean_angle.is_some() || s.kappa.is_some() {
                return Err(v.err(
                    "orientation",
                    "mean_angle and kappa are for orientation = \"fisher\"",
                ));
            }
            Orientation::Uniform
        }
        "fisher" | "von_mises" => {
            let mean = s.mean_angle.ok_or_else(|| {
                v.err("mean_angle", "missing: required for a fisher set (degrees)")
            })?;
            let kappa = v.required("kappa", s.kappa, "a fisher set")?;
            Orientation::VonMises {
                mean: mean.to_radians(),
                kappa,
            }
        }
        other => {
            return Err(v.err(
                "orientation",
                &format!("unknown orientation '{other}': expected uniform or fisher"),
            ))
        }
    };
    Ok(FractureSet {
        count,
        orientation,
        length,
    })
}

/// The shape's bounding box.
fn bounding_box(shape: &Shape) -> ([f64; 2], [f64; 2]) {
    match *shape {
        Shape::Rectangle { width, height } | Shape::Block { width, height } => {
            ([0.0, 0.0], [width, height])
        }
        Shape::Disk { radius: r }
        | Shape::Annulus {
            outer_radius: r, ..
        } => ([-r, -r], [r, r]),
        Shape::PlateWithHole { width, height, .. } => {
            ([-0.5 * width, -0.5 * height], [0.5 * width, 0.5 * height])
        }
    }
}

fn grain_boundary(v: &Validator<'_>, gb: &GrainBoundaryTable) -> Result<(), CaseError> {
    v.positive_opt("tensile_strength", gb.tensile_strength)?;
    v.positive_opt("cohesion", gb.cohesion)?;
    v.positive_opt("fracture_energy_mode1", gb.fracture_energy_mode1)?;
    v.positive_opt("fracture_energy_mode2", gb.fracture_energy_mode2)?;
    if let Some(a) = gb.friction_angle {
        if !(0.0..90.0).contains(&a) {
            return Err(v.err(
                "friction_angle",
                &format!("must lie in [0, 90) degrees, got {a}"),
            ));
        }
    }
    Ok(())
}
