//! Building the run's model: rank 0 makes the mesh (generator or Gmsh), checks it, splits it
//! into the FDEM mesh, partitions the triangles with METIS and builds every rank's subdomain
//! (its triangles, joints, vertex stars and thermal lists, the joints of pre-cracks broken),
//! which it sends to that rank. Then rank 0 drops the global mesh and the partition: after
//! set-up no rank holds global arrays. What rank 0 keeps ([`ModelInfo`]) is figures for the
//! reports, the mesh outline (boundary edges, for the plots) and the joint table that the field
//! file's `/mesh/joints` takes at its creation (the run drops it once written). When joints
//! break during the run, every rank splits its own thermal nodes (`crate::bookkeeping`): the
//! run never goes back to a global mesh.
//!
//! The set-up limit that remains: rank 0 meshes, checks and partitions the whole mesh and
//! builds every subdomain, so set-up is serial and rank 0 must hold the whole mesh and its
//! partition for a while (about 0.5 kB per triangle: some 10^7 triangles on a 24 GiB node).
//! What would remove it: a parallel mesh read (each rank reading its share of a partitioned
//! Gmsh file or an HDF5 mesh) and a parallel partitioner (ParMETIS, Debian `libparmetis-dev`),
//! each rank then building its own subdomain from its part and exchanging the vertex stars of
//! its boundary vertices with its neighbours; the subdomain format would not change.

use crate::case::{MeshSource, Scene};
use crate::comm::Comm;
use crate::mesh::quality::{check, QualityReport};
use crate::mesh::{generate, gmsh, FdemMesh, Mesh};
use crate::stars::StarIndex;
use crate::subdomain::{build_subdomain, Subdomain};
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
            features,
        } => generate::generate_with(shape, *element_size, features)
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

/// The joints that start broken: those on a pre-crack or a fracture of the network. A
/// segment that lies on no joint is an error (it must follow mesh edges).
pub fn pre_broken_joints(scene: &Scene, fdem: &FdemMesh) -> Result<Vec<bool>, String> {
    let mut broken = vec![false; fdem.joints.len()];
    let Some(cracks) = crate::joint_sets::initial_cracks(scene) else {
        return Ok(broken);
    };
    let mut hit = vec![false; cracks.labels.len()];
    for (j, joint) in fdem.joints.iter().enumerate() {
        let [a0, a1, _, _] = joint.nodes();
        let p = |i: u32| [fdem.node_x[i as usize], fdem.node_y[i as usize]];
        for k in cracks.index.covering_all(p(a0), p(a1)) {
            broken[j] = true;
            hit[k] = true;
        }
    }
    if let Some(k) = hit.iter().position(|h| !h) {
        return Err(format!(
            "{}: {} lies on no joint: a pre-crack must run along interior mesh edges",
            scene.file.display(),
            cracks.labels[k]
        ));
    }
    Ok(broken)
}

/// What rank 0 keeps after building the model: figures for reports, the mesh outline, and
/// the joint table until the field file takes it. Not the mesh.
pub struct ModelInfo {
    pub quality: QualityReport,
    pub n_triangles: usize,
    pub n_joints: usize,
    pub n_vertices: usize,
    /// Every boundary edge as `[boundary id, x0, y0, x1, y1]` (`io::run_files::boundary_rows`):
    /// the outline of the plots and the field file's `/mesh/boundary_edges`.
    pub outline: Vec<f64>,
    /// Every joint as `[global id, x0, y0, x1, y1]` (`io::run_files::joint_rows`) for the field
    /// file's `/mesh/joints`: taken (and so dropped) by the run when it creates the file.
    pub joint_rows: Option<Vec<f64>>,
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
        let mut own = send_subdomains(comm, &g.fdem, &part, &broken);
        own.n_thermal_nodes_global = comm.sum_u64(own.thermal.n_owned_tnodes as u64);
        let info = ModelInfo {
            quality: g.quality.clone(),
            n_triangles: g.fdem.n_triangles(),
            n_joints: g.fdem.joints.len(),
            n_vertices: g.mesh.n_vertices(),
            outline: crate::io::run_files::boundary_rows(&g.fdem),
            joint_rows: Some(crate::io::run_files::joint_rows(&g.fdem)),
        };
        Ok((own, Some(info)))
    } else {
        if broadcast_status(comm, false) {
            return Err("rank 0 failed to build the model".into());
        }
        let got = receive_subdomain(comm);
        // the global count is collective: every rank takes part, a failed one with none
        let total = comm.sum_u64(got.as_ref().map_or(0, |s| s.thermal.n_owned_tnodes as u64));
        let mut own = got.map_err(|e| format!("rank {rank}: subdomain: {e}"))?;
        own.n_thermal_nodes_global = total;
        Ok((own, None))
    }
}

/// Rank 0 builds every rank's subdomain, sends them, and returns its own.
fn send_subdomains(comm: &Comm, fdem: &FdemMesh, part: &[u32], broken: &[bool]) -> Subdomain {
    let n_ranks = comm.size() as u32;
    let index = StarIndex::new(fdem);
    if let Some(world) = comm.mpi() {
        for r in 1..n_ranks {
            let s = build_subdomain(fdem, part, n_ranks, r, &index, broken);
            let bytes = s.encode();
            world
                .process_at_rank(r as i32)
                .send_with_tag(&bytes[..], TAG_SUBDOMAIN);
        }
    }
    build_subdomain(fdem, part, n_ranks, 0, &index, broken)
}

fn receive_subdomain(comm: &Comm) -> Result<Subdomain, String> {
    let world = comm.mpi().expect("more than one rank implies MPI");
    let (bytes, _) = world
        .process_at_rank(0)
        .receive_vec_with_tag::<u8>(TAG_SUBDOMAIN);
    Subdomain::decode(&bytes)
}

/// Rank 0 tells every rank whether it failed; returns the flag on every rank.
fn broadcast_status(comm: &Comm, failed: bool) -> bool {
    let mut flag = failed as u64;
    if let Some(world) = comm.mpi() {
        world.process_at_rank(0).broadcast_into(&mut flag);
    }
    flag != 0
}
