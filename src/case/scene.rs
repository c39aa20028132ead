//! Parsing and validation of a case file into a `Scene`, the validated description a run is
//! built from. Checks that need the mesh (boundary and region names) are in `Scene::bind`.

use super::mechanics::MechanicsSetup;
use super::schema::{
    CaseFile, FractureTable, MaterialTable, PatchTable, ThermalBoundaryTable, VerifySpec,
};
use super::spans::{keys, place_at, Place, Seg, Spans};
use crate::mechanics::material::{ElasticConstants, ElasticMaterial, JointMaterial};
use crate::mechanics::problem::MechanicalCondition;
use crate::mesh::generate::{Shape, DEFAULT_MAX_TRIANGLES, MAX_TRIANGLES};
use crate::thermal::problem::ThermalMaterial;
use crate::thermal::{BoundaryCondition, TimeFunction};
use std::fmt;
use std::path::{Path, PathBuf};

/// An error in a case file: the file, the line and column when known (with the text of that
/// line), the key, and what is wrong.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CaseError {
    pub file: String,
    pub line: Option<usize>,
    /// In characters, from 1 (u32 and a boxed line keep the error small).
    pub column: Option<u32>,
    /// The offending line of the case file.
    pub source_line: Option<Box<str>>,
    pub key: String,
    pub msg: String,
}

impl CaseError {
    /// The error at `place` (line, column and its text).
    fn at(file: &str, place: Option<Place>, key: &str, msg: &str) -> CaseError {
        CaseError {
            file: file.to_string(),
            line: place.as_ref().map(|p| p.line),
            column: place.as_ref().map(|p| p.column as u32),
            source_line: place.map(|p| p.text.into_boxed_str()),
            key: key.to_string(),
            msg: msg.to_string(),
        }
    }
}

impl fmt::Display for CaseError {
    /// One line, `file:line:column: `key`: message | the offending line`: control
    /// characters (a newline in a quoted value, say) are escaped.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (file, key, msg) = (
            one_line(&self.file),
            one_line(&self.key),
            one_line(&self.msg),
        );
        let place = match (self.line, self.column) {
            (Some(l), Some(c)) => format!("{file}:{l}:{c}"),
            (Some(l), None) => format!("{file}:{l}"),
            _ => file,
        };
        match key.is_empty() {
            false => write!(f, "{place}: `{key}`: {msg}")?,
            true => write!(f, "{place}: {msg}")?,
        }
        match self.source_line.as_deref().map(str::trim) {
            Some(l) if !l.is_empty() => write!(f, " | {}", one_line(l)),
            _ => Ok(()),
        }
    }
}

/// `s` with its control characters escaped (`\n`, `\u{1b}`).
fn one_line(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_control() {
                c.escape_debug().to_string()
            } else {
                c.to_string()
            }
        })
        .collect()
}

/// Most output steps (field writes, start and end included) a case may ask for: an
/// `output.interval` or `output.times` beyond it is refused (a mistyped interval would
/// otherwise fill the disk or the memory).
pub const MAX_OUTPUT_STEPS: usize = 10_000;

impl std::error::Error for CaseError {}

/// Where the mesh comes from.
#[derive(Clone, Debug, PartialEq)]
pub enum MeshSource {
    Generated {
        shape: Shape,
        element_size: f64,
        /// Grains and fractures the mesh follows (`[mesh.grains]`, `[mesh.fractures]`).
        features: Box<crate::mesh::generate::MeshFeatures>,
    },
    Gmsh(PathBuf),
}

/// Thermal time integration.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scheme {
    Explicit,
    BackwardEuler,
    CrankNicolson,
    Steady,
}

impl Scheme {
    pub fn parse(s: &str) -> Option<Scheme> {
        Some(match s {
            "explicit" => Scheme::Explicit,
            "backward_euler" => Scheme::BackwardEuler,
            "crank_nicolson" => Scheme::CrankNicolson,
            "steady" => Scheme::Steady,
            _ => return None,
        })
    }
    pub fn name(&self) -> &'static str {
        match self {
            Scheme::Explicit => "explicit",
            Scheme::BackwardEuler => "backward_euler",
            Scheme::CrankNicolson => "crank_nicolson",
            Scheme::Steady => "steady",
        }
    }
}

/// The validated thermal set-up.
#[derive(Clone, Debug, PartialEq)]
pub struct ThermalSetup {
    pub scheme: Scheme,
    pub time_step: Option<f64>,
    pub safety: f64,
    /// Refuse an explicit step above the stable limit (`thermal.check_time_step`).
    pub check_time_step: bool,
    pub initial_temperature: f64,
    pub tolerance: f64,
    pub max_iterations: usize,
    pub gap_conductance: f64,
    /// Error-controlled heat steps (`[thermal.adaptive]`); None: the fixed `time_step`.
    pub adaptive: Option<crate::thermal::AdaptiveStep>,
    /// Conditions by boundary name, in case-file order.
    pub conditions: Vec<(String, BoundaryCondition)>,
}

/// Output settings.
#[derive(Clone, Debug, PartialEq)]
pub struct OutputSetup {
    pub directory: PathBuf,
    pub prefix: String,
    pub interval: Option<f64>,
    pub times: Vec<f64>,
    pub fields: bool,
    /// Simulated and wall-clock seconds between checkpoints (runs with mechanics).
    pub checkpoint_interval: Option<f64>,
    pub checkpoint_wall: Option<f64>,
}

/// How intact joints are modelled.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum JointMode {
    /// Every joint carries the penalty law from the start (the seed's FDEM).
    Penalty,
    /// Intact joints are ties (`mechanics::ties`), activated at `activation` times their
    /// strength (infinite: never, a scene without fracture).
    Adaptive { activation: f64 },
}

/// A validated case.
#[derive(Clone, Debug)]
pub struct Scene {
    pub name: String,
    pub description: String,
    pub file: PathBuf,
    pub mesh: MeshSource,
    /// Boundary patches applied to the mesh after it is built.
    pub patches: Vec<PatchTable>,
    pub materials: Vec<MaterialTable>,
    pub thermal: Option<ThermalSetup>,
    pub mechanics: Option<MechanicsSetup>,
    /// Present when joints may break.
    pub fracture: Option<FractureTable>,
    /// How intact joints are modelled (`fracture.joints`; also without fracture).
    pub joints: JointMode,
    /// Present when contact runs.
    pub contact: Option<super::contact::ContactSetup>,
    pub end_time: f64,
    pub output: OutputSetup,
    pub verify: Option<VerifySpec>,
    /// The case file's text as read (checkpoints store it, restarts compare it).
    pub text: String,
    /// What the accuracy targets (`[accuracy]`) chose, one sentence each.
    pub choices: Vec<String>,
}

/// Reads and validates a case file.
pub fn load(path: &Path) -> Result<Scene, CaseError> {
    let text = std::fs::read_to_string(path).map_err(|e| CaseError {
        file: path.display().to_string(),
        msg: format!("cannot read the case file: {e}"),
        ..CaseError::default()
    })?;
    load_str(&text, path)
}

/// Validates case text as if read from `path` (relative paths resolve against its directory).
pub fn load_str(text: &str, path: &Path) -> Result<Scene, CaseError> {
    let file = path.display().to_string();
    let syntax = |e: toml::de::Error| {
        let place = e.span().map(|s| place_at(text, s.start));
        CaseError::at(&file, place, "", &e.message().trim().replace('\n', " "))
    };
    // accuracy targets complete the case from the measured fronts before it is read
    let mut doc: toml::Table = toml::from_str(text).map_err(syntax)?;
    let choices = super::accuracy::apply(&mut doc).map_err(|msg| CaseError {
        file: file.clone(),
        msg,
        ..CaseError::default()
    })?;
    let raw: CaseFile = match choices.is_empty() {
        true => toml::from_str(text).map_err(syntax)?,
        false => toml::Value::Table(doc).try_into().map_err(|e| CaseError {
            file: file.clone(),
            msg: format!("after the accuracy targets' choices: {}", e.message()),
            ..CaseError::default()
        })?,
    };
    let v = Validator {
        file: &file,
        text,
        scope: None,
    };
    v.finite_numbers()?;
    let name = match &raw.name {
        Some(n) => {
            v.file_name("name", n)?;
            n.clone()
        }
        None => {
            let stem = path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "case".into());
            if stem.chars().any(char::is_control) {
                return Err(v.err(
                    "name",
                    "the case file's name has a control character: give a `name`",
                ));
            }
            stem
        }
    };
    let dir = path.parent().unwrap_or(Path::new("."));

    let phys = raw.physics.clone();
    if !phys.thermal && !phys.mechanics {
        return Err(v.err(
            "physics",
            "no physics is switched on: set thermal and/or mechanics to true",
        ));
    }
    if phys.fracture && !phys.mechanics {
        return Err(v.err("fracture", "fracture needs mechanics = true"));
    }
    for (on, present, key) in [
        (phys.thermal, raw.thermal.is_some(), "thermal"),
        (phys.mechanics, raw.mechanics.is_some(), "mechanics"),
    ] {
        if on && !present {
            return Err(v.err(
                "physics",
                &format!("physics.{key} is on but the [{key}] table is missing"),
            ));
        }
        if !on && present {
            return Err(v.err(
                key,
                &format!("a [{key}] table is given but physics.{key} is off"),
            ));
        }
    }
    let contact = super::contact::setup(&v.table("contact"), &raw, phys.thermal && phys.fracture)?;
    // without fracture a [fracture] table may only say how intact joints are modelled
    if let (Some(f), false) = (&raw.fracture, phys.fracture) {
        if f.weibull_modulus.is_some()
            || !f.pre_cracks.is_empty()
            || f.activation.is_some()
            || f.grain_boundary.is_some()
        {
            return Err(v.err(
                "fracture",
                "a [fracture] table with strengths, pre-cracks or an activation is given but \
                 physics.fracture is off (only `joints` applies without fracture)",
            ));
        }
    }

    let mesh = v.table("mesh").mesh(&raw, dir)?;
    if raw.materials.is_empty() {
        return Err(v.err("material", "at least one [[material]] table is required"));
    }
    for (i, m) in raw.materials.iter().enumerate() {
        let v = v.within("material", i);
        v.text_name("region", &m.region)?;
        if raw.materials[..i].iter().any(|o| o.region == m.region) {
            return Err(v.err(
                "region",
                &format!(
                    "a second [[material]] table for region '{}': give each region one table",
                    m.region
                ),
            ));
        }
        if let Some(t) = m.initial_temperature {
            v.temperature("initial_temperature", t)?;
        }
        if phys.thermal {
            v.material(m)?;
        } else {
            v.positive("density", m.density)?;
        }
        if phys.mechanics {
            super::mechanics::check_material(&v, m, phys.fracture)?;
        }
    }
    for (i, p) in raw.mesh.patches.iter().enumerate() {
        let v = v.within("mesh.patch", i);
        v.text_name("name", &p.name)?;
        v.text_name("from", &p.from)?;
    }
    let thermal = match &raw.thermal {
        Some(th) => Some(v.table("thermal").thermal(th)?),
        None => None,
    };
    let end_time = match (&raw.time, thermal.as_ref().map(|t| t.scheme)) {
        (Some(_), Some(Scheme::Steady)) if phys.mechanics => return Err(v.err(
            "time",
            "a steady thermal state with mechanics is solved once and relaxed once: remove [time]",
        )),
        (Some(t), _) => {
            v.table("time").positive("end", t.end)?;
            t.end
        }
        (None, Some(Scheme::Steady)) => 0.0,
        (None, _) => {
            return Err(v.err(
                "time",
                "a transient run needs a [time] table with `end` (s)",
            ))
        }
    };
    let mechanics = match &raw.mechanics {
        Some(m) => Some(super::mechanics::setup(
            &v.table("mechanics"),
            m,
            thermal.as_ref(),
        )?),
        None => None,
    };
    let fracture = if phys.fracture {
        let f = raw
            .fracture
            .clone()
            .unwrap_or(super::schema::FractureTable {
                weibull_modulus: None,
                seed: 1,
                pre_cracks: Vec::new(),
                joints: None,
                activation: None,
                grain_boundary: None,
            });
        for (i, c) in f.pre_cracks.iter().enumerate() {
            let v = v.within("fracture.pre_crack", i);
            let l = (c.to[0] - c.from[0]).hypot(c.to[1] - c.from[1]);
            if !(l > 0.0 && l.is_finite()) {
                return Err(v.err(
                    "pre_crack",
                    &format!(
                        "a pre-crack needs two distinct finite end points, got from = {:?}, to = {:?}",
                        c.from, c.to
                    ),
                ));
            }
        }
        if let Some(m) = f.weibull_modulus {
            v.positive("weibull_modulus", m)?;
        }
        Some(f)
    } else {
        None
    };
    let joints = {
        let v = v.table("fracture");
        let f = raw.fracture.as_ref();
        let activation = f.and_then(|f| f.activation).unwrap_or(0.8);
        if !(activation > 0.0 && activation <= 1.0) {
            return Err(v.err(
                "activation",
                &format!("the activation fraction must be in (0, 1], got {activation}"),
            ));
        }
        match f.and_then(|f| f.joints.as_deref()) {
            None | Some("penalty") => JointMode::Penalty,
            Some("adaptive") => JointMode::Adaptive {
                activation: if phys.fracture {
                    activation
                } else {
                    f64::INFINITY
                },
            },
            Some(other) => {
                return Err(v.err(
                    "joints",
                    &format!("unknown joint mode '{other}': expected \"penalty\" or \"adaptive\""),
                ))
            }
        }
    };
    let out = &raw.output;
    {
        let v = v.table("output");
        v.output_schedule(out, end_time)?;
        v.positive_opt("checkpoint_interval", out.checkpoint_interval)?;
        v.positive_opt("checkpoint_wall", out.checkpoint_wall)?;
        if let Some(p) = &out.prefix {
            v.file_name("prefix", p)?;
        }
        if let Some(d) = &out.directory {
            v.text_name("directory", d)?;
        }
    }
    if let Some(spec) = &raw.verify {
        v.table("verify").verify(spec)?;
    }
    let mut times = out.times.clone().unwrap_or_default();
    for &t in &times {
        if !(t >= 0.0 && t <= end_time) {
            return Err(v.err(
                "times",
                &format!("output time {t} is outside [0, {end_time}]"),
            ));
        }
    }
    times.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let output = OutputSetup {
        directory: PathBuf::from(out.directory.clone().unwrap_or_else(|| "out".into())),
        prefix: out.prefix.clone().unwrap_or_else(|| name.clone()),
        interval: out.interval,
        times,
        fields: out.fields.unwrap_or(true),
        checkpoint_interval: out.checkpoint_interval,
        checkpoint_wall: out.checkpoint_wall,
    };
    Ok(Scene {
        name,
        description: raw.description.clone().unwrap_or_default(),
        file: path.to_path_buf(),
        mesh,
        patches: raw.mesh.patches.clone(),
        materials: raw.materials.clone(),
        thermal,
        mechanics,
        fracture,
        joints,
        contact,
        end_time,
        output,
        verify: raw.verify.clone(),
        text: text.to_string(),
        choices,
    })
}

impl Validator<'_> {
    fn thermal(&self, th: &super::schema::ThermalTable) -> Result<ThermalSetup, CaseError> {
        let v = self;
        let scheme = Scheme::parse(&th.scheme).ok_or_else(|| {
            v.err(
                "scheme",
                &format!(
                "unknown scheme '{}': expected explicit, backward_euler, crank_nicolson or steady",
                th.scheme
            ),
            )
        })?;
        v.positive_opt("time_step", th.time_step)?;
        if !(th.safety > 0.0 && (th.safety <= 1.0 || !th.check_time_step)) {
            return Err(v.err(
                "safety",
                "must be in (0, 1] (above 1 only with check_time_step = false)",
            ));
        }
        v.fraction("tolerance", th.tolerance)?;
        v.at_least_one("max_iterations", th.max_iterations as u64)?;
        v.temperature("initial_temperature", th.initial_temperature)?;
        if let Some(g) = th.gap_conductance {
            v.non_negative("gap_conductance", g)?;
        }
        let mut conditions = Vec::new();
        for (i, b) in th.boundaries.iter().enumerate() {
            let v = v.within("thermal.boundary", i);
            v.text_name("name", &b.name)?;
            if conditions.iter().any(|(n, _): &(String, _)| *n == b.name) {
                return Err(v.err_at_value(
                    "name",
                    &b.name,
                    "this boundary has two thermal conditions",
                ));
            }
            if let Some(c) = v.condition(b, th.initial_temperature)? {
                conditions.push((b.name.clone(), c));
            }
        }
        if scheme == Scheme::Steady && th.time_step.is_some() {
            return Err(v.err(
                "time_step",
                "a steady problem is not marched in time: remove it",
            ));
        }
        let adaptive = match &th.adaptive {
            Some(a) => Some(v.adaptive(a, scheme, th.time_step)?),
            None => None,
        };
        Ok(ThermalSetup {
            scheme,
            time_step: th.time_step,
            adaptive,
            safety: th.safety,
            check_time_step: th.check_time_step,
            initial_temperature: th.initial_temperature,
            tolerance: th.tolerance,
            max_iterations: th.max_iterations,
            gap_conductance: th.gap_conductance.unwrap_or(0.0),
            conditions,
        })
    }
}

/// A scene bound to a mesh: per-region materials and initial temperatures, and the
/// conditions on every boundary (by boundary index).
pub struct BoundScene {
    pub materials: Vec<ThermalMaterial>,
    pub initial: Vec<f64>,
    pub conditions: Vec<Option<BoundaryCondition>>,
    /// Mechanics (empty when it does not run): per region.
    pub elastic: Vec<ElasticConstants>,
    pub joints: Vec<JointMaterial>,
    /// Initial velocity per region (m/s).
    pub initial_velocity: Vec<[f64; 2]>,
    pub mech_conditions: Vec<Option<MechanicalCondition>>,
}

impl Scene {
    fn validator(&self) -> Validator<'_> {
        Validator {
            file: self.file.to_str().unwrap_or("case"),
            text: &self.text,
            scope: None,
        }
    }

    /// The material table of every region (its own, else the `"*"` one).
    fn region_materials(&self, region_names: &[String]) -> Result<Vec<&MaterialTable>, CaseError> {
        let v = self.validator();
        for m in &self.materials {
            if m.region != "*" && !region_names.contains(&m.region) {
                return Err(v.err_at_value(
                    "region",
                    &m.region,
                    &format!(
                        "the mesh has no region '{}' (it has: {})",
                        m.region,
                        region_names.join(", ")
                    ),
                ));
            }
        }
        region_names
            .iter()
            .map(|r| {
                self.materials
                    .iter()
                    .find(|m| &m.region == r)
                    .or_else(|| self.materials.iter().find(|m| m.region == "*"))
                    .ok_or_else(|| {
                        v.err(
                            "material",
                            &format!("no material for region '{r}' (add one, or region = \"*\")"),
                        )
                    })
            })
            .collect()
    }

    fn boundary_index(&self, boundary_names: &[String], name: &str) -> Result<usize, CaseError> {
        boundary_names
            .iter()
            .position(|n| n == name)
            .ok_or_else(|| {
                self.validator().err_at_value(
                    "name",
                    name,
                    &format!(
                        "the mesh has no boundary '{}' (it has: {})",
                        name,
                        boundary_names.join(", ")
                    ),
                )
            })
    }

    /// Resolves regions and boundary names against the mesh's names.
    pub fn bind(
        &self,
        region_names: &[String],
        boundary_names: &[String],
    ) -> Result<BoundScene, CaseError> {
        let v = self.validator();
        let mats = self.region_materials(region_names)?;
        let mut b = BoundScene {
            materials: Vec::new(),
            initial: Vec::new(),
            conditions: vec![None; boundary_names.len()],
            elastic: Vec::new(),
            joints: Vec::new(),
            initial_velocity: Vec::new(),
            mech_conditions: vec![None; boundary_names.len()],
        };
        if let Some(th) = &self.thermal {
            for m in &mats {
                b.materials.push(ThermalMaterial {
                    conductivity: m.conductivity.unwrap_or(0.0),
                    capacity: m.density * m.specific_heat.unwrap_or(0.0),
                    source: m.heat_source,
                });
                b.initial
                    .push(m.initial_temperature.unwrap_or(th.initial_temperature));
            }
            for (name, c) in &th.conditions {
                b.conditions[self.boundary_index(boundary_names, name)?] = Some(*c);
            }
        }
        if let Some(me) = &self.mechanics {
            for m in &mats {
                let em = ElasticMaterial {
                    young: m.young_modulus.unwrap_or(0.0),
                    poisson: m.poisson_ratio.unwrap_or(0.0),
                    density: m.density,
                    expansion: m.thermal_expansion.unwrap_or(0.0),
                };
                let c = em.constants(me.plane).map_err(|e| v.err("material", &e))?;
                b.elastic.push(c);
                b.initial_velocity
                    .push(m.initial_velocity.unwrap_or([0.0; 2]));
                let pn = m.normal_penalty.unwrap_or(100.0 * em.young);
                let pt = m.tangential_penalty.unwrap_or(pn);
                let jm = if self.fracture.is_some() {
                    JointMaterial {
                        normal_penalty: pn,
                        tangential_penalty: pt,
                        tensile_strength: m.tensile_strength.unwrap_or(0.0),
                        cohesion: m.cohesion.unwrap_or(0.0),
                        friction_angle: m.friction_angle.unwrap_or(0.0).to_radians(),
                        gf_mode1: m.fracture_energy_mode1.unwrap_or(0.0),
                        gf_mode2: m.fracture_energy_mode2.unwrap_or(0.0),
                    }
                } else {
                    // unbreakable joints: strengths so high that the law stays the penalty line
                    JointMaterial {
                        normal_penalty: pn,
                        tangential_penalty: pt,
                        tensile_strength: 1e6 * pn,
                        cohesion: 1e6 * pt,
                        friction_angle: 0.0,
                        gf_mode1: 1e6 * pn,
                        gf_mode2: 1e6 * pt,
                    }
                };
                jm.validate().map_err(|e| v.err("material", &e))?;
                b.joints.push(jm);
            }
            for (name, c) in &me.conditions {
                b.mech_conditions[self.boundary_index(boundary_names, name)?] = Some(*c);
            }
        }
        Ok(b)
    }
}

#[derive(Clone, Copy)]
pub(super) struct Validator<'a> {
    file: &'a str,
    text: &'a str,
    /// The table being checked (`thermal`), or the array of tables and the index of the table
    /// (`material`, 2): keys are looked up in it first.
    scope: Option<(&'a str, Option<usize>)>,
}

/// The place of the start of line `line` (1-based) of `text`.
fn place_at_line(text: &str, line: usize) -> Place {
    let offset: usize = text
        .split_inclusive('\n')
        .take(line - 1)
        .map(str::len)
        .sum();
    place_at(text, offset)
}

/// Whether `line` (a line of the case text) sets `key`.
fn sets(line: &str, key: &str) -> bool {
    let l = line.trim_start();
    l.starts_with(key) && l[key.len()..].trim_start().starts_with('=')
}

impl Validator<'_> {
    fn adaptive(
        &self,
        a: &super::schema::AdaptiveTable,
        scheme: Scheme,
        time_step: Option<f64>,
    ) -> Result<crate::thermal::AdaptiveStep, CaseError> {
        let v = self;
        if matches!(scheme, Scheme::Explicit | Scheme::Steady) {
            return Err(v.err(
                "adaptive",
                &format!(
                    "adaptive heat steps are for the implicit schemes (backward_euler, \
                     crank_nicolson), not {}: remove [thermal.adaptive]",
                    scheme.name()
                ),
            ));
        }
        v.positive("adaptive.tolerance", a.tolerance)?;
        v.positive_opt("adaptive.initial_step", a.initial_step)?;
        v.positive_opt("adaptive.min_step", a.min_step)?;
        v.positive_opt("adaptive.max_step", a.max_step)?;
        if let (Some(lo), Some(hi)) = (a.min_step, a.max_step) {
            if lo > hi {
                return Err(v.err(
                    "adaptive.min_step",
                    &format!("min_step = {lo:e} s is above max_step = {hi:e} s"),
                ));
            }
        }
        v.positive_opt("adaptive.breakage_step", a.breakage_step)?;
        if let Some(b) = a.burst {
            v.at_least_one("adaptive.burst", b)?;
        }
        Ok(crate::thermal::AdaptiveStep {
            tolerance: a.tolerance,
            initial_step: a.initial_step.or(time_step),
            min_step: a.min_step,
            max_step: a.max_step,
            burst: a.burst.unwrap_or(10),
            breakage_step: a.breakage_step,
        })
    }
}

impl<'a> Validator<'a> {
    /// The same validator looking up lines in the `index`-th `[[table]]` first.
    pub(super) fn within(&self, table: &'a str, index: usize) -> Validator<'a> {
        Validator {
            scope: Some((table, Some(index))),
            ..*self
        }
    }

    /// The same validator looking up keys in `[table]` first.
    pub(super) fn table(&self, table: &'a str) -> Validator<'a> {
        Validator {
            scope: Some((table, None)),
            ..*self
        }
    }

    /// Where `key` (a leaf or a dotted path) is, from the TOML spans: in the scope's table,
    /// else from the root; the scope's table header where its table lacks the key; else its
    /// first appearance anywhere. Text search where the text does not parse.
    fn place_of(&self, key: &str) -> Option<Place> {
        let leaf = key.rsplit('.').next().unwrap_or(key);
        let Some(spans) = Spans::parse(self.text) else {
            return self.line_of(key).map(|l| place_at_line(self.text, l));
        };
        if let Some((table, index)) = self.scope {
            let mut base = keys(table);
            base.extend(index.map(Seg::Index));
            let with = |tail: Vec<Seg<'_>>| {
                let mut p = base.clone();
                p.extend(tail);
                spans.at(&p)
            };
            return with(keys(key))
                .or_else(|| with(vec![Seg::Key(leaf)]))
                .or_else(|| spans.at(&keys(key)))
                .or_else(|| spans.at(&base))
                .or_else(|| spans.first_leaf(leaf));
        }
        spans.at(&keys(key)).or_else(|| spans.first_leaf(leaf))
    }

    /// Line of `key = ...` in the scope's table, else the table's header line (text search).
    fn line_in_scope(&self, leaf: &str) -> Option<usize> {
        let (table, Some(index)) = self.scope? else {
            return None;
        };
        let header = format!("[[{table}]]");
        let lines: Vec<&str> = self.text.lines().collect();
        let start = lines
            .iter()
            .enumerate()
            .filter(|(_, l)| l.split('#').next().unwrap_or("").trim() == header)
            .nth(index)?
            .0;
        let found = lines[start + 1..]
            .iter()
            .take_while(|l| !l.trim_start().starts_with('['))
            .position(|l| sets(l, leaf));
        Some(found.map_or(start, |i| start + 1 + i) + 1)
    }

    /// Line of the first `key = ...` in the text (best effort).
    fn line_of(&self, key: &str) -> Option<usize> {
        let leaf = key.rsplit('.').next().unwrap_or(key);
        if let Some(l) = self.line_in_scope(leaf) {
            return Some(l);
        }
        self.text
            .lines()
            .position(|l| {
                sets(l, leaf) || l.trim() == format!("[{key}]") || l.trim() == format!("[[{key}]]")
            })
            .map(|i| i + 1)
    }
    pub(super) fn err(&self, key: &str, msg: &str) -> CaseError {
        CaseError::at(self.file, self.place_of(key), key, msg)
    }
    /// [`err`](Self::err) on a key that has `value` (the spans find the key of the scope's
    /// table, which has it).
    pub(super) fn err_at_value(&self, key: &str, _value: &str, msg: &str) -> CaseError {
        self.err(key, msg)
    }
    pub(super) fn positive(&self, key: &str, x: f64) -> Result<(), CaseError> {
        if x > 0.0 && x.is_finite() {
            Ok(())
        } else {
            Err(self.err(key, &format!("must be positive and finite, got {x}")))
        }
    }
    pub(super) fn non_negative(&self, key: &str, x: f64) -> Result<(), CaseError> {
        if x >= 0.0 && x.is_finite() {
            Ok(())
        } else {
            Err(self.err(key, &format!("must be zero or positive, got {x}")))
        }
    }
    /// A count of at least one (an iteration or step limit).
    pub(super) fn at_least_one(&self, key: &str, n: u64) -> Result<(), CaseError> {
        match n {
            0 => Err(self.err(key, "must be at least 1")),
            _ => Ok(()),
        }
    }
    /// One of the keywords `options` (the first of each pair) for the key's value, `default`
    /// where it is absent.
    pub(super) fn keyword<T: Copy>(
        &self,
        key: &str,
        value: Option<&str>,
        default: T,
        options: &[(&str, T)],
    ) -> Result<T, CaseError> {
        let Some(value) = value else {
            return Ok(default);
        };
        if let Some(&(_, t)) = options.iter().find(|(name, _)| *name == value) {
            return Ok(t);
        }
        let names: Vec<&str> = options.iter().map(|(name, _)| *name).collect();
        let expected = match names.split_last() {
            Some((last, [])) => last.to_string(),
            Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
            None => String::new(),
        };
        Err(self.err(
            key,
            &format!("unknown {key} '{value}': expected {expected}"),
        ))
    }
    /// A number in (0, 1) (a relative tolerance).
    pub(super) fn fraction(&self, key: &str, x: f64) -> Result<(), CaseError> {
        if x > 0.0 && x < 1.0 {
            Ok(())
        } else {
            Err(self.err(key, &format!("must lie in (0, 1), got {x}")))
        }
    }
    /// An absolute temperature (K): finite and >= 0.
    pub(super) fn temperature(&self, key: &str, x: f64) -> Result<(), CaseError> {
        if x >= 0.0 && x.is_finite() {
            Ok(())
        } else {
            Err(self.err(
                key,
                &format!("must be an absolute temperature (K): finite and >= 0, got {x}"),
            ))
        }
    }
    /// A name printed in messages and files: not empty, one line, no control characters.
    pub(super) fn text_name(&self, key: &str, s: &str) -> Result<(), CaseError> {
        let err = |what: &str| Err(self.err(key, what));
        if s.trim().is_empty() {
            return err("must not be empty");
        }
        if let Some(c) = s.chars().find(|c| c.is_control()) {
            return err(&format!(
                "must be one line of printable text, but it has the control character {:?}",
                c
            ));
        }
        Ok(())
    }
    /// A name that becomes part of a file name in the output folder: also no path separator
    /// and no `..` (it must not lead out of the folder).
    pub(super) fn file_name(&self, key: &str, s: &str) -> Result<(), CaseError> {
        self.text_name(key, s)?;
        if s.contains(['/', '\\']) || s.contains("..") {
            return Err(self.err(
                key,
                &format!(
                    "'{s}' must be a plain file name, without '/', '\\' or '..' (output files \
                     must stay in the output folder)"
                ),
            ));
        }
        Ok(())
    }
    /// Every number anywhere in the file is finite (no `nan`, `inf`, or a literal that
    /// overflows to infinity); the keys' ranges are checked where they are used.
    fn finite_numbers(&self) -> Result<(), CaseError> {
        fn walk(path: &str, v: &toml::Value) -> Option<(String, f64)> {
            match v {
                // a verification's accepted value may be infinite (a divergence it asserts)
                toml::Value::Float(x) if !x.is_finite() && !path.ends_with("accepted") => {
                    Some((path.to_string(), *x))
                }
                toml::Value::Array(a) => a.iter().find_map(|e| walk(path, e)),
                toml::Value::Table(t) => t.iter().find_map(|(k, e)| {
                    let p = if path.is_empty() {
                        k.clone()
                    } else {
                        format!("{path}.{k}")
                    };
                    walk(&p, e)
                }),
                _ => None,
            }
        }
        let Ok(table) = self.text.parse::<toml::Table>() else {
            return Ok(());
        };
        let Some((key, x)) = walk("", &toml::Value::Table(table)) else {
            return Ok(());
        };
        // the place: that key with a literal nan or inf, else the key's first place
        let leaf = key.rsplit('.').next().unwrap_or(&key);
        let place = self
            .text
            .lines()
            .position(|l| {
                let lower = l.to_ascii_lowercase();
                sets(l, leaf) && (lower.contains("nan") || lower.contains("inf"))
            })
            .map(|i| {
                let at = place_at_line(self.text, i + 1);
                let col = at.text.find('=').map_or(0, |c| c + 1);
                let skip = at.text[col..].len() - at.text[col..].trim_start().len();
                Place {
                    column: at.text[..col + skip].chars().count() + 1,
                    ..at
                }
            })
            .or_else(|| self.place_of(leaf));
        Err(CaseError::at(
            self.file,
            place,
            &key,
            &format!("must be a finite number, got {x}"),
        ))
    }
    /// The output schedule writes at most `MAX_OUTPUT_STEPS` steps.
    fn output_schedule(
        &self,
        out: &super::schema::OutputTable,
        end_time: f64,
    ) -> Result<(), CaseError> {
        self.positive_opt("interval", out.interval)?;
        let listed = out.times.as_ref().map_or(0, Vec::len);
        if listed + 2 > MAX_OUTPUT_STEPS {
            return Err(self.err(
                "times",
                &format!(
                    "{listed} output times are more than the limit of {MAX_OUTPUT_STEPS} output \
                     steps"
                ),
            ));
        }
        if let Some(dt) = out.interval {
            let steps = (end_time / dt).floor() + (listed + 2) as f64;
            if steps > MAX_OUTPUT_STEPS as f64 {
                return Err(self.err(
                    "interval",
                    &format!(
                        "an output every {dt} s up to t = {end_time} s makes {steps:.3e} output \
                         steps, more than the limit of {MAX_OUTPUT_STEPS}: use a larger interval"
                    ),
                ));
            }
        }
        Ok(())
    }
    /// The numbers of a `[verify]` table.
    fn verify(&self, spec: &VerifySpec) -> Result<(), CaseError> {
        self.positive("verify.tolerance", spec.tolerance)?;
        for &h in spec.convergence_sizes.iter().flatten() {
            self.positive("convergence_sizes", h)?;
        }
        for c in &spec.checks {
            for &t in c.times.iter().flatten() {
                self.non_negative("verify.check.times", t)?;
            }
        }
        for &h in spec.order.iter().flat_map(|o| &o.sizes) {
            self.positive("verify.order.sizes", h)?;
        }
        Ok(())
    }
    pub(super) fn positive_opt(&self, key: &str, x: Option<f64>) -> Result<(), CaseError> {
        x.map_or(Ok(()), |x| self.positive(key, x))
    }
    pub(super) fn required(&self, key: &str, x: Option<f64>, what: &str) -> Result<f64, CaseError> {
        let x = x.ok_or_else(|| self.err(key, &format!("missing: required for {what}")))?;
        self.positive(key, x)?;
        Ok(x)
    }

    fn mesh(&self, raw: &CaseFile, dir: &Path) -> Result<MeshSource, CaseError> {
        let m = &raw.mesh;
        match (&m.generator, &m.file) {
            (Some(_), Some(_)) => {
                Err(self.err("file", "give either `generator` or `file`, not both"))
            }
            (None, None) => Err(self.err("mesh", "missing `generator` or `file`")),
            (None, Some(f)) => {
                if m.grains.is_some() || m.fractures.is_some() {
                    return Err(self.err(
                        "file",
                        "[mesh.grains] and [mesh.fractures] need a generator, not a mesh file",
                    ));
                }
                let p = dir.join(f);
                if !p.is_file() {
                    return Err(self.err(
                        "file",
                        &format!("mesh file '{}' does not exist", p.display()),
                    ));
                }
                Ok(MeshSource::Gmsh(p))
            }
            (Some(g), None) => {
                let what = format!("the {g} generator");
                let shape = match g.as_str() {
                    "rectangle" => Shape::Rectangle {
                        width: self.required("width", m.width, &what)?,
                        height: self.required("height", m.height, &what)?,
                    },
                    "block" => Shape::Block {
                        width: self.required("width", m.width, &what)?,
                        height: self.required("height", m.height, &what)?,
                    },
                    "disk" => Shape::Disk {
                        radius: self.required("radius", m.radius, &what)?,
                    },
                    "annulus" => {
                        let a = self.required("inner_radius", m.inner_radius, &what)?;
                        let b = self.required("outer_radius", m.outer_radius, &what)?;
                        if a >= b {
                            return Err(self.err("inner_radius", "must be below outer_radius"));
                        }
                        Shape::Annulus {
                            inner_radius: a,
                            outer_radius: b,
                        }
                    }
                    "plate_with_hole" => Shape::PlateWithHole {
                        width: self.required("width", m.width, &what)?,
                        height: self.required("height", m.height, &what)?,
                        radius: self.required("radius", m.radius, &what)?,
                    },
                    other => {
                        return Err(self.err(
                            "generator",
                            &format!("unknown generator '{other}': expected rectangle, block, disk, annulus or plate_with_hole"),
                        ))
                    }
                };
                let h = self.required("element_size", m.element_size, &what)?;
                let estimate = shape.estimated_triangles(h);
                if estimate > DEFAULT_MAX_TRIANGLES && !m.allow_large {
                    return Err(self.err(
                        "element_size",
                        &format!(
                            "h = {h} m makes about {estimate:.2e} triangles, more than the \
                             limit of {DEFAULT_MAX_TRIANGLES:.0e}: use a larger element_size, \
                             or set mesh.allow_large = true (up to {MAX_TRIANGLES:.0e})"
                        ),
                    ));
                }
                let features = super::features::realise(self, raw, &shape, h, dir)?;
                Ok(MeshSource::Generated {
                    shape,
                    element_size: h,
                    features: Box::new(features),
                })
            }
        }
    }

    fn material(&self, m: &MaterialTable) -> Result<(), CaseError> {
        self.positive("density", m.density)?;
        let k = m.conductivity.ok_or_else(|| {
            self.err(
                "conductivity",
                "missing: required for thermal physics (W/(m K))",
            )
        })?;
        self.positive("conductivity", k)?;
        let c = m.specific_heat.ok_or_else(|| {
            self.err(
                "specific_heat",
                "missing: required for thermal physics (J/(kg K))",
            )
        })?;
        self.positive("specific_heat", c)?;
        if !m.heat_source.is_finite() {
            return Err(self.err("heat_source", "must be finite"));
        }
        Ok(())
    }

    fn condition(
        &self,
        b: &ThermalBoundaryTable,
        initial: f64,
    ) -> Result<Option<BoundaryCondition>, CaseError> {
        let value = |what: &str| {
            b.value.ok_or_else(|| {
                self.err_at_value(
                    "name",
                    &b.name,
                    &format!("boundary '{}': `value` is required for {what}", b.name),
                )
            })
        };
        Ok(match b.kind.as_str() {
            "insulated" => None,
            "temperature" => {
                let end = value("a temperature condition")?;
                self.temperature("value", end)?;
                let start = b.start_value.unwrap_or(initial);
                self.temperature("start_value", start)?;
                let f = match b.function.as_deref().unwrap_or("constant") {
                    "constant" => TimeFunction::Constant(end),
                    "ramp" => {
                        let d = self.required("ramp_time", b.ramp_time, "a ramp")?;
                        TimeFunction::Ramp {
                            start,
                            end,
                            duration: d,
                        }
                    }
                    "exponential" => {
                        let tau = self.required("time_constant", b.time_constant, "an exponential approach")?;
                        TimeFunction::Exponential { start, end, tau }
                    }
                    other => {
                        return Err(self.err(
                            "function",
                            &format!("unknown function '{other}': expected constant, ramp or exponential"),
                        ))
                    }
                };
                Some(BoundaryCondition::Temperature(f))
            }
            "flux" => Some(BoundaryCondition::Flux(value("a flux condition")?)),
            "convection" => {
                let h = b.heat_transfer_coefficient.ok_or_else(|| {
                    self.err("heat_transfer_coefficient", "missing: required for convection")
                })?;
                self.non_negative("heat_transfer_coefficient", h)?;
                let amb = b.ambient_temperature.ok_or_else(|| {
                    self.err("ambient_temperature", "missing: required for convection")
                })?;
                self.temperature("ambient_temperature", amb)?;
                Some(BoundaryCondition::Convection { h, ambient: amb })
            }
            other => {
                return Err(self.err_at_value(
                    "type",
                    other,
                    &format!("unknown boundary type '{other}': expected temperature, flux, convection or insulated"),
                ))
            }
        })
    }
}
