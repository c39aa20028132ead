//! The TOML schema of a case file, as serde types. Unknown keys are errors
//! (`deny_unknown_fields`); optional keys have documented defaults.

use serde::{Deserialize, Deserializer};

/// `[f64; N]` from an array of exactly `N` numbers (serde's fixed-size arrays take the first
/// `N` elements of a longer array and drop the rest without a word).
fn exact<'de, D: Deserializer<'de>, const N: usize>(d: D) -> Result<[f64; N], D::Error> {
    let v = Vec::<f64>::deserialize(d)?;
    v.try_into().map_err(|v: Vec<f64>| {
        serde::de::Error::invalid_length(v.len(), &format!("an array of {N} numbers").as_str())
    })
}

/// `exact` for an optional key (used with `#[serde(default)]`).
fn exact_opt<'de, D: Deserializer<'de>, const N: usize>(
    d: D,
) -> Result<Option<[f64; N]>, D::Error> {
    exact::<D, N>(d).map(Some)
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct CaseFile {
    /// Case name (default: the file stem).
    pub name: Option<String>,
    pub description: Option<String>,
    pub mesh: MeshTable,
    #[serde(default)]
    pub physics: PhysicsTable,
    #[serde(rename = "material", default)]
    pub materials: Vec<MaterialTable>,
    pub thermal: Option<ThermalTable>,
    pub mechanics: Option<MechanicsTable>,
    pub fracture: Option<FractureTable>,
    pub contact: Option<ContactTable>,
    pub time: Option<TimeTable>,
    #[serde(default)]
    pub output: OutputTable,
    pub verify: Option<VerifySpec>,
    /// A sweep over the case's knobs (`fdemtm study`; `crate::study::spec` reads it, every
    /// other command ignores it).
    #[serde(rename = "study")]
    pub _study: Option<toml::Value>,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct MeshTable {
    /// `rectangle`, `block` (structured), `disk`, `annulus`, `plate_with_hole`; or absent when `file` is given.
    pub generator: Option<String>,
    /// Gmsh MSH 4.1 file, relative to the case file.
    pub file: Option<String>,
    pub width: Option<f64>,
    pub height: Option<f64>,
    pub radius: Option<f64>,
    pub inner_radius: Option<f64>,
    pub outer_radius: Option<f64>,
    /// Target element edge length (m); required for generators.
    pub element_size: Option<f64>,
    /// Named patches cut out of existing boundaries (loading platens, heated windows).
    #[serde(rename = "patch", default)]
    pub patches: Vec<PatchTable>,
    /// Allow a generated mesh of more than `generate::DEFAULT_MAX_TRIANGLES` (estimated)
    /// triangles (default false).
    #[serde(default)]
    pub allow_large: bool,
    /// A Voronoi grain structure (rectangle generator): regions are its minerals.
    pub grains: Option<GrainsTable>,
    /// A pre-existing fracture network the mesh follows; its joints start broken.
    pub fractures: Option<FracturesTable>,
}

/// `[mesh.grains]`: Poisson seeds, Lloyd-relaxed, their Voronoi cells the grains.
#[derive(Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GrainsTable {
    /// Target grain size (m): diameter of the circle of the mean grain area.
    pub grain_size: f64,
    /// Lloyd relaxation steps (default 5; 0: Poisson-Voronoi, the widest size spread).
    #[serde(default = "five")]
    pub lloyd_iterations: u64,
    /// Seed of the grain seeds and of the mineral order (default 1).
    #[serde(default = "one")]
    pub seed: u64,
    #[serde(rename = "mineral", default)]
    pub minerals: Vec<MineralTable>,
}

/// `[[mesh.grains.mineral]]`: a mineral (a region of the mesh) and its area fraction.
#[derive(Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MineralTable {
    pub name: String,
    pub fraction: f64,
}

/// `[mesh.fractures]`: segments from a CSV file and/or stochastic sets.
#[derive(Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FracturesTable {
    /// CSV of segments `x0,y0,x1,y1` (m), relative to the case file.
    pub file: Option<String>,
    /// Seed of the sets (default 1).
    #[serde(default = "one")]
    pub seed: u64,
    #[serde(rename = "set", default)]
    pub sets: Vec<FractureSetTable>,
}

/// `[[mesh.fractures.set]]`: one fracture set.
#[derive(Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FractureSetTable {
    /// Exactly one of: a fixed number, fractures per m^2 (Poisson), or a target P21 (1/m).
    pub count: Option<u64>,
    pub density: Option<f64>,
    pub p21: Option<f64>,
    /// `uniform` (default) or `fisher` (von Mises: `mean_angle`, `kappa`).
    pub orientation: Option<String>,
    /// Mean direction (degrees counter-clockwise from +x).
    pub mean_angle: Option<f64>,
    /// Concentration of the von Mises distribution (> 0).
    pub kappa: Option<f64>,
    /// Lengths: density `~ l^-length_exponent` on `[length_min, length_max]` (m).
    pub length_min: f64,
    pub length_max: f64,
    pub length_exponent: f64,
}

fn five() -> u64 {
    5
}

/// A new named boundary made of the edges of boundary `from` whose midpoints lie in a box
/// (absent bounds are open) or within `angle` degrees of a direction (for circles).
#[derive(Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PatchTable {
    pub name: String,
    pub from: String,
    pub x_min: Option<f64>,
    pub x_max: Option<f64>,
    pub y_min: Option<f64>,
    pub y_max: Option<f64>,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct PhysicsTable {
    #[serde(default = "yes")]
    pub thermal: bool,
    #[serde(default)]
    pub mechanics: bool,
    #[serde(default)]
    pub fracture: bool,
    #[serde(default)]
    pub contact: bool,
}

impl Default for PhysicsTable {
    fn default() -> Self {
        PhysicsTable {
            thermal: true,
            mechanics: false,
            fracture: false,
            contact: false,
        }
    }
}

fn yes() -> bool {
    true
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct MaterialTable {
    /// Region name the material applies to; `"*"` (default) for every region without its own.
    #[serde(default = "star")]
    pub region: String,
    /// kg/m^3
    pub density: f64,
    /// J/(kg K); required when thermal physics runs.
    pub specific_heat: Option<f64>,
    /// W/(m K); required when thermal physics runs.
    pub conductivity: Option<f64>,
    /// Volumetric heat source, W/m^3 (default 0).
    #[serde(default)]
    pub heat_source: f64,
    /// Initial temperature of the region (K); overrides `thermal.initial_temperature`.
    pub initial_temperature: Option<f64>,
    // Mechanical properties, used when mechanics runs (later issues).
    pub young_modulus: Option<f64>,
    pub poisson_ratio: Option<f64>,
    pub thermal_expansion: Option<f64>,
    pub tensile_strength: Option<f64>,
    pub cohesion: Option<f64>,
    pub friction_angle: Option<f64>,
    pub fracture_energy_mode1: Option<f64>,
    pub fracture_energy_mode2: Option<f64>,
    pub normal_penalty: Option<f64>,
    pub tangential_penalty: Option<f64>,
    /// Initial velocity of the region's nodes [vx, vy] (m/s), default at rest.
    #[serde(default, deserialize_with = "exact_opt::<_, 2>")]
    pub initial_velocity: Option<[f64; 2]>,
}

fn star() -> String {
    "*".into()
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct ThermalTable {
    /// `explicit`, `backward_euler`, `crank_nicolson` or `steady`.
    pub scheme: String,
    /// Requested step (s); explicit default: the stable step times `safety`.
    pub time_step: Option<f64>,
    /// Safety factor on the explicit stable step (default 0.9).
    #[serde(default = "safety")]
    pub safety: f64,
    /// Refuse an explicit step above the stable limit (default true). Switching it off is
    /// for stability studies (a step above the limit is then warned about and taken; `safety`
    /// may exceed 1).
    #[serde(default = "yes")]
    pub check_time_step: bool,
    /// Initial temperature (K), default 0.
    #[serde(default)]
    pub initial_temperature: f64,
    /// CG relative residual tolerance (default 1e-10).
    #[serde(default = "tolerance")]
    pub tolerance: f64,
    /// CG iteration limit (default 10000).
    #[serde(default = "max_iterations")]
    pub max_iterations: usize,
    /// Conductance across broken joints, W/(m^2 K) (used when fracture runs).
    pub gap_conductance: Option<f64>,
    /// Error-controlled heat steps (implicit schemes); absent: the fixed `time_step`.
    pub adaptive: Option<AdaptiveTable>,
    #[serde(rename = "boundary", default)]
    pub boundaries: Vec<ThermalBoundaryTable>,
}

/// `[thermal.adaptive]`: heat steps chosen by a local error estimate.
#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct AdaptiveTable {
    /// Largest estimated local temperature error of one step (K, max over nodes).
    pub tolerance: f64,
    /// First step (s); default `thermal.time_step`, else end time / 1000.
    pub initial_step: Option<f64>,
    /// Smallest and largest steps (s); defaults end time * 1e-9 and unbounded.
    pub min_step: Option<f64>,
    pub max_step: Option<f64>,
    /// Most joints one heat step may break before it is taken again shorter (default 10).
    pub burst: Option<u64>,
    /// Longest heat step in which joints may break (s; default: no limit).
    pub breakage_step: Option<f64>,
}

fn safety() -> f64 {
    0.9
}
fn tolerance() -> f64 {
    1e-10
}
fn max_iterations() -> usize {
    10000
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct ThermalBoundaryTable {
    /// Name of a mesh boundary.
    pub name: String,
    /// `temperature`, `flux`, `convection` or `insulated`.
    #[serde(rename = "type")]
    pub kind: String,
    /// Temperature (K) or flux into the body (W/m^2).
    pub value: Option<f64>,
    /// Temperature time function: `constant` (default), `ramp`, `exponential`.
    pub function: Option<String>,
    /// Start value of a ramp or exponential (default: the initial temperature).
    pub start_value: Option<f64>,
    /// Duration of a ramp (s).
    pub ramp_time: Option<f64>,
    /// Time constant of an exponential approach (s).
    pub time_constant: Option<f64>,
    /// Convection coefficient h, W/(m^2 K).
    pub heat_transfer_coefficient: Option<f64>,
    /// Convection ambient temperature (K).
    pub ambient_temperature: Option<f64>,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct TimeTable {
    /// End time (s).
    pub end: f64,
}

#[derive(Deserialize, Debug, Clone, Default)]
#[serde(deny_unknown_fields)]
pub struct OutputTable {
    /// Output directory, relative to the working directory (default `out`).
    pub directory: Option<String>,
    /// File name prefix (default: the case name).
    pub prefix: Option<String>,
    /// Time between field outputs (s); default: start and end only.
    pub interval: Option<f64>,
    /// Explicit output times (s), in addition to start and end.
    pub times: Option<Vec<f64>>,
    /// Write HDF5/XDMF fields (default true).
    pub fields: Option<bool>,
    /// Simulated time between checkpoints (s); runs with mechanics. Default: none (a stop
    /// signal still writes one).
    pub checkpoint_interval: Option<f64>,
    /// Wall-clock time between checkpoints (s).
    pub checkpoint_wall: Option<f64>,
}

/// What `fdemtm verify` checks for this case (the analytic solution is chosen by `kind`).
#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct VerifySpec {
    /// `field` (data: `crate::verify::field`) or an event case's driver.
    pub kind: String,
    /// Error tolerance of the main check.
    pub tolerance: f64,
    /// Element sizes of an event case's generated meshes (the Brazilian disk), coarse to fine.
    pub convergence_sizes: Option<Vec<f64>>,
    /// Case-specific parameters of the check (`[verify.params]`), read by the case's code.
    pub params: Option<toml::Table>,
    /// Field cases (`kind = "field"`, `crate::verify::field`): the closed form's name, the
    /// runs, the checks, the order study, the axis of `--plots`.
    pub solution: Option<String>,
    #[serde(default, rename = "run")]
    pub runs: Vec<crate::verify::field::RunSpec>,
    #[serde(default, rename = "check")]
    pub checks: Vec<crate::verify::field::CheckSpec>,
    pub order: Option<crate::verify::field::OrderSpec>,
    pub plot: Option<String>,
    /// Event (driver) cases: the values their checks gave when last accepted, one per check
    /// in the driver's order (field cases keep theirs in each `[[verify.check]]`).
    #[serde(default)]
    pub accepted: Vec<f64>,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct MechanicsTable {
    /// `stress` or `strain` (plane stress / plane strain).
    pub plane: String,
    /// `quasi_static` (default with heat: relax to equilibrium after every heat step) or
    /// `dynamic` (one shared step).
    pub coupling: Option<String>,
    /// Stress-free temperature T0 (K), default the thermal initial temperature.
    pub reference_temperature: Option<f64>,
    /// Damping as a fraction of the critical `mu_c = 2 h sqrt(rho E)` (default: quasi-static
    /// relaxation damps the slowest, domain-size mode critically; dynamic runs are undamped).
    pub damping: Option<f64>,
    /// Requested step (s); default `safety` times the stable estimate.
    pub time_step: Option<f64>,
    /// Safety factor on the stable estimate `h / sqrt(max(M, p) / rho)` (default 0.5; the
    /// stable limit is about 0.85).
    #[serde(default = "mech_safety")]
    pub safety: f64,
    /// Relaxation stops when the largest unbalanced force is below this fraction of the
    /// largest internal force (default 1e-4).
    #[serde(default = "residual")]
    pub residual_tolerance: f64,
    /// Relaxation step limit per heat step (default 200000).
    #[serde(default = "max_relax")]
    pub max_relaxation_steps: usize,
    /// Quasi-static equilibrium: `newton` (default: Newton, linear steps by `linear_solver`,
    /// PETSc) or `relaxation` (damped explicit steps).
    pub equilibrium: Option<String>,
    /// Newton's linear solves: `auto` (default: direct below `DIRECT_LIMIT` unknowns,
    /// Krylov above), `direct` (MUMPS) or `krylov` (GMRES + GAMG, direct where it fails).
    pub linear_solver: Option<String>,
    /// Newton iterations per damage pass (default 50).
    #[serde(default = "max_newton")]
    pub max_newton_iterations: usize,
    /// Newton: the damage passes stop when no joint's damage grew by more than this (default
    /// 0.01) and none broke.
    #[serde(default = "damage_tol")]
    pub damage_tolerance: f64,
    /// Newton: damage passes per round at one load level (default 60); a crack cascade may
    /// take 8 rounds before the relaxation carries it on.
    #[serde(default = "max_passes")]
    pub max_damage_passes: usize,
    /// Newton: solve with the tangent of an earlier iterate (its factorisation or multigrid
    /// reused) while that lowers the residual by half per iteration: `intact` (default: while
    /// no joint is damaged), `always` or `never`.
    pub reuse_tangent: Option<String>,
    /// Newton: Anderson acceleration of the damage passes' fixed point, `anderson` or `none`.
    pub damage_acceleration: Option<String>,
    /// Gravity (m/s^2), default none.
    #[serde(default, deserialize_with = "exact_opt::<_, 2>")]
    pub gravity: Option<[f64; 2]>,
    /// Initial stress [sxx, syy, sxy] (Pa), default none.
    #[serde(default, deserialize_with = "exact_opt::<_, 3>")]
    pub initial_stress: Option<[f64; 3]>,
    /// Refuse a time step above the stable limit (default true). Switching it off is for
    /// stability studies: the energy guard then stops a diverging run.
    #[serde(default = "yes")]
    pub check_time_step: bool,
    #[serde(rename = "boundary", default)]
    pub boundaries: Vec<MechanicsBoundaryTable>,
}

fn mech_safety() -> f64 {
    0.5
}
fn residual() -> f64 {
    1e-4
}
fn max_relax() -> usize {
    200_000
}
fn max_newton() -> usize {
    50
}
fn max_passes() -> usize {
    60
}
fn damage_tol() -> f64 {
    1e-2
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct MechanicsBoundaryTable {
    pub name: String,
    /// `fixed`, `velocity`, `traction`, `pressure` or `free`.
    #[serde(rename = "type")]
    pub kind: String,
    /// For `fixed`: `x`, `y` or `both` (default both).
    pub components: Option<String>,
    /// For `velocity` (m/s); an absent component is free.
    pub vx: Option<f64>,
    pub vy: Option<f64>,
    /// For `traction` (Pa).
    pub tx: Option<f64>,
    pub ty: Option<f64>,
    /// For `pressure` (Pa, positive pushing in).
    pub value: Option<f64>,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct FractureTable {
    /// Weibull modulus of a statistical joint strength (tensile strength and cohesion scaled
    /// per joint by a Weibull variate of mean 1); absent: uniform strength.
    pub weibull_modulus: Option<f64>,
    /// Seed of the strength distribution (default 1). Same seed, same joints.
    #[serde(default = "one")]
    pub seed: u64,
    /// Pre-existing cracks: straight segments along mesh edges whose joints start broken
    /// (natural fractures, notches, saw cuts).
    #[serde(rename = "pre_crack", default)]
    pub pre_cracks: Vec<PreCrackTable>,
    /// Intact joints: `"penalty"` (default: every joint carries its penalty law from the
    /// start) or `"adaptive"` (intact joints are ties, the corners sharing one displacement,
    /// until the traction across one reaches `activation` times its strength).
    pub joints: Option<String>,
    /// Fraction of a joint's strength at which an adaptive joint is activated (default 0.8),
    /// in (0, 1].
    pub activation: Option<f64>,
    /// Joint properties on grain boundaries (`[mesh.grains]`); absent keys: the region's.
    pub grain_boundary: Option<GrainBoundaryTable>,
}

/// `[fracture.grain_boundary]`: the strength and fracture energies of joints between grains.
#[derive(Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GrainBoundaryTable {
    pub tensile_strength: Option<f64>,
    pub cohesion: Option<f64>,
    /// Degrees.
    pub friction_angle: Option<f64>,
    pub fracture_energy_mode1: Option<f64>,
    pub fracture_energy_mode2: Option<f64>,
}

/// A pre-existing crack from `from` to `to` (m): every joint whose edge lies on it starts
/// broken.
#[derive(Deserialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PreCrackTable {
    #[serde(deserialize_with = "exact::<_, 2>")]
    pub from: [f64; 2],
    #[serde(deserialize_with = "exact::<_, 2>")]
    pub to: [f64; 2],
}

impl PreCrackTable {
    /// Whether the edge `a`-`b` lies on the segment (within 1e-9 of its length).
    pub fn covers(&self, a: [f64; 2], b: [f64; 2]) -> bool {
        self.segment().covers(a, b)
    }

    pub fn segment(&self) -> crate::mesh::segments::Segment {
        crate::mesh::segments::Segment::new(self.from, self.to)
    }
}

fn one() -> u64 {
    1
}

/// Contact between fragments and bodies (used when `physics.contact` is on).
#[derive(Deserialize, Debug, Clone, Default)]
#[serde(deny_unknown_fields)]
pub struct ContactTable {
    /// Normal contact penalty p (Pa): contact stress `p phi` (default: the largest joint
    /// normal penalty of the materials, itself 100 E by default).
    pub penalty: Option<f64>,
    /// Tangential (stick) penalty (Pa), default the normal penalty.
    pub tangential_penalty: Option<f64>,
    /// Coulomb friction coefficient (default: tan of the smallest material friction angle,
    /// 0 where no material gives one).
    pub friction: Option<f64>,
    /// Normal contact damping as a fraction of critical per pair (default 0).
    #[serde(default)]
    pub damping_ratio: f64,
    /// Candidate buffer (skin) as a fraction of the mean element size (default 0.3):
    /// candidates are rebuilt when a node has moved half of it.
    #[serde(default = "contact_buffer")]
    pub buffer: f64,
    /// Heat conductance of closed crack faces, W/(m^2 K) (default: the gap conductance).
    pub conductance: Option<f64>,
    /// A fragment more than this many domain sizes outside the initial domain stops the run
    /// (default 10).
    #[serde(default = "contact_extent")]
    pub max_extent: f64,
    /// Friction in a Newton equilibrium: `stick` (default: the history plus the elastic
    /// stick of the slip since the last converged load level, capped at Coulomb, its stiffness
    /// in the tangent with that of contacts at zero gap) or `held` (the history held through
    /// the equilibrium: no tangential stiffness; cheaper where no body rests on friction).
    pub equilibrium_friction: Option<String>,
}

fn contact_buffer() -> f64 {
    0.3
}
fn contact_extent() -> f64 {
    10.0
}
