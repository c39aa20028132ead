//! Mechanics: constant-strain triangles with thermal stress (`cst`), the Munjiza/Yan joint law
//! (`joint`), the step's force passes (`forces`), the central-difference update and the stable
//! step (`integrate`), loads and supports (`conditions`), materials, the subdomain's problem
//! (`problem`), its Newton equilibrium (`newton`) and the adaptive joints' tie nodes (`ties`).
//! Kernels are plain functions over slices; only `problem`, `newton` and `ties` reach other
//! ranks, through `comm`.

pub mod conditions;
pub mod cst;
pub mod damage_mixing;
pub mod forces;
pub mod integrate;
pub mod joint;
pub mod material;
pub mod newton;
pub mod problem;
pub mod ties;
