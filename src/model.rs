//! Building the run's model: rank 0 makes the mesh (generator or Gmsh), checks it, splits it
//! into the FDEM mesh, binds the thermal nodes, partitions the triangles with METIS and builds
//! every rank's subdomain, which it sends to that rank. After this no rank holds global arrays.
//!
//! Limit of this design: rank 0 must hold the whole mesh and its partition while it builds the
//! subdomains (about 0.5 kB per triangle: some 10^7 triangles on a 24 GiB node). Larger runs
//! need parallel mesh reading and ParMETIS-style parallel partitioning, with each rank
//! building its own subdomain from its part; the subdomain format would not change.

use crate::case::{MeshSource, Scene};
use crate::comm::Comm;
use crate::mesh::quality::{check, QualityReport};
use crate::mesh::{generate, gmsh, FdemMesh, Mesh};
use crate::subdomain::{build_subdomain, CornerGroups, Subdomain};
use crate::thermal::binding::bind_nodes;
use mpi::traits::*;
use std::path::Path;

const TAG_SUBDOMAIN: i32 = 21;

/// The global mesh of a case, as rank 0 builds it.
pub struct GlobalMesh {
    pub mesh: Mesh,
    pub quality: QualityReport,
    pub fdem: FdemMesh,
}

/// Builds and checks the mesh of a scene (serial; rank 0 only).
pub fn build_mesh(scene: &Scene) -> Result<GlobalMesh, String> {
    let mesh = match &scene.mesh {
        MeshSource::Generated {
            shape,
            element_size,
        } => generate::generate(shape, *element_size)
            .map_err(|e| format!("{}: mesh: {e}", scene.file.display()))?,
        MeshSource::Gmsh(p) => gmsh::read_msh(p).map_err(|e| e.to_string())?,
    };
    let mut mesh = mesh;
    apply_patches(&mut mesh, &scene.patches)
        .map_err(|e| format!("{}: {e}", scene.file.display()))?;
    let quality = check(&mesh).map_err(|e| format!("{}: mesh: {e}", mesh_name(scene)))?;
    let fdem =
        FdemMesh::from_mesh(&mesh).map_err(|e| format!("{}: mesh: {e}", mesh_name(scene)))?;
    Ok(GlobalMesh {
        mesh,
        quality,
        fdem,
    })
}

/// Moves the edges of each patch's `from` boundary whose midpoints lie in its box into a new
/// boundary named after the patch.
pub fn apply_patches(mesh: &mut Mesh, patches: &[crate::case::PatchTable]) -> Result<(), String> {
    for p in patches {
        if mesh.boundary_index(&p.name).is_some() {
            return Err(format!(
                "mesh.patch '{}': a boundary of that name exists already",
                p.name
            ));
        }
        let from = mesh.boundary_index(&p.from).ok_or_else(|| {
            format!(
                "mesh.patch '{}': the mesh has no boundary '{}' to cut it from",
                p.name, p.from
            )
        })?;
        let inside = |v: f64, lo: Option<f64>, hi: Option<f64>| {
            lo.is_none_or(|l| v >= l) && hi.is_none_or(|h| v <= h)
        };
        let (x, y) = (&mesh.x, &mesh.y);
        let (taken, kept): (Vec<[u32; 2]>, Vec<[u32; 2]>) =
            mesh.boundaries[from].edges.iter().partition(|e| {
                let mx = 0.5 * (x[e[0] as usize] + x[e[1] as usize]);
                let my = 0.5 * (y[e[0] as usize] + y[e[1] as usize]);
                inside(mx, p.x_min, p.x_max) && inside(my, p.y_min, p.y_max)
            });
        if taken.is_empty() {
            return Err(format!(
                "mesh.patch '{}': no edge of boundary '{}' lies in the given box",
                p.name, p.from
            ));
        }
        mesh.boundaries[from].edges = kept;
        mesh.boundaries.push(crate::mesh::Boundary {
            name: p.name.clone(),
            edges: taken,
        });
    }
    Ok(())
}

fn mesh_name(scene: &Scene) -> String {
    match &scene.mesh {
        MeshSource::Gmsh(p) => p.display().to_string(),
        MeshSource::Generated { .. } => scene.file.display().to_string(),
    }
}

/// Partitions the FDEM mesh into `n_parts` (METIS k-way over triangles adjacent through joints).
pub fn partition(fdem: &FdemMesh, n_parts: u32) -> Result<Vec<u32>, String> {
    let pairs: Vec<[u32; 2]> = fdem.joints.iter().map(|j| j.tri).collect();
    fdemtm_partition::partition_kway(fdem.n_triangles(), &pairs, n_parts, None)
        .map_err(|e| format!("partition: {e}"))
}

/// Reads a partition file and checks that it matches the mesh.
pub fn read_partition(path: &Path, fdem: &FdemMesh, n_parts: u32) -> Result<Vec<u32>, String> {
    let part = fdemtm_partition::read_partition_file(path, fdem.n_triangles(), n_parts)
        .map_err(|e| e.to_string())?;
    Ok(part)
}

/// The joints that start broken: those on a pre-crack of the scene. A pre-crack that lies on
/// no joint is an error (it must follow mesh edges).
pub fn pre_broken_joints(scene: &Scene, fdem: &FdemMesh) -> Result<Vec<bool>, String> {
    let cracks: &[crate::case::PreCrackTable] =
        scene.fracture.as_ref().map_or(&[], |f| &f.pre_cracks);
    let mut broken = vec![false; fdem.joints.len()];
    for (k, c) in cracks.iter().enumerate() {
        let mut hit = false;
        for (j, joint) in fdem.joints.iter().enumerate() {
            let [a0, a1, _, _] = joint.nodes();
            let p = |i: u32| [fdem.node_x[i as usize], fdem.node_y[i as usize]];
            if c.covers(p(a0), p(a1)) {
                broken[j] = true;
                hit = true;
            }
        }
        if !hit {
            return Err(format!(
                "{}: fracture.pre_crack {} (from {:?} to {:?}) lies on no joint: a pre-crack must \
                 run along interior mesh edges",
                scene.file.display(),
                k + 1,
                c.from,
                c.to
            ));
        }
    }
    Ok(broken)
}

/// Corner groups of the initial node binding (every joint intact).
pub fn initial_groups(fdem: &FdemMesh) -> CornerGroups {
    let intact = vec![true; fdem.joints.len()];
    CornerGroups::new(bind_nodes(fdem.n_nodes(), &fdem.joints, &intact))
}

/// What rank 0 keeps after building the model: figures for reports, and the global FDEM
/// mesh and partition it needs to rebuild the thermal topology when joints break.
pub struct ModelInfo {
    pub quality: QualityReport,
    pub n_triangles: usize,
    pub n_joints: usize,
    pub n_vertices: usize,
    pub fdem: FdemMesh,
    pub part: Vec<u32>,
}

/// Builds the model on rank 0 and hands every rank its subdomain. On failure every rank
/// returns an error; rank 0's holds the message, the others' say rank 0 failed.
pub fn distribute(
    comm: &Comm,
    scene: &Scene,
    partition_file: Option<&Path>,
) -> Result<(Subdomain, Option<ModelInfo>), String> {
    let n_ranks = comm.size() as u32;
    let rank = comm.rank() as u32;
    if rank == 0 {
        let built = (|| {
            let g = build_mesh(scene)?;
            if (n_ranks as usize) > g.fdem.n_triangles() {
                return Err(format!(
                    "more ranks ({n_ranks}) than triangles ({}): use fewer ranks or a finer mesh",
                    g.fdem.n_triangles()
                ));
            }
            let part = match partition_file {
                Some(p) => read_partition(p, &g.fdem, n_ranks)?,
                None => partition(&g.fdem, n_ranks)?,
            };
            let broken = pre_broken_joints(scene, &g.fdem)?;
            Ok((g, part, broken))
        })();
        let failed = built.is_err();
        broadcast_status(comm, failed);
        let (g, part, broken) = built?;
        let own = if broken.iter().any(|&b| b) {
            let intact: Vec<bool> = broken.iter().map(|b| !b).collect();
            let groups = CornerGroups::new(bind_nodes(g.fdem.n_nodes(), &g.fdem.joints, &intact));
            send_subdomains(comm, &g.fdem, &part, &groups, &broken)
        } else {
            send_subdomains(comm, &g.fdem, &part, &initial_groups(&g.fdem), &[])
        };
        let info = ModelInfo {
            quality: g.quality.clone(),
            n_triangles: g.fdem.n_triangles(),
            n_joints: g.fdem.joints.len(),
            n_vertices: g.mesh.n_vertices(),
            fdem: g.fdem,
            part,
        };
        Ok((own, Some(info)))
    } else {
        if broadcast_status(comm, false) {
            return Err("rank 0 failed to build the model".into());
        }
        receive_subdomain(comm)
            .map(|s| (s, None))
            .map_err(|e| format!("rank {rank}: subdomain: {e}"))
    }
}

/// Rank 0 builds every rank's subdomain, sends them, and returns its own.
fn send_subdomains(
    comm: &Comm,
    fdem: &FdemMesh,
    part: &[u32],
    groups: &CornerGroups,
    broken: &[bool],
) -> Subdomain {
    let n_ranks = comm.size() as u32;
    if let Some(world) = comm.mpi() {
        for r in 1..n_ranks {
            let s = build_subdomain(fdem, part, n_ranks, r, groups, broken);
            let bytes = s.encode();
            world
                .process_at_rank(r as i32)
                .send_with_tag(&bytes[..], TAG_SUBDOMAIN);
        }
    }
    build_subdomain(fdem, part, n_ranks, 0, groups, broken)
}

fn receive_subdomain(comm: &Comm) -> Result<Subdomain, String> {
    let world = comm.mpi().expect("more than one rank implies MPI");
    let (bytes, _) = world
        .process_at_rank(0)
        .receive_vec_with_tag::<u8>(TAG_SUBDOMAIN);
    Subdomain::decode(&bytes)
}

/// The exchange/borders phase after joints broke: rank 0 collects every rank's broken joints
/// (global ids of the joints each rank owns), unbinds the thermal nodes across them, and hands
/// every rank its rebuilt subdomain (ownership of triangles does not change). Collective.
pub fn rebuild_after_breakage(
    comm: &Comm,
    info: Option<&ModelInfo>,
    broken_owned: &[u64],
) -> Result<Subdomain, String> {
    let ids: Vec<f64> = broken_owned.iter().map(|&g| g as f64).collect();
    let all = comm.gather_to_root(&ids);
    if comm.is_root() {
        let info = info.ok_or("rank 0 lost the global model")?;
        let mut broken = vec![false; info.fdem.joints.len()];
        for g in all.unwrap_or_default() {
            broken[g as usize] = true;
        }
        let intact: Vec<bool> = broken.iter().map(|b| !b).collect();
        let groups = CornerGroups::new(bind_nodes(info.fdem.n_nodes(), &info.fdem.joints, &intact));
        Ok(send_subdomains(
            comm, &info.fdem, &info.part, &groups, &broken,
        ))
    } else {
        receive_subdomain(comm)
    }
}

/// Rank 0 tells every rank whether it failed; returns the flag on every rank.
fn broadcast_status(comm: &Comm, failed: bool) -> bool {
    let mut flag = failed as u64;
    if let Some(world) = comm.mpi() {
        world.process_at_rank(0).broadcast_into(&mut flag);
    }
    flag != 0
}
