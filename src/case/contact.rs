//! Validation of the `[contact]` table: contact runs only with mechanics, every number is
//! checked here, and defaults that depend on materials (penalty, friction) are left `None`
//! for the mechanics set-up to derive from the bound materials.

use super::scene::{CaseError, Validator};
use super::schema::CaseFile;

/// The validated contact set-up.
#[derive(Clone, Debug, PartialEq)]
pub struct ContactSetup {
    /// Normal penalty (Pa); `None`: the largest joint normal penalty.
    pub penalty: Option<f64>,
    /// Tangential penalty (Pa); `None`: the normal penalty.
    pub tangential_penalty: Option<f64>,
    /// Friction coefficient; `None`: tan of the smallest material friction angle.
    pub friction: Option<f64>,
    pub damping_ratio: f64,
    /// Candidate buffer as a fraction of the mean element size.
    pub buffer: f64,
    /// Conductance of closed crack faces (W/(m^2 K)); `None`: the gap conductance.
    pub conductance: Option<f64>,
    pub max_extent: f64,
    /// Friction sticks elastically in a Newton equilibrium (`equilibrium_friction =
    /// "stick"`, the default) or is held at its history (`"held"`).
    pub stick_in_equilibrium: bool,
}

/// Checks `physics.contact` against the `[contact]` table and validates the table.
/// `heat_across_cracks`: heat and fracture both run (a conductance is meaningful).
pub(super) fn setup(
    v: &Validator<'_>,
    raw: &CaseFile,
    heat_across_cracks: bool,
) -> Result<Option<ContactSetup>, CaseError> {
    let on = raw.physics.contact;
    if !on {
        if raw.contact.is_some() {
            return Err(v.err(
                "contact",
                "a [contact] table is given but physics.contact is off",
            ));
        }
        return Ok(None);
    }
    if !raw.physics.mechanics {
        return Err(v.err("contact", "contact needs mechanics = true"));
    }
    let c = raw.contact.clone().unwrap_or_default();
    // serde defaults do not apply to a missing table
    let (buffer, max_extent) = if raw.contact.is_some() {
        (c.buffer, c.max_extent)
    } else {
        (0.3, 10.0)
    };
    v.positive_opt("penalty", c.penalty)?;
    v.positive_opt("tangential_penalty", c.tangential_penalty)?;
    if let Some(f) = c.friction {
        v.non_negative("friction", f)?;
    }
    v.non_negative("damping_ratio", c.damping_ratio)?;
    if !(buffer > 0.0 && buffer <= 2.0) {
        return Err(v.err(
            "buffer",
            &format!("must lie in (0, 2] (a fraction of the element size), got {buffer}"),
        ));
    }
    if !(max_extent >= 1.0 && max_extent.is_finite()) {
        return Err(v.err(
            "max_extent",
            &format!("must be a finite number of domain sizes >= 1, got {max_extent}"),
        ));
    }
    if let Some(k) = c.conductance {
        v.non_negative("conductance", k)?;
        if !heat_across_cracks {
            return Err(v.err(
                "conductance",
                "heat through contacts needs thermal and fracture physics (it acts on closed \
                 crack faces)",
            ));
        }
    }
    let stick_in_equilibrium = match c.equilibrium_friction.as_deref() {
        None | Some("stick") => true,
        Some("held") => false,
        Some(o) => {
            return Err(v.err(
                "equilibrium_friction",
                &format!("must be \"stick\" or \"held\", got \"{o}\""),
            ))
        }
    };
    Ok(Some(ContactSetup {
        penalty: c.penalty,
        tangential_penalty: c.tangential_penalty,
        friction: c.friction,
        damping_ratio: c.damping_ratio,
        buffer,
        conductance: c.conductance,
        max_extent,
        stick_in_equilibrium,
    }))
}

#[cfg(test)]
mod tests {
    /// Every shipped case file loads (the main job and the examples as well as the
    /// verification cases); the main job runs contact.
    #[test]
    fn shipped_cases_load() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("cases");
        let mut n = 0;
        for dir in [root.clone(), root.join("verify")] {
            for e in std::fs::read_dir(&dir).unwrap() {
                let p = e.unwrap().path();
                if p.extension().is_some_and(|x| x == "toml") {
                    crate::case::load(&p).unwrap_or_else(|e| panic!("{e}"));
                    n += 1;
                }
            }
        }
        assert!(n >= 20, "{n} case files");
        let main = crate::case::load(&root.join("hollow_cylinder_cracking.toml")).unwrap();
        let c = main.contact.expect("the main job runs contact");
        assert_eq!(c.conductance, Some(5000.0));
    }
}
