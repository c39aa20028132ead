//! The grain and fracture-network generators (issue 15 items 1 and 2): grain sizes and mineral
//! fractions measured on the mesh against their targets, the statistics of the fracture-set
//! sampler against its distributions, the mesh's edges covering every fracture and grain
//! boundary (and the fractures' joints starting broken), grain-boundary joints taking their own
//! material, `fdemtm mesh`'s report, and bad input refused with a message naming the key.

mod common;
use common::*;
use fdemtm::case::{load, load_str, MeshSource, Scene};
use fdemtm::mesh::network::{Count, FractureSet, Orientation};
use fdemtm::mesh::random::{PowerLaw, Rng};
use fdemtm::mesh::segments::{Segment, SegmentIndex};
use fdemtm::mesh::{grains, Mesh};
use std::f64::consts::PI;
use std::path::Path;

fn study(name: &str) -> Scene {
    load(&root().join("cases/studies").join(name)).unwrap()
}

fn within(got: f64, target: f64, rel: f64) -> bool {
    (got - target).abs() <= rel * target.abs()
}

fn features(scene: &Scene) -> &fdemtm::mesh::generate::MeshFeatures {
    match &scene.mesh {
        MeshSource::Generated { features, .. } => features,
        _ => panic!("a generated mesh"),
    }
}

/// The length of every segment covered by edges of `mesh` that lie on it.
fn covered_lengths(mesh: &Mesh, segments: &[Segment]) -> Vec<f64> {
    let mut edges: Vec<[u32; 2]> = mesh
        .triangles
        .iter()
        .flat_map(|t| (0..3).map(move |k| [t[k].min(t[(k + 1) % 3]), t[k].max(t[(k + 1) % 3])]))
        .collect();
    edges.sort_unstable();
    edges.dedup();
    let at = |v: u32| [mesh.x[v as usize], mesh.y[v as usize]];
    let index = SegmentIndex::new(segments.to_vec());
    let mut covered = vec![0.0; segments.len()];
    for e in &edges {
        for k in index.covering_all(at(e[0]), at(e[1])) {
            covered[k] += Segment::new(at(e[0]), at(e[1])).length();
        }
    }
    covered
}

/// Every segment is covered by mesh edges over its whole length.
fn assert_covered(mesh: &Mesh, segments: &[Segment], what: &str) {
    for (s, c) in segments.iter().zip(covered_lengths(mesh, segments)) {
        assert!(within(c, s.length(), 1e-9), "{what}: {s:?}: covered {c}");
    }
    println!(
        "{what}: all {} segments covered by mesh edges",
        segments.len()
    );
}

#[test]
fn grain_sizes_and_mineral_fractions_meet_their_targets() {
    // the study case (127 grains) and a larger specimen (about 1,270 grains, no Lloyd steps:
    // Poisson-Voronoi, the widest spread)
    let base = std::fs::read_to_string(root().join("cases/studies/granite_grains.toml")).unwrap();
    let big = base
        .replace("width = 0.02", "width = 0.1")
        .replace("height = 0.02", "height = 0.04")
        .replace("lloyd_iterations = 5", "lloyd_iterations = 0")
        .replace("element_size = 8e-4", "element_size = 5e-4");
    let path = root().join("cases/studies/granite_grains.toml");
    for (text, what) in [
        (base.as_str(), "study"),
        (big.as_str(), "large, Poisson-Voronoi"),
    ] {
        let scene = load_str(text, &path).unwrap();
        let g = features(&scene).grains.as_ref().unwrap();
        let mesh = fdemtm::model::build_mesh(&scene).unwrap().mesh;
        let grain = grains::triangle_grains(&mesh, g).unwrap();
        let s = grains::stats(&mesh, &grain, 3);
        let d = g.spec.grain_size;
        let target_area = 0.25 * PI * d * d;
        println!(
            "{what}: {} grains, mean area {:.4e} (target {target_area:.4e}), mean diameter \
             {:.4e} (target {d:.4e}), cv {:.3}, fractions {:?} (targets {:?})",
            s.n_grains, s.mean_area, s.mean_diameter, s.cv_area, s.fractions, g.spec.fractions
        );
        assert!(within(s.mean_area, target_area, 0.05), "{what}: {s:?}");
        // the mean of sqrt(area) is below sqrt(mean area): by 0.9% after 5 Lloyd steps, by
        // 3.8% for Poisson-Voronoi grains (coefficient of variation of the area 0.55)
        assert!(within(s.mean_diameter, d, 0.05), "{what}: {s:?}");
        for (f, t) in s.fractions.iter().zip(&g.spec.fractions) {
            assert!(within(*f, *t, 0.05), "{what}: fractions {:?}", s.fractions);
        }
        assert_eq!(mesh.regions, vec!["quartz", "feldspar", "biotite"]);
        // every grain boundary is followed by mesh edges
        assert_covered(&mesh, &g.boundaries, what);
    }
}

/// Modified Bessel functions I0, I1 (series).
fn bessel_i01(k: f64) -> (f64, f64) {
    let (mut i0, mut i1, mut t0, mut t1) = (0.0, 0.0, 1.0, 0.5 * k);
    for m in 0..200 {
        i0 += t0;
        i1 += t1;
        let m = m as f64;
        t0 *= (0.5 * k).powi(2) / ((m + 1.0) * (m + 1.0));
        t1 *= (0.5 * k).powi(2) / ((m + 1.0) * (m + 2.0));
    }
    (i0, i1)
}

#[test]
fn fracture_set_sampler_statistics() {
    let length = PowerLaw {
        min: 0.05,
        max: 2.0,
        exponent: 2.5,
    };
    let n = 40_000;
    for (mean_deg, kappa) in [(30.0f64, 20.0f64), (120.0, 4.0), (-45.0, 1.0)] {
        let set = FractureSet {
            count: Count::Exact(n),
            orientation: Orientation::VonMises {
                mean: mean_deg.to_radians(),
                kappa,
            },
            length,
        };
        let segs = set.sample(&mut Rng::new(9, 1), [0.0, 0.0], [10.0, 10.0]);
        assert_eq!(segs.len(), n);
        let (mut c, mut s, mut lsum) = (0.0, 0.0, 0.0);
        let mut lens = Vec::with_capacity(n);
        for g in &segs {
            let t = (g.b[1] - g.a[1]).atan2(g.b[0] - g.a[0]);
            c += t.cos();
            s += t.sin();
            lsum += g.length();
            lens.push(g.length());
        }
        let mean = s.atan2(c).to_degrees();
        let r = c.hypot(s) / n as f64;
        let (i0, i1) = bessel_i01(kappa);
        lens.sort_by(f64::total_cmp);
        let median = lens[n / 2];
        // the median of l^-a on [lo, hi]: the inverse distribution at 1/2
        let (p, q) = (0.05f64.powf(-1.5), 2.0f64.powf(-1.5));
        let median_target = (0.5 * (p + q)).powf(-1.0 / 1.5);
        println!(
            "von Mises {mean_deg} deg, kappa {kappa}: mean {mean:.3} deg, resultant {r:.4} \
             (I1/I0 {:.4}); lengths: mean {:.4} (target {:.4}), median {median:.4} \
             (target {median_target:.4}), range {:.4}..{:.4}",
            i1 / i0,
            lsum / n as f64,
            length.mean(),
            lens[0],
            lens[n - 1]
        );
        assert!(within(mean, mean_deg, 0.05), "mean {mean} vs {mean_deg}");
        assert!(within(r, i1 / i0, 0.05), "resultant {r} vs {}", i1 / i0);
        assert!(within(lsum / n as f64, length.mean(), 0.05));
        assert!(within(median, median_target, 0.05));
        assert!(lens[0] >= 0.05 && lens[n - 1] <= 2.0);
    }
    // uniform: no preferred direction (axial resultant near 0), angles over [0, 180)
    let set = FractureSet {
        count: Count::Exact(n),
        orientation: Orientation::Uniform,
        length,
    };
    let segs = set.sample(&mut Rng::new(9, 2), [0.0, 0.0], [1.0, 1.0]);
    let (c, s) = segs.iter().fold((0.0, 0.0), |(c, s), g| {
        let t = (g.b[1] - g.a[1]).atan2(g.b[0] - g.a[0]);
        (c + (2.0 * t).cos(), s + (2.0 * t).sin())
    });
    assert!(c.hypot(s) / (n as f64) < 0.02);
    // Poisson counts: the mean number of a density over many draws
    let set = FractureSet {
        count: Count::Density(50.0),
        ..set
    };
    let mut rng = Rng::new(4, 0);
    let counts: f64 = (0..400)
        .map(|_| set.sample(&mut rng, [0.0, 0.0], [2.0, 1.0]).len() as f64)
        .sum();
    assert!(within(counts / 400.0, 100.0, 0.05), "{}", counts / 400.0);
}

#[test]
fn mesh_follows_every_fracture_and_their_joints_start_broken() {
    let scene = study("fracture_network.toml");
    let net = features(&scene).fractures.clone().unwrap();
    assert!(net.segments.len() > 20, "{}", net.segments.len());
    let g = fdemtm::model::build_mesh(&scene).unwrap();
    assert_covered(&g.mesh, &net.segments, "network in a rectangle");
    let broken = fdemtm::model::pre_broken_joints(&scene, &g.fdem).unwrap();
    let length: f64 = g
        .fdem
        .joints
        .iter()
        .zip(&broken)
        .filter(|(_, b)| **b)
        .map(|(j, _)| {
            let [a, b, _, _] = j.nodes();
            let p = |i: u32| [g.fdem.node_x[i as usize], g.fdem.node_y[i as usize]];
            Segment::new(p(a), p(b)).length()
        })
        .sum();
    let total: f64 = net.segments.iter().map(Segment::length).sum();
    // the broken joints are the network, overlaps of crossing fractures aside (none: crossings
    // are points)
    assert!(within(length, total, 1e-9), "{length} vs {total}");

    // the same on a plate with a hole (fractures clipped at the bore, kept on its chords)
    let text = std::fs::read_to_string(root().join("cases/studies/fracture_network.toml"))
        .unwrap()
        .replace(
            "generator = \"rectangle\"\nwidth = 1.0\nheight = 1.0",
            "generator = \"plate_with_hole\"\nwidth = 1.0\nheight = 1.0\nradius = 0.1",
        )
        .replace("file = \"fracture_network.csv\"\n", "")
        .replace("name = \"bottom\"", "name = \"hole\"");
    let scene = load_str(&text, &root().join("cases/studies/plate.toml")).unwrap();
    let net = features(&scene).fractures.clone().unwrap();
    let g = fdemtm::model::build_mesh(&scene).unwrap();
    assert_covered(&g.mesh, &net.segments, "network in a plate with a hole");
    fdemtm::model::pre_broken_joints(&scene, &g.fdem).unwrap();
}

#[test]
fn mesh_command_reports_grains_p21_and_percolation() {
    let d = tempdir();
    for (case, needles) in [
        (
            "granite_grains.toml",
            &["grains: 127", "mean area", "quartz 0.3", "biotite 0.1"][..],
        ),
        (
            "fracture_network.toml",
            &["fracture network:", "P21", "percolation: left-right"][..],
        ),
    ] {
        let p = root().join("cases/studies").join(case);
        let o = fdemtm(&["mesh", p.to_str().unwrap()], d.path());
        assert!(o.status.success(), "{}", text(&o));
        let out = String::from_utf8_lossy(&o.stdout);
        for n in needles {
            assert!(out.contains(n), "{case}: no {n:?} in\n{out}");
        }
    }
}

/// Loads every `(text, needles)` as `dir/case.toml`: refused in one line holding every needle.
fn refused(cases: &[(String, &[&str])], dir: &Path) {
    for (text, needles) in cases {
        let e = load_str(text, &dir.join("case.toml"))
            .unwrap_err()
            .to_string();
        assert_eq!(e.lines().count(), 1, "{e}");
        for n in *needles {
            assert!(e.contains(n), "no {n:?} in: {e}");
        }
    }
}

#[test]
fn bad_grain_and_network_input_is_refused_naming_the_key() {
    let d = tempdir();
    let g = std::fs::read_to_string(root().join("cases/studies/granite_grains.toml")).unwrap();
    refused(
        &[
            (
                g.replace("fraction = 0.10", "fraction = 0.05"),
                &["`mesh.grains.mineral.fraction`", "must sum to 1, got 0.95"],
            ),
            (
                g.replace("grain_size = 2e-3", "grain_size = 5e-4"),
                &["`grain_size`", "at least twice"],
            ),
            (
                g.replace(
                    "generator = \"rectangle\"\nwidth = 0.02\nheight = 0.02",
                    "generator = \"disk\"\nradius = 0.01",
                ),
                &["`mesh.grains`", "rectangle"],
            ),
            (
                g.replace(
                    "[fracture.grain_boundary]\n",
                    "[fracture.grain_boundary]\ncolour = 1\n",
                ),
                &["unknown field `colour`"],
            ),
        ],
        d.path(),
    );
    let n = std::fs::read_to_string(root().join("cases/studies/fracture_network.toml")).unwrap();
    write(
        d.path(),
        "fracture_network.csv",
        "0.1,0.1,0.5,0.5\n0.2,0.9,1.2,0.8\n",
    );
    refused(
        &[(n.clone(), &["`file`", "line 2", "lies outside the domain"])],
        d.path(),
    );
    write(d.path(), "fracture_network.csv", "0.1,0.1,0.5\n");
    refused(
        &[(n.clone(), &["`file`", "line 1: expected four"])],
        d.path(),
    );
    write(d.path(), "fracture_network.csv", "0.1,0.1,0.5,0.5\n");
    let no_fracture = n
        .replace("fracture = true", "fracture = false")
        .replace("[fracture]\nseed = 2026\n", "")
        .replace("contact = true", "contact = false")
        .replace("[contact]\nconductance = 5000.0\n", "");
    refused(
        &[
            (
                n.replacen("length_exponent = 2.5", "length_exponent = -1.5", 1),
                &["`length_exponent`", "must be positive"],
            ),
            (
                n.replacen("length_max = 0.5", "length_max = 0.01", 1),
                &["`length_max`", "below length_min"],
            ),
            (n.replacen("kappa = 20.0\n", "", 1), &["`kappa`", "missing"]),
            (
                n.replacen("p21 = 2.0", "p21 = 2.0\ncount = 10", 1),
                &["`count`", "exactly one"],
            ),
            (
                n.replacen("orientation = \"fisher\"", "orientation = \"normal\"", 1),
                &["`orientation`", "unknown orientation"],
            ),
            (no_fracture, &["`mesh.fractures`", "physics.fracture"]),
        ],
        d.path(),
    );
}

#[test]
fn grain_boundary_joints_take_their_own_material() {
    // at twice the case's resolution: more than 1,000 joints on grain boundaries
    let path = root().join("cases/studies/granite_grains.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(
        text.contains("element_size = 8e-4\n"),
        "the case's element size changed"
    );
    let scene = load_str(
        &text.replace("element_size = 8e-4\n", "element_size = 4e-4\n"),
        &path,
    )
    .unwrap();
    let g = fdemtm::model::build_mesh(&scene).unwrap();
    let (index, gb) = fdemtm::joint_sets::grain_boundaries(&scene).unwrap();
    let on_boundary = |j: &fdemtm::mesh::Joint| {
        let [a, b, _, _] = j.nodes();
        let p = |i: u32| [g.fdem.node_x[i as usize], g.fdem.node_y[i as usize]];
        index.covering(p(a), p(b)).is_some()
    };
    // every joint between triangles of two minerals is on a grain boundary
    let region = |t: u32| g.fdem.triangle_region[t as usize];
    let between_minerals = g
        .fdem
        .joints
        .iter()
        .filter(|j| region(j.tri[0]) != region(j.tri[1]) && !on_boundary(j))
        .count();
    let on_boundary = g.fdem.joints.iter().filter(|j| on_boundary(j)).count();
    println!(
        "{} joints, {on_boundary} on grain boundaries",
        g.fdem.joints.len()
    );
    assert!(on_boundary > 1000 && on_boundary < g.fdem.joints.len() / 2);
    assert_eq!(between_minerals, 0);
    let base = fdemtm::mechanics::material::JointMaterial {
        normal_penalty: 1e12,
        tangential_penalty: 1e12,
        tensile_strength: 1e7,
        cohesion: 3e7,
        friction_angle: 0.5,
        gf_mode1: 10.0,
        gf_mode2: 100.0,
    };
    let m = fdemtm::joint_sets::grain_boundary_material(&base, gb);
    assert_eq!(m.tensile_strength, 5e6);
    assert_eq!(m.gf_mode1, 4.0);
    assert!((m.friction_angle - 30f64.to_radians()).abs() < 1e-15);
    assert_eq!(m.normal_penalty, 1e12);
}

/// A 6 mm grain-based specimen heated from 20 C to 420 C in 200 s at its surface, with
/// `grains` and `boundaries` as the strength keys of the minerals and of
/// `[fracture.grain_boundary]`.
fn small_granite(grains: &str, boundaries: &str) -> String {
    let mineral = |name: &str, e: f64, alpha: f64| {
        format!(
            "[[material]]\nregion = \"{name}\"\ndensity = 2650.0\nyoung_modulus = {e}\n\
             poisson_ratio = 0.2\nconductivity = 3.0\nspecific_heat = 750.0\n\
             thermal_expansion = {alpha}\n{grains}\nfracture_energy_mode1 = 5.0\n\
             fracture_energy_mode2 = 50.0\n\n"
        )
    };
    let ramp = |side: &str| {
        format!(
            "[[thermal.boundary]]\nname = \"{side}\"\ntype = \"temperature\"\n\
             function = \"ramp\"\nstart_value = 293.15\nvalue = 693.15\nramp_time = 200.0\n\n"
        )
    };
    format!(
        "name = \"granite_grains\"\n[physics]\nthermal = true\nmechanics = true\n\
         fracture = true\ncontact = true\n\n[mesh]\ngenerator = \"rectangle\"\nwidth = 0.006\n\
         height = 0.006\nelement_size = 6e-4\n\n[mesh.grains]\ngrain_size = 2e-3\nseed = 3\n\n\
         [[mesh.grains.mineral]]\nname = \"quartz\"\nfraction = 0.5\n\n\
         [[mesh.grains.mineral]]\nname = \"feldspar\"\nfraction = 0.5\n\n{}{}\
         [fracture.grain_boundary]\n{boundaries}\n\n[thermal]\nscheme = \"backward_euler\"\n\
         time_step = 20.0\ninitial_temperature = 293.15\n\n{}{}{}{}\
         [mechanics]\nplane = \"stress\"\n\n[[mechanics.boundary]]\nname = \"bottom\"\n\
         type = \"fixed\"\ncomponents = \"y\"\n\n[[mechanics.boundary]]\nname = \"left\"\n\
         type = \"fixed\"\ncomponents = \"x\"\n\n[time]\nend = 200.0\n\n[output]\n\
         directory = \"out\"\ninterval = 100.0\n",
        mineral("quartz", 90e9, 1.4e-5),
        mineral("feldspar", 70e9, 5e-6),
        ramp("left"),
        ramp("right"),
        ramp("bottom"),
        ramp("top"),
    )
}

/// Runs [`small_granite`] in a new directory: the directory and the crack events'
/// `grain_boundary` flags (from the CSV), at least 3 of them.
fn run_small_granite(grains: &str, boundaries: &str) -> (tempfile::TempDir, Vec<u8>) {
    let d = tempdir();
    let case = write(d.path(), "case.toml", &small_granite(grains, boundaries));
    run_with_summary(1, &case, d.path());
    let flags = grain_boundary_flags(d.path());
    assert!(flags.len() >= 3, "{} events", flags.len());
    (d, flags)
}

/// The crack events' `grain_boundary` flags of a finished run in `dir/out` (CSV).
fn grain_boundary_flags(dir: &Path) -> Vec<u8> {
    let csv = std::fs::read_to_string(dir.join("out/granite_grains_cracks.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = header.iter().position(|c| *c == "grain_boundary").unwrap();
    lines
        .map(|l| l.split(',').nth(col).unwrap().parse().unwrap())
        .collect()
}

#[test]
fn crack_events_say_whether_they_broke_a_grain_boundary() {
    let strong = "tensile_strength = 1e10\ncohesion = 1e10\nfriction_angle = 30.0";
    let weak = "tensile_strength = 3e6\ncohesion = 9e6\nfriction_angle = 30.0";
    // grains that cannot break: every crack is on a grain boundary
    let (d, flags) = run_small_granite(strong, weak);
    assert!(flags.iter().all(|&f| f == 1), "{flags:?}");
    // the study's figure script counts them the same way
    let o = std::process::Command::new("python3")
        .arg(root().join("scripts/study_granite.py"))
        .args([d.path().join("out"), d.path().join("figures")])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let res = std::fs::read_to_string(d.path().join("figures/granite_grains_result.json")).unwrap();
    assert_eq!(
        json_int(&res, "crack_events") as usize,
        flags.len(),
        "{res}"
    );
    assert_eq!(
        json_int(&res, "grain_boundary_events") as usize,
        flags.len()
    );
    assert_eq!(json_int(&res, "intra_grain_events"), 0);
    assert!(d
        .path()
        .join("figures/granite_grains_crack_pattern.png")
        .exists());
    // grain boundaries that cannot break: every crack is inside a grain
    let (_d, flags) = run_small_granite(weak, strong);
    assert!(flags.iter().all(|&f| f == 0), "{flags:?}");
}

#[test]
fn field_file_holds_the_fracture_network() {
    let d = tempdir();
    write(
        d.path(),
        "net.csv",
        "x0,y0,x1,y1\n0.0,0.02,0.1,0.07\n0.06,0.0,0.03,0.1\n",
    );
    let text = "name = \"net\"\n[physics]\nthermal = false\nmechanics = true\nfracture = true\n\
         contact = true\n\n[mesh]\ngenerator = \"rectangle\"\nwidth = 0.1\nheight = 0.1\n\
         element_size = 0.01\n\n[mesh.fractures]\nfile = \"net.csv\"\n\n[[material]]\n\
         density = 2650.0\nyoung_modulus = 5e10\npoisson_ratio = 0.25\ntensile_strength = 8e6\n\
         cohesion = 2.5e7\nfriction_angle = 45.0\nfracture_energy_mode1 = 5.0\n\
         fracture_energy_mode2 = 50.0\n\n[mechanics]\nplane = \"strain\"\n\n\
         [[mechanics.boundary]]\nname = \"bottom\"\ntype = \"fixed\"\n\n[time]\nend = 1e-6\n\n\
         [output]\ndirectory = \"out\"\ninterval = 1e-6\n";
    let case = write(d.path(), "case.toml", text);
    run_with_summary(1, &case, d.path());
    let h5 = d.path().join("out/net.h5");
    python_ok(&format!(
        r#"
import h5py, numpy as np
f = h5py.File('{}', 'r')
t = f['mesh/fractures']
assert list(t.attrs['columns']) == ['x0', 'y0', 'x1', 'y1'], list(t.attrs['columns'])
r = t[()]
# the two fractures split where they cross: their pieces add up to the two lengths
L = np.hypot(r[:, 2] - r[:, 0], r[:, 3] - r[:, 1]).sum()
want = np.hypot(0.1, 0.05) + np.hypot(0.03, 0.1)
assert abs(L - want) < 1e-9 * want, (L, want, r)
"#,
        h5.display()
    ));
}

/// The wellbore figure script's two scaled parts against their brute-force forms: the grid
/// search for the network's joints finds what the all-pairs test finds, and the union-find fed
/// in time order measures at each time what a graph built afresh from that time's edges does.
#[test]
fn wellbore_script_network_search_and_connectivity_match_brute_force() {
    let script = format!(
        r#"
import sys, numpy as np
sys.path.insert(0, '{}')
import study_wellbore as w
rng = np.random.default_rng(3)
nj, h = 20000, 0.01
a = rng.uniform(0, 1, (nj, 2)); ang = rng.uniform(0, np.pi, nj)
joints = np.column_stack([np.arange(nj), a, a + h * np.stack([np.cos(ang), np.sin(ang)], 1)])
f0 = rng.uniform(0, 1, (40, 2)); fa = rng.uniform(0, np.pi, 40); fl = rng.uniform(0.05, 0.5, 40)
fr = np.column_stack([f0, f0 + fl[:, None] * np.stack([np.cos(fa), np.sin(fa)], 1)])
tol = 0.3 * h
mid = 0.5 * (joints[:, 1:3] + joints[:, 3:5]); on = np.zeros(nj, bool)
for x0, y0, x1, y1 in fr:
    d = np.array([x1 - x0, y1 - y0])
    t = np.clip(((mid - [x0, y0]) @ d) / (d @ d), 0.0, 1.0)
    on |= np.linalg.norm(mid - ([x0, y0] + t[:, None] * d), axis=1) < tol
found = w.network_joints(joints, fr, tol)
assert len(found) > 100 and np.array_equal(found, joints[on]), (len(found), on.sum())
# a lattice of vertices, edges in time order, the bore at vertex 0, outer vertices the last row
n = 15
pts = np.array([[i, j] for j in range(n) for i in range(n)], float) * 0.1
ids, count = w.vertex_ids(pts, 1e-3)
assert count == n * n and len(set(ids.tolist())) == n * n
k = 300
ends = rng.integers(0, n * n, (k, 2))
bore, outer = np.array([0]), np.arange(n * (n - 1), n * n)
g = w.Connectivity(ends, bore, outer, n * n)
for upto in [0, 40, 120, 300]:
    g.feed(upto)
    on, reaches = g.measure()
    fresh = w.Connectivity(ends[:upto], bore, outer, n * n)
    fresh.feed(upto)
    parent = list(range(n * n))
    def find(i):
        while parent[i] != i:
            i = parent[i]
        return i
    for x, y in ends[:upto]:
        parent[find(x)] = find(y)
    want = np.array([find(x) == find(0) for x, _ in ends[:upto]], bool)
    assert np.array_equal(on, want), upto
    assert reaches == any(find(o) == find(0) for o in outer), upto
    assert np.array_equal(fresh.measure()[0], want), upto
print('ok')
"#,
        root().join("scripts").display()
    );
    assert_eq!(python_ok(&script).trim(), "ok");
}
